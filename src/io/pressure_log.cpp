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
// The cell layers of n probes spread evenly from layer k0 to k1; a short column (fewer layers than probes) has
// fewer.
std::vector<int> probe_layers(int n, int k0, int k1) {
  std::vector<int> ks;
  for (int m = 0; m < n; ++m) {
    const int k = n == 1 ? k0 : k0 + (int)std::lround((double)m * (k1 - k0) / (n - 1));
    if (!ks.empty() && ks.back() == k) continue;
    ks.push_back(k);
  }
  return ks;
}

double layer_centre(const Grid &g, int k) { return g.box().lo[2] + (k + 0.5) * g.h[2]; }

// The column header line, without its newline: written by a new run, compared with the file's by a restart.
std::string column_header(const Grid &g, const std::vector<int> &layers) {
  std::string h = "t [s],dp_bed [Pa]";
  char col[64];
  for (int k : layers) {
    std::snprintf(col, sizeof col, ",p(z=%.6g m) [Pa]", layer_centre(g, k));
    h += col;
  }
  return h;
}

// A header's probes for the restart's error ("3 probes at z = 0.001875, 0.005625, 0.009375 m"): the heights
// alone, as two whole header lines of up to 64 probes would bury the message; a line that is no such header is
// quoted, cut short.
std::string probe_list(const std::string &header) {
  const std::string pre = "p(z=", post = " m) [Pa]";
  std::istringstream cols(header);
  std::string c, list;
  int n = 0;
  for (int i = 0; std::getline(cols, c, ','); ++i) {
    const bool ours = i == 0   ? c == "t [s]"
                      : i == 1 ? c == "dp_bed [Pa]"
                               : c.size() > pre.size() + post.size() && c.starts_with(pre) && c.ends_with(post);
    if (!ours) return "the columns '" + header.substr(0, 120) + (header.size() > 120 ? "...'" : "'");
    if (i >= 2) list += (n++ ? ", " : "") + c.substr(pre.size(), c.size() - pre.size() - post.size());
  }
  if (n == 0) return "no probes";
  return std::to_string(n) + (n == 1 ? " probe at z = " : " probes at z = ") + list + " m";
}

// What a restart keeps of the file it continues: its column header line ("" when it has none) and its text up
// to the last row at or before t_limit.
struct KeptRows {
  std::string header, text;
};

KeptRows read_kept(std::istream &in, double t_limit) {
  KeptRows k;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    if (line[0] != '#') {
      if (k.header.empty()) k.header = line; // the first line that is no comment
      else if (std::strtod(line.c_str(), nullptr) > t_limit) break;
    }
    k.text += line;
    k.text += '\n';
  }
  return k;
}

// Replaces the file by text (through a temporary file and a rename); false when it cannot be written.
bool rewrite(const std::string &path, const std::string &text) {
  const std::string tmp = path + ".part";
  std::ofstream out(tmp, std::ios::trunc);
  out << text;
  out.close();
  return out && std::rename(tmp.c_str(), path.c_str()) == 0;
}

enum OpenStatus : int { kOpened = 0, kCannotWrite = 1, kOtherColumns = 2 };

PetscErrorCode bcast_string(MPI_Comm comm, std::string *s) {
  PetscFunctionBeginUser;
  int len = (int)s->size();
  PetscCallMPI(MPI_Bcast(&len, 1, MPI_INT, 0, comm));
  s->resize(len);
  if (len) PetscCallMPI(MPI_Bcast(s->data(), len, MPI_CHAR, 0, comm));
  PetscFunctionReturn(PETSC_SUCCESS);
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
  const int k0 = std::min(grid.n[2] - 1, grid.cell_index(2, floor_z + 0.5 * grid.h[2]));
  const int k1 = grid.n[2] - 1;
  probe_k_ = probe_layers(p.probes, k0, k1);
  probe_z_.clear();
  for (int k : probe_k_) probe_z_.push_back(layer_centre(grid, k));
  local_.assign(2 * probe_k_.size(), 0.0);
  global_.assign(2 * probe_k_.size(), 0.0);
  const std::string header = column_header(grid, probe_k_);
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  int status = kOpened;
  std::string file_header; // a restart's file whose columns are not this run's: its header line
  const std::string path = dir + "/" + kPressureSeriesFile;
  path_ = path;
  if (rank == 0) {
    bool fresh = t_start <= 0;
    if (!fresh) {
      std::ifstream in(path);
      fresh = !in.good(); // a run without the file before
      if (!fresh) {
        // The rows are one flow step apart and their times printed with %.10g, which can put the checkpoint's
        // own row up to 5e-10 t after t_start: 1e-9 t keeps it, and half this run's flow step bounds that, so no
        // later row is kept either (a restart that accepted a longer flow step than the file's rows were written
        // with still drops the row one old step after the checkpoint, unless t / step > 5e8).
        const KeptRows kept = read_kept(in, t_start + std::min(0.5 * flow_step, 1e-9 * std::fabs(t_start) + 1e-15));
        in.close();
        if (kept.header.empty()) fresh = true; // no column header, so no rows either: written anew
        else if (kept.header != header) status = kOtherColumns, file_header = kept.header; // left as it is
        else if (!rewrite(path, kept.text)) status = kCannotWrite;
      }
    }
    if (status == kOpened) {
      file_ = std::fopen(path.c_str(), fresh ? "w" : "a");
      if (!file_) status = kCannotWrite;
    }
    if (status == kOpened && fresh) {
      std::fprintf(file_, "# fluidbed pressure series: one row per flow step; pressures are gauge (p - p_top), the "
                          "probes plane means over a cell layer\n");
      std::fprintf(file_, "%s\n", header.c_str());
      if (std::fflush(file_) != 0) status = kCannotWrite;
    }
    if (status == kOpened) {
      std::fseek(file_, 0, SEEK_END);
      complete_bytes_ = std::ftell(file_);
    }
  }
  PetscCallMPI(MPI_Bcast(&status, 1, MPI_INT, 0, comm));
  if (status == kOtherColumns) {
    // the probe count that would give the file's columns with this run's grid and floor, if one does
    PetscCall(bcast_string(comm, &file_header));
    int same = -1;
    for (int n = 0; n <= PressureLogParams::kMaxProbes && same < 0; ++n)
      if (column_header(grid, probe_layers(n, k0, k1)) == file_header) same = n;
    char fix[160];
    if (same >= 0) std::snprintf(fix, sizeof fix, "restart with the file's -output_pressure_probes %d, or ", same);
    else
      std::snprintf(fix, sizeof fix, "no -output_pressure_probes gives the file's heights with this run's grid and "
                                     "particles' floor (dem_floor_height): restart ");
    SETERRQ(comm, PETSC_ERR_USER_INPUT,
            "restart: the pressure series %s has %s, and this run (-output_pressure_probes %d) would append rows of "
            "%s under that header, mislabelled: %sinto another -output_dir, or with "
            "-output_pressure_series false",
            path.c_str(), probe_list(file_header).c_str(), p.probes, probe_list(header).c_str(), fix);
  }
  PetscCheck(status == kOpened, comm, PETSC_ERR_FILE_OPEN,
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
