#pragma once
// Snapshot output: one parallel HDF5 file per snapshot (format "fluidbed-snapshot-1", docs/output.md) plus
// XDMF side files so ParaView opens the particles and the gas fields directly.
//
// The writer knows nothing of the DEM's data structures: the solver passes views (pointers into its own
// arrays, any order, any rank) and the writer moves particles to their id-range owner (redistribute.hpp)
// so the file holds them in id order, each rank writing one contiguous hyperslab collectively.
#include <petscvec.h>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/core/petsc_compat.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace fb::io {

inline constexpr const char *kSnapshotFormat = "fluidbed-snapshot-1";

// The particles this rank holds, structure of arrays, in any order. x/v/w[d] point to n_local values of
// component d (positions [m], velocities [m/s], angular velocities [rad/s]).
struct ParticleView {
  int64_t n_global = 0, n_local = 0;
  const int64_t *id = nullptr;
  const double *x[3] = {nullptr, nullptr, nullptr};
  const double *v[3] = {nullptr, nullptr, nullptr};
  const double *w[3] = {nullptr, nullptr, nullptr};
  // The particles' own walls (their floor lies above the gas grid's plenum layer), written as the attributes
  // particles_lo / particles_hi so that an analysis measures positions from them without re-deriving solver
  // rules. Null: not written (a reader then falls back to domain_lo / domain_hi).
  const fb::Box *box = nullptr;
};

// Gas fields as DMDA global Vecs: porosity and pressure on the grid's cell DM (dof 1), velocity_cc the
// cell-centred gas velocity on a DMDA with the same layout and dof 3 (DMDACreateCompatibleDMDA(grid.dm(), 3)).
// Any Vec may be null (not written); the grid gives the domain and cell-count attributes.
struct GasView {
  const fb::Grid *grid = nullptr;
  Vec porosity = nullptr;
  Vec pressure = nullptr;
  Vec velocity_cc = nullptr;
};

using ParamList = std::vector<std::pair<std::string, std::string>>;

// Writes one snapshot file at `path` (collective). The domain_lo/hi and grid_cells attributes come from
// gas->grid; without a gas view (a DEM-only scene) pass `box` instead (grid_cells is then 0 0 0). The file is
// written under path + ".part" and renamed when complete, so `path` never names a half-written snapshot. The
// file's space is claimed before it is written (h5::File::create): on a full disk every rank stops with one
// error naming the file, and `note` (what the caller keeps, what to do) ends its message.
PetscErrorCode write_snapshot(MPI_Comm comm, const std::string &path, double time, int64_t step,
                              const ParticleView &particles, const GasView *gas, const ParamList &params,
                              const fb::Box *box = nullptr, const std::string &note = "");

// One snapshot's entry in the XDMF side files.
struct XdmfEntry {
  std::string file; // name relative to the directory, e.g. snap_000012.h5
  double time = 0;
  int64_t n_particles = 0;
  std::array<int, 3> cells{0, 0, 0};
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};
  bool porosity = false, pressure = false, velocity = false;
};
// Writes DIR/particles.xmf (and DIR/gas.xmf when any entry has gas fields) for the given entries, rank-local:
// the caller decides which rank writes. Each file is written to a temporary name and renamed, so a reader (or a
// run stopped at any moment) always finds a complete, valid XDMF file.
PetscErrorCode write_xdmf_files(const std::string &dir, const std::vector<XdmfEntry> &entries);

// A directory of snapshots with its XDMF files: owns DIR, the snapshot counter and the XDMF entries.
class SnapshotSeries {
public:
  // Creates DIR (and parents) if needed. first_index > 0 continues a restarted run: the existing snapshots with
  // smaller indices are listed in the XDMF files again (their metadata is re-read), later ones are overwritten.
  PetscErrorCode open(MPI_Comm comm, const std::string &dir, int64_t first_index = 0);
  // A restart at time t_keep: lists DIR's snapshots in index order up to the last readable one at or before
  // t_keep and continues after it (whatever output_interval wrote them); t_keep < 0 (a new run) keeps none. Those
  // after it belong to the trajectory the restart replaces: their names go in *removed, and remove_planned()
  // deletes them, which the run calls once its set-up has passed every check (a refused run deletes nothing).
  PetscErrorCode resume(MPI_Comm comm, const std::string &dir, double t_keep, std::vector<std::string> *removed);
  PetscErrorCode remove_planned();
  // Writes DIR/snap_NNNNNN.h5 (NNNNNN = next index), updates the XDMF files, returns the path in *path.
  PetscErrorCode write(double time, int64_t step, const ParticleView &particles, const GasView *gas,
                       const ParamList &params, std::string *path = nullptr, const fb::Box *box = nullptr);
  // What a failed write says at its end (the run's last checkpoint, what to do).
  void set_error_note(const std::string &note) { note_ = note; }
  int64_t next_index() const { return next_; }
  const std::string &dir() const { return dir_; }
  const std::vector<XdmfEntry> &entries() const { return entries_; }
  static std::string file_name(int64_t index); // "snap_000042.h5"

private:
  MPI_Comm comm_ = MPI_COMM_NULL;
  std::string dir_, note_;
  int64_t next_ = 0;
  std::vector<XdmfEntry> entries_;
  std::vector<std::string> planned_removal_;
};

// Bytes one snapshot takes on disk (datasets plus a metadata allowance), for the start-up message.
uint64_t estimate_snapshot_bytes(int64_t n_particles, std::array<int, 3> cells, bool porosity, bool pressure,
                                 bool velocity, size_t n_params);

struct DiskSpace {
  uint64_t bytes_per_snapshot = 0, bytes_planned = 0, bytes_free = 0;
  int64_t snapshots_that_fit = 0;
  bool enough = true;
  std::string message; // one line for the solver to print; names the shortfall when !enough
};
// statvfs on DIR (rank 0, broadcast). The solver prints `message` at start-up and warns when !enough.
PetscErrorCode check_disk_space(MPI_Comm comm, const std::string &dir, uint64_t bytes_per_snapshot,
                                int64_t snapshots_planned, DiskSpace *out);

// Creates a directory and its parents (rank-local; "exists" is success).
PetscErrorCode make_directories(const std::string &dir);
// The same, returning "" or what went wrong instead of stopping (for callers that first agree on the error across
// ranks: the analysis, the snapshot series).
std::string make_dirs(const std::string &dir);

} // namespace fb::io
