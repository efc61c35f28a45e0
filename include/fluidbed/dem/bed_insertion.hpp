#pragma once
// Initial particles: random non-overlapping insertion in a region of the box (to settle under gravity), or a
// LAMMPS/LIGGGHTS 'sphere' data file (the peers' settled beds). Every rank builds the same full list; the DEM
// keeps what its blocks own.
#include <string>
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/dem/contact_model.hpp"

namespace fb::dem {

struct ParticleInit {
  double x[3];
  double v[3];
  double w[3];
};

struct BedInsertion {
  // Fills `out` (ids are the indices) from the bed_* keys; identical on every rank.
  static PetscErrorCode create(MPI_Comm comm, const BedParams &p, const ContactModel &cm, const Box &box,
                               std::vector<ParticleInit> &out);
  // Random sequential addition of n spheres of diameter d with a surface gap >= gap in [lo, hi] (centres).
  static PetscErrorCode random(MPI_Comm comm, long n, double d, double gap, const Box &region, uint64_t seed,
                               std::vector<ParticleInit> &out);
  // n random sites of a cubic lattice of spacing 1.05 (d + gap), each jittered: no overlaps by construction.
  static PetscErrorCode lattice(MPI_Comm comm, long n, double d, double gap, const Box &region, uint64_t seed,
                                std::vector<ParticleInit> &out);
  // Checks what the file says against the run: diameter and density, the box (x, y bounds), every particle
  // inside the walls and above the floor, and no two particles overlapping by more than max_overlap d. Refuses a
  // directory, a file without an 'N atoms' header line and an Atoms section of another atom style than sphere;
  // `origin` (Params::origin of bed_file, "" for none) says in those messages where the path was given.
  static PetscErrorCode read_lammps_data(MPI_Comm comm, const std::string &path, const ContactModel &cm,
                                         const Box &box, std::vector<ParticleInit> &out, double max_overlap = 0.02,
                                         const std::string &origin = "");
  // The packing fraction random sequential addition reaches in reasonable time (it jams at 0.38 in bulk; walls
  // and the surface gap lower that), and what the jittered lattice holds (0.52 at zero spacing, 0.45 with room).
  static constexpr double kMaxInsertionFraction = 0.30;
  static constexpr double kMaxLatticeFraction = 0.45;
};

} // namespace fb::dem
