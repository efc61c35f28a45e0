// The paper's pictures: slices through the middle of the bed extracted from the snapshots, coloured by the
// mixing analysis' median rule, written as CSV for tools/plot_pictures.py (docs/bubbles.md).
#include "fluidbed/analysis/slice_pictures.hpp"

#include "text.hpp"
#include "fluidbed/analysis/bubbles.hpp"
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/analysis/mixing.hpp"
#include "fluidbed/io/snapshot.hpp" // make_dirs

#include <algorithm>
#include <numeric>

namespace fb::analysis::pictures {

using namespace fb::io; // snapshots, h5, the id ranges

using namespace text;

PetscErrorCode extract(MPI_Comm comm, int64_t begin, int64_t n, const double *xyz, double y_lo, double y_hi,
                       const uint8_t *white, Picture *out) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  std::vector<int64_t> ids;
  std::vector<double> rows; // x, y, z, colour
  for (int64_t i = 0; i < n; ++i) {
    const double y = xyz[3 * i + 1];
    if (!(y >= y_lo && y < y_hi)) continue;
    ids.push_back(begin + i);
    rows.insert(rows.end(), {xyz[3 * i], y, xyz[3 * i + 2], white ? (white[i] ? 0.0 : 1.0) : -1.0});
  }
  int mine = (int)ids.size();
  std::vector<int> counts(size), displs(size + 1, 0), counts4(size), displs4(size + 1, 0);
  PetscCallMPI(MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm));
  for (int r = 0; r < size; ++r) {
    displs[r + 1] = displs[r] + counts[r];
    counts4[r] = 4 * counts[r], displs4[r + 1] = 4 * displs[r + 1];
  }
  const int total = rank == 0 ? displs[size] : 0;
  std::vector<int64_t> all_ids(total);
  std::vector<double> all_rows(4 * (size_t)total);
  PetscCallMPI(MPI_Gatherv(ids.data(), mine, MPI_INT64_T, all_ids.data(), counts.data(), displs.data(), MPI_INT64_T,
                           0, comm));
  PetscCallMPI(MPI_Gatherv(rows.data(), 4 * mine, MPI_DOUBLE, all_rows.data(), counts4.data(), displs4.data(),
                           MPI_DOUBLE, 0, comm));
  out->id = std::move(all_ids); // ranks hold consecutive id ranges in rank order: already in id order
  out->x.resize(total), out->y.resize(total), out->z.resize(total), out->colour.resize(total);
  for (int i = 0; i < total; ++i) {
    out->x[i] = all_rows[4 * i], out->y[i] = all_rows[4 * i + 1], out->z[i] = all_rows[4 * i + 2];
    out->colour[i] = (int8_t)all_rows[4 * i + 3];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

namespace {
// The snapshot nearest to t among those with time in [lo, hi] (ties: the earlier); -1 when there is none.
int nearest(const std::vector<SnapshotInfo> &s, double t, double lo, double hi) {
  const double tol = 1e-9 * std::max(1.0, std::fabs(hi));
  int best = -1;
  for (int i = 0; i < (int)s.size(); ++i) {
    if (s[i].time < lo - tol || s[i].time > hi + tol) continue;
    if (best < 0 || std::fabs(s[i].time - t) < std::fabs(s[best].time - t)) best = i;
  }
  return best;
}
} // namespace

PetscErrorCode analyse_run(MPI_Comm comm, const std::string &dir, const Options &opt, double t0, double t1,
                           double window_start, double window_length, RunPictures *out,
                           const std::vector<SnapshotInfo> *snapshots) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  out->dir = dir, out->pictures.clear(), out->note.clear(), out->window = -1;
  std::vector<SnapshotInfo> listed;
  if (!snapshots) PetscCall(mixing::list_run(comm, dir, &listed));
  const std::vector<SnapshotInfo> &snaps = snapshots ? *snapshots : listed;
  const SnapshotInfo &s0 = snaps.front();
  if (out->gas_pressure.empty()) s0.parameter("gas_pressure", &out->gas_pressure);
  out->diameter = opt.diameter;
  if (!(out->diameter > 0)) {
    std::string d;
    out->diameter = s0.parameter("dem_diameter", &d) ? std::strtod(d.c_str(), nullptr) : NAN;
  }
  if (!(out->diameter > 0)) {
    out->note = "no particle diameter (the case has no dem_diameter): give -mixing_picture_diameter; no pictures";
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  {
    SnapshotReader rd;
    PetscCall(rd.open(comm, s0.path, false));
    PetscCall(bubbles::read_particle_box(rd, &out->particles_lo, &out->particles_hi));
    PetscCall(rd.close());
  }
  // Two gas cells deep, centred on the middle of the particles' box in y (the paper's Fig. 1 slice).
  const double hy = s0.grid_cells[1] > 0 ? (s0.domain_hi[1] - s0.domain_lo[1]) / s0.grid_cells[1] : 2.5 * out->diameter;
  if (s0.grid_cells[1] <= 0) out->note = "no gas grid: the slice is 5 particle diameters deep";
  const double ym = 0.5 * (out->particles_lo[1] + out->particles_hi[1]);
  out->y_lo = ym - hy, out->y_hi = ym + hy;

  const IdRange range = id_range(s0.n_particles, rank, size);
  const int64_t n = range.size();
  std::vector<double> xyz(3 * (size_t)n);
  auto read = [&](int s) -> PetscErrorCode {
    PetscFunctionBeginUser;
    SnapshotReader rd;
    PetscCall(rd.open(comm, snaps[s].path, false));
    PetscCall(rd.read_positions(range.begin, range.end, xyz.data()));
    PetscCall(rd.close());
    PetscFunctionReturn(PETSC_SUCCESS);
  };
  auto picture = [&](const char *fig, double t_req, int s, const uint8_t *white) -> PetscErrorCode {
    PetscFunctionBeginUser;
    PetscCall(read(s));
    Picture p;
    PetscCall(extract(comm, range.begin, n, xyz.data(), out->y_lo, out->y_hi, white, &p));
    p.figure = fig, p.t_requested = t_req, p.t = snaps[s].time, p.snapshot = s;
    out->pictures.push_back(std::move(p));
    PetscFunctionReturn(PETSC_SUCCESS);
  };

  // Fig. 1: the requested times, anywhere in the run.
  std::vector<double> times = opt.times;
  if (times.empty()) times.push_back(0.5 * (t0 + t1));
  for (double t : times) {
    const int s = nearest(snaps, t, -INFINITY, INFINITY);
    PetscCall(picture("fig1", t, s, nullptr));
  }

  // Fig. 3: coloured at the window start as the analysis colours (median of (z, id)), then the window's times.
  if (window_start >= 0 && window_length > 0 && s0.n_particles >= 2) {
    const int sc = nearest(snaps, window_start, window_start, window_start + window_length);
    if (sc < 0) {
      out->note += std::string(out->note.empty() ? "" : "; ") + "no snapshot at the window start: no Fig. 3";
    } else {
      out->window = opt.window, out->window_start = snaps[sc].time, out->window_length = window_length;
      PetscCall(read(sc));
      std::vector<int64_t> ids(n);
      std::iota(ids.begin(), ids.end(), range.begin);
      std::vector<mixing::Key> scratch;
      mixing::Key thr;
      PetscCall(mixing::median_threshold(comm, n, xyz.data() + 2, 3, ids.data(), &scratch, &thr));
      std::vector<uint8_t> white(n);
      for (int64_t i = 0; i < n; ++i) white[i] = mixing::Key{xyz[3 * i + 2], ids[i]} < thr ? 1 : 0;
      std::vector<double> wt = opt.window_times;
      if (wt.empty()) wt = {0.0, window_length / 8, window_length / 4, window_length / 2, window_length};
      for (double tau : wt) {
        const double t = out->window_start + tau;
        const int s = nearest(snaps, t, out->window_start, out->window_start + window_length);
        if (s < 0) continue;
        PetscCall(picture("fig3", tau, s, white.data()));
      }
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_run_csv(MPI_Comm comm, const RunPictures &r, const std::string &out_dir) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string err;
  if (rank == 0) {
    const std::string dir = out_dir + "/" + r.label;
    std::string s = "figure,t_requested,t,id,x,y,z,colour\n";
    for (const Picture &p : r.pictures)
      for (size_t i = 0; i < p.id.size(); ++i)
        s += p.figure + "," + num(p.t_requested) + "," + num(p.t) + "," + std::to_string(p.id[i]) + "," +
             num(p.x[i]) + "," + num(p.y[i]) + "," + num(p.z[i]) + "," +
             (p.colour[i] < 0 ? "" : p.colour[i] == 0 ? "white" : "black") + "\n";
    std::string info = "key,value\n";
    info += "label," + csv(r.label) + "\ngas_pressure," + csv(r.gas_pressure) + "\ndiameter," + num(r.diameter) + "\n";
    const char *ax = "xyz";
    for (int d = 0; d < 3; ++d)
      info += std::string(1, ax[d]) + "_lo," + num(r.particles_lo[d]) + "\n" + std::string(1, ax[d]) + "_hi," +
              num(r.particles_hi[d]) + "\n";
    info += "slice_y_lo," + num(r.y_lo) + "\nslice_y_hi," + num(r.y_hi) + "\nwindow," +
            (r.window >= 0 ? std::to_string(r.window) : std::string()) + "\nwindow_start," + num(r.window_start) +
            "\nwindow_length," + num(r.window_length) + "\nnote," + csv(r.note) + "\n";
    err = io::make_dirs(dir);
    if (err.empty()) err = write_text(dir + "/slice_particles.csv", s);
    if (err.empty()) err = write_text(dir + "/slice_info.csv", info);
  }
  PetscCall(h5::collective_check(comm, err.empty(), "fluidbed-mixing output: " + err, PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::analysis::pictures
