#include "fluidbed/parallel/rebalance.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace fb {

namespace {
// Relative cost of one listed pair against one particle update in the cost model (partition_weight: cost).
constexpr double kPairCost = 1.0;
// A METIS map replaces the one in force only when it lowers the imbalance by at least this fraction: a map that
// the block granularity cannot improve is not redone at every check.
constexpr double kMinGain = 0.02;

PetscErrorCode partition_stage(PetscLogStage *stage) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogStageGetId("Partition", stage));
  if (*stage < 0) PetscCall(PetscLogStageRegister("Partition", stage));
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

void PartitionBalancer::declare(Params &P) {
  P.choice("partition_map",
           "Particle ownership map at the start: dmda (the gas DMDA's own ownership: the gas and particle partitions "
           "coincide) or metis (the block graph weighted by the particles, cut by METIS; the gas stays on its DMDA)",
           {"dmda", "metis"}, std::string("dmda"));
  P.real("partition_rebalance_threshold", "-",
         "Re-partition the particles with METIS when the imbalance (max/mean work per rank) exceeds this, checked "
         "every partition_check_interval steps; 0: never",
         0.0, Range::nonnegative());
  P.integer("partition_check_interval", "steps",
            "Macro steps (flow steps, or DEM steps in a granular scene) between imbalance checks", 100,
            Range::at_least(1));
  P.choice("partition_weight",
           "Work of a block: particles (its particle count) or cost (particles + listed contact pairs, a model of "
           "the DEM's work from the neighbour lists)",
           {"particles", "cost"}, std::string("particles"));
}

PetscErrorCode PartitionBalancer::setup(const Params &P, DemSystem &dem, std::function<PetscErrorCode()> after_remap,
                                        long step, const std::string &output_dir) {
  PetscFunctionBeginUser;
  dem_ = &dem;
  after_remap_ = std::move(after_remap);
  comm_ = dem.comm();
  metis_ = P.get_choice("partition_map") == "metis";
  cost_ = P.get_choice("partition_weight") == "cost";
  threshold_ = P.get_real("partition_rebalance_threshold");
  interval_ = P.get_int("partition_check_interval");
  PetscCheck(threshold_ == 0.0 || threshold_ >= 1.0, comm_, PETSC_ERR_USER_INPUT,
             "partition_rebalance_threshold = %g: the imbalance max/mean is at least 1, so give 0 (never rebalance) "
             "or a value >= 1 (e.g. 1.1)",
             threshold_);
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm_, &size));
  if (metis_ || threshold_ > 0)
    PetscCall(PetscPrintf(comm_,
                          "  partition: particles on the %s map of %d ownership blocks, %s; weight %s\n",
                          metis_ ? "METIS" : "DMDA", dem.map().n_blocks(),
                          threshold_ > 0 ? ("METIS rebalance above imbalance " + std::to_string(threshold_).substr(0, 5) +
                                            " (checked every " + std::to_string(interval_) + " steps)")
                                               .c_str()
                                         : "no rebalancing",
                          cost_ ? "cost (particles + listed pairs)" : "particles"));
  if (size == 1 || (!metis_ && threshold_ <= 0)) PetscFunctionReturn(PETSC_SUCCESS);
  // the history: on a restart, read the map in force at its step from the restart's directory
  std::string restart_dir;
  if (P.is_declared("restart") && !P.get_text("restart").empty()) {
    namespace fs = std::filesystem;
    const fs::path r(P.get_text("restart"));
    restart_dir = (fs::is_directory(r) ? r : r.parent_path()).string();
    if (restart_dir.empty()) restart_dir = ".";
  }
  if (!output_dir.empty()) history_ = output_dir + "/" + kHistoryFile;
  bool restored = false;
  if (!restart_dir.empty()) PetscCall(restore(restart_dir, step, &restored));
  if (!restored) {
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(comm_, &rank));
    if (rank == 0 && !history_.empty()) std::remove(history_.c_str()); // a new history (new run, or no record)
    if (metis_) PetscCall(rebalance(step, true));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

namespace {
struct RecordHead {
  char magic[4];
  int32_t applied;
  int64_t step;
  double kept_at;
  int32_t n_blocks;
  int32_t pad;
};
} // namespace

void PartitionBalancer::record(const Event &ev, const std::vector<int> *owners) {
  int rank;
  MPI_Comm_rank(comm_, &rank);
  if (rank != 0 || history_.empty()) return;
  FILE *f = std::fopen(history_.c_str(), "ab");
  if (!f) return; // the history only serves bitwise restarts; a run goes on without it
  std::fseek(f, 0, SEEK_END);
  const long before = std::ftell(f);
  RecordHead h;
  std::memcpy(h.magic, "FBPM", 4);
  h.applied = ev.applied ? 1 : 0;
  h.step = ev.step;
  h.kept_at = kept_at_;
  h.n_blocks = (int32_t)dem_->map().n_blocks();
  h.pad = 0;
  bool ok = std::fwrite(&h, sizeof h, 1, f) == 1;
  if (ev.applied && owners) {
    std::vector<int32_t> o(owners->begin(), owners->end());
    ok = ok && std::fwrite(o.data(), sizeof(int32_t), o.size(), f) == o.size();
  }
  int e = errno;
  if (std::fclose(f) != 0 && ok) ok = false, e = errno;
  if (!ok) { // a full disk: no partial record (the records after one could not be read), said once
    std::error_code ec;
    std::filesystem::resize_file(history_, (std::uintmax_t)std::max(0L, before), ec);
    std::fprintf(stderr,
                 "WARNING: cannot write %s at step %ld (%s): the partition history stops here; a restart from a later "
                 "checkpoint may not continue bit for bit\n",
                 history_.c_str(), (long)ev.step, std::strerror(e));
    history_.clear();
  }
}

PetscErrorCode PartitionBalancer::restore(const std::string &dir, long step, bool *restored) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm_, &rank));
  PetscCallMPI(MPI_Comm_size(comm_, &size));
  const int nb = dem_->map().n_blocks();
  std::vector<int> owners;
  long map_step = -1;
  double kept = 0;
  if (rank == 0) {
    // every record up to the restart's step: the last applied map and the last decision's state
    std::vector<char> keep; // the records kept, rewritten as this run's history
    if (FILE *f = std::fopen((dir + "/" + kHistoryFile).c_str(), "rb")) {
      RecordHead h;
      std::vector<int32_t> o(nb);
      while (std::fread(&h, sizeof h, 1, f) == 1 && std::memcmp(h.magic, "FBPM", 4) == 0 && h.n_blocks == nb) {
        if (h.applied && std::fread(o.data(), sizeof(int32_t), nb, f) != (size_t)nb) break;
        if (h.step > step) break;
        const char *hp = reinterpret_cast<const char *>(&h);
        keep.insert(keep.end(), hp, hp + sizeof h);
        if (h.applied) {
          const char *op = reinterpret_cast<const char *>(o.data());
          keep.insert(keep.end(), op, op + sizeof(int32_t) * nb);
          if (*std::max_element(o.begin(), o.end()) < size) owners.assign(o.begin(), o.end()), map_step = h.step;
          else owners.clear(), map_step = -1; // written on more ranks: not this run's map
        }
        kept = h.kept_at;
      }
      std::fclose(f);
    }
    if (map_step >= 0 && !history_.empty()) {
      const std::string tmp = history_ + ".part";
      if (FILE *w = std::fopen(tmp.c_str(), "wb")) {
        const bool put = std::fwrite(keep.data(), 1, keep.size(), w) == keep.size();
        int e = errno;
        const bool closed = std::fclose(w) == 0;
        if (!closed && put) e = errno;
        if (closed && put) std::rename(tmp.c_str(), history_.c_str());
        else { // a full disk: no history rather than one that mixes in the records after the checkpoint
          std::remove(tmp.c_str());
          std::remove(history_.c_str());
          std::fprintf(stderr,
                       "WARNING: cannot write %s (%s): this run keeps no partition history; a restart from one of its "
                       "checkpoints may not continue bit for bit\n",
                       tmp.c_str(), std::strerror(e));
          history_.clear();
        }
      }
    }
  }
  double info[2] = {(double)map_step, kept};
  PetscCallMPI(MPI_Bcast(info, 2, MPI_DOUBLE, 0, comm_));
  *restored = info[0] >= 0;
  if (!*restored) PetscFunctionReturn(PETSC_SUCCESS);
  owners.resize(nb);
  PetscCallMPI(MPI_Bcast(owners.data(), nb, MPI_INT, 0, comm_));
  kept_at_ = info[1];
  double before, after;
  PetscCall(imbalance(&before));
  PetscCall(dem_->remap(owners));
  if (after_remap_) PetscCall(after_remap_());
  PetscCall(imbalance(&after));
  PetscCall(PetscPrintf(comm_,
                        "partition: restart at step %ld with the map made at step %ld (%s/%s): imbalance %.3f -> %.3f\n",
                        step, (long)info[0], dir.c_str(), kHistoryFile, before, after));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode PartitionBalancer::particle_work(std::vector<double> *w, double *mine) {
  PetscFunctionBeginUser;
  const ParticleStore &S = dem_->particles();
  double sum = 0;
  if (!cost_) {
    sum = (double)S.n_owned;
    if (w) {
      w->assign(S.n_local, 0.0);
      for (size_t i = 0; i < S.n_local; ++i) (*w)[i] = S.owned[i] ? 1.0 : 0.0;
    }
  } else {
    // every listed pair half to each of its particles: a particle's cost is 1 + kPairCost x (its partners within
    // the cut-off) / 2, the same on any map (an owned particle's partners are all listed, owned or ghost), so the
    // loads METIS sees do not change with the map it makes. The pairs a cut makes two ranks compute are the
    // ghost traffic, which the edge weights carry.
    const NeighborList &nl = dem_->neighbor_list();
    std::vector<double> &c = work_;
    c.assign(S.n_local, 0.0);
    if (nl.offset.size() == S.n_local + 1)
      for (size_t a = 0; a < S.n_local; ++a)
        for (int32_t e = nl.offset[a]; e < nl.offset[a + 1]; ++e) c[a] += 0.5, c[nl.partner(e)] += 0.5;
    for (size_t i = 0; i < S.n_local; ++i) {
      c[i] = S.owned[i] ? 1.0 + kPairCost * c[i] : 0.0;
      sum += c[i];
    }
    if (w) *w = c;
  }
  *mine = sum;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode PartitionBalancer::imbalance(double *value) {
  PetscFunctionBeginUser;
  double mine;
  PetscCall(particle_work(nullptr, &mine));
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm_, &size));
  std::vector<double> all(size);
  PetscCallMPI(MPI_Allgather(&mine, 1, MPI_DOUBLE, all.data(), 1, MPI_DOUBLE, comm_));
  double mx = 0, sum = 0;
  for (double x : all) mx = std::max(mx, x), sum += x;
  *value = sum > 0 ? mx / (sum / size) : 1.0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode PartitionBalancer::after_macro_step(long step) {
  PetscFunctionBeginUser;
  if (threshold_ <= 0 || step % interval_ != 0 || dem_->frozen()) PetscFunctionReturn(PETSC_SUCCESS);
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm_, &size));
  if (size == 1) PetscFunctionReturn(PETSC_SUCCESS);
  PetscLogStage stage;
  PetscCall(partition_stage(&stage));
  PetscCall(PetscLogStagePush(stage));
  double imb;
  PetscCall(imbalance(&imb));
  // after a map was kept for want of gain, try again only once the imbalance has grown
  if (imb > threshold_ && (kept_at_ == 0 || imb > kept_at_ * (1.0 + kMinGain))) PetscCall(rebalance(step, false));
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode PartitionBalancer::rebalance(long step, bool force) {
  PetscFunctionBeginUser;
  const double t0 = MPI_Wtime();
  Event ev;
  ev.step = step;
  PetscCall(imbalance(&ev.before));
  std::vector<double> w;
  double mine;
  PetscCall(particle_work(&w, &mine));
  std::vector<int> owners;
  MetisResult res;
  PetscCall(metis_block_owners(comm_, dem_->map(), dem_->cutoff(), dem_->particles(), &w, owners, &res));
  ev.predicted = res.imbalance;
  ev.edgecut = res.edgecut;
  ev.applied = force || res.imbalance < ev.before * (1.0 - kMinGain);
  if (ev.applied) {
    // particles that change rank: owned ones whose reference position lies in a block with a new owner
    const ParticleStore &S = dem_->particles();
    const BlockMap &m = dem_->map();
    long leaving = 0;
    for (size_t i = 0; i < S.n_local; ++i)
      if (S.owned[i] && owners[m.block_of(S.x_ref[0][i], S.x_ref[1][i], S.x_ref[2][i])] != m.rank) ++leaving;
    PetscCallMPI(MPI_Allreduce(&leaving, &ev.migrated, 1, MPI_LONG, MPI_SUM, comm_));
    PetscCall(dem_->remap(owners));
    if (after_remap_) PetscCall(after_remap_());
    PetscCall(imbalance(&ev.after));
  } else {
    ev.after = ev.before;
  }
  int nn = (int)dem_->map().neighbours.size();
  PetscCallMPI(MPI_Allreduce(&nn, &ev.max_neighbours, 1, MPI_INT, MPI_MAX, comm_));
  ev.seconds = MPI_Wtime() - t0;
  kept_at_ = ev.applied ? 0.0 : ev.before;
  record(ev, &owners);
  const char *what = cost_ ? "cost" : "particles";
  if (ev.applied)
    PetscCall(PetscPrintf(comm_,
                          "partition: step %ld: %s map, imbalance %.3f -> %.3f (max/mean %s per rank), %ld particles "
                          "migrated, neighbour ranks <= %d, edge cut %ld, %.3g s\n",
                          step, events_.empty() ? "first METIS" : "METIS rebalance", ev.before, ev.after, what, ev.migrated,
                          ev.max_neighbours, ev.edgecut, ev.seconds));
  else
    PetscCall(PetscPrintf(comm_,
                          "partition: step %ld: imbalance %.3f above %.3f, but a METIS map would give %.3f: map kept "
                          "(the block granularity limits the balance; finer grid cells would help)\n",
                          step, ev.before, threshold_, ev.predicted));
  events_.push_back(ev);
  PetscFunctionReturn(PETSC_SUCCESS);
}

long PartitionBalancer::rebalances() const {
  long n = 0;
  for (const auto &e : events_) n += (e.applied && e.step > 0);
  return n;
}

} // namespace fb
