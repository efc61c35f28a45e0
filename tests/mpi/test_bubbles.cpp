// fluidbed-test: ranks=1,2,3 timeout=120 labels=mixing;mpi
// Bubble detection (docs/bubbles.md) on synthetic porosity fields written as snapshots: three spheres of known
// radius rising at known speeds through an emulsion, a static U-shaped void whose two arms are joined only in a
// lower slab (so that the merge across ranks must be transitive), the gas plenum below the particles' floor and a
// freeboard above the bed, into which the smallest sphere rises in the last snapshot. The slab boundaries of 2 and
// 3 ranks (z = 24; z = 16, 32) cut every object. Checked: counts exactly, each bubble's cells, centroid, solids
// fraction and extent against an independent evaluation of the same lattice, its diameter and rise velocity
// against the true sphere within 10 %, the tracking, the plenum and freeboard exclusions, and that one rank alone
// gives bitwise the same frames as all ranks.
#include "fluidbed/analysis/bubbles.hpp"
#include "fluidbed/analysis/bed_analysis.hpp"

#include "test_mixing_support.hpp"

#include <cstring>
#include <fstream>
#include <sstream>

using namespace fb::io;
using namespace fb::analysis;
using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::mixing::Held;
using fb::testing::mixing::mix64;
using fb::testing::mixing::TempDir;

namespace {

constexpr int NX = 28, NY = 12, NZ = 48;
constexpr double H = 1e-3;     // cell size [m]
constexpr int kBedTop = 36;    // layers 1 .. 35 hold the emulsion, 36 .. 47 are freeboard, 0 is the plenum
constexpr int kSnaps = 6;
constexpr double kDt = 0.01, kT0 = 1.0; // snapshot spacing and first time [s]

// Spheres in cell units (cell (i, j, k) is centred at (i + 1/2, j + 1/2, k + 1/2)); U in cells per snapshot.
struct Sphere {
  double cx, cy, cz0, R, U;
  double cz(int n) const { return cz0 + U * n; }
  bool inside(int i, int j, int k, int n) const {
    const double dx = i + 0.5 - cx, dy = j + 0.5 - cy, dz = k + 0.5 - cz(n);
    return dx * dx + dy * dy + dz * dz <= R * R;
  }
  double speed() const { return U * H / kDt; } // [m/s]
};
// Centres off the lattice's symmetry points, so that the discretisation is generic.
const Sphere kSpheres[3] = {{4.1, 5.7, 6.3, 3.0, 3.7}, {17.3, 6.15, 8.4, 4.2, 2.5}, {25.1, 5.35, 20.2, 2.6, 3.1}};
// Two pillars (x 9..10; y 1..2 and 8..9; z 10..30) joined by a bar at z 10..11: one region.
bool in_u_shape(int i, int j, int k) {
  if (i < 9 || i > 10 || k < 10 || k > 30) return false;
  if (j >= 1 && j <= 2) return true;
  if (j >= 8 && j <= 9) return true;
  return k <= 11 && j >= 1 && j <= 9;
}
double hash01(int i, int j, int k, int n) {
  return (double)(mix64(((uint64_t)n * 131 + k) * 1000003ULL + (uint64_t)j * 1009 + i) % 1000000) / 1e6;
}
// Object the cell belongs to: 0..2 spheres, 3 the U, -1 none.
int object_of(int i, int j, int k, int n) {
  for (int s = 0; s < 3; ++s)
    if (kSpheres[s].inside(i, j, k, n)) return s;
  return in_u_shape(i, j, k) ? 3 : -1;
}
double porosity(int i, int j, int k, int n) {
  if (k == 0 || k >= kBedTop) return 1.0;                                  // plenum, freeboard
  if (object_of(i, j, k, n) >= 0) return 0.85 + 0.15 * hash01(i, j, k, n); // voids: eps in [0.85, 1)
  return 0.40 + 0.2 * hash01(i, j, k, n);                                 // emulsion: [0.40, 0.60)
}

// The expected bubble of an object, evaluated directly from the lattice (independent of the tool's code).
struct Expected {
  bool present = false;
  int64_t cells = 0, first = INT64_MAX;
  double centroid[3] = {0, 0, 0}, solids = 0;
  int lo[3] = {1 << 30, 1 << 30, 1 << 30}, hi[3] = {-1, -1, -1};
};
Expected expected(int obj, int n) {
  Expected e;
  double s[3] = {0, 0, 0}, sol = 0;
  bool reaches_freeboard = false;
  for (int k = 0; k < NZ; ++k)
    for (int j = 0; j < NY; ++j)
      for (int i = 0; i < NX; ++i) {
        if (object_of(i, j, k, n) != obj) continue;
        if (k >= kBedTop) {
          reaches_freeboard = true;
          continue;
        }
        ++e.cells;
        e.first = std::min<int64_t>(e.first, ((int64_t)k * NY + j) * NX + i);
        const int c[3] = {i, j, k};
        for (int d = 0; d < 3; ++d) s[d] += c[d] + 0.5, e.lo[d] = std::min(e.lo[d], c[d]), e.hi[d] = std::max(e.hi[d], c[d]);
        sol += 1.0 - porosity(i, j, k, n);
      }
  e.present = e.cells > 0 && !reaches_freeboard;
  for (int d = 0; d < 3; ++d) e.centroid[d] = s[d] / e.cells * H;
  e.solids = sol / e.cells;
  return e;
}

PetscErrorCode write_series(const std::string &dir, bool with_particle_box) {
  PetscFunctionBeginUser;
  fb::Box box;
  box.lo = {0, 0, 0}, box.hi = {NX * H, NY * H, NZ * H};
  fb::Box pbox = box;
  pbox.lo[2] = H; // the particles' floor one cell above the bottom: layer 0 is the plenum
  fb::Grid grid;
  PetscCall(grid.create(PETSC_COMM_WORLD, box, {NX, NY, NZ}));
  Vec por;
  PetscCall(DMCreateGlobalVector(grid.dm(), &por));
  fb::io::SnapshotSeries series;
  PetscCall(series.open(PETSC_COMM_WORLD, dir));
  const int64_t N = 16;
  Held h;
  h.deal(N, 7);
  const fb::io::ParamList params{{"gas_pressure", "300000"}, {"dem_diameter", "0.0005"}};
  for (int n = 0; n < kSnaps; ++n) {
    for (size_t p = 0; p < h.id.size(); ++p) // particles: somewhere in the bed, moving (not looked at here)
      for (int d = 0; d < 3; ++d)
        h.x[d][p] = pbox.lo[d] + (0.1 + 0.8 * hash01((int)h.id[p], d, 0, n)) * (d == 2 ? 30 * H : pbox.hi[d]);
    PetscScalar ***a;
    PetscCall(DMDAVecGetArray(grid.dm(), por, &a));
    for (int k = grid.lo[2]; k < grid.hi[2]; ++k)
      for (int j = grid.lo[1]; j < grid.hi[1]; ++j)
        for (int i = grid.lo[0]; i < grid.hi[0]; ++i) a[k][j][i] = porosity(i, j, k, n);
    PetscCall(DMDAVecRestoreArray(grid.dm(), por, &a));
    fb::io::GasView gas{&grid, por, nullptr, nullptr};
    fb::io::ParticleView view = h.view(N);
    view.box = with_particle_box ? &pbox : nullptr; // the particles_lo/hi attributes
    PetscCall(series.write(kT0 + n * kDt, 100 * n, view, &gas, params));
  }
  PetscCall(VecDestroy(&por));
  PetscFunctionReturn(PETSC_SUCCESS);
}

struct Fixture {
  TempDir tmp;
  std::string run, run_no_box;
  Fixture() {
    run = tmp.path + "/p3bar";
    run_no_box = tmp.path + "/nobox";
    if (write_series(run, true) != 0) run.clear();
    if (write_series(run_no_box, false) != 0) run_no_box.clear();
  }
};
Fixture *g_fixture = nullptr;
Fixture &fixture() {
  if (!g_fixture) g_fixture = new Fixture;
  return *g_fixture;
}
struct Cleanup : ::testing::Environment {
  void TearDown() override {
    delete g_fixture;
    g_fixture = nullptr;
  }
};
[[maybe_unused]] ::testing::Environment *const g_cleanup = ::testing::AddGlobalTestEnvironment(new Cleanup);

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

} // namespace

TEST(Bubbles, FieldGeometryExcludesThePlenum) {
  // Floor one cell above the bottom: layer 0's centre (0.5 h) is below it, layer 1's (1.5 h) above.
  auto f = bubbles::make_field({NX, NY, NZ}, {0, 0, 0}, {NX * H, NY * H, NZ * H}, {0, 0, H}, {NX * H, NY * H, NZ * H});
  EXPECT_EQ(f.cell_lo[2], 1);
  EXPECT_EQ(f.cell_hi[2], NZ);
  EXPECT_EQ(f.cell_lo[0], 0);
  EXPECT_EQ(f.cell_hi[0], NX);
  EXPECT_DOUBLE_EQ(f.h[1], H);
}

TEST(Bubbles, SpheresRisingAcrossRanks) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  bubbles::Options opt; // threshold 0.8, every region counted, search radius = previous diameter
  bubbles::RunBubbles r;
  ASSERT_EQ(bubbles::analyse_run(PETSC_COMM_WORLD, fx.run, opt, kT0, kT0 + (kSnaps - 1) * kDt, &r), 0);
  EXPECT_EQ(r.label, "p3bar");
  EXPECT_EQ(r.gas_pressure, "300000");
  ASSERT_EQ((int)r.frames.size(), kSnaps);
  // Expected discretisation error: a sphere of radius R cells holds N = 4 pi R^3 / 3 + dN cells (the cell centres
  // inside it: the lattice-point remainder dN, of the order of the cells its surface cuts with either sign), so
  // d_eq = (6 N / pi)^(1/3) h is off 2R by dN / (3N), and the centroid is off the centre by a fraction of a cell.
  // For these radii (2.6, 3.0, 4.2 cells) and off-symmetry centres the lattice evaluation below gives
  // |dN/N| <= 2.6 % (d within 0.9 %) and centroid offsets <= 0.031 cell, so the velocity from displacements of
  // 2.5-3.7 cells is within 2 * 0.031 / 2.5 = 2.5 %: the 10 % asked for tests the tool, not the lattice (a symmetric
  // centre is the bad case: R = 2.6 at a cell centre holds 88 cells, +6 % in d).
  int track_of[4] = {-1, -1, -1, -1}, index_of[4] = {-1, -1, -1, -1};
  for (int n = 0; n < kSnaps; ++n) {
    SCOPED_TRACE("snapshot " + std::to_string(n));
    const bubbles::Frame &f = r.frames[n];
    EXPECT_NEAR(f.time, kT0 + n * kDt, 1e-12);
    EXPECT_EQ(f.surface_layer, kBedTop - 1);
    EXPECT_NEAR(f.bed_surface, kBedTop * H, 1e-15);
    // The plenum (336 cells at eps = 1) is not a bubble; the freeboard is not either.
    int n_expected = 0;
    int64_t freeboard = (int64_t)NX * NY * (NZ - kBedTop);
    for (int obj = 0; obj < 4; ++obj) {
      const Expected e = expected(obj, n);
      if (!e.present) {
        for (int k = 0; k < kBedTop; ++k) // the cells of an erupting sphere below the surface join the freeboard
          for (int j = 0; j < NY; ++j)
            for (int i = 0; i < NX; ++i) freeboard += object_of(i, j, k, n) == obj;
        if (obj < 3) {
          track_of[obj] = -1, index_of[obj] = -1;
        }
        continue;
      }
      ++n_expected;
      const bubbles::Bubble *b = nullptr;
      int idx = -1;
      for (size_t q = 0; q < f.bubbles.size(); ++q)
        if (f.bubbles[q].first_cell == e.first) b = &f.bubbles[q], idx = (int)q;
      ASSERT_NE(b, nullptr) << "object " << obj;
      EXPECT_EQ(b->cells, e.cells) << "object " << obj;
      for (int d = 0; d < 3; ++d) {
        EXPECT_NEAR(b->centroid[d], e.centroid[d], 1e-15) << "object " << obj << " d " << d;
        EXPECT_NEAR(b->extent[d], (e.hi[d] - e.lo[d] + 1) * H, 1e-15);
      }
      EXPECT_NEAR(b->solids, e.solids, 1e-10) << "object " << obj; // fixed point 2^-40 per cell
      EXPECT_NEAR(b->volume, e.cells * H * H * H, 1e-20);
      EXPECT_FALSE(b->spans_width);
      if (obj < 3) {
        const Sphere &s = kSpheres[obj];
        // the lattice itself within the stated discretisation error, then the tool against the true sphere
        EXPECT_LT(std::fabs(std::cbrt(6.0 * e.cells / M_PI) / (2 * s.R) - 1), 0.01);
        EXPECT_LT(std::fabs(b->d_eq / (2 * s.R * H) - 1), 0.10) << "object " << obj << " d " << b->d_eq;
      }
      // Tracking: the same object continues its track; its velocity is the centroid displacement over dt.
      if (n == 0) {
        EXPECT_EQ(b->prev, -1);
        EXPECT_TRUE(std::isnan(b->velocity[2]));
      } else {
        EXPECT_EQ(b->prev, index_of[obj]) << "object " << obj;
        EXPECT_EQ(b->track, track_of[obj]) << "object " << obj;
        const Expected e0 = expected(obj, n - 1);
        EXPECT_NEAR(b->velocity[2], (e.centroid[2] - e0.centroid[2]) / kDt, 1e-10);
        const double v_true = obj < 3 ? kSpheres[obj].speed() : 0.0;
        if (obj < 3) EXPECT_LT(std::fabs(b->velocity[2] / v_true - 1), 0.10) << "object " << obj;
        else EXPECT_EQ(b->velocity[2], 0.0); // the static void
        EXPECT_NEAR(b->velocity[0], (e.centroid[0] - e0.centroid[0]) / kDt, 1e-10); // the lattice set changes
        EXPECT_NEAR(b->velocity[1], (e.centroid[1] - e0.centroid[1]) / kDt, 1e-10);
      }
      track_of[obj] = b->track, index_of[obj] = idx;
    }
    EXPECT_EQ((int)f.bubbles.size(), n_expected); // counts exact: 4, then 3 once the small sphere erupts
    EXPECT_EQ(n_expected, n < kSnaps - 1 ? 4 : 3);
    EXPECT_EQ(f.freeboard_cells, freeboard);
  }
  // Per-run numbers over the period.
  const auto &s = r.summary;
  EXPECT_EQ(s.n_frames, kSnaps);
  EXPECT_EQ(s.n_bubbles, 4 * kSnaps - 1);
  EXPECT_NEAR(s.bubbles_per_snapshot, (4.0 * kSnaps - 1) / kSnaps, 1e-12);
  EXPECT_EQ(s.n_tracked, 4 * (kSnaps - 1) - 1);
  EXPECT_NEAR(s.column_width, NY * H, 1e-15);
  EXPECT_GT(s.d_max, 2 * 4.2 * H * 0.9);
  EXPECT_NEAR(s.spanning_fraction, 0.0, 0.0);
}

TEST(Bubbles, OneRankGivesBitwiseTheSameFrames) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  bubbles::Options opt;
  const double t1 = kT0 + (kSnaps - 1) * kDt;
  bubbles::RunBubbles all;
  ASSERT_EQ(bubbles::analyse_run(PETSC_COMM_WORLD, fx.run, opt, kT0, t1, &all), 0);
  MPI_Comm self;
  MPI_Comm_split(PETSC_COMM_WORLD, comm_rank() == 0 ? 0 : MPI_UNDEFINED, 0, &self);
  bool same = true;
  if (comm_rank() == 0) {
    bubbles::RunBubbles one;
    same = bubbles::analyse_run(self, fx.run, opt, kT0, t1, &one) == 0 && one.frames.size() == all.frames.size();
    for (size_t n = 0; same && n < one.frames.size(); ++n) {
      const auto &a = one.frames[n], &b = all.frames[n];
      same = a.bubbles.size() == b.bubbles.size() && a.freeboard_cells == b.freeboard_cells &&
             a.surface_layer == b.surface_layer;
      for (size_t q = 0; same && q < a.bubbles.size(); ++q) {
        const auto &x = a.bubbles[q], &y = b.bubbles[q];
        same = x.cells == y.cells && x.first_cell == y.first_cell && x.track == y.track && x.prev == y.prev &&
               same_bits(x.solids, y.solids) && same_bits(x.d_eq, y.d_eq);
        for (int d = 0; d < 3; ++d)
          same = same && same_bits(x.centroid[d], y.centroid[d]) && same_bits(x.extent[d], y.extent[d]) &&
                 (std::isnan(x.velocity[d]) ? std::isnan(y.velocity[d]) : same_bits(x.velocity[d], y.velocity[d]));
      }
    }
    MPI_Comm_free(&self);
  }
  EXPECT_TRUE(all_ranks(same));
}

TEST(Bubbles, WithoutTheParticleBoxThePlenumCounts) {
  // Snapshots written before particles_lo/hi existed: the field falls back to the box, and the plenum layer
  // (eps = 1 everywhere, 28 x 12 cells) is then a bubble that fills the cross-section. This is why the tool
  // reads the particles' floor.
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run_no_box.empty());
  bubbles::Options opt;
  bubbles::RunBubbles r;
  ASSERT_EQ(bubbles::analyse_run(PETSC_COMM_WORLD, fx.run_no_box, opt, kT0, kT0 + 1, &r), 0);
  ASSERT_EQ((int)r.frames.size(), kSnaps);
  const auto &b = r.frames[0].bubbles;
  ASSERT_EQ((int)b.size(), 5);
  EXPECT_EQ(b[0].cells, NX * NY);
  EXPECT_TRUE(b[0].spans_width);
  EXPECT_NEAR(b[0].centroid[2], 0.5 * H, 1e-15);
}

TEST(Bubbles, ThresholdAndMinimumSize) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  bubbles::Options opt;
  opt.min_cells = 100; // leaves the two larger spheres (116, 310 cells) and the U (>= 170 cells)
  bubbles::RunBubbles r;
  ASSERT_EQ(bubbles::analyse_run(PETSC_COMM_WORLD, fx.run, opt, kT0, kT0 + 1, &r), 0);
  EXPECT_EQ((int)r.frames[0].bubbles.size(), 3);
  EXPECT_EQ(r.frames[0].small_cells, expected(2, 0).cells);
  opt.min_cells = 1;
  opt.threshold = 0.95; // voids have eps in [0.85, 1): they break up into many small regions
  ASSERT_EQ(bubbles::analyse_run(PETSC_COMM_WORLD, fx.run, opt, kT0, kT0 + 1, &r), 0);
  EXPECT_GT((int)r.frames[0].bubbles.size(), 4);
}

TEST(Bubbles, CsvFiles) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  bubbles::Options opt;
  bubbles::RunBubbles r;
  ASSERT_EQ(bubbles::analyse_run(PETSC_COMM_WORLD, fx.run, opt, kT0, kT0 + 1, &r), 0);
  const std::string out = fx.tmp.path + "/out";
  ASSERT_EQ(bubbles::write_run_csv(PETSC_COMM_WORLD, r, out), 0);
  ASSERT_EQ(bubbles::write_summary_csv(PETSC_COMM_WORLD, {r}, opt, out), 0);
  bool ok = true;
  if (comm_rank() == 0) {
    std::ifstream in(out + "/bubbles_p3bar.csv");
    std::string line;
    int rows = -1;
    while (std::getline(in, line)) ++rows;
    ok = rows == 4 * kSnaps - 1;
    std::ifstream sm(out + "/bubbles_summary.csv");
    std::getline(sm, line);
    ok = ok && line.rfind("label,run,gas_pressure,threshold", 0) == 0;
    std::getline(sm, line);
    ok = ok && line.rfind("p3bar,", 0) == 0 && line.find(",300000,0.8,") != std::string::npos;
    std::ifstream fr(out + "/p3bar/bubble_frames.csv");
    rows = -1;
    while (std::getline(fr, line)) ++rows;
    ok = ok && rows == kSnaps;
  }
  EXPECT_TRUE(all_ranks(ok));
}

// A run without bubbles printed "d_eq median nan mm": it says so, and its CSV files spell no number "nan" (an
// undefined value is an empty field, docs/bubbles.md). Bubbles without a rise velocity printed "nan m/s".
TEST(Bubbles, NoBubblesIsSaidAndWritesNoNan) {
  Fixture &fx = fixture();
  ASSERT_FALSE(fx.run.empty());
  mixing::Options opt;
  opt.out_dir = fx.tmp.path + "/out_none";
  opt.bubbles.threshold = 0.9999999; // above every void (eps < 0.99999985); eps = 1 only in plenum and freeboard
  opt.spectrum.enabled = opt.pictures.enabled = false, opt.plot = false, opt.verbose = true;
  mixing::RunResult run;
  run.dir = fx.run, run.label = "p3bar", run.t_first = kT0, run.t_last = kT0 + (kSnaps - 1) * kDt;
  mixing::ExtraResult extra;
  std::string said;
  {
    fb::testing::Capture c;
    ASSERT_EQ(mixing::analyse_extras(PETSC_COMM_WORLD, opt, run, &extra), 0);
    said = fb::testing::Capture::text();
  }
  ASSERT_EQ((int)extra.bubbles.frames.size(), kSnaps);
  EXPECT_EQ(extra.bubbles.summary.n_bubbles, 0);
  if (comm_rank() == 0) {
    EXPECT_NE(said.find("bubbles: no bubbles found in 6 porosity fields"), std::string::npos) << said;
    EXPECT_EQ(said.find("nan"), std::string::npos) << said; // the directory's name is not printed with the line
  }
  ASSERT_EQ(bubbles::write_summary_csv(PETSC_COMM_WORLD, {extra.bubbles}, opt.bubbles, opt.out_dir), 0);
  bool ok = true;
  if (comm_rank() == 0)
    for (const std::string f : {"/bubbles_summary.csv", "/bubbles_p3bar.csv", "/p3bar/bubble_frames.csv"}) {
      std::ifstream in(opt.out_dir + f);
      std::stringstream ss;
      ss << in.rdbuf();
      std::string text = ss.str();
      // the temporary directory's random name could spell "nan" itself
      for (size_t at; (at = text.find(fx.tmp.path)) != std::string::npos;) text.erase(at, fx.tmp.path.size());
      for (char &ch : text) ch = (char)std::tolower((unsigned char)ch);
      EXPECT_FALSE(text.empty()) << f;
      EXPECT_EQ(text.find("nan"), std::string::npos) << f << ":\n" << text;
      EXPECT_EQ(text.find("inf"), std::string::npos) << f << ":\n" << text;
      if (f == "/bubbles_summary.csv") {
        EXPECT_NE(text.find(",no bubbles found"), std::string::npos) << text;
      }
      ok = ok && text.find("nan") == std::string::npos;
    }
  EXPECT_TRUE(all_ranks(ok));
  // bubbles in one snapshot only: none has a rise velocity, which the line says in words too
  run.t_last = kT0;
  opt.bubbles.threshold = 0.8;
  {
    fb::testing::Capture c;
    ASSERT_EQ(mixing::analyse_extras(PETSC_COMM_WORLD, opt, run, &extra), 0);
    said = fb::testing::Capture::text();
  }
  EXPECT_EQ(extra.bubbles.summary.n_tracked, 0);
  EXPECT_GT(extra.bubbles.summary.n_bubbles, 0);
  if (comm_rank() == 0) {
    EXPECT_NE(said.find("rise velocity: none tracked"), std::string::npos) << said;
    EXPECT_EQ(said.find("nan"), std::string::npos) << said;
  }
}

TEST(Bubbles, NonFinitePorosityIsAnError) {
  // detect() on a 4 x 3 x 6 field held in z-slabs, one NaN at cell (2, 1, 4): every rank stops, naming the cell.
  const int nx = 4, ny = 3, nz = 6;
  auto f = bubbles::make_field({nx, ny, nz}, {0, 0, 0}, {1, 1, 1}, {0, 0, 0}, {1, 1, 1});
  auto [z0, z1] = z_slab(nz, comm_rank(), fb::testing::comm_size());
  std::vector<double> eps((size_t)(z1 - z0) * nx * ny, 0.5);
  if (4 >= z0 && 4 < z1) eps[(size_t)(4 - z0) * nx * ny + 1 * nx + 2] = NAN;
  bubbles::Frame fr;
  const PetscErrorCode ierr = fb::testing::expect_petsc_error(
      [&] { return bubbles::detect(PETSC_COMM_WORLD, f, z0, z1, eps.data(), bubbles::Options(), "field X", &fr); });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(fb::testing::last_error_message().find("field X: the porosity of cell (i, j, k) = (2, 1, 4) is not finite"),
            std::string::npos)
      << fb::testing::last_error_message();
}
