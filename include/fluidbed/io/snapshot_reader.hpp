#pragma once
// Reading snapshot files (format "fluidbed-snapshot-1", docs/output.md) in parallel.
//
// open() validates the whole structure (format, attributes, every dataset's shape and type, n_particles, and
// optionally that the ids are 0..N-1 in order) before anything is read, and every malformed input stops with
// a PETSc error naming the file and what is wrong. All calls are collective over the reader's communicator.
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/core/redistribute.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace fb::io {

struct SnapshotInfo {
  std::string path;
  double time = 0;
  int64_t step = 0, n_particles = 0;
  std::array<double, 3> domain_lo{0, 0, 0}, domain_hi{0, 0, 0};
  std::array<int, 3> grid_cells{0, 0, 0}; // (nx, ny, nz); gas datasets are [nz][ny][nx]
  // The particles' own walls (root attributes particles_lo / particles_hi): in a coupled run the floor lies one
  // gas cell above domain_lo z (the plenum). Files written before these attributes existed lack them; then
  // has_particle_box is false and particles_lo/hi repeat domain_lo/hi.
  bool has_particle_box = false;
  std::array<double, 3> particles_lo{0, 0, 0}, particles_hi{0, 0, 0};
  bool has_porosity = false, has_pressure = false, has_velocity = false;
  std::vector<std::pair<std::string, std::string>> parameters; // /parameters, in name order
  // The value of a /parameters key, or "" (and false) when absent.
  bool parameter(const std::string &key, std::string *value) const;
};

class SnapshotReader {
public:
  // Opens and validates. check_ids reads /particles/id (each rank its id range) and requires row i to hold id i.
  PetscErrorCode open(MPI_Comm comm, const std::string &path, bool check_ids = true);
  PetscErrorCode close();
  const SnapshotInfo &info() const { return info_; }
  MPI_Comm comm() const { return file_.comm(); }

  // Rows [begin, end) of /particles/<name> (position, velocity, angular_velocity) into out[(end-begin)*3].
  PetscErrorCode read_particles(const std::string &name, int64_t begin, int64_t end, double *out);
  PetscErrorCode read_positions(int64_t begin, int64_t end, double *xyz) {
    return read_particles("position", begin, end, xyz);
  }
  PetscErrorCode read_ids(int64_t begin, int64_t end, int64_t *ids);
  // z-planes [z0, z1) of /gas/<name> (porosity, pressure: [z1-z0][ny][nx]; velocity: [z1-z0][ny][nx][3]).
  PetscErrorCode read_gas(const std::string &name, int z0, int z1, double *out);
  PetscErrorCode read_porosity(int z0, int z1, double *out) { return read_gas("porosity", z0, z1, out); }
  // Checks /particles/id row by row (rank r reads its id range); called by open() when check_ids.
  PetscErrorCode validate_ids();

  // The generic file, for callers that store more (checkpoints).
  const h5::File &file() const { return file_; }

private:
  h5::File file_;
  SnapshotInfo info_;
};

// The z-planes rank `rank` of `size` reads in a slab split of nz planes.
std::pair<int, int> z_slab(int nz, int rank, int size);

} // namespace fb::io
