#pragma once
// Progress lines for long runs: step, simulated time, throughput and ETA, printed by rank 0 every
// run_progress_interval seconds of wall time (the decision is rank 0's, broadcast, so all ranks agree).
#include <petscsys.h>

#include <string>

namespace fb {

class Progress {
public:
  Progress(MPI_Comm comm, double interval_s, double t_end, long n_particles);
  // Cheap on most steps: asks the clock every `stride` steps only. Collective.
  bool due(long step);
  double elapsed() const { return MPI_Wtime() - t0_; }
  // throughput since the start [particle-steps per second], total over ranks
  double particle_steps_per_second(long dem_steps) const;
  std::string eta(double t_sim) const;

private:
  MPI_Comm comm_;
  double interval_, t_end_, t0_, last_;
  long n_;
  int stride_ = 16;
};

std::string format_duration(double seconds);

} // namespace fb
