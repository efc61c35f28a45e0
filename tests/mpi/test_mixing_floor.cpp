// fluidbed-test: ranks=1,2,3 timeout=300 labels=io;mixing
// The origin of the positions (docs/mixing.md "Origin"): a bed resting on a floor h0 above the box bottom (the
// plenum of a coupled run), with side walls moved in as well, whose mixing number measured from the particles'
// own walls is M(t) = 1 - e^{-2t} cos(6t) exactly in x, y and z. The true t95 = -ln(0.05)/2 = 1.4979 s. The
// snapshots are written by the project's snapshot writer with the walls recorded (ParticleView::box); the
// positions are built in the test from the walls (test_mixing_support.hpp, CurveSeries), not by the tool's code.
//   - With the walls recorded the tool measures from them: t95 within 1 % (in fact 1e-6: exact data).
//   - Without them (a file from before particles_lo/hi) it measures from the box and says so; then it reads
//     M' = alpha + (1 - alpha) M, alpha = h0 / (h0 + L/2), i.e. A' = 1 - alpha and t95' = ln(20 (1 - alpha))/2:
//     3.3 % short in z and x, 8.4 % in y here -- the error the 1 % bound above would catch.
//   - The porosity PDF leaves the plenum (porosity 1) out and says how many cells it used.
#include "test_mixing_support.hpp"

#include <hdf5.h>

using namespace fb::analysis::mixing;
using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;
using fb::testing::mixing::CurveSeries;
using fb::testing::mixing::TempDir;

namespace {
const double kTrueT95 = -std::log(0.05) / 2.0; // 1.4979 s
double curve(int, int, double t) { return 1.0 - std::exp(-2.0 * t) * std::cos(6.0 * t); }

CurveSeries series(bool record) {
  CurveSeries s;
  s.K = 1; // one 2-s window of 51 snapshots per series: enough for the fit, cheap on a loaded machine
  s.M = curve;
  s.walls.lo[0] += 0.001; // x: walls 1 mm inside the box on the low side
  s.walls.lo[1] += 0.0005; // y: 0.5 mm
  s.record_walls = record;
  return s;
}
} // namespace

TEST(MixingFloor, T95FromTheParticlesFloorAndWalls) {
  TempDir tmp;
  const CurveSeries s = series(true);
  const std::string run = tmp.path + "/floor";
  ASSERT_EQ(s.write(run), 0);
  RunResult r;
  ASSERT_EQ(analyse_run(PETSC_COMM_WORLD, run, s.options(tmp.path + "/out"), &r), 0);
  EXPECT_TRUE(r.walls.recorded);
  EXPECT_NE(r.walls.note.find("particles_lo/hi"), std::string::npos) << r.walls.note;
  for (int d = 0; d < 3; ++d) EXPECT_EQ(r.walls.lo[d], s.walls.lo[d]);
  ASSERT_EQ((int)r.fits.size(), 3 * s.K);
  for (const auto &f : r.fits) {
    SCOPED_TRACE("window " + std::to_string(f.window) + " direction " + std::to_string(f.direction));
    double worst = 0;
    for (size_t j = 0; j < f.M.size(); ++j) worst = std::max(worst, std::fabs(f.M[j] - curve(0, 0, f.t[j])));
    EXPECT_LT(worst, 1e-9); // fixed-point sums: 2^-44 of the span per particle
    EXPECT_LT(std::fabs(f.fit.t95 / kTrueT95 - 1.0), 0.01) << f.fit.t95;
    EXPECT_EQ(f.fit.status, FitStatus::Measured) << f.fit.note;
  }
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(r.t95[d].n, s.K);
    EXPECT_LT(std::fabs(r.t95[d].mean / kTrueT95 - 1.0), 0.01) << r.t95[d].mean;
  }
  // PDF: the plenum plane (porosity 1) is left out; the rest alternates 0.41 / 0.65 plane by plane.
  ASSERT_TRUE(r.has_pdf);
  EXPECT_EQ(r.pdf_plenum_planes, 1);
  EXPECT_EQ(r.pdf_cells, (int64_t)s.cells[0] * s.cells[1] * (s.cells[2] - 1));
  EXPECT_EQ(r.pdf_samples, r.pdf_cells * s.K * s.samples());
  EXPECT_NE(r.pdf_note.find("1 plenum plane(s)"), std::string::npos) << r.pdf_note;
  ASSERT_EQ(r.pdf.size(), 50u);
  // 19 bed planes 1..19: the 9 even ones at 0.41 (bin 20), the 10 odd ones at 0.65 (bin 32); nothing at 1 (bin 49)
  EXPECT_NEAR(r.pdf[20] * 0.02, 9.0 / 19.0, 1e-12);
  EXPECT_NEAR(r.pdf[32] * 0.02, 10.0 / 19.0, 1e-12);
  EXPECT_EQ(r.pdf[49], 0.0);
}

TEST(MixingFloor, OlderSnapshotsFallBackToTheBoxAndSaySo) {
  TempDir tmp;
  const CurveSeries s = series(false);
  const std::string run = tmp.path + "/old";
  ASSERT_EQ(s.write(run), 0);
  RunResult r;
  ASSERT_EQ(analyse_run(PETSC_COMM_WORLD, run, s.options(tmp.path + "/out"), &r), 0);
  EXPECT_FALSE(r.walls.recorded);
  EXPECT_NE(r.walls.note.find("domain_lo/hi"), std::string::npos) << r.walls.note;
  for (const auto &f : r.fits) {
    const int d = f.direction;
    const double a = s.alpha(d), want = std::log(20.0 * (1.0 - a)) / 2.0;
    SCOPED_TRACE("direction " + std::to_string(d) + " alpha " + std::to_string(a));
    EXPECT_LT(std::fabs(f.fit.A / (1.0 - a) - 1.0), 1e-6) << f.fit.A;
    EXPECT_LT(std::fabs(f.fit.t95 / want - 1.0), 1e-6) << f.fit.t95;
    EXPECT_GT(1.0 - f.fit.t95 / kTrueT95, 0.03); // the bias the 1 % bound of the test above rules out
  }
  // Without the floor the plenum cannot be told apart: every plane is used, porosity 1 included (1/20).
  ASSERT_TRUE(r.has_pdf);
  EXPECT_EQ(r.pdf_plenum_planes, 0);
  EXPECT_NEAR(r.pdf[49] * 0.02, 1.0 / 20.0, 1e-12);
}

// A snapshot with only one of the pair (a damaged or hand-made file) is refused by the reader, naming both.
TEST(MixingFloor, HalfAPairOfWallsIsAnError) {
  TempDir tmp;
  CurveSeries s = series(true);
  s.K = 1, s.T = 0.2, s.dt = 0.04; // 6 snapshots
  const std::string run = tmp.path + "/half";
  ASSERT_EQ(s.write(run), 0);
  const std::string file = run + "/" + fb::io::SnapshotSeries::file_name(2);
  MPI_Barrier(PETSC_COMM_WORLD);
  if (comm_rank() == 0) {
    hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    EXPECT_GE(H5Adelete(f, "particles_hi"), 0);
    H5Fclose(f);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  RunResult r;
  PetscErrorCode ierr =
      expect_petsc_error([&] { return analyse_run(PETSC_COMM_WORLD, run, s.options(tmp.path + "/out"), &r); });
  EXPECT_TRUE(all_ranks(ierr != 0));
  EXPECT_NE(last_error_message().find("has attribute particles_lo but not particles_hi"), std::string::npos)
      << last_error_message();
  EXPECT_NE(last_error_message().find("snap_000002.h5"), std::string::npos) << last_error_message();
}
