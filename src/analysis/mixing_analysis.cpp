// The mixing analysis of whole runs: listing and checking a run's snapshots, streaming them once through the
// analysis windows (each rank its id range), the porosity PDF, CSV output and the plotting script.
#include "fluidbed/analysis/mixing.hpp"
#include "fluidbed/analysis/pressure_trend.hpp"

#include "fluidbed/analysis/bed_analysis.hpp" // bubbles, pressure fluctuations, pictures (docs/bubbles.md)
#include "fluidbed/analysis/mixing_params.hpp"

#include "fluidbed/core/collective.hpp"
#include "fluidbed/core/redistribute.hpp"
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/io/model_keys.hpp"
#include "fluidbed/io/snapshot.hpp" // make_dirs
#include "text.hpp"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

namespace fb::analysis::mixing {

using namespace fb::io; // snapshots, h5, the id ranges

using namespace text;

namespace {

const char kDirName[3] = {'x', 'y', 'z'};

std::string base_name(std::string dir) {
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  auto p = dir.rfind('/');
  std::string b = p == std::string::npos ? dir : dir.substr(p + 1);
  return b.empty() || b == "." ? "run" : b;
}

// "snap_000123.h5" -> 123; -1 when the name is not a snapshot.
int64_t snapshot_index(const std::string &name) {
  if (name.size() < 9 || name.rfind("snap_", 0) != 0 || name.substr(name.size() - 3) != ".h5") return -1;
  const std::string digits = name.substr(5, name.size() - 8);
  if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) return -1;
  return std::stoll(digits);
}

// What the run listing needs of a snapshot, as plain data (exchanged between ranks as bytes).
struct Meta {
  int64_t file = 0, index = 0, step = 0, n_particles = 0;
  double time = 0, lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  double plo[3] = {0, 0, 0}, phi[3] = {0, 0, 0}; // particles_lo/hi (= lo/hi when the file has none)
  int64_t cells[3] = {0, 0, 0};
  uint8_t gas[3] = {0, 0, 0};
  uint8_t particle_box = 0;
};

std::string g_captured;
PetscErrorCode capture(MPI_Comm, int, const char *, const char *, PetscErrorCode n, PetscErrorType p,
                       const char *mess, void *) {
  if (p == PETSC_ERROR_INITIAL && mess) g_captured = mess;
  return n;
}

// The /parameters keys that say which physics a run computes: the sections dem_, domain_, gas_, grid_ and
// coupling_, and the bed's particle count (the model keys a restart refuses to change, is_model_key in
// src/io/run_output.cpp). Left out, because a restart continuing the same run may change them: run control (run_time,
// restart, output_*, checkpoint_*, partition_*) and io::restart_may_change's keys (io/model_keys.hpp: round-off
// numerics, guards, the staged workflows' gas_enabled and dem_frozen). restart_accept rides along: a change it
// lists is the run's own.
bool run_model_key(const std::string &k) {
  // not model keys, kept to tell an accepted change and a switch of the gas phase (below)
  if (k == "restart_accept" || k == "gas_enabled") return true;
  if (fb::io::restart_may_change(k)) return false;
  if (k == "bed_count") return true;
  for (const char *sec : {"dem_", "domain_", "gas_", "grid_", "coupling_"})
    if (k.rfind(sec, 0) == 0) return true;
  return false;
}

// Two parameter values alike: the same text, or the same number spelt differently (0.5 and 5e-1).
bool same_value(const std::string &a, const std::string &b) {
  if (a == b) return true;
  char *ea = nullptr, *eb = nullptr;
  const double x = std::strtod(a.c_str(), &ea), y = std::strtod(b.c_str(), &eb);
  return ea != a.c_str() && eb != b.c_str() && *ea == 0 && *eb == 0 && x == y;
}

// Opens and validates one snapshot on this rank alone; a failure returns its message instead of printing it.
// *model: its run_model_key() parameters.
PetscErrorCode inspect(const std::string &path, Meta *m, std::string *err,
                       std::vector<std::pair<std::string, std::string>> *model) {
  g_captured.clear();
  PetscPushErrorHandler(capture, nullptr);
  SnapshotReader r;
  PetscErrorCode ierr = r.open(PETSC_COMM_SELF, path, false);
  if (!ierr) {
    const SnapshotInfo &s = r.info();
    m->time = s.time, m->step = s.step, m->n_particles = s.n_particles;
    for (int d = 0; d < 3; ++d) m->lo[d] = s.domain_lo[d], m->hi[d] = s.domain_hi[d], m->cells[d] = s.grid_cells[d];
    for (int d = 0; d < 3; ++d) m->plo[d] = s.particles_lo[d], m->phi[d] = s.particles_hi[d];
    m->gas[0] = s.has_porosity, m->gas[1] = s.has_pressure, m->gas[2] = s.has_velocity;
    m->particle_box = s.has_particle_box;
    model->clear();
    for (const auto &kv : s.parameters)
      if (run_model_key(kv.first)) model->push_back(kv);
    ierr = r.close();
  }
  PetscPopErrorHandler();
  if (ierr) *err = g_captured.empty() ? "snapshot '" + path + "' cannot be read" : g_captured;
  return ierr;
}

} // namespace

// ---------------------------------------------------------------------------------------------------------------
PetscErrorCode list_run(MPI_Comm comm, const std::string &dir, std::vector<SnapshotInfo> *snapshots) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  // Rank 0 lists the directory and shares the names.
  std::string names, err;
  if (rank == 0) {
    DIR *d = opendir(dir.c_str());
    if (!d) {
      err = "run directory '" + dir + "' cannot be read: " + std::strerror(errno);
    } else {
      std::vector<std::pair<int64_t, std::string>> found;
      while (dirent *e = readdir(d)) {
        int64_t idx = snapshot_index(e->d_name);
        if (idx >= 0) found.emplace_back(idx, e->d_name);
      }
      closedir(d);
      std::sort(found.begin(), found.end());
      for (const auto &f : found) names += f.second + "\n";
    }
  }
  PetscCall(bcast_string(comm, &err));
  PetscCheck(err.empty(), comm, PETSC_ERR_FILE_OPEN, "%s", err.c_str());
  PetscCall(bcast_string(comm, &names));
  std::vector<std::string> files;
  std::istringstream in(names);
  for (std::string name; std::getline(in, name);) files.push_back(name);
  PetscCheck(!files.empty(), comm, PETSC_ERR_FILE_OPEN,
             "run directory '%s' holds no snapshots (files snap_NNNNNN.h5 written by fluidbed)", dir.c_str());

  // The metadata of every file: rank r inspects files r, r+P, ... alone (no collective open per file), then the
  // ranks exchange what they found. A bad file stops everybody with the message of the first bad file.
  std::vector<Meta> mine;
  std::vector<std::vector<std::pair<std::string, std::string>>> models; // of mine, in the same order
  std::string first_err;
  int64_t first_bad = INT64_MAX;
  for (size_t i = rank; i < files.size(); i += size) {
    Meta m;
    std::string err;
    std::vector<std::pair<std::string, std::string>> model;
    if (inspect(dir + "/" + files[i], &m, &err, &model)) {
      if ((int64_t)i < first_bad) first_bad = (int64_t)i, first_err = err;
      continue;
    }
    m.index = snapshot_index(files[i]);
    m.file = (int64_t)i;
    mine.push_back(m);
    models.push_back(std::move(model));
  }
  // the first bad file in the series' order names the error, whichever rank inspected it
  PetscCall(collective_check(comm, first_bad == INT64_MAX, first_bad, first_err, PETSC_ERR_FILE_UNEXPECTED));
  // One run's physics: every snapshot's model keys agree with the first file's (rank 0 inspected it), else two
  // runs wrote into this directory (a new run over an old one's files) and the series would mix them. Keys only
  // one of the two files holds (an older fluidbed wrote fewer) are not compared.
  {
    std::string ref_text;
    if (rank == 0)
      for (const auto &kv : models.front()) ref_text += kv.first + '\0' + kv.second + '\0';
    PetscCall(bcast_string(comm, &ref_text));
    std::map<std::string, std::string> ref;
    for (size_t a = 0; a < ref_text.size();) {
      const size_t b = ref_text.find('\0', a), c = ref_text.find('\0', b + 1);
      ref[ref_text.substr(a, b - a)] = ref_text.substr(b + 1, c - b - 1);
      a = c + 1;
    }
    auto shown = [](const std::string &v) { return v.empty() ? std::string("''") : v; };
    int64_t first_other = INT64_MAX;
    std::string msg;
    for (size_t j = 0; j < mine.size() && first_other == INT64_MAX; ++j) // mine are in file order
      for (const auto &[k, v] : models[j]) {
        auto it = ref.find(k);
        if (k == "restart_accept" || k == "gas_enabled" || it == ref.end() || same_value(it->second, v)) continue;
        // settle, then fluidize (the gas switched on at a restart): the restart compared the gas, its grid and the
        // particles' floor as they resolve; here they are not compared across the switch
        const auto gas_of = [](const std::vector<std::pair<std::string, std::string>> &m) {
          for (const auto &p : m)
            if (p.first == "gas_enabled") return p.second;
          return std::string();
        };
        const auto ref_gas = ref.find("gas_enabled");
        const bool switched = ref_gas != ref.end() && !same_value(ref_gas->second, gas_of(models[j]));
        if (switched && (k.rfind("gas_", 0) == 0 || k.rfind("grid_", 0) == 0 || k.rfind("coupling_", 0) == 0 ||
                         k == "dem_floor_height"))
          continue;
        // a change the run's restart accepted (restart_accept lists it): still one run
        const auto acc = std::find_if(models[j].begin(), models[j].end(),
                                      [](const auto &p) { return p.first == "restart_accept"; });
        if (acc != models[j].end() && fb::io::accept_lists(acc->second, k)) continue;
        first_other = mine[j].file;
        msg = format_message("%s has %s = %s, %s %s: two runs wrote into '%s'; give the directory of one run",
                             files[mine[j].file].c_str(), k.c_str(), shown(v).c_str(), files[0].c_str(),
                             shown(it->second).c_str(), dir.c_str());
        break;
      }
    PetscCall(collective_check(comm, first_other == INT64_MAX, first_other, msg, PETSC_ERR_FILE_UNEXPECTED));
  }
  std::vector<Meta> metas(files.size());
  {
    std::vector<int> counts(size), displs(size + 1, 0);
    int n_mine = (int)(mine.size() * sizeof(Meta));
    PetscCallMPI(MPI_Allgather(&n_mine, 1, MPI_INT, counts.data(), 1, MPI_INT, comm));
    for (int r = 0; r < size; ++r) displs[r + 1] = displs[r] + counts[r];
    std::vector<Meta> gathered(files.size());
    PetscCallMPI(MPI_Allgatherv(mine.data(), n_mine, MPI_BYTE, gathered.data(), counts.data(), displs.data(),
                                MPI_BYTE, comm));
    for (const auto &m : gathered) metas[m.file] = m;
  }
  std::vector<std::pair<int64_t, SnapshotInfo>> list;
  for (size_t i = 0; i < files.size(); ++i) {
    const Meta &m = metas[i];
    SnapshotInfo info;
    info.path = dir + "/" + files[i];
    info.time = m.time, info.step = m.step, info.n_particles = m.n_particles;
    for (int d = 0; d < 3; ++d)
      info.domain_lo[d] = m.lo[d], info.domain_hi[d] = m.hi[d], info.grid_cells[d] = (int)m.cells[d];
    for (int d = 0; d < 3; ++d) info.particles_lo[d] = m.plo[d], info.particles_hi[d] = m.phi[d];
    info.has_porosity = m.gas[0], info.has_pressure = m.gas[1], info.has_velocity = m.gas[2];
    info.has_particle_box = m.particle_box;
    list.emplace_back(m.index, std::move(info));
  }

  std::stable_sort(list.begin(), list.end(),
                   [](const auto &a, const auto &b) { return a.second.time < b.second.time; });
  const SnapshotInfo &s0 = list[0].second;
  for (size_t i = 1; i < list.size(); ++i) {
    const SnapshotInfo &a = list[i - 1].second, &b = list[i].second;
    const char *pa = a.path.c_str(), *pb = b.path.c_str();
    PetscCheck(b.time != a.time, comm, PETSC_ERR_FILE_UNEXPECTED,
               "snapshots '%s' and '%s' have the same time t = %.17g s: a duplicated snapshot (a restart that "
               "rewrote output?); remove one of them",
               pa, pb, a.time);
    PetscCheck(list[i].first > list[i - 1].first && b.step >= a.step, comm, PETSC_ERR_FILE_UNEXPECTED,
               "snapshots out of time order: '%s' (index %lld, step %lld, t = %.10g s) is later in time than '%s' "
               "(index %lld, step %lld, t = %.10g s) but comes before it in index or step order; a time attribute is "
               "wrong or files of two runs are mixed",
               pb, (long long)list[i].first, (long long)b.step, b.time, pa, (long long)list[i - 1].first,
               (long long)a.step, a.time);
    PetscCheck(b.n_particles == s0.n_particles, comm, PETSC_ERR_FILE_UNEXPECTED,
               "the particle count changes from %lld in '%s' to %lld in '%s': the mixing analysis follows the same "
               "particles through the run",
               (long long)s0.n_particles, s0.path.c_str(), (long long)b.n_particles, pb);
    PetscCheck(b.domain_lo == s0.domain_lo && b.domain_hi == s0.domain_hi, comm, PETSC_ERR_FILE_UNEXPECTED,
               "the domain (domain_lo/domain_hi) of '%s' differs from that of '%s'", pb, s0.path.c_str());
    PetscCheck(!(b.has_porosity && a.has_porosity) || b.grid_cells == a.grid_cells, comm, PETSC_ERR_FILE_UNEXPECTED,
               "the gas grid changes between '%s' (%d x %d x %d) and '%s' (%d x %d x %d)", pa, a.grid_cells[0],
               a.grid_cells[1], a.grid_cells[2], pb, b.grid_cells[0], b.grid_cells[1], b.grid_cells[2]);
  }
  // The particles' walls: every snapshot that records them records the same ones.
  const SnapshotInfo *with_box = nullptr;
  for (const auto &e : list)
    if (e.second.has_particle_box) {
      const SnapshotInfo &b = e.second;
      if (!with_box) with_box = &b;
      PetscCheck(b.particles_lo == with_box->particles_lo && b.particles_hi == with_box->particles_hi, comm,
                 PETSC_ERR_FILE_UNEXPECTED,
                 "the particles' walls (particles_lo/particles_hi) of '%s' differ from those of '%s': the mixing "
                 "analysis measures every snapshot from the same floor and walls; are files of two runs mixed?",
                 b.path.c_str(), with_box->path.c_str());
    }
  snapshots->clear();
  for (auto &e : list) snapshots->push_back(std::move(e.second));
  // The case parameters (operating pressure, ...) of the first snapshot.
  SnapshotReader r;
  PetscCall(r.open(comm, snapshots->front().path, false));
  snapshots->front().parameters = r.info().parameters;
  PetscCall(r.close());
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---------------------------------------------------------------------------------------------------------------
Walls particle_walls(const std::vector<SnapshotInfo> &snapshots) {
  Walls w;
  if (snapshots.empty()) return w;
  const SnapshotInfo *with_box = nullptr;
  for (const auto &s : snapshots) {
    if (s.has_particle_box && !with_box) with_box = &s;
    if (!s.has_particle_box) ++w.snapshots_without;
  }
  const SnapshotInfo &src = with_box ? *with_box : snapshots.front();
  w.recorded = with_box != nullptr;
  w.lo = w.recorded ? src.particles_lo : src.domain_lo;
  w.hi = w.recorded ? src.particles_hi : src.domain_hi;
  if (w.recorded) {
    w.note = "positions from the particles' walls (particles_lo/hi): floor z = " + fmt(w.lo[2]) + " m (" +
             fmt(w.lo[2] - src.domain_lo[2]) + " m above the box bottom), x " + fmt(w.lo[0]) + " .. " +
             fmt(w.hi[0]) + " m, y " + fmt(w.lo[1]) + " .. " + fmt(w.hi[1]) + " m";
    if (w.snapshots_without)
      w.note += "; " + std::to_string(w.snapshots_without) + " of " + std::to_string(snapshots.size()) +
                " snapshots lack particles_lo/hi and are measured from the walls the others record";
  } else {
    w.note = "the snapshots carry no particles_lo/hi (written before they existed): positions measured from the box "
             "(domain_lo/hi); in a coupled run the particles' floor lies above the box bottom, which biases M_z "
             "towards 1 and shortens t95_z";
  }
  return w;
}

int plenum_planes(const SnapshotInfo &s, double floor_z) {
  const int nz = s.grid_cells[2];
  if (nz <= 0) return 0;
  const double dz = (s.domain_hi[2] - s.domain_lo[2]) / nz;
  int k = 0;
  while (k < nz && s.domain_lo[2] + (k + 0.5) * dz < floor_z) ++k;
  return k;
}

// ---------------------------------------------------------------------------------------------------------------
namespace {
// The bin of porosity e among `bins` over [0, 1]; e == 1 exactly belongs to the last bin, values outside
// [0, 1] go to the end bins and are counted.
int pdf_bin(double e, int bins, int64_t *clipped) {
  int b = (int)std::floor(e * bins);
  if (b < 0 || b >= bins) {
    if (e < 0 || e > 1) ++*clipped;
    b = std::clamp(b, 0, bins - 1);
  }
  return b;
}
} // namespace

namespace {

constexpr int kMinSamples = 6;

// Checks that every position this rank read is finite and near the box; names the first bad particle.
PetscErrorCode check_positions(MPI_Comm comm, const SnapshotInfo &s, int64_t begin, int64_t n, const double *xyz) {
  PetscFunctionBeginUser;
  int64_t bad = INT64_MAX;
  for (int64_t i = 0; i < n && bad == INT64_MAX; ++i)
    for (int d = 0; d < 3; ++d) {
      const double x = xyz[3 * i + d], L = s.domain_hi[d] - s.domain_lo[d];
      if (!std::isfinite(x) || x < s.domain_lo[d] - L || x > s.domain_hi[d] + L) {
        bad = begin + i;
        break;
      }
    }
  std::string msg;
  if (bad != INT64_MAX) {
    const double *q = &xyz[3 * (bad - begin)];
    msg = format_message("snapshot '%s': particle %lld has position (%g, %g, %g), not finite or far outside the "
                         "domain [%g, %g] x [%g, %g] x [%g, %g]",
                         s.path.c_str(), (long long)bad, q[0], q[1], q[2], s.domain_lo[0], s.domain_hi[0],
                         s.domain_lo[1], s.domain_hi[1], s.domain_lo[2], s.domain_hi[2]);
  }
  PetscCall(collective_check(comm, bad == INT64_MAX, bad, msg, PETSC_ERR_FILE_UNEXPECTED)); // the lowest id
  PetscFunctionReturn(PETSC_SUCCESS);
}

struct WindowState {
  int first = -1, last = -1; // snapshot indices (sorted order) of the window's first and last sample
  double t0 = 0;
  std::array<std::vector<uint8_t>, 3> white; // per direction, this rank's particles
};

} // namespace

PetscErrorCode analyse_run(MPI_Comm comm, const std::string &dir, const Options &opt, RunResult *out) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  *out = RunResult();
  out->dir = dir;
  out->label = base_name(dir);
  // the command line's range says the same; Options filled in code get the same check before anything is read
  PetscCheck(opt.pdf_bins >= 1 && opt.pdf_bins <= kMaxPdfBins, comm, PETSC_ERR_USER_INPUT,
             "-mixing_pdf_bins %d is out of range: it must satisfy 1 <= mixing_pdf_bins <= %d (a porosity PDF over "
             "the cells of a run's snapshots cannot fill more bins)",
             opt.pdf_bins, kMaxPdfBins);

  std::vector<SnapshotInfo> snaps;
  PetscCall(list_run(comm, dir, &snaps));
  const SnapshotInfo &s0 = snaps.front();
  out->n_snapshots = (int)snaps.size();
  out->n_particles = s0.n_particles;
  out->t_first = s0.time;
  out->t_last = snaps.back().time;
  s0.parameter("gas_pressure", &out->gas_pressure);
  PetscCheck(out->n_particles >= 2, comm, PETSC_ERR_FILE_UNEXPECTED,
             "run '%s' has %lld particles: the mixing analysis needs at least 2", dir.c_str(),
             (long long)out->n_particles);
  PetscCheck(snaps.size() >= (size_t)kMinSamples, comm, PETSC_ERR_FILE_UNEXPECTED,
             "run '%s' has %zu snapshots: the mixing analysis needs at least %d", dir.c_str(), snaps.size(),
             kMinSamples);
  {
    std::vector<double> times(snaps.size());
    for (size_t s = 0; s < snaps.size(); ++s) times[s] = snaps[s].time;
    PetscCall(choose_windows(times, dir, opt.windows, &out->windows, &out->window_note));
  }
  out->walls = particle_walls(snaps);
  const Walls &walls = out->walls;

  // Which snapshots each window samples: from the first at or after its nominal start, for `length` seconds.
  const double tol = 1e-9 * std::max(1.0, std::fabs(out->t_last));
  const int W = (int)out->windows.size(), S = (int)snaps.size();
  std::vector<WindowState> ws(W);
  for (int w = 0; w < W; ++w) {
    const Window &win = out->windows[w];
    for (int s = 0; s < S && ws[w].first < 0; ++s)
      if (snaps[s].time >= win.start - tol) ws[w].first = s;
    PetscCheck(ws[w].first >= 0, comm, PETSC_ERR_PLIB, "window %d has no snapshot", w);
    // choose_windows refused windows that share their first snapshot, by the same rule as here
    PetscCheck(w == 0 || ws[w].first != ws[w - 1].first, comm, PETSC_ERR_PLIB,
               "windows %d and %d start at the same snapshot", w - 1, w);
    ws[w].t0 = snaps[ws[w].first].time;
    for (int s = ws[w].first; s < S && snaps[s].time <= ws[w].t0 + win.length + tol; ++s) ws[w].last = s;
    const int n = ws[w].last - ws[w].first + 1;
    PetscCheck(n >= kMinSamples, comm, PETSC_ERR_USER_INPUT,
               "run '%s': analysis window %g .. %g s holds only %d snapshot(s); the fit needs at least %d: write "
               "snapshots more often or use longer windows (-mixing_window_length)",
               dir.c_str(), win.start, win.end(), n, kMinSamples);
  }
  std::vector<int> dirs;
  for (int d = 0; d < 3; ++d)
    if (opt.directions[d]) dirs.push_back(d);
  PetscCheck(!dirs.empty(), comm, PETSC_ERR_USER_INPUT, "no direction to analyse: give -mixing_directions x,y,z");
  // Result slots, window-major then direction.
  for (int w = 0; w < W; ++w)
    for (int d : dirs) {
      WindowFit f;
      f.window = w, f.direction = d, f.t_start = ws[w].t0, f.length = out->windows[w].length;
      out->fits.push_back(f);
    }
  auto fit_at = [&](int w, int di) -> WindowFit & { return out->fits[(size_t)w * dirs.size() + di]; };

  // The porosity PDF averages over the analysed period: first window start .. last window end.
  const int pdf_first = ws.front().first, pdf_last = ws.back().last;
  const int nx = s0.grid_cells[0], ny = s0.grid_cells[1], nz = s0.grid_cells[2];
  // The plenum (cells whose centre lies below the particles' floor, porosity 1 by construction) is no part of the
  // bed: gas-field statistics leave it out. Each rank reads a slab of the planes above it.
  const int kp = plenum_planes(s0, walls.lo[2]);
  out->pdf_plenum_planes = kp;
  auto [z0, z1] = z_slab(std::max(nz - kp, 0), rank, size);
  z0 += kp, z1 += kp;
  std::vector<double> eps_sum, eps_buf;
  std::vector<int64_t> inst_count; // instantaneous PDF: this rank's counts per bin
  int64_t inst_clipped = 0;
  bool pdf_grid_known = false;

  if (opt.verbose)
    PetscCall(PetscPrintf(comm,
                          "fluidbed-mixing: run '%s': %d snapshots, t = %.6g .. %.6g s, %lld particles\n  origin: %s\n"
                          "  windows: %s\n",
                          dir.c_str(), S, out->t_first, out->t_last, (long long)out->n_particles, walls.note.c_str(),
                          out->window_note.c_str()));

  const int64_t N = out->n_particles;
  const IdRange range = id_range(N, rank, size);
  const int64_t n = range.size();
  std::vector<int64_t> ids(n);
  std::iota(ids.begin(), ids.end(), range.begin);
  std::vector<double> xyz((size_t)n * 3);
  std::vector<Key> scratch;
  const FixedPoint fp = fixed_point_for(N);
  const int64_t n_white = N / 2;
  std::vector<int64_t> local, global, q(n); // q: this snapshot's fixed-point coordinates along one direction

  for (int s = 0; s < S; ++s) {
    std::vector<int> cover; // windows sampling this snapshot
    for (int w = 0; w < W; ++w)
      if (s >= ws[w].first && s <= ws[w].last) cover.push_back(w);
    const bool for_pdf = s >= pdf_first && s <= pdf_last && snaps[s].has_porosity;
    if (cover.empty() && !for_pdf) continue;
    const SnapshotInfo &info = snaps[s];
    SnapshotReader rd;
    PetscCall(rd.open(comm, info.path, true));

    if (!cover.empty()) {
      PetscCall(rd.read_positions(range.begin, range.end, xyz.data()));
      PetscCall(check_positions(comm, info, range.begin, n, xyz.data()));
      // Colour at window starts: white = the first floor(N/2) particles in (x_d, id) order.
      for (int w : cover) {
        if (s != ws[w].first) continue;
        for (int d : dirs) {
          Key thr;
          PetscCall(median_threshold(comm, n, xyz.data() + d, 3, ids.data(), &scratch, &thr));
          auto &white = ws[w].white[d];
          white.resize(n);
          for (int64_t i = 0; i < n; ++i) white[i] = Key{xyz[3 * i + d], ids[i]} < thr ? 1 : 0;
        }
      }
      // Integer sums of u = (x - lo)/L: all particles per direction, white ones per (window, direction).
      const size_t nd = dirs.size();
      local.assign(nd * (1 + cover.size()), 0);
      for (size_t di = 0; di < nd; ++di) {
        const int d = dirs[di];
        const double lo = walls.lo[d], invL = 1.0 / (walls.hi[d] - walls.lo[d]);
        int64_t sa = 0;
        for (int64_t i = 0; i < n; ++i) sa += (q[i] = fp((xyz[3 * i + d] - lo) * invL));
        local[di] = sa;
        for (size_t c = 0; c < cover.size(); ++c) {
          const auto &white = ws[cover[c]].white[d];
          int64_t sw = 0;
          for (int64_t i = 0; i < n; ++i) sw += white[i] ? q[i] : 0;
          local[nd * (1 + c) + di] = sw;
        }
      }
      global.assign(local.size(), 0);
      PetscCallMPI(MPI_Allreduce(local.data(), global.data(), (int)local.size(), MPI_INT64_T, MPI_SUM, comm));
      for (size_t di = 0; di < nd; ++di) {
        const double mean_all = (double)global[di] / (double)N;
        PetscCheck(mean_all != 0.0, comm, PETSC_ERR_FILE_UNEXPECTED,
                   "snapshot '%s': the mean %c position of all particles is at the lower wall, so x_white cannot be "
                   "normalised by it",
                   info.path.c_str(), kDirName[dirs[di]]);
        for (size_t c = 0; c < cover.size(); ++c) {
          const double mean_white = (double)global[nd * (1 + c) + di] / (double)n_white;
          WindowFit &f = fit_at(cover[c], (int)di);
          f.t_abs.push_back(info.time);
          f.t.push_back(info.time - ws[cover[c]].t0);
          f.M.push_back(2.0 * (mean_white / mean_all - 0.5));
        }
      }
    }

    if (for_pdf) {
      const size_t cells = (size_t)(z1 - z0) * ny * nx;
      if (!pdf_grid_known) eps_sum.assign(cells, 0.0), pdf_grid_known = true;
      eps_buf.resize(cells);
      PetscCall(rd.read_porosity(z0, z1, eps_buf.data()));
      if (opt.pdf_cell_mean) {
        for (size_t c = 0; c < cells; ++c) eps_sum[c] += eps_buf[c];
      } else {
        if (inst_count.empty()) inst_count.assign(std::max(opt.pdf_bins, 1), 0);
        for (size_t c = 0; c < cells; ++c) ++inst_count[pdf_bin(eps_buf[c], (int)inst_count.size(), &inst_clipped)];
      }
      if (out->pdf_snapshots == 0) out->pdf_t0 = info.time;
      out->pdf_t1 = info.time;
      ++out->pdf_snapshots;
    }
    PetscCall(rd.close());
  }

  // Fits on rank 0 (TAO on PETSC_COMM_SELF), results broadcast so every rank returns the same report.
  for (auto &f : out->fits) {
    double v[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    std::string note;
    PetscErrorCode ierr = rank == 0 ? fit_mixing_curve(f.t, f.M, f.length, &f.fit) : PETSC_SUCCESS;
    PetscCall(h5::collective_check(comm, ierr == PETSC_SUCCESS, "run '" + dir + "': the fit of window " +
                                                                   std::to_string(f.window) + " failed",
                                   PETSC_ERR_LIB));
    if (rank == 0) {
      v[0] = f.fit.A, v[1] = f.fit.gamma, v[2] = f.fit.omega, v[3] = f.fit.t95, v[4] = f.fit.rms;
      v[5] = f.fit.iterations, v[6] = f.fit.reason, v[7] = (double)f.fit.status, v[8] = f.fit.starts;
      note = f.fit.note;
    }
    PetscCallMPI(MPI_Bcast(v, 9, MPI_DOUBLE, 0, comm));
    PetscCall(bcast_string(comm, &note));
    f.fit.A = v[0], f.fit.gamma = v[1], f.fit.omega = v[2], f.fit.t95 = v[3], f.fit.rms = v[4];
    f.fit.iterations = (int)v[5], f.fit.reason = (int)v[6], f.fit.converged = f.fit.reason > 0;
    f.fit.status = (FitStatus)(int)v[7], f.fit.starts = (int)v[8];
    f.fit.note = note;
  }
  // Statistics over the measured windows only: a window whose fit did not converge, left the sane range or
  // extrapolates beyond the window says nothing reliable about t95 (docs/mixing.md "Fit status").
  for (size_t di = 0; di < dirs.size(); ++di) {
    const int d = dirs[di];
    std::vector<double> t95, A, g, om;
    auto &count = out->status_count[d];
    count.fill(0);
    for (int w = 0; w < W; ++w) {
      const Fit &q = fit_at(w, (int)di).fit;
      ++count[(int)q.status];
      if (q.status != FitStatus::Measured) continue;
      t95.push_back(q.t95), A.push_back(q.A), g.push_back(q.gamma), om.push_back(q.omega);
    }
    out->n_windows[d] = W;
    out->t95[d] = mean_two_sigma(t95), out->A[d] = mean_two_sigma(A);
    out->gamma[d] = mean_two_sigma(g), out->omega[d] = mean_two_sigma(om);
    std::string others;
    for (FitStatus st : {FitStatus::Extrapolated, FitStatus::OutOfRange, FitStatus::NotConverged})
      if (count[(int)st])
        others += (others.empty() ? "" : ", ") + std::to_string(count[(int)st]) + " " +
                  (st == FitStatus::Extrapolated   ? "extrapolated"
                   : st == FitStatus::OutOfRange ? "out of range"
                                                 : "not converged");
    out->fit_summary[d] = (t95.empty() ? "none measured: measured 0 of " : "measured " + std::to_string(t95.size()) +
                                                                              " of ") +
                          std::to_string(W) + (others.empty() ? "" : " (" + others + ")");
  }

  // Porosity PDF over [0, 1], normalised to unit area: a histogram of every cell of every snapshot
  // (instantaneous), or of the per-cell time averages (cell_mean).
  if (out->pdf_snapshots > 0) {
    const int bins = std::max(opt.pdf_bins, 1);
    std::vector<int64_t> count(bins, 0), total(bins, 0);
    int64_t clipped = 0;
    if (opt.pdf_cell_mean) {
      for (double sum : eps_sum) ++count[pdf_bin(sum / out->pdf_snapshots, bins, &clipped)];
    } else if (!inst_count.empty()) {
      count = inst_count, clipped = inst_clipped;
    }
    PetscCallMPI(MPI_Allreduce(count.data(), total.data(), bins, MPI_INT64_T, MPI_SUM, comm));
    int64_t clipped_all = 0;
    PetscCallMPI(MPI_Allreduce(&clipped, &clipped_all, 1, MPI_INT64_T, MPI_SUM, comm));
    out->pdf_cells = (int64_t)nx * ny * (nz - kp);
    out->pdf_samples = out->pdf_cells * (opt.pdf_cell_mean ? 1 : out->pdf_snapshots);
    const double cells = (double)out->pdf_samples, width = 1.0 / bins;
    out->pdf_edges.resize(bins + 1);
    out->pdf.resize(bins);
    for (int b = 0; b <= bins; ++b) out->pdf_edges[b] = b * width;
    for (int b = 0; b < bins; ++b) out->pdf[b] = total[b] / (cells * width);
    out->has_pdf = true;
    out->pdf_note = std::string(opt.pdf_cell_mean ? "cell time averages" : "instantaneous cell porosities") +
                    " of " + std::to_string(out->pdf_snapshots) + " porosity fields over " + fmt(out->pdf_t0) +
                    " .. " + fmt(out->pdf_t1) + " s, " + std::to_string(bins) + " bins, " +
                    std::to_string(out->pdf_cells) + " cells per field (" +
                    (kp ? std::to_string(kp) + " plenum plane(s) below the particles' floor left out"
                        : std::string("no plenum below the particles' floor")) +
                    "), " + std::to_string(out->pdf_samples) + " samples";
    if (clipped_all)
      out->pdf_note += "; " + std::to_string(clipped_all) + " samples with a porosity outside [0, 1] were put in "
                                                             "the end bins";
  } else {
    out->pdf_note = "no /gas/porosity in the analysed snapshots: porosity PDF skipped";
  }

  if (opt.verbose) {
    std::string p = out->gas_pressure.empty() ? "" : " (gas_pressure = " + out->gas_pressure + ")";
    PetscCall(PetscPrintf(comm, "  t95 over the measured windows of %d, mean +- 2 sigma [standard error]%s:\n", W,
                          p.c_str()));
    for (int d : dirs) {
      const Stats &q = out->t95[d];
      if (q.n == 0)
        PetscCall(PetscPrintf(comm, "    %c: no t95, %s\n", kDirName[d], out->fit_summary[d].c_str()));
      else if (q.n == 1)
        PetscCall(PetscPrintf(comm, "    %c: %.4g s (one window: no spread), %s   (A %.3g, gamma %.3g 1/s, omega %.3g rad/s)\n",
                              kDirName[d], q.mean, out->fit_summary[d].c_str(), out->A[d].mean, out->gamma[d].mean,
                              out->omega[d].mean));
      else
        PetscCall(PetscPrintf(comm, "    %c: %.4g +- %.3g s [%.2g s], %s   (A %.3g, gamma %.3g 1/s, omega %.3g rad/s)\n",
                              kDirName[d], q.mean, q.two_sigma, q.std_error, out->fit_summary[d].c_str(),
                              out->A[d].mean, out->gamma[d].mean, out->omega[d].mean));
    }
    for (const auto &f : out->fits)
      if (f.fit.status != FitStatus::Measured || !f.fit.note.empty())
        PetscCall(PetscPrintf(comm, "    window %.6g s, %c: %s%s%s\n", f.t_start, kDirName[f.direction],
                              status_name(f.fit.status), f.fit.note.empty() ? "" : ": ", f.fit.note.c_str()));
    PetscCall(PetscPrintf(comm, "  porosity PDF: %s\n", out->pdf_note.c_str()));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---------------------------------------------------------------------------------------------------------------
namespace {

std::string run_csv_text(const RunResult &r, std::map<std::string, std::string> *files) {
  std::string wcsv = "window,direction,t_start,t_end,n_samples,A,gamma,omega,t95,rms,converged,status,note\n";
  std::array<std::string, 3> mcsv;
  std::array<bool, 3> used{false, false, false};
  for (const auto &f : r.fits) {
    const int d = f.direction;
    used[d] = true;
    wcsv += std::to_string(f.window) + "," + kDirName[d] + "," + num_or_nan(f.t_start) + "," +
            num_or_nan(f.t_start + f.length) + "," + std::to_string(f.t.size()) + "," + num_or_nan(f.fit.A) + "," +
            num_or_nan(f.fit.gamma) + "," + num_or_nan(f.fit.omega) + "," + num_or_nan(f.fit.t95) + "," +
            num_or_nan(f.fit.rms) + "," + (f.fit.converged ? "1" : "0") + "," + status_name(f.fit.status) + "," +
            csv(f.fit.note) + "\n";
    if (mcsv[d].empty()) mcsv[d] = "window,t_abs,t,M,M_fit\n";
    for (size_t j = 0; j < f.t.size(); ++j)
      mcsv[d] += std::to_string(f.window) + "," + num_or_nan(f.t_abs[j]) + "," + num_or_nan(f.t[j]) + "," +
                 num_or_nan(f.M[j]) + "," + num_or_nan(model(f.fit.A, f.fit.gamma, f.fit.omega, f.t[j])) + "\n";
  }
  (*files)["mixing_windows.csv"] = wcsv;
  for (int d = 0; d < 3; ++d)
    if (used[d]) (*files)[std::string("mixing_M_") + kDirName[d] + ".csv"] = mcsv[d];
  if (r.has_pdf) {
    std::string p = "bin_lo,bin_hi,bin_centre,pdf\n";
    for (size_t b = 0; b < r.pdf.size(); ++b)
      p += num_or_nan(r.pdf_edges[b]) + "," + num_or_nan(r.pdf_edges[b + 1]) + "," +
           num_or_nan(0.5 * (r.pdf_edges[b] + r.pdf_edges[b + 1])) + "," + num_or_nan(r.pdf[b]) + "\n";
    (*files)["porosity_pdf.csv"] = p;
  }
  std::string info = "key,value\n";
  info += "run," + csv(r.dir) + "\nlabel," + csv(r.label) + "\ngas_pressure," + csv(r.gas_pressure) + "\n";
  info += "n_particles," + std::to_string(r.n_particles) + "\nn_snapshots," + std::to_string(r.n_snapshots) + "\n";
  info += "t_first," + num_or_nan(r.t_first) + "\nt_last," + num_or_nan(r.t_last) + "\nwindows," + csv(r.window_note) +
          "\n";
  info += "origin," + csv(r.walls.note) + "\n";
  info += "walls_recorded," + std::string(r.walls.recorded ? "1" : "0") + "\n";
  for (int d = 0; d < 3; ++d)
    info += std::string("wall_lo_") + kDirName[d] + "," + num_or_nan(r.walls.lo[d]) + "\nwall_hi_" + kDirName[d] + "," +
            num_or_nan(r.walls.hi[d]) + "\n";
  info += "porosity_pdf," + csv(r.pdf_note) + "\n";
  info += "pdf_plenum_planes," + std::to_string(r.pdf_plenum_planes) + "\npdf_cells_per_field," +
          std::to_string(r.pdf_cells) + "\npdf_samples," + std::to_string(r.pdf_samples) + "\n";
  (*files)["run_info.csv"] = info;
  return "";
}

} // namespace

PetscErrorCode write_run_csv(MPI_Comm comm, const RunResult &r, const std::string &out_dir) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string err;
  if (rank == 0) {
    const std::string dir = out_dir + "/" + r.label;
    err = io::make_dirs(dir);
    std::map<std::string, std::string> files;
    run_csv_text(r, &files);
    for (const auto &kv : files)
      if (err.empty()) err = write_text(dir + "/" + kv.first, kv.second);
  }
  PetscCall(h5::collective_check(comm, err.empty(), "fluidbed-mixing output: " + err, PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_summary_csv(MPI_Comm comm, const std::vector<RunResult> &runs, const std::string &out_dir) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string err;
  if (rank == 0) {
    // Statistics over the measured windows; empty where there is none (t95) or only one (2 sigma, stderr).
    std::string s = "label,run,gas_pressure,direction,n_windows,n_measured,t95_mean,t95_2sigma,t95_stderr,A_mean,"
                    "gamma_mean,omega_mean,n_particles,fit_status\n";
    for (const auto &r : runs)
      for (int d = 0; d < 3; ++d) {
        if (r.n_windows[d] == 0) continue;
        s += csv(r.label) + "," + csv(r.dir) + "," + csv(r.gas_pressure) + "," + kDirName[d] + "," +
             std::to_string(r.n_windows[d]) + "," + std::to_string(r.t95[d].n) + "," + num(r.t95[d].mean) +
             "," + num(r.t95[d].two_sigma) + "," + num(r.t95[d].std_error) + "," +
             num(r.A[d].mean) + "," + num(r.gamma[d].mean) + "," + num(r.omega[d].mean) +
             "," + std::to_string(r.n_particles) + "," + csv(r.fit_summary[d]) + "\n";
      }
    err = io::make_dirs(out_dir);
    if (err.empty()) err = write_text(out_dir + "/t95_summary.csv", s);
  }
  PetscCall(h5::collective_check(comm, err.empty(), "fluidbed-mixing output: " + err, PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_pressure_trend(MPI_Comm comm, const std::vector<RunResult> &runs, const Options &opt) {
  PetscFunctionBeginUser;
  if (runs.size() < 2) PetscFunctionReturn(PETSC_SUCCESS); // one run: no trend to speak of
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string s = "direction,n_runs,slope_per_doubling,slope_se,slope_se_from_errors,slope_in_se,t95_at_1bar,"
                  "chi2_dof,resolved,note\n";
  std::string lines;
  for (int d = 0; d < 3; ++d) {
    bool any = false;
    std::vector<double> x, y, se;
    std::string left_out;
    for (const auto &r : runs) {
      if (r.n_windows[d] == 0) continue;
      any = true;
      char *end = nullptr;
      const double p = r.gas_pressure.empty() ? NAN : std::strtod(r.gas_pressure.c_str(), &end);
      const bool has_p = std::isfinite(p) && p > 0 && end && *end == '\0';
      const bool has_se = r.t95[d].n >= 2 && std::isfinite(r.t95[d].std_error) && r.t95[d].std_error > 0;
      if (!has_p || !has_se) {
        left_out += (left_out.empty() ? "" : ", ") + r.label +
                    (has_p ? " (fewer than 2 measured windows)" : " (no gas_pressure)");
        continue;
      }
      x.push_back(std::log2(p / 1e5)), y.push_back(r.t95[d].mean), se.push_back(r.t95[d].std_error);
    }
    if (!any) continue;
    const Trend t = weighted_line(x, y, se);
    std::string note = t.note;
    if (!left_out.empty()) note = "left out: " + left_out + (note.empty() ? "" : "; " + note);
    const double k = t.valid() ? t.t_ratio() : NAN;
    const char *verdict = !t.valid() ? "no trend" : k <= -2 ? "falls" : k >= 2 ? "rises" : "not resolved";
    const std::string said = k <= -2 ? "t95 falls with pressure" : k >= 2 ? "t95 rises with pressure"
                                                                          : "no trend beyond the scatter";
    s += std::string(1, kDirName[d]) + "," + std::to_string(t.n) + "," + num_or_nan(t.slope) + "," +
         num_or_nan(t.slope_se) + "," + num_or_nan(t.slope_se_raw) + "," + num_or_nan(k) + "," +
         num_or_nan(t.intercept) + "," + num_or_nan(t.chi2_dof) + "," + verdict + "," + csv(note) + "\n";
    char b[320];
    if (t.valid())
      std::snprintf(b, sizeof b, "    %c: %+.3g +- %.2g s per doubling (%.1f standard errors; chi2/dof %.2g): %s%s\n",
                    kDirName[d], t.slope, t.slope_se, k, t.chi2_dof, said.c_str(),
                    note.empty() ? "" : (" (" + note + ")").c_str());
    else std::snprintf(b, sizeof b, "    %c: no trend: %s\n", kDirName[d], note.c_str());
    lines += b;
  }
  std::string err;
  if (rank == 0 && lines.size()) err = write_text(opt.out_dir + "/t95_pressure_trend.csv", s);
  PetscCall(h5::collective_check(comm, err.empty(), "fluidbed-mixing output: " + err, PETSC_ERR_FILE_WRITE));
  if (opt.verbose && lines.size())
    PetscCall(PetscPrintf(comm,
                          "  t95 against pressure: t95 = a + b log2(p / 1 bar) through the runs' means, weights "
                          "1/SE^2 (docs/mixing.md):\n%s",
                          lines.c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---------------------------------------------------------------------------------------------------------------
namespace {

// Runs the plotting script on rank 0; a missing python3 or matplotlib is reported, never an error.
PetscErrorCode plot(MPI_Comm comm, const Options &opt, const std::vector<RunResult> &runs) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank != 0) PetscFunctionReturn(PETSC_SUCCESS);
  std::string python = opt.python;
  if (python.empty()) python = access("/usr/bin/python3", X_OK) == 0 ? "/usr/bin/python3" : "python3";
  std::string script = opt.plot_script.empty() ? default_tools_dir() + "/plot_mixing.py" : opt.plot_script;
  if (access(script.c_str(), R_OK) != 0) {
    PetscCall(PetscPrintf(PETSC_COMM_SELF,
                          "fluidbed-mixing: plotting script '%s' not found (-mixing_plot_script PATH); plots skipped, "
                          "the CSV files are in '%s'\n",
                          script.c_str(), opt.out_dir.c_str()));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  auto quote = [](const std::string &s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
  };
  const std::string probe = quote(python) + " -c 'import matplotlib' > /dev/null 2>&1";
  if (std::system(probe.c_str()) != 0) {
    PetscCall(PetscPrintf(PETSC_COMM_SELF,
                          "fluidbed-mixing: %s with matplotlib is not available (install python3-matplotlib, or give "
                          "-mixing_python PATH); plots skipped, the CSV files are in '%s'\n",
                          python.c_str(), opt.out_dir.c_str()));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  std::string cmd = quote(python) + " " + quote(script) + " " + quote(opt.out_dir);
  for (const auto &r : runs) cmd += " " + quote(r.label);
  if (std::system(cmd.c_str()) != 0)
    PetscCall(PetscPrintf(PETSC_COMM_SELF, "fluidbed-mixing: the plotting script failed (%s); the CSV files are in '%s'\n",
                          cmd.c_str(), opt.out_dir.c_str()));
  else if (opt.verbose)
    PetscCall(PetscPrintf(PETSC_COMM_SELF, "fluidbed-mixing: plots written to '%s'\n", opt.out_dir.c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Why `dir` cannot become the output directory, or "" when it is a writable directory or can be made one. Nothing
// is created: a run that stops on other bad input leaves no empty directory behind.
std::string output_dir_problem(const std::string &dir) {
  if (dir.empty()) return "the path is empty";
  std::string parent = dir[0] == '/' ? "/" : ".";
  for (size_t pos = 0; pos != std::string::npos;) {
    pos = dir.find('/', pos + 1);
    const std::string prefix = dir.substr(0, pos);
    if (prefix.empty() || prefix == "/") continue;
    struct stat st;
    if (::stat(prefix.c_str(), &st) != 0) {
      if (errno != ENOENT) return "cannot look at '" + prefix + "': " + std::strerror(errno);
      // the first missing component: made in its parent, which must let us
      if (access(parent.c_str(), W_OK | X_OK) != 0)
        return "cannot create '" + prefix + "' in '" + parent + "': " + std::strerror(errno);
      return "";
    }
    if (!S_ISDIR(st.st_mode)) return "'" + prefix + "' is not a directory";
    parent = prefix;
  }
  if (access(dir.c_str(), W_OK | X_OK) != 0) return "'" + dir + "' is not writable: " + std::strerror(errno);
  return "";
}

} // namespace

PetscErrorCode run_tool(MPI_Comm comm, const Options &opt, std::vector<RunResult> *results) {
  PetscFunctionBeginUser;
  PetscCheck(!opt.runs.empty(), comm, PETSC_ERR_USER_INPUT,
             "no run given: fluidbed-mixing -run DIR [-run DIR2 ...] (or the directories before any option)");
  {
    // before the analysis, which otherwise ran to its end and only then failed to write, without naming the option
    PetscMPIInt rank;
    PetscCallMPI(MPI_Comm_rank(comm, &rank));
    std::string why = rank == 0 ? output_dir_problem(opt.out_dir) : "";
    PetscCall(bcast_string(comm, &why));
    PetscCheck(why.empty(), comm, PETSC_ERR_USER_INPUT,
               "-mixing_out '%s' cannot be the output directory: %s; give a directory to write the results into (it "
               "is created if missing)",
               opt.out_dir.c_str(), why.c_str());
  }
  results->clear();
  std::map<std::string, int> seen;
  std::vector<ExtraResult> extras; // bed_analysis.hpp
  for (const auto &dir : opt.runs) {
    RunResult r;
    PetscCall(analyse_run(comm, dir, opt, &r));
    if (seen[r.label]++) r.label += "_" + std::to_string(seen[r.label]); // two runs named alike
    PetscCall(write_run_csv(comm, r, opt.out_dir));
    extras.emplace_back();
    PetscCall(analyse_extras(comm, opt, r, &extras.back()));
    results->push_back(std::move(r));
  }
  PetscCall(write_summary_csv(comm, *results, opt.out_dir));
  PetscCall(write_pressure_trend(comm, *results, opt));
  if (opt.verbose) PetscCall(PetscPrintf(comm, "fluidbed-mixing: CSV files written to '%s'\n", opt.out_dir.c_str()));
  if (opt.plot) PetscCall(plot(comm, opt, *results));
  PetscCall(finish_extras(comm, opt, *results, extras));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---------------------------------------------------------------------------------------------------------------
PetscErrorCode check_unused_options(MPI_Comm comm, bool solvers) {
  PetscFunctionBeginUser;
  Params P; // the declarations only: check_unused() knows what is read from them
  P.options_only("fluidbed-mixing");
  MixingParams::declare(P);
  PetscCall(P.check_unused(comm, solvers));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode options_from_command_line(MPI_Comm comm, int argc, char **argv, Options *opt) {
  PetscFunctionBeginUser;
  // Run directories: leading positional arguments, and the value of every -run (comma lists allowed).
  opt->runs.clear();
  auto add_list = [&](const std::string &v) {
    std::stringstream ss(v);
    for (std::string item; std::getline(ss, item, ',');)
      if (!item.empty()) opt->runs.push_back(item);
  };
  int i = 1;
  for (; i < argc && argv[i][0] != '-'; ++i) opt->runs.push_back(argv[i]);
  for (; i < argc; ++i)
    if (std::strcmp(argv[i], "-run") == 0) {
      PetscCheck(i + 1 < argc && argv[i + 1][0] != '-', comm, PETSC_ERR_USER_INPUT,
                 "-run needs a directory: -run DIR");
      add_list(argv[++i]);
    }
  PetscBool has;
  PetscCall(PetscOptionsHasName(nullptr, nullptr, "-run", &has)); // marks -run as used for -options_left

  // The -mixing_* options: declared like the solver's case keys (mixing_params.hpp), so that -help lists them
  // with units and ranges and a misspelt one is refused naming the nearest.
  Params P;
  P.options_only("fluidbed-mixing");
  MixingParams::declare(P);
  PetscCall(P.read(comm));
  PetscCall(MixingParams::parse(comm, P, opt));
  PetscCall(check_unused_options(comm, false)); // a misspelt PETSc option (-ksp_monitr) or another program's
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::analysis::mixing
