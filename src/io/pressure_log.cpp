#include "fluidbed/io/pressure_log.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace fb::io {

PressureLog::~PressureLog() {
  if (file_) std::fclose(file_);
}

namespace {
// Keeps the header and the rows up to t_limit (restart: the rows after the checkpoint are written again).
// Returns false when the file cannot be rewritten.
bool truncate_after(const std::string &path, double t_limit) {
  std::ifstream in(path);
  if (!in) return true; // nothing to keep (a run without the file before)
  std::ostringstream kept;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line[0] != '#' && std::strtod(line.c_str(), nullptr) > t_limit) break;
    kept << line << '\n';
  }
  in.close();
  const std::string tmp = path + ".part";
  std::ofstream out(tmp, std::ios::trunc);
  out << kept.str();
  out.close();
  return out && std::rename(tmp.c_str(), path.c_str()) == 0;
}
} // namespace

PetscErrorCode PressureLog::open(MPI_Comm comm, const PressureLogParams &p, const Grid &grid, double floor_z,
                                 const std::string &dir, double t_start, double flow_step) {
  PetscFunctionBeginUser;
  comm_ = comm, grid_ = &grid;
  enabled_ = p.enabled;
  if (!enabled_) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCheck(flow_step > 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "PressureLog::open: flow_step %g s must be positive",
             flow_step);
  const int n_probes = p.probes;
  const int k0 = std::min(grid.n[2] - 1, grid.cell_index(2, floor_z + 0.5 * grid.h[2]));
  const int k1 = grid.n[2] - 1;
  for (int m = 0; m < n_probes; ++m) {
    const int k = n_probes == 1 ? k0 : k0 + (int)std::lround((double)m * (k1 - k0) / (n_probes - 1));
    if (!probe_k_.empty() && probe_k_.back() == k) continue; // a short column: fewer layers than probes
    probe_k_.push_back(k);
    probe_z_.push_back(grid.box().lo[2] + (k + 0.5) * grid.h[2]);
  }
  local_.assign(2 * probe_k_.size(), 0.0);
  global_.assign(2 * probe_k_.size(), 0.0);
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  int ok = 1;
  const std::string path = dir + "/" + kPressureSeriesFile;
  path_ = path;
  if (rank == 0) {
    bool fresh = t_start <= 0;
    if (!fresh) {
      std::ifstream probe(path);
      fresh = !probe.good();
      // The rows are one flow step apart and their times printed with %.10g, which can put the checkpoint's
      // own row up to 5e-10 t after t_start: half a flow step keeps it, and no row after it, whatever the
      // rounding.
      if (!fresh) ok = truncate_after(path, t_start + 0.5 * flow_step);
    }
    if (ok) {
      file_ = std::fopen(path.c_str(), fresh ? "w" : "a");
      ok = file_ != nullptr;
    }
    if (ok && fresh) {
      std::fprintf(file_, "# fluidbed pressure series: one row per flow step; pressures are gauge (p - p_top), the "
                          "probes plane means over a cell layer\n");
      std::fprintf(file_, "t [s],dp_bed [Pa]");
      for (double z : probe_z_) std::fprintf(file_, ",p(z=%.6g m) [Pa]", z);
      std::fprintf(file_, "\n");
      ok = std::fflush(file_) == 0;
    }
    if (ok) {
      std::fseek(file_, 0, SEEK_END);
      complete_bytes_ = std::ftell(file_);
    }
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  PetscCheck(ok, comm, PETSC_ERR_FILE_OPEN,
             "cannot write the pressure series %s: choose another -output_dir, or -output_pressure_series false",
             path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode PressureLog::record(double t, double bed_pressure_drop, Vec pressure) {
  PetscFunctionBeginUser;
  if (!enabled_) PetscFunctionReturn(PETSC_SUCCESS);
  const Grid &g = *grid_;
  const int mx = g.hi[0] - g.lo[0], my = g.hi[1] - g.lo[1];
  std::fill(local_.begin(), local_.end(), 0.0);
  const PetscScalar *p;
  PetscCall(VecGetArrayRead(pressure, &p));
  for (size_t m = 0; m < probe_k_.size(); ++m) {
    const int k = probe_k_[m];
    if (k < g.lo[2] || k >= g.hi[2]) continue;
    const PetscScalar *layer = p + (size_t)mx * my * (k - g.lo[2]);
    double s = 0;
    for (int q = 0; q < mx * my; ++q) s += layer[q];
    local_[2 * m] = s, local_[2 * m + 1] = mx * my;
  }
  PetscCall(VecRestoreArrayRead(pressure, &p));
  PetscCallMPI(MPI_Reduce(local_.data(), global_.data(), (int)local_.size(), MPI_DOUBLE, MPI_SUM, 0, comm_));
  if (file_) {
    std::fprintf(file_, "%.10g,%.7e", t, bed_pressure_drop);
    for (size_t m = 0; m < probe_k_.size(); ++m)
      std::fprintf(file_, ",%.7e", global_[2 * m + 1] > 0 ? global_[2 * m] / global_[2 * m + 1] : 0.0);
    std::fprintf(file_, "\n");
    // a killed run keeps every row up to its stop (a restart drops those after its checkpoint)
    if (std::fflush(file_) != 0 || std::ferror(file_)) {
      // disk full: the run goes on (its snapshots and checkpoints stop it if the disk stays full), the series
      // stops at its last complete row (a partial one would make the file unreadable), said once
      const int e = errno;
      std::fclose(file_);
      file_ = nullptr;
      const bool cut = ::truncate(path_.c_str(), complete_bytes_) == 0;
      std::fprintf(stderr,
                   "WARNING: cannot write %s at t = %.6g s (%s): the pressure series stops %s and the run goes on "
                   "without it (free space, or choose another -output_dir)\n",
                   path_.c_str(), t, std::strerror(e), cut ? "at its last complete row" : "here");
    } else complete_bytes_ = std::ftell(file_);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::io
