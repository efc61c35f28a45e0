#include "checkpoint_v1.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "fluidbed/dem/dem_system.hpp"

namespace fb::io::detail {

namespace {
constexpr int kV1Fixed = 27;     // x, v, w, f, t, x_ref, wall springs
constexpr int kV1RecordWidth = 4; // partner id (bit-cast), spring[3]
constexpr const char *kV1History = "partition_history.bin";

struct V1RecordHead { // partition_history.bin's record head, as rank 0 wrote it with fwrite (x86-64 layout)
  char magic[4];
  int32_t applied;
  int64_t step;
  double kept_at;
  int32_t n_blocks;
  int32_t pad;
};
static_assert(sizeof(V1RecordHead) == 32);
} // namespace

PetscErrorCode read_v1_particles(const h5::File &f, int64_t row0, int64_t n, int run_width, std::vector<double> *rows,
                                 std::vector<int64_t> *rec_count, std::vector<double> *recs) {
  PetscFunctionBeginUser;
  // the converter maps v1's columns onto save_state()'s row: the same today, column for column
  static_assert(dem::DemSystem::kRecordWidth == kV1RecordWidth, "map the v1 contact records onto save_state()'s");
  int64_t W;
  PetscCall(h5::read_attribute(f, "/", "state_width", &W, 1));
  PetscCall(h5::collective_check(f.comm(), W == kV1Fixed || W == kV1Fixed + dem::ParticleStore::kFluidFields,
                                 "HDF5 file '" + f.path() + "': state_width " + std::to_string(W) +
                                     " is neither a granular (27) nor a coupled (35) fluidbed-checkpoint-1 row"));
  std::vector<double> file_rows((size_t)n * W);
  PetscCall(h5::read_rows(f, "/particles/state", (int)W, row0, n, file_rows.data()));
  const int copy = (int)std::min<int64_t>(W, run_width);
  rows->assign((size_t)n * run_width, 0.0);
  for (int64_t k = 0; k < n; ++k)
    std::copy_n(file_rows.begin() + k * W, copy, rows->begin() + k * run_width);
  PetscCall(h5::read_ragged(f, "/particles/contacts", row0, n, kV1RecordWidth, rec_count, recs));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode read_v1_partition(MPI_Comm comm, const std::string &dir, long step, int n_ranks, int n_blocks,
                                 parallel::PartitionBalancer::Saved *s) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  *s = parallel::PartitionBalancer::Saved{};
  std::vector<int> owners;
  long map_step = -1;
  double kept = 0;
  int any = 0;
  std::vector<double> ev; // per decision: step, applied, kept_at (all a v1 record kept; the rest was printed)
  if (rank == 0) {
    // every record up to the restart's step: the last applied map and the last decision's state
    if (FILE *fp = std::fopen((dir + "/" + kV1History).c_str(), "rb")) {
      V1RecordHead h;
      std::vector<int32_t> o(n_blocks);
      while (std::fread(&h, sizeof h, 1, fp) == 1 && std::memcmp(h.magic, "FBPM", 4) == 0 && h.n_blocks == n_blocks) {
        if (h.applied && std::fread(o.data(), sizeof(int32_t), n_blocks, fp) != (size_t)n_blocks) break;
        if (h.step > step) break;
        any = 1;
        if (h.applied) owners.assign(o.begin(), o.end()), map_step = (long)h.step;
        kept = h.kept_at;
        ev.insert(ev.end(), {(double)h.step, (double)h.applied, h.kept_at});
      }
      std::fclose(fp);
    }
  }
  PetscCallMPI(MPI_Bcast(&any, 1, MPI_INT, 0, comm));
  if (!any) PetscFunctionReturn(PETSC_SUCCESS);
  double info[2] = {(double)map_step, kept};
  PetscCallMPI(MPI_Bcast(info, 2, MPI_DOUBLE, 0, comm));
  int nh = (int)ev.size() / 3;
  PetscCallMPI(MPI_Bcast(&nh, 1, MPI_INT, 0, comm));
  ev.resize(3 * (size_t)nh);
  PetscCallMPI(MPI_Bcast(ev.data(), 3 * nh, MPI_DOUBLE, 0, comm));
  std::vector<parallel::PartitionBalancer::Event> history(nh);
  const double unknown = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < nh; ++i) {
    auto &e = history[i];
    e.step = (long)ev[3 * i], e.applied = ev[3 * i + 1] != 0, e.kept_at = ev[3 * i + 2];
    e.before = e.after = e.predicted = e.seconds = unknown;
    e.migrated = e.edgecut = -1, e.max_neighbours = -1;
  }
  s->present = true;
  s->source = dir + "/" + kV1History;
  s->n_ranks = n_ranks;
  s->map_step = (long)info[0];
  s->kept_at = info[1];
  s->history = std::move(history);
  if (s->map_step >= 0) {
    owners.resize(n_blocks);
    PetscCallMPI(MPI_Bcast(owners.data(), n_blocks, MPI_INT, 0, comm));
    s->owners = std::move(owners);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::io::detail
