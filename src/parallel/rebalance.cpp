#include "fluidbed/parallel/rebalance.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <utility>

#include "fluidbed/h5/h5.hpp"

namespace fb::parallel {

namespace {
// Relative cost of one listed pair against one particle's own work per DEM step in the cost model
// (partition_weight: cost). From the DEM events of the 1-rank coupled bench run (docs/partition.md): a particle's
// integration, its share of the rebuilds, the walls and the coupling ~18.6 ns per DEM step, a listed pair in the
// pair kernel ~8.3 ns. (It was 1.0; on 2 ranks the two measured the same within the host's noise.)
constexpr double kPairCost = 0.45;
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

PetscErrorCode PartitionBalancer::setup(const PartitionParams &p, dem::DemSystem &dem,
                                        std::function<PetscErrorCode()> after_remap, long step) {
  PetscFunctionBeginUser;
  dem_ = &dem;
  after_remap_ = std::move(after_remap);
  comm_ = dem.comm();
  metis_ = p.map == PartitionMap::Metis;
  cost_ = p.weight == PartitionWeight::Cost;
  threshold_ = p.rebalance_threshold;
  interval_ = p.check_interval;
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
  past_ = saved_.history; // the run's decisions so far stay in its checkpoints, whatever this run does
  if (size == 1 || (!metis_ && threshold_ <= 0)) PetscFunctionReturn(PETSC_SUCCESS);
  bool restored = false;
  if (saved_.present) PetscCall(restore(step, &restored));
  if (!restored && metis_) PetscCall(rebalance(step, true));
  PetscFunctionReturn(PETSC_SUCCESS);
}

namespace {
// The columns of the checkpoint's history, one dataset each ([n_decisions]).
struct HistoryColumns {
  std::vector<int64_t> step, applied, migrated, edgecut, max_neighbours;
  std::vector<double> before, after, predicted, kept_at, seconds;
  using Int = std::pair<const char *, std::vector<int64_t> *>;
  using Real = std::pair<const char *, std::vector<double> *>;
  std::array<Int, 5> ints() {
    return {Int{"step", &step}, Int{"applied", &applied}, Int{"migrated", &migrated}, Int{"edgecut", &edgecut},
            Int{"max_neighbours", &max_neighbours}};
  }
  std::array<Real, 5> reals() {
    return {Real{"imbalance_before", &before}, Real{"imbalance_after", &after}, Real{"imbalance_predicted", &predicted},
            Real{"kept_at", &kept_at}, Real{"seconds", &seconds}};
  }
};
} // namespace

std::vector<PartitionBalancer::Event> PartitionBalancer::history() const {
  std::vector<Event> h = past_;
  h.insert(h.end(), events_.begin(), events_.end());
  return h;
}

PetscErrorCode PartitionBalancer::save(const h5::File &f, const std::string &group) const {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(f.comm(), &rank));
  PetscCallMPI(MPI_Comm_size(f.comm(), &size));
  // replicated data: rank 0 writes every row
  const BlockMap &m = dem_->map();
  const int64_t nb = m.n_blocks(), mine = rank == 0 ? nb : 0;
  std::vector<int64_t> owner(m.owner.begin(), m.owner.end());
  PetscCall(h5::create_group(f, group));
  PetscCall(h5::write_rows(f, group + "/owner", nb, 0, 0, mine, owner.data()));
  PetscCall(h5::write_attribute(f, group + "/owner", "meaning",
                                std::string("the rank owning the particles of each ownership block (block index i + "
                                            "nb_x (j + nb_y k), blocks of block_cells gas cells)")));
  const int blocks[3] = {m.nb[0], m.nb[1], m.nb[2]}, cells[3] = {m.cells[0], m.cells[1], m.cells[2]};
  const int64_t ranks = size, ms = map_step_;
  PetscCall(h5::write_attribute(f, group, "blocks", blocks, 3));
  PetscCall(h5::write_attribute(f, group, "block_cells", cells, 3));
  PetscCall(h5::write_attribute(f, group, "n_ranks", &ranks, 1));
  PetscCall(h5::write_attribute(f, group, "map_step", &ms, 1));
  PetscCall(h5::write_attribute(f, group, "kept_at", &kept_at_, 1));
  PetscCall(h5::write_attribute(f, group, "map", std::string(map_step_ >= 0 ? "metis" : "dmda")));
  const std::vector<Event> h = history();
  HistoryColumns c;
  for (const Event &e : h) {
    c.step.push_back(e.step), c.applied.push_back(e.applied), c.migrated.push_back(e.migrated);
    c.edgecut.push_back(e.edgecut), c.max_neighbours.push_back(e.max_neighbours);
    c.before.push_back(e.before), c.after.push_back(e.after), c.predicted.push_back(e.predicted);
    c.kept_at.push_back(e.kept_at), c.seconds.push_back(e.seconds);
  }
  const std::string hg = group + "/history";
  const int64_t n = (int64_t)h.size(), hn = rank == 0 ? n : 0;
  PetscCall(h5::create_group(f, hg));
  PetscCall(h5::write_attribute(f, hg, "meaning",
                                std::string("one row per rebalancing decision: the macro step after which it was "
                                            "taken, whether the METIS map was applied, the imbalance (max/mean work "
                                            "per rank) before and after it and as METIS predicted, the particles "
                                            "migrated, the edge cut, the largest neighbour-rank count, the imbalance a "
                                            "map was kept at after it (0: none) and its wall time [s]")));
  for (const auto &[name, v] : c.ints()) PetscCall(h5::write_rows(f, hg + "/" + name, n, 0, 0, hn, v->data()));
  for (const auto &[name, v] : c.reals()) PetscCall(h5::write_rows(f, hg + "/" + name, n, 0, 0, hn, v->data()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode PartitionBalancer::load(const h5::File &f, const std::string &group) {
  PetscFunctionBeginUser;
  Saved s;
  s.present = true;
  int64_t ranks, ms;
  PetscCall(h5::read_attribute(f, group, "n_ranks", &ranks, 1));
  PetscCall(h5::read_attribute(f, group, "map_step", &ms, 1));
  PetscCall(h5::read_attribute(f, group, "kept_at", &s.kept_at, 1));
  s.n_ranks = (int)ranks, s.map_step = (long)ms;
  std::vector<hsize_t> dims;
  H5T_class_t cls;
  PetscCall(h5::dataset_shape(f, group + "/owner", &dims, &cls));
  std::vector<int64_t> owner(dims.empty() ? 0 : dims[0]);
  PetscCall(h5::read_rows(f, group + "/owner", 0, 0, (int64_t)owner.size(), owner.data()));
  s.owners.assign(owner.begin(), owner.end());
  const std::string hg = group + "/history";
  PetscCall(h5::dataset_shape(f, hg + "/step", &dims, &cls));
  const int64_t n = dims.empty() ? 0 : (int64_t)dims[0];
  HistoryColumns c;
  for (const auto &[name, v] : c.ints()) {
    v->resize(n);
    PetscCall(h5::read_rows(f, hg + "/" + name, 0, 0, n, v->data()));
  }
  for (const auto &[name, v] : c.reals()) {
    v->resize(n);
    PetscCall(h5::read_rows(f, hg + "/" + name, 0, 0, n, v->data()));
  }
  for (int64_t i = 0; i < n; ++i) {
    Event e;
    e.step = (long)c.step[i], e.applied = c.applied[i] != 0, e.migrated = (long)c.migrated[i];
    e.edgecut = (long)c.edgecut[i], e.max_neighbours = (int)c.max_neighbours[i];
    e.before = c.before[i], e.after = c.after[i], e.predicted = c.predicted[i];
    e.kept_at = c.kept_at[i], e.seconds = c.seconds[i];
    s.history.push_back(e);
  }
  saved_ = std::move(s);
  PetscFunctionReturn(PETSC_SUCCESS);
}

// The checkpoint's map, when it was made for this run's ranks and blocks, and the state of the decisions.
PetscErrorCode PartitionBalancer::restore(long step, bool *restored) {
  PetscFunctionBeginUser;
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm_, &size));
  *restored = false;
  const Saved &s = saved_;
  const int nb = dem_->map().n_blocks();
  const bool map_fits = (int)s.owners.size() == nb && *std::max_element(s.owners.begin(), s.owners.end()) < size;
  const bool same_ranks = s.n_ranks == size && (s.map_step < 0 || map_fits);
  if (!same_ranks) PetscFunctionReturn(PETSC_SUCCESS); // another rank count: a new map for this one
  kept_at_ = s.kept_at;
  if (s.map_step < 0) PetscFunctionReturn(PETSC_SUCCESS); // the DMDA map was in force: it is this run's too
  double before, after;
  PetscCall(imbalance(&before));
  PetscCall(dem_->remap(s.owners));
  if (after_remap_) PetscCall(after_remap_());
  PetscCall(imbalance(&after));
  map_step_ = s.map_step;
  *restored = true;
  PetscCall(PetscPrintf(comm_,
                        "partition: restart at step %ld with the map made at step %ld (from %s): imbalance %.3f -> %.3f\n",
                        step, s.map_step, s.source.c_str(), before, after));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode PartitionBalancer::particle_work(std::vector<double> *w, double *mine) {
  PetscFunctionBeginUser;
  const dem::ParticleStore &S = dem_->particles();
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
    const dem::NeighborList &nl = dem_->neighbor_list();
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
    const dem::ParticleStore &S = dem_->particles();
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
  ev.kept_at = kept_at_;
  if (ev.applied) map_step_ = step;
  const char *what = cost_ ? "cost" : "particles";
  // One line per applied map. A map not worth applying is said once; after that such checks are only counted,
  // and the next applied map's line gives their number: a check every 10 flow steps would otherwise put
  // thousands of lines in a 10 s run's log. The checkpoint's history keeps every decision.
  if (ev.applied) {
    char since[96] = "";
    if (kept_unsaid_ > 0) std::snprintf(since, sizeof since, " (%ld checks kept the map since the last line)", kept_unsaid_);
    kept_unsaid_ = 0;
    PetscCall(PetscPrintf(comm_,
                          "partition: step %ld: %s map, imbalance %.3f -> %.3f (max/mean %s per rank), %ld particles "
                          "migrated, neighbour ranks <= %d, edge cut %ld, %.3g s%s\n",
                          step, events_.empty() ? "first METIS" : "METIS rebalance", ev.before, ev.after, what, ev.migrated,
                          ev.max_neighbours, ev.edgecut, ev.seconds, since));
  } else if (!kept_said_) {
    kept_said_ = true;
    PetscCall(PetscPrintf(comm_,
                          "partition: step %ld: imbalance %.3f above %.3f, but a METIS map would give %.3f: map kept "
                          "(a new map must gain 2 %%; if maps stay this far from 1, the blocks are too coarse: finer "
                          "grid cells would help). Later such checks are counted, not printed\n",
                          step, ev.before, threshold_, ev.predicted));
  } else {
    ++kept_unsaid_;
  }
  events_.push_back(ev);
  PetscFunctionReturn(PETSC_SUCCESS);
}

long PartitionBalancer::rebalances() const {
  long n = 0;
  for (const auto &e : events_) n += (e.applied && e.step > 0);
  return n;
}

} // namespace fb::parallel
