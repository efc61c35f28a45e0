#include "fluidbed/core/progress.hpp"

#include <cmath>
#include <cstdio>

namespace fb {

Progress::Progress(MPI_Comm comm, double interval_s, double t_end, long n)
    : comm_(comm), interval_(interval_s), t_end_(t_end), t0_(MPI_Wtime()), last_(t0_), n_(n) {}

bool Progress::due(long step) {
  if (interval_ <= 0 || step % stride_) return false;
  int yes = 0;
  const double now = MPI_Wtime();
  int rank;
  MPI_Comm_rank(comm_, &rank);
  if (rank == 0 && now - last_ >= interval_) yes = 1;
  MPI_Bcast(&yes, 1, MPI_INT, 0, comm_);
  if (yes) last_ = now;
  return yes;
}

double Progress::particle_steps_per_second(long dem_steps) const {
  double e = elapsed();
  return e > 0 ? (double)n_ * dem_steps / e : 0.0;
}

std::string Progress::eta(double t_sim) const {
  if (t_sim <= 0) return "--";
  return format_duration(elapsed() * (t_end_ - t_sim) / t_sim);
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--";
  long t = (long)std::lround(s);
  char b[32];
  std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

} // namespace fb
