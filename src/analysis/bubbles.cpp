// Bubble detection in porosity fields, parallel over z-slabs, tracking between snapshots, per-run statistics and
// CSV output (docs/bubbles.md).
#include "fluidbed/analysis/bubbles.hpp"

#include "text.hpp"
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/analysis/mixing.hpp"
#include "fluidbed/io/snapshot.hpp" // make_dirs

#include <algorithm>
#include <cstring>
#include <limits>
#include <numeric>
#include <tuple>

namespace fb::analysis::bubbles {

using namespace fb::io; // snapshots, h5, the id ranges

using namespace text;

namespace {
PetscErrorCode particle_box(const h5::File &f, const SnapshotInfo &info, std::array<double, 3> *lo,
                            std::array<double, 3> *hi, bool *recorded) {
  PetscFunctionBeginUser;
  *lo = info.domain_lo, *hi = info.domain_hi;
  const bool has = h5::has_attribute(f, "/", "particles_lo") && h5::has_attribute(f, "/", "particles_hi");
  if (has) {
    PetscCall(h5::read_attribute(f, "/", "particles_lo", lo->data(), 3));
    PetscCall(h5::read_attribute(f, "/", "particles_hi", hi->data(), 3));
    for (int d = 0; d < 3; ++d)
      PetscCheck((*hi)[d] > (*lo)[d], f.comm(), PETSC_ERR_FILE_UNEXPECTED,
                 "snapshot '%s': particles_hi[%d] = %g is not above particles_lo[%d] = %g", info.path.c_str(), d,
                 (*hi)[d], d, (*lo)[d]);
  }
  if (recorded) *recorded = has;
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

PetscErrorCode read_particle_box(const SnapshotReader &rd, std::array<double, 3> *lo, std::array<double, 3> *hi,
                                 bool *recorded) {
  return particle_box(rd.file(), rd.info(), lo, hi, recorded);
}

Field make_field(std::array<int, 3> cells, std::array<double, 3> domain_lo, std::array<double, 3> domain_hi,
                 std::array<double, 3> particles_lo, std::array<double, 3> particles_hi) {
  Field f;
  f.n = cells, f.lo = domain_lo, f.particles_lo = particles_lo, f.particles_hi = particles_hi;
  for (int d = 0; d < 3; ++d) {
    f.h[d] = cells[d] > 0 ? (domain_hi[d] - domain_lo[d]) / cells[d] : 0.0;
    if (cells[d] <= 0) continue;
    // Cells whose centre lo + (i + 1/2) h lies inside [particles_lo, particles_hi] (a small tolerance keeps a
    // centre exactly on the wall, as when the floor sits half a cell above a centre, on the inside).
    const double a = (particles_lo[d] - domain_lo[d]) / f.h[d] - 0.5, b = (particles_hi[d] - domain_lo[d]) / f.h[d] - 0.5;
    f.cell_lo[d] = std::clamp((int)std::ceil(a - 1e-9), 0, cells[d]);
    f.cell_hi[d] = std::clamp((int)std::floor(b + 1e-9) + 1, f.cell_lo[d], cells[d]);
  }
  return f;
}

namespace {

// A component's integer record: everything needed to merge parts found on different ranks exactly.
enum { kCells, kSi, kSj, kSk, kSeps, kImin, kImax, kJmin, kJmax, kKmin, kKmax, kFirst, kRec };
constexpr double kEpsScale = 1099511627776.0; // 2^40: porosity in fixed point, sums exact up to 2^22 cells

int64_t find_root(std::vector<int64_t> &p, int64_t a) {
  while (p[a] != a) a = p[a] = p[p[a]];
  return a;
}
// The smaller index becomes the root, so a set's root is its smallest member (the first in scan order).
void unite(std::vector<int64_t> &p, int64_t a, int64_t b) {
  a = find_root(p, a), b = find_root(p, b);
  if (a == b) return;
  if (a < b) p[b] = a;
  else p[a] = b;
}

void merge_rec(int64_t *into, const int64_t *r) {
  for (int q : {kCells, kSi, kSj, kSk, kSeps}) into[q] += r[q];
  for (int q : {kImin, kJmin, kKmin, kFirst}) into[q] = std::min(into[q], r[q]);
  for (int q : {kImax, kJmax, kKmax}) into[q] = std::max(into[q], r[q]);
}

} // namespace

PetscErrorCode detect(MPI_Comm comm, const Field &f, int z0, int z1, const double *eps, const Options &opt,
                      const std::string &what, Frame *out) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  const int nx = f.n[0], ny = f.n[1], nz = f.n[2];
  const int64_t plane = (int64_t)nx * ny, nloc = (int64_t)(z1 - z0) * plane;
  const auto &cl = f.cell_lo, &ch = f.cell_hi;
  const double thr = opt.threshold;
  Frame &fr = *out;
  fr.bubbles.clear();
  fr.active_cells = fr.freeboard_cells = fr.small_cells = 0;

  // A porosity that is not a number would silently drop or join cells.
  int64_t bad = INT64_MAX;
  for (int64_t c = 0; c < nloc; ++c)
    if (!std::isfinite(eps[c])) {
      bad = (int64_t)z0 * plane + c;
      break;
    }
  // Mean porosity of this slab's layers (inside the particles' box), for the bed surface.
  std::vector<double> layer(nz, 0.0);
  const double per_layer = (double)(ch[0] - cl[0]) * (ch[1] - cl[1]);
  if (bad == INT64_MAX)
    for (int k = std::max(z0, cl[2]); k < std::min(z1, ch[2]); ++k) {
      double s = 0;
      for (int j = cl[1]; j < ch[1]; ++j)
        for (int i = cl[0]; i < ch[0]; ++i) s += eps[(k - z0) * plane + (int64_t)j * nx + i];
      layer[k] = per_layer > 0 ? s / per_layer : 1.0;
    }

  // Local components of this slab: union-find over its active cells, 6-connected.
  std::vector<int64_t> parent(nloc, -1);
  for (int k = z0; k < z1 && bad == INT64_MAX; ++k) {
    if (k < cl[2] || k >= ch[2]) continue;
    for (int j = cl[1]; j < ch[1]; ++j)
      for (int i = cl[0]; i < ch[0]; ++i) {
        const int64_t c = (k - z0) * plane + (int64_t)j * nx + i;
        if (!(eps[c] > thr)) continue;
        parent[c] = c;
        if (i > cl[0] && parent[c - 1] >= 0) unite(parent, c, c - 1);
        if (j > cl[1] && parent[c - nx] >= 0) unite(parent, c, c - nx);
        if (k > z0 && parent[c - plane] >= 0) unite(parent, c, c - plane);
      }
  }
  std::vector<int64_t> comp(nloc, -1), rec;
  int64_t ncomp = 0;
  for (int64_t c = 0; c < nloc; ++c) {
    if (parent[c] < 0) continue;
    const int64_t r = find_root(parent, c);
    const int i = (int)(c % nx), j = (int)(c / nx % ny), k = z0 + (int)(c / plane);
    const int64_t q = std::llround(std::clamp(eps[c], 0.0, 2.0) * kEpsScale);
    if (r == c) { // the smallest cell of its component: open a record
      comp[c] = ncomp++;
      rec.insert(rec.end(), {0, 0, 0, 0, 0, i, i, j, j, k, k, (int64_t)z0 * plane + c});
    }
    comp[c] = comp[r];
    int64_t *a = rec.data() + comp[c] * kRec;
    a[kCells] += 1, a[kSi] += i, a[kSj] += j, a[kSk] += k, a[kSeps] += q;
    a[kImin] = std::min<int64_t>(a[kImin], i), a[kImax] = std::max<int64_t>(a[kImax], i);
    a[kJmin] = std::min<int64_t>(a[kJmin], j), a[kJmax] = std::max<int64_t>(a[kJmax], j);
    a[kKmax] = std::max<int64_t>(a[kKmax], k); // kKmin is the first cell's layer already
  }

  // One exchange of everything small: per rank its slab, component count, first bad cell, the local labels of
  // its bottom and top planes (so that every rank can join the components that touch across slab boundaries;
  // the planes are small next to the slabs) and its layers' mean porosities (bit copies of the doubles).
  enum { mZ0, mZ1, mN, mBad, mHead };
  const int64_t pw = mHead + 2 * plane + nz;
  std::vector<int64_t> meta(pw, -1), meta_all((size_t)pw * size);
  meta[mZ0] = z0, meta[mZ1] = z1, meta[mN] = ncomp, meta[mBad] = bad;
  if (z1 > z0)
    for (int64_t q = 0; q < plane; ++q) {
      const int64_t b = q, t = (int64_t)(z1 - z0 - 1) * plane + q;
      meta[mHead + q] = parent[b] >= 0 ? comp[b] : -1;
      meta[mHead + plane + q] = parent[t] >= 0 ? comp[t] : -1;
    }
  std::memcpy(meta.data() + mHead + 2 * plane, layer.data(), sizeof(double) * nz);
  PetscCallMPI(MPI_Allgather(meta.data(), (int)pw, MPI_INT64_T, meta_all.data(), (int)pw, MPI_INT64_T, comm));
  auto M = [&](int r) { return meta_all.data() + (size_t)pw * r; };
  int64_t bad_all = INT64_MAX;
  for (int r = 0; r < size; ++r) bad_all = std::min(bad_all, M(r)[mBad]);
  PetscCheck(bad_all == INT64_MAX, comm, PETSC_ERR_FILE_UNEXPECTED,
             "%s: the porosity of cell (i, j, k) = (%lld, %lld, %lld) is not finite", what.c_str(),
             (long long)(bad_all % nx), (long long)(bad_all / nx % ny), (long long)(bad_all / plane));

  // The bed surface: the highest layer whose mean porosity is below the threshold (each layer's mean comes from
  // the one rank holding it, summed there in C order: the same on any rank count).
  std::vector<double> layer_all(nz, 0.0);
  for (int r = 0; r < size; ++r) {
    const int64_t *m = M(r);
    for (int64_t k = m[mZ0]; k < m[mZ1]; ++k) std::memcpy(&layer_all[k], m + mHead + 2 * plane + k, sizeof(double));
  }
  int surface = -1;
  for (int k = ch[2] - 1; k >= cl[2]; --k)
    if (layer_all[k] < thr) {
      surface = k;
      break;
    }
  fr.surface_layer = surface;
  const double cell_volume = f.h[0] * f.h[1] * f.h[2];
  fr.bed_surface = surface >= 0 ? f.lo[2] + (surface + 1) * f.h[2] : NAN;
  fr.bed_volume = surface >= 0 ? (surface + 1 - cl[2]) * per_layer * cell_volume : 0.0;

  // Global labels: rank r's components are offset_r + 0 .. n_r - 1; every rank's records.
  std::vector<int> counts(size), displs(size + 1, 0);
  std::vector<int64_t> offset(size + 1, 0);
  for (int r = 0; r < size; ++r) {
    counts[r] = (int)(M(r)[mN] * kRec), displs[r + 1] = displs[r] + counts[r];
    offset[r + 1] = offset[r] + M(r)[mN];
  }
  std::vector<int64_t> rec_all(displs[size]);
  PetscCallMPI(MPI_Allgatherv(rec.data(), (int)rec.size(), MPI_INT64_T, rec_all.data(), counts.data(), displs.data(),
                              MPI_INT64_T, comm));
  const int64_t G = offset[size];
  std::vector<int64_t> gp(G);
  std::iota(gp.begin(), gp.end(), 0);
  int prev = -1;
  for (int r = 0; r < size; ++r) {
    const int64_t *pr = M(r);
    if (pr[mZ1] <= pr[mZ0]) continue; // empty slab
    if (prev >= 0) {
      const int64_t *pp = M(prev);
      PetscCheck(pp[mZ1] == pr[mZ0], comm, PETSC_ERR_ARG_WRONG,
                 "bubble detection: rank %d holds planes %lld .. %lld but the previous slab ends at %lld; the ranks "
                 "must hold consecutive z-slabs in rank order",
                 r, (long long)pr[mZ0], (long long)pr[mZ1], (long long)pp[mZ1]);
      for (int64_t q = 0; q < plane; ++q) {
        const int64_t a = pp[mHead + plane + q], b = pr[mHead + q];
        if (a >= 0 && b >= 0) unite(gp, offset[prev] + a, offset[r] + b);
      }
    }
    prev = r;
  }
  // Merge the parts into their roots (a root is the part with the smallest label, so it comes first).
  std::vector<int64_t> acc(rec_all.size());
  std::vector<int64_t> roots;
  for (int64_t g = 0; g < G; ++g) {
    const int64_t r = find_root(gp, g);
    if (r == g) {
      std::copy_n(rec_all.data() + g * kRec, kRec, acc.data() + g * kRec);
      roots.push_back(g);
    } else {
      merge_rec(acc.data() + r * kRec, rec_all.data() + g * kRec);
    }
  }
  for (int64_t g : roots) {
    const int64_t *a = acc.data() + g * kRec;
    fr.active_cells += a[kCells];
    if (a[kKmax] > surface) {
      fr.freeboard_cells += a[kCells];
      continue;
    }
    if (a[kCells] < opt.min_cells) {
      fr.small_cells += a[kCells];
      continue;
    }
    Bubble b;
    b.cells = a[kCells];
    b.volume = (double)b.cells * cell_volume;
    b.d_eq = std::cbrt(6.0 * b.volume / M_PI);
    const int64_t s[3] = {a[kSi], a[kSj], a[kSk]};
    const int64_t mn[3] = {a[kImin], a[kJmin], a[kKmin]}, mx[3] = {a[kImax], a[kJmax], a[kKmax]};
    for (int d = 0; d < 3; ++d) {
      b.centroid[d] = f.lo[d] + ((double)s[d] / (double)b.cells + 0.5) * f.h[d];
      b.extent[d] = (double)(mx[d] - mn[d] + 1) * f.h[d];
    }
    b.solids = 1.0 - (double)a[kSeps] / (kEpsScale * (double)b.cells);
    b.first_cell = a[kFirst];
    b.spans_width = mn[0] == cl[0] && mx[0] == ch[0] - 1 && mn[1] == cl[1] && mx[1] == ch[1] - 1;
    fr.bubbles.push_back(b);
  }
  std::sort(fr.bubbles.begin(), fr.bubbles.end(),
            [](const Bubble &x, const Bubble &y) { return x.first_cell < y.first_cell; });
  PetscFunctionReturn(PETSC_SUCCESS);
}

void track_frames(const Frame &prev, Frame *cur, const Options &opt, int *next_track) {
  struct Pair {
    double dist;
    int a, b;
  };
  std::vector<Pair> pairs;
  for (int a = 0; a < (int)prev.bubbles.size(); ++a) {
    const Bubble &p = prev.bubbles[a];
    const double radius = opt.search_radius > 0 ? opt.search_radius : p.d_eq;
    for (int b = 0; b < (int)cur->bubbles.size(); ++b) {
      const Bubble &q = cur->bubbles[b];
      if (q.centroid[2] < p.centroid[2]) continue; // bubbles rise: the successor is not lower
      double d2 = 0;
      for (int d = 0; d < 3; ++d) d2 += (q.centroid[d] - p.centroid[d]) * (q.centroid[d] - p.centroid[d]);
      const double dist = std::sqrt(d2);
      if (dist <= radius) pairs.push_back({dist, a, b});
    }
  }
  std::sort(pairs.begin(), pairs.end(),
            [](const Pair &x, const Pair &y) { return std::tie(x.dist, x.a, x.b) < std::tie(y.dist, y.a, y.b); });
  std::vector<char> used_a(prev.bubbles.size(), 0), used_b(cur->bubbles.size(), 0);
  const double dt = cur->time - prev.time;
  for (const Pair &p : pairs) {
    if (used_a[p.a] || used_b[p.b]) continue;
    used_a[p.a] = used_b[p.b] = 1;
    Bubble &q = cur->bubbles[p.b];
    const Bubble &o = prev.bubbles[p.a];
    q.prev = p.a, q.track = o.track;
    for (int d = 0; d < 3; ++d) q.velocity[d] = dt > 0 ? (q.centroid[d] - o.centroid[d]) / dt : NAN;
  }
  for (auto &q : cur->bubbles)
    if (q.prev < 0) q.track = (*next_track)++;
}

namespace {
// Quantile p of sorted values, linear between order statistics (as numpy's default).
double quantile(const std::vector<double> &v, double p) {
  if (v.empty()) return NAN;
  const double x = p * (double)(v.size() - 1);
  const size_t i = (size_t)std::floor(x);
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (x - (double)i) * (v[i + 1] - v[i]);
}
} // namespace

Summary summarise(const std::vector<Frame> &frames, double t0, double t1, double column_width) {
  Summary s;
  s.column_width = column_width;
  const double tol = 1e-9 * std::max(1.0, std::fabs(t1));
  std::vector<double> d, vz;
  double solids_sum = 0, solids_volume = 0, volume = 0, fraction_sum = 0, surface_sum = 0, largest_sum = 0;
  int64_t spanning = 0;
  int n_surface = 0;
  for (const Frame &f : frames) {
    if (f.time < t0 - tol || f.time > t1 + tol) continue;
    ++s.n_frames;
    double largest = 0, vol = 0;
    for (const Bubble &b : f.bubbles) {
      d.push_back(b.d_eq);
      largest = std::max(largest, b.d_eq);
      vol += b.volume;
      solids_sum += b.solids, solids_volume += b.solids * b.volume;
      spanning += b.spans_width;
      if (std::isfinite(b.velocity[2])) vz.push_back(b.velocity[2]);
    }
    volume += vol;
    largest_sum += largest;
    if (f.bed_volume > 0) fraction_sum += vol / f.bed_volume;
    if (std::isfinite(f.bed_surface)) surface_sum += f.bed_surface, ++n_surface;
  }
  s.n_bubbles = (int64_t)d.size();
  s.n_tracked = (int64_t)vz.size();
  if (s.n_frames == 0) return s;
  s.bubbles_per_snapshot = (double)s.n_bubbles / s.n_frames;
  s.bubble_fraction = fraction_sum / s.n_frames;
  if (n_surface) s.bed_surface_mean = surface_sum / n_surface;
  if (column_width > 0) s.d_largest_over_width_mean = largest_sum / s.n_frames / column_width;
  if (!d.empty()) {
    s.d_mean = std::accumulate(d.begin(), d.end(), 0.0) / (double)d.size();
    std::sort(d.begin(), d.end());
    s.d_median = quantile(d, 0.5), s.d_p10 = quantile(d, 0.1), s.d_p90 = quantile(d, 0.9), s.d_max = d.back();
    if (column_width > 0) s.d_max_over_width = s.d_max / column_width;
    s.spanning_fraction = (double)spanning / (double)d.size();
    s.solids_mean = solids_sum / (double)d.size();
    s.solids_volume_weighted = volume > 0 ? solids_volume / volume : NAN;
  }
  if (!vz.empty()) {
    s.rise_velocity_mean = std::accumulate(vz.begin(), vz.end(), 0.0) / (double)vz.size();
    std::sort(vz.begin(), vz.end());
    s.rise_velocity_median = quantile(vz, 0.5);
  }
  return s;
}

PetscErrorCode analyse_run(MPI_Comm comm, const std::string &dir, const Options &opt, double t0, double t1,
                           RunBubbles *out, const std::vector<SnapshotInfo> *snapshots) {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  PetscCallMPI(MPI_Comm_size(comm, &size));
  out->dir = dir, out->t0 = t0, out->t1 = t1;
  out->frames.clear(), out->note.clear();
  if (out->label.empty()) {
    std::string b = dir;
    while (b.size() > 1 && b.back() == '/') b.pop_back();
    out->label = b.substr(b.rfind('/') == std::string::npos ? 0 : b.rfind('/') + 1);
  }
  std::vector<SnapshotInfo> listed;
  if (!snapshots) PetscCall(mixing::list_run(comm, dir, &listed));
  const std::vector<SnapshotInfo> &snaps = snapshots ? *snapshots : listed;
  snaps.front().parameter("gas_pressure", &out->gas_pressure);
  std::vector<double> eps;
  double width = NAN;
  int next_track = 0;
  const double tol = 1e-9 * std::max(1.0, std::fabs(t1));
  for (size_t s = 0; s < snaps.size(); ++s) {
    // Only the analysed period: the start-up (a rising plug, the first bubbles) is not the bed's bubbling, and
    // every file read costs a collective open.
    if (!snaps[s].has_porosity || snaps[s].time < t0 - tol || snaps[s].time > t1 + tol) continue;
    // The listing validated every file (shapes included), so only the porosity and the particles' box are read,
    // without SnapshotReader's second validation (a file open and a few attributes instead of every one).
    const SnapshotInfo &info = snaps[s];
    h5::File file;
    PetscCall(file.open_read(comm, info.path));
    std::array<double, 3> plo, phi;
    PetscCall(particle_box(file, info, &plo, &phi, nullptr));
    const Field f = make_field(info.grid_cells, info.domain_lo, info.domain_hi, plo, phi);
    auto [z0, z1] = z_slab(f.n[2], rank, size);
    eps.resize((size_t)(z1 - z0) * f.n[1] * f.n[0]);
    const h5::Box3 global{(hsize_t)f.n[2], (hsize_t)f.n[1], (hsize_t)f.n[0]};
    PetscCall(h5::read_block(file, "/gas/porosity", global, 1, {(hsize_t)z0, 0, 0},
                             {(hsize_t)(z1 - z0), (hsize_t)f.n[1], (hsize_t)f.n[0]}, eps.data()));
    PetscCall(file.close());
    Frame fr;
    fr.time = info.time, fr.snapshot = (int)s;
    PetscCall(detect(comm, f, z0, z1, eps.data(), opt, "snapshot '" + info.path + "'", &fr));
    if (!out->frames.empty()) track_frames(out->frames.back(), &fr, opt, &next_track);
    else
      for (auto &b : fr.bubbles) b.track = next_track++;
    out->frames.push_back(std::move(fr));
    width = std::min(phi[0] - plo[0], phi[1] - plo[1]);
  }
  if (out->frames.empty()) out->note = "no snapshot with /gas/porosity in the analysed period: no bubbles";
  out->summary = summarise(out->frames, t0, t1, width);
  // said in words: the sizes of no bubble are undefined (they printed as "nan mm"), and the summary CSV leaves
  // them empty
  if (!out->frames.empty() && out->summary.n_bubbles == 0) {
    char b[256];
    std::snprintf(b, sizeof b,
                  "no bubbles found in %d porosity fields (%.6g .. %.6g s): no region of cells with eps > %.8g below "
                  "the bed surface",
                  out->summary.n_frames, t0, t1, opt.threshold);
    out->note = b;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_run_csv(MPI_Comm comm, const RunBubbles &r, const std::string &out_dir) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string err;
  if (rank == 0 && !r.frames.empty()) {
    std::string b = "snapshot,t,bubble,track,prev,cells,volume,d_eq,x,y,z,solids,extent_x,extent_y,extent_z,"
                    "spans_width,vx,vy,vz\n";
    std::string fcsv = "snapshot,t,n_bubbles,bubble_volume,d_largest,bed_surface,bed_volume,active_cells,"
                       "freeboard_cells,small_cells\n";
    for (const Frame &f : r.frames) {
      double vol = 0, largest = NAN;
      for (size_t k = 0; k < f.bubbles.size(); ++k) {
        const Bubble &q = f.bubbles[k];
        vol += q.volume;
        largest = std::isfinite(largest) ? std::max(largest, q.d_eq) : q.d_eq;
        b += std::to_string(f.snapshot) + "," + num(f.time) + "," + std::to_string(k) + "," + std::to_string(q.track) +
             "," + std::to_string(q.prev) + "," + std::to_string(q.cells) + "," + num(q.volume) + "," + num(q.d_eq);
        for (int d = 0; d < 3; ++d) b += "," + num(q.centroid[d]);
        b += "," + num(q.solids);
        for (int d = 0; d < 3; ++d) b += "," + num(q.extent[d]);
        b += std::string(",") + (q.spans_width ? "1" : "0");
        for (int d = 0; d < 3; ++d) b += "," + num(q.velocity[d]);
        b += "\n";
      }
      fcsv += std::to_string(f.snapshot) + "," + num(f.time) + "," + std::to_string(f.bubbles.size()) +
              "," + num(vol) + "," + num(largest) + "," + num(f.bed_surface) + "," + num(f.bed_volume) + "," +
              std::to_string(f.active_cells) + "," + std::to_string(f.freeboard_cells) + "," +
              std::to_string(f.small_cells) + "\n";
    }
    err = io::make_dirs(out_dir + "/" + r.label);
    if (err.empty()) err = write_text(out_dir + "/bubbles_" + r.label + ".csv", b);
    if (err.empty()) err = write_text(out_dir + "/" + r.label + "/bubble_frames.csv", fcsv);
  }
  PetscCall(h5::collective_check(comm, err.empty(), "fluidbed-mixing output: " + err, PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_summary_csv(MPI_Comm comm, const std::vector<RunBubbles> &runs, const Options &opt,
                                 const std::string &out_dir) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string err;
  if (rank == 0) {
    std::string s = "label,run,gas_pressure,threshold,t_start,t_end,n_snapshots,n_bubbles,bubbles_per_snapshot,"
                    "d_eq_mean,d_eq_median,d_eq_p10,d_eq_p90,d_eq_max,column_width,d_max_over_width,"
                    "d_largest_over_width_mean,spanning_fraction,n_tracked,rise_velocity_mean,rise_velocity_median,"
                    "solids_mean,solids_volume_weighted,bubble_fraction,bed_surface_mean,note\n";
    for (const auto &r : runs) {
      const Summary &q = r.summary;
      s += csv(r.label) + "," + csv(r.dir) + "," + csv(r.gas_pressure) + "," + num(opt.threshold) + "," + num(r.t0) +
           "," + num(r.t1) + "," + std::to_string(q.n_frames) + "," + std::to_string(q.n_bubbles) + "," +
           num(q.bubbles_per_snapshot) + "," + num(q.d_mean) + "," + num(q.d_median) + "," + num(q.d_p10) + "," +
           num(q.d_p90) + "," + num(q.d_max) + "," + num(q.column_width) + "," + num(q.d_max_over_width) + "," +
           num(q.d_largest_over_width_mean) + "," + num(q.spanning_fraction) + "," + std::to_string(q.n_tracked) +
           "," + num(q.rise_velocity_mean) + "," + num(q.rise_velocity_median) + "," + num(q.solids_mean) + "," +
           num(q.solids_volume_weighted) + "," + num(q.bubble_fraction) + "," + num(q.bed_surface_mean) + "," +
           csv(r.note) + "\n";
    }
    err = io::make_dirs(out_dir);
    if (err.empty()) err = write_text(out_dir + "/bubbles_summary.csv", s);
  }
  PetscCall(h5::collective_check(comm, err.empty(), "fluidbed-mixing output: " + err, PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::analysis::bubbles
