// fluidbed-test: ranks=1,2,3 timeout=120 labels=mixing;mpi
// The slice extraction behind the paper's pictures (docs/bubbles.md): which particles lie in the slice two gas
// cells deep through the middle of the bed, at which snapshot each picture is taken, and the colours of Fig. 3
// (white: the lower half in (z, id) order at the window start, as the mixing analysis colours them), against a
// serial evaluation of the same rules, with particles dealt to the ranks at random, heights with many ties, and
// positions that change between snapshots.
#include "fluidbed/analysis/slice_pictures.hpp"

#include "test_mixing_support.hpp"

#include <fstream>

using namespace fb::io;
using namespace fb::analysis;
using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::mixing::Held;
using fb::testing::mixing::TempDir;

namespace {

constexpr int64_t N = 301; // odd: the middle particle is black
constexpr int kSnaps = 6;
constexpr double kT0 = 0.5, kDt = 0.1;
// 8 x 8 x 24 cells of 1.25 x 1 x 1.25 mm: the slice is y in [4 - 1, 4 + 1) mm.
const std::array<int, 3> kCells{8, 8, 24};

// Positions of particle id at snapshot n: y on a 0.5 mm ladder offset by 0.01 mm (no particle on a slice edge),
// x spread, z on seven levels (ties broken by id).
double px(int64_t id, int) { return 0.0006 + 0.0088 * (double)(id % 11) / 10.0; }
double py(int64_t id, int n) { return 0.00051 + 0.0005 * (double)((id + n) % 16); }
double pz(int64_t id, int n) { return 0.002 + 0.001 * (double)((id + 3 * n) % 7); }
bool in_slice(int64_t id, int n) { return py(id, n) >= 0.003 && py(id, n) < 0.005; }

PetscErrorCode write_series(const std::string &dir, bool with_diameter) {
  PetscFunctionBeginUser;
  fb::Box box, pbox;
  box.lo = {0, 0, 0}, box.hi = {0.01, 0.008, 0.03};
  pbox = box;
  pbox.lo[2] = 0.00125;
  fb::Grid grid;
  PetscCall(grid.create(PETSC_COMM_WORLD, box, kCells));
  Vec por;
  PetscCall(DMCreateGlobalVector(grid.dm(), &por));
  PetscCall(VecSet(por, 0.5));
  fb::io::SnapshotSeries series;
  PetscCall(series.open(PETSC_COMM_WORLD, dir));
  fb::io::ParamList params{{"gas_pressure", "200000"}};
  if (with_diameter) params.push_back({"dem_diameter", "0.0005"});
  Held h;
  for (int n = 0; n < kSnaps; ++n) {
    h.deal(N, 11 + n); // dealt anew: every rank holds other particles in every snapshot
    for (size_t i = 0; i < h.id.size(); ++i)
      h.x[0][i] = px(h.id[i], n), h.x[1][i] = py(h.id[i], n), h.x[2][i] = pz(h.id[i], n);
    fb::io::GasView gas{&grid, por, nullptr, nullptr};
    fb::io::ParticleView view = h.view(N);
    view.box = &pbox;
    PetscCall(series.write(kT0 + n * kDt, 10 * n, view, &gas, params));
  }
  PetscCall(VecDestroy(&por));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// The serial colouring: the first floor(N/2) particles in (z, id) order at snapshot n are white.
std::vector<int> white_at(int n) {
  std::vector<std::pair<double, int64_t>> k;
  for (int64_t id = 0; id < N; ++id) k.push_back({pz(id, n), id});
  std::sort(k.begin(), k.end());
  std::vector<int> w(N, 0);
  for (int64_t q = 0; q < N / 2; ++q) w[k[q].second] = 1;
  return w;
}

} // namespace

TEST(SlicePictures, ParticlesInTheSliceAndTheirColours) {
  TempDir tmp;
  const std::string run = tmp.path + "/p2bar";
  ASSERT_EQ(write_series(run, true), 0);
  pictures::Options opt;
  opt.times = {0.61, 5.0};              // -> the snapshots at 0.6 s and (the last) 1.0 s
  opt.window_times = {0.0, 0.1, 0.26}; // from the window start 0.7 s: 0.7, 0.8 and (nearest to 0.96) 1.0 s
  pictures::RunPictures r;
  r.label = "p2bar";
  ASSERT_EQ(pictures::analyse_run(PETSC_COMM_WORLD, run, opt, kT0, 1.0, 0.7, 0.3, &r), 0);
  EXPECT_EQ(r.note, "");
  EXPECT_EQ(r.gas_pressure, "200000");
  EXPECT_DOUBLE_EQ(r.diameter, 0.0005);
  EXPECT_NEAR(r.y_lo, 0.003, 1e-15); // middle of the particles' box in y (4 mm) -+ one cell (1 mm)
  EXPECT_NEAR(r.y_hi, 0.005, 1e-15);
  EXPECT_NEAR(r.particles_lo[2], 0.00125, 0);
  EXPECT_NEAR(r.window_start, 0.7, 1e-12);
  bool ok = true;
  std::string why;
  if (comm_rank() == 0) {
    const int expect_snap[5] = {1, 5, 2, 3, 5};
    const char *expect_fig[5] = {"fig1", "fig1", "fig3", "fig3", "fig3"};
    ok = r.pictures.size() == 5;
    why = "pictures " + std::to_string(r.pictures.size());
    const std::vector<int> white = white_at(2); // coloured at the window start (snapshot 2, t = 0.7 s)
    EXPECT_EQ(std::count(white.begin(), white.end(), 1), N / 2);
    for (size_t p = 0; ok && p < r.pictures.size(); ++p) {
      const auto &pc = r.pictures[p];
      const int n = expect_snap[p];
      ok = pc.snapshot == n && pc.figure == expect_fig[p] && std::fabs(pc.t - (kT0 + n * kDt)) < 1e-12;
      if (!ok) why = "picture " + std::to_string(p) + " at snapshot " + std::to_string(pc.snapshot);
      std::vector<int64_t> ids;
      for (int64_t id = 0; id < N; ++id)
        if (in_slice(id, n)) ids.push_back(id);
      ok = ok && pc.id == ids && !ids.empty();
      if (!ok && why.empty()) why = "ids of picture " + std::to_string(p);
      for (size_t i = 0; ok && i < ids.size(); ++i) {
        const int64_t id = ids[i];
        ok = pc.x[i] == px(id, n) && pc.y[i] == py(id, n) && pc.z[i] == pz(id, n);
        const int expect_colour = pc.figure == "fig1" ? -1 : (white[id] ? 0 : 1);
        ok = ok && pc.colour[i] == expect_colour;
        if (!ok) why = "particle " + std::to_string(id) + " of picture " + std::to_string(p);
      }
    }
    // 4 of the 16 y levels are in the slice: about a quarter of the particles per picture
    if (ok) {
      EXPECT_NEAR((double)r.pictures[0].id.size() / N, 0.25, 0.01);
    }
  }
  EXPECT_TRUE(all_ranks(ok)) << why;

  ASSERT_EQ(pictures::write_run_csv(PETSC_COMM_WORLD, r, tmp.path + "/out"), 0);
  bool csv_ok = true;
  if (comm_rank() == 0) {
    std::ifstream in(tmp.path + "/out/p2bar/slice_particles.csv");
    std::string line;
    std::getline(in, line);
    csv_ok = line == "figure,t_requested,t,id,x,y,z,colour";
    size_t rows = 0, whites = 0, blacks = 0, total = 0;
    while (std::getline(in, line)) {
      ++rows;
      whites += line.size() > 6 && line.substr(line.size() - 6) == ",white";
      blacks += line.size() > 6 && line.substr(line.size() - 6) == ",black";
    }
    for (const auto &pc : r.pictures) total += pc.id.size();
    csv_ok = csv_ok && rows == total && whites + blacks == total - r.pictures[0].id.size() - r.pictures[1].id.size();
    std::ifstream info(tmp.path + "/out/p2bar/slice_info.csv");
    std::string all((std::istreambuf_iterator<char>(info)), std::istreambuf_iterator<char>());
    csv_ok = csv_ok && all.find("\ndiameter,0.0005\n") != std::string::npos &&
             all.find("\nz_lo,0.00125\n") != std::string::npos && all.find("\nwindow_start,0.7\n") != std::string::npos;
  }
  EXPECT_TRUE(all_ranks(csv_ok));
}

TEST(SlicePictures, WithoutADiameterThereAreNoPictures) {
  TempDir tmp;
  const std::string run = tmp.path + "/nodiam";
  ASSERT_EQ(write_series(run, false), 0);
  pictures::RunPictures r;
  ASSERT_EQ(pictures::analyse_run(PETSC_COMM_WORLD, run, pictures::Options(), kT0, 1.0, 0.7, 0.3, &r), 0);
  EXPECT_TRUE(r.pictures.empty());
  EXPECT_NE(r.note.find("-mixing_picture_diameter"), std::string::npos);
  pictures::Options opt;
  opt.diameter = 0.0004; // given: pictures, the default Fig. 1 time is the middle of the period (0.71 -> 0.7 s)
  ASSERT_EQ(pictures::analyse_run(PETSC_COMM_WORLD, run, opt, kT0, 0.92, -1, 0, &r), 0);
  EXPECT_DOUBLE_EQ(r.diameter, 0.0004);
  EXPECT_EQ(r.window, -1);
  bool ok = true;
  if (comm_rank() == 0) ok = r.pictures.size() == 1 && r.pictures[0].snapshot == 2;
  EXPECT_TRUE(all_ranks(ok));
}
