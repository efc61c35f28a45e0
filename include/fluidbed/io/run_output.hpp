#pragma once
// What a run leaves on disk: snapshots (parallel HDF5 + XDMF, snapshot.hpp) at output_interval, checkpoints at
// checkpoint_interval, at the end, and when the batch system asks (SIGTERM, SIGUSR1, SIGINT), and the restart
// from a checkpoint. The time loop calls after_step() once per macro step; nothing else here touches the loop.
//
// Checkpoint (format "fluidbed-checkpoint-2", docs/output.md): each module writes and reads its own group with
// named datasets: /particles (the DEM: every per-particle state in id order and the contact history,
// DemSystem::save/load), /gas (GasSolver::save/load), /partition (the block map and the rebalancing history,
// PartitionBalancer::save/load), /clock (time and steps), /run_averages (the sums of the summary's time
// averages, LoopSums) and /parameters (the case). This class moves the
// particles to their id-range owners and back, and decides what a restart continues. A checkpoint is written to
// a temporary name and renamed, and DIR/checkpoint.latest (also renamed into place) names the newest complete
// one, so a kill during the write never destroys the last good checkpoint. A "fluidbed-checkpoint-1" file (rows
// of 27 + n doubles by position, the partition history in partition_history.bin) restarts through a converter
// (checkpoint_v1.cpp); any other format is refused, naming it.
#include <csignal>
#include <string>
#include <vector>

#include "fluidbed/coupling/coupling.hpp"
#include "fluidbed/dem/dem_system.hpp"
#include "fluidbed/gas/gas_solver.hpp"
#include "fluidbed/core/redistribute.hpp"
#include "fluidbed/io/output_params.hpp"
#include "fluidbed/io/snapshot.hpp"
#include "fluidbed/parallel/rebalance.hpp"

namespace fb::io {

inline constexpr const char *kCheckpointFormat = "fluidbed-checkpoint-2";
inline constexpr const char *kCheckpointFormatV1 = "fluidbed-checkpoint-1"; // still restarts (converted)

struct RunClock {
  double t = 0;       // simulated time [s]
  long dem_steps = 0; // DEM steps done
  long macro = 0;     // macro steps done (flow steps, or DEM steps in a granular scene)
  // The time origin: t = origin_t + (macro - origin_macro) macro_dt. (0, 0) for a run from t = 0 and for every
  // restart that keeps its macro step, so that t is macro * macro_dt bit for bit. A restart with another macro step
  // (a time step changed with restart_accept, or a granular checkpoint starting a coupled run) renumbers its
  // macro steps to the new step (macro = t / macro_dt, rounded, so that the schedules in macro steps stay on the
  // run's time grid) and puts the origin at the checkpoint: time goes on from the checkpoint's, never back.
  double origin_t = 0;
  long origin_macro = 0;
  double time_at(long m, double macro_dt) const; // one compiled form (run_output.cpp): the same bits everywhere
  // The last macro step of a run ending at or just before t_end (never a step past it).
  long last_macro(double t_end, double macro_dt) const;
};

// Sums the time loop accumulates over a run (the summary's time averages, run/simulation.cpp), as named values.
// Every checkpoint keeps them (/run_averages) and a restart gives them back, so that a run resumed from a
// checkpoint ends with the summary of the run that was never stopped. They must be the same on every rank (sums of
// reduced values): rank 0's are what a checkpoint holds.
struct LoopSums {
  std::vector<std::string> names;
  std::vector<double> values;
  bool restored = false; // restart(): the checkpoint had every name
  std::string missing;   // restart(): why they were not restored ("" when they were, or no restart)
};

class RunOutput {
public:
  // p: the output_*, checkpoint_* and restart keys (OutputParams::parse). P: every case value, read here only
  // as text (values_as_text(), origin()) for the parameters a snapshot and a checkpoint record and for the
  // restart's comparison of the model with the checkpoint's; case_name names the default output directory.
  // gas may be null (granular scene). Prints the output plan (sizes, disk) and installs the signal handlers.
  PetscErrorCode setup(MPI_Comm comm, const OutputParams &p, const Params &P, const std::string &case_name,
                       const Grid &grid, dem::DemSystem &dem, gas::GasSolver *gas, double macro_dt, double t_end);
  // The partition the checkpoints save and a restart loads (before restart(); the run sets it up afterwards).
  void add_partition(parallel::PartitionBalancer *b) { balancer_ = b; }
  // The loop's sums the checkpoints save and a restart loads (before restart()).
  void add_loop_sums(LoopSums *s) { sums_ = s; }
  // -restart PATH (a checkpoint file, or a directory holding checkpoint.latest): loads it and sets the clock
  // (with its origin, RunClock). Returns false in *restarted when no restart was asked for. The snapshots of
  // OUT after the checkpoint's time (a trajectory the restart replaces) are planned for removal (commit()), and
  // the series goes on after the last one kept; OUT's checkpoints of this run's phase up to the checkpoint's time
  // count towards checkpoint_keep.
  PetscErrorCode restart(RunClock *clock, bool *restarted);
  // What restart() found to remove from OUT (the snapshots after the checkpoint, or an earlier run's series),
  // done here, once the run's set-up has passed every check: a refused run leaves OUT as it was.
  PetscErrorCode commit();
  // A new run's first snapshot (t = 0), when snapshots are on.
  PetscErrorCode start(const RunClock &clock) { return snap_every_ > 0 ? write_snapshot(clock) : PETSC_SUCCESS; }
  // After every macro step: a snapshot or checkpoint when due; on a signal a checkpoint and *stop = true.
  PetscErrorCode after_step(const RunClock &clock, bool *stop);
  // At the end of the run: the final checkpoint (and snapshot, if output is on and the last was not at t).
  PetscErrorCode finish(const RunClock &clock);

  PetscErrorCode write_checkpoint(const RunClock &clock, std::string *path = nullptr);
  PetscErrorCode write_snapshot(const RunClock &clock);
  const std::string &dir() const { return dir_; }
  // The run's last macro step (at or just before run_time; after restart(), on the checkpoint's clock).
  long last_macro() const { return n_macro_; }
  // After restart(): whether the run continues the checkpoint's trajectory bit for bit (as printed).
  bool bit_for_bit() const { return bit_for_bit_; }
  // Installs the stop handlers (SIGTERM, SIGUSR1, SIGINT): the run calls it first, so that a signal during the
  // set-up stops the run at its first step with a checkpoint.
  static void catch_stop_signals();
  // The signal that asked the run to stop (0: none), set asynchronously by the handler.
  static volatile std::sig_atomic_t signal_received;

private:
  PetscErrorCode gas_view(GasView *v);
  PetscErrorCode write_checkpoint_file(const RunClock &clock, const std::string &tmp, uint64_t reserve,
                                       const PayloadOut &out, int size);
  // The end of a failed output's message: the last complete checkpoint (kept) and how to go on.
  std::string recovery_note() const;
  PetscErrorCode print_plan(long macro0);
  MPI_Comm comm_ = MPI_COMM_NULL;
  const Params *P_ = nullptr;
  OutputParams out_;
  const Grid *grid_ = nullptr;
  dem::DemSystem *dem_ = nullptr;
  gas::GasSolver *gas_ = nullptr;
  parallel::PartitionBalancer *balancer_ = nullptr;
  LoopSums *sums_ = nullptr;
  SnapshotSeries series_;
  std::string dir_, restart_, removal_note_;
  long snap_every_ = 0, ckpt_every_ = 0; // in macro steps (0: never)
  double macro_dt_ = 0;
  double t_end_ = 0;
  long n_macro_ = 0;
  bool bit_for_bit_ = false, signal_checked_ = false;
  int keep_ = 2;
  bool gas_fields_ = true, final_checkpoint_ = true;
  long last_snapshot_macro_ = -1, last_checkpoint_macro_ = -1;
  Vec ucc_ = nullptr; // cell-centred gas velocity for snapshots
  std::vector<std::string> written_checkpoints_;
  std::string last_good_checkpoint_; // the newest complete checkpoint: written, or restarted from
  // scratch for the particle views and checkpoint payloads (kept: no reallocation at every output)
  std::vector<int64_t> ids_, rec_count_;
  std::vector<double> xs_[3], vs_[3], ws_[3], rows_, recs_;
};

} // namespace fb::io
