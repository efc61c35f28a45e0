#pragma once
// The particle partition of a run: which block -> rank map the particles start with (partition_map: the gas
// DMDA's own ownership, or METIS) and when it is redone (partition_rebalance_threshold). Every
// partition_check_interval macro steps the imbalance, max/mean of the work per rank (owned particles, or the cost
// model of partition_weight), is measured with one allgather; above the threshold a METIS map of the current loads
// (metis_partition.hpp) replaces the map, the particles migrate with their contact history (DemSystem::remap) and
// the caller's after_remap runs (a coupled run rebuilds its gas-particle transfers there,
// GasParticleCoupling::rebuild_transfers; the balancer does not know the coupling). Only at a macro-step boundary,
// and one log line each time: step, imbalance before -> after, particles migrated, neighbour ranks.
//
// The DEM's sums do not depend on the decomposition (docs/dem.md), so a METIS-mapped or rebalanced granular run
// is bitwise the run on the DMDA map and on one rank; a coupled run agrees to the pressure solver's tolerance (the
// deposits reach a gas cell from other ranks in another order).
#include <functional>
#include <string>
#include <vector>

#include "fluidbed/dem/dem_system.hpp"
#include "fluidbed/parallel/metis_partition.hpp"
#include "fluidbed/parallel/partition_params.hpp"

namespace fb {

class PartitionBalancer {
public:
  struct Event {
    long step = 0;            // macro step after which the map changed (0: at set-up)
    double before = 1, after = 1; // measured imbalance, max/mean work per rank
    double predicted = 1;     // METIS's map on the block loads
    long migrated = 0;        // particles that changed rank
    int max_neighbours = 0;   // largest neighbour-rank count after
    long edgecut = 0;
    double seconds = 0;
    bool applied = false;     // false: METIS would not have improved the balance, map kept
  };

  // After the particles exist (new bed or restart). partition_map: metis makes the first METIS map at once.
  // after_remap: called (collectively) each time the particles moved to a new map, before the imbalance after it is
  // measured; empty in a granular scene. Collective. step: the macro step the run starts at (a restart's).
  // output_dir: where the map history goes (OUT/partition_history.bin, see below); "" keeps none.
  // restart: the checkpoint (file or directory, the restart key) this run continues, "" for a new run. On a restart
  // the map in force at the checkpoint's step is read back from the restart directory's history,
  // with the state of the rebalancing decisions, so that a METIS-mapped coupled run continues bit for bit (the
  // deposits' summation order depends on the map); without a history a new METIS map is made.
  PetscErrorCode setup(const PartitionParams &p, DemSystem &dem, std::function<PetscErrorCode()> after_remap = {},
                       long step = 0, const std::string &output_dir = "", const std::string &restart = "");
  // At the end of a macro step: the check on its schedule, a rebalance when the imbalance passed the threshold.
  PetscErrorCode after_macro_step(long step);
  // A METIS map now (force: even if it does not improve the balance). Collective.
  PetscErrorCode rebalance(long step, bool force);
  // max/mean over ranks of the work this rank owns (collective).
  PetscErrorCode imbalance(double *value);

  bool metis_map() const { return metis_; }
  double threshold() const { return threshold_; }
  const std::vector<Event> &events() const { return events_; }
  long rebalances() const; // applied events after set-up

  // The history file: one record per decision (step, kept_at, applied, the owners when applied), appended by
  // rank 0. Records past a restart's step (a continuation that was not checkpointed) are dropped at the restart.
  static constexpr const char *kHistoryFile = "partition_history.bin";

private:
  PetscErrorCode particle_work(std::vector<double> *w, double *mine); // per store slot (owned) and the rank's sum
  PetscErrorCode restore(const std::string &dir, long step, bool *restored);
  void record(const Event &ev, const std::vector<int> *owners); // rank 0: append to the history
  std::string history_;                                         // this run's history file ("" : none)
  DemSystem *dem_ = nullptr;
  std::function<PetscErrorCode()> after_remap_;
  MPI_Comm comm_ = MPI_COMM_NULL;
  bool metis_ = false, cost_ = false;
  double threshold_ = 0;
  double kept_at_ = 0; // imbalance at which the last METIS map was not worth applying (0: none)
  long interval_ = 100;
  std::vector<Event> events_;
  std::vector<double> work_;
};

} // namespace fb
