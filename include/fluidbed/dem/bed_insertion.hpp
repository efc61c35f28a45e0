#pragma once
// Initial particles: random non-overlapping insertion in a region of the box (to settle under gravity), or a
// LAMMPS/LIGGGHTS 'sphere' data file (the peers' settled beds). Every rank builds the same full list; the DEM
// keeps what its blocks own.
#include <string>
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/dem/contact_model.hpp"

namespace fb {

struct ParticleInit {
  double x[3];
  double v[3];
  double w[3];
};

struct BedInsertion {
  static void declare(Params &P);
  // Fills `out` (ids are the indices) from the bed_* keys; identical on every rank.
  static PetscErrorCode create(MPI_Comm comm, const Params &P, const ContactModel &cm, const Box &box,
                               std::vector<ParticleInit> &out);
  // Random sequential addition of n spheres of diameter d with a surface gap >= gap in [lo, hi] (centres).
  static PetscErrorCode random(MPI_Comm comm, long n, double d, double gap, const Box &region, uint64_t seed,
                               std::vector<ParticleInit> &out);
  static PetscErrorCode read_lammps_data(MPI_Comm comm, const std::string &path, const ContactModel &cm,
                                         const Box &box, std::vector<ParticleInit> &out);
  // The packing fraction random insertion can reach in reasonable time (jamming of RSA is 0.38).
  static constexpr double kMaxInsertionFraction = 0.35;
};

} // namespace fb
