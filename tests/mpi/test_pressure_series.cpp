// fluidbed-test: ranks=1,2 timeout=300 labels=io;mpi
// The pressure time series (OUT/pressure_series.csv, include/fluidbed/io/pressure_log.hpp): one row per flow step
// at t = k dt, its bed pressure drop column the very numbers the run summary averages, probe heights on the cell
// layers above the particles' floor, and a run stopped and restarted leaves the same file as one run straight
// (also where the printed time of the checkpoint's row rounds above it); a restart with other probes is refused.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "run_case.hpp"

using namespace fb;
using fb::testing::run_case;

namespace {
// 1500 particles dropped into a fluidized 10 mm box: the pressure drop moves at every flow step.
const std::string kCoupled =
    fb::testing::kCollidingBed + "-gas_enabled -gas_inflow_velocity 0.3 -pressure_ksp_rtol 1e-12 ";

struct Series {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  std::string text;
};

Series read_series(const std::string &dir) {
  Series s;
  std::ifstream in(dir + "/pressure_series.csv");
  std::stringstream all;
  all << in.rdbuf();
  s.text = all.str();
  std::istringstream lines(s.text);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == 't') {
      s.header.push_back(line);
      continue;
    }
    std::vector<double> row;
    std::istringstream cells(line);
    std::string c;
    while (std::getline(cells, c, ',')) row.push_back(std::stod(c));
    s.rows.push_back(row);
  }
  return s;
}

// A time as the file's time column prints it (%.10g), read back.
double printed(double t) {
  char b[32];
  std::snprintf(b, sizeof b, "%.10g", t);
  return std::strtod(b, nullptr);
}

std::string exact(double x) {
  char b[32];
  std::snprintf(b, sizeof b, "%.17g", x);
  return b;
}
} // namespace

TEST(PressureSeries, OneRowPerFlowStepMatchingTheSummary) {
  const std::string dir = fb::testing::scratch_dir("pseries");
  run::RunSummary sum;
  // 40 flow steps of 1e-4 s; the summary averages dp_bed over t > 0.002 s (its default: the second half)
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.004 -output_pressure_probes 3 -output_dir " + dir, &sum), 0);
  if (fb::testing::comm_rank() != 0) return;
  Series s = read_series(dir);
  ASSERT_EQ(s.header.size(), 1u);
  // probes: the layers from the first above the particles' floor (one cell, 1.25 mm, above the bottom: cell 1,
  // centre 1.875 mm) to the top layer (cell 7, centre 9.375 mm), evenly: cells 1, 4, 7
  EXPECT_NE(s.header[0].find("p(z=0.001875 m)"), std::string::npos) << s.header[0];
  EXPECT_NE(s.header[0].find("p(z=0.005625 m)"), std::string::npos) << s.header[0];
  EXPECT_NE(s.header[0].find("p(z=0.009375 m)"), std::string::npos) << s.header[0];
  ASSERT_EQ(s.rows.size(), 40u);
  double mean = 0;
  int n = 0;
  for (size_t k = 0; k < s.rows.size(); ++k) {
    ASSERT_EQ(s.rows[k].size(), 5u);
    EXPECT_NEAR(s.rows[k][0], (k + 1) * 1e-4, 1e-12); // written with 10 significant digits
    if (s.rows[k][0] > 0.002 + 1e-12) mean += s.rows[k][1], ++n;
  }
  ASSERT_EQ(n, 20);
  mean /= n;
  // the file holds 8 significant digits of the values the summary averaged: they agree to 1e-7 relative
  EXPECT_NEAR(mean, sum.bed_pressure_drop, 1e-7 * std::fabs(sum.bed_pressure_drop) + 1e-9);
  // the gauge pressure falls with height through the bed: probe 1 (in it) above probe 3 (top layer, near p = 0)
  EXPECT_GT(s.rows.back()[2], s.rows.back()[4]);
}

TEST(PressureSeries, RestartLeavesTheSameFile) {
  const std::string straight = fb::testing::scratch_dir("pseries_straight"),
                    half = fb::testing::scratch_dir("pseries_half");
  // the stop at 0.002 s (20 flow steps) is on the preconditioner's rebuild schedule: the restart is bit for bit
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.004 -output_dir " + straight), 0);
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.002 -output_dir " + half), 0);
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.003 -output_dir " + half + " -restart " + half), 0);
  // a second restart from the same (older) checkpoint must drop the rows after it, not append them twice
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.004 -output_dir " + half + " -restart " + half + "/checkpoint_000000020.h5"), 0);
  if (fb::testing::comm_rank() != 0) return;
  const Series a = read_series(straight), b = read_series(half);
  EXPECT_EQ(a.rows.size(), 40u);
  EXPECT_EQ(a.text, b.text);
}

// A flow step of 11 significant digits: the checkpoint's time (10 steps, 1.0000000006e-3 s) is printed
// 0.001000000001, above it. The restart must keep that row (it is one flow step from the next) and write the
// rows after it, as the straight run did.
TEST(PressureSeries, RestartKeepsTheCheckpointRowPrintedAboveItsTime) {
  const double dt = 1.0000000006e-4;
  ASSERT_GT(printed(10 * dt), 10 * dt);
  const std::string opts = kCoupled + "-gas_flow_step " + exact(dt) + " -output_pressure_probes 2 ";
  const std::string straight = fb::testing::scratch_dir("pseries_round_straight"),
                    half = fb::testing::scratch_dir("pseries_round_half");
  ASSERT_EQ(run_case(opts + "-run_time " + exact(20 * dt) + " -output_dir " + straight), 0);
  run::RunSummary s;
  ASSERT_EQ(run_case(opts + "-run_time " + exact(10 * dt) + " -output_dir " + half, &s), 0);
  ASSERT_EQ(s.clock.macro, 10);
  // the checkpoint's own time, as the run computed it: its printed row is above it, by more than the relative
  // tolerance (1e-12) a restart once allowed, so this test fails if the row is dropped
  const double t = s.clock.t;
  ASSERT_GT(printed(t), t * (1 + 1e-12) + 1e-15) << exact(t);
  ASSERT_EQ(run_case(opts + "-run_time " + exact(20 * dt) + " -output_dir " + half + " -restart " + half), 0);
  if (fb::testing::comm_rank() != 0) return;
  const Series a = read_series(straight), b = read_series(half);
  ASSERT_EQ(a.rows.size(), 20u);
  EXPECT_EQ(a.rows[9][0], printed(t));
  EXPECT_EQ(b.rows.size(), 20u);
  EXPECT_EQ(a.text, b.text);
}

// The probes are the file's columns: a restart that would put others there (another output_pressure_probes, a
// particles' floor that moved them) stops before its first step, names both and the ways out, and leaves the
// file as it was.
TEST(PressureSeries, RestartWithOtherProbesIsRefusedAndLeavesTheFile) {
  const std::string dir = fb::testing::scratch_dir("pseries_probes");
  const std::string file = dir + "/pressure_series.csv";
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.001 -output_pressure_probes 3 -output_dir " + dir), 0);
  const std::string before = read_series(dir).text; // every rank reads it (one file system)
  ASSERT_FALSE(before.empty());
  auto restart_error = [&](const std::string &extra) {
    const PetscErrorCode ierr = fb::testing::expect_petsc_error([&] {
      return run_case(kCoupled + "-run_time 0.002 -output_dir " + dir + " -restart " + dir + " " + extra);
    });
    EXPECT_EQ(ierr, PETSC_ERR_USER_INPUT);
    return ierr ? fb::testing::last_error_message() : std::string("(no error)");
  };
  std::string msg = restart_error("-output_pressure_probes 2");
  EXPECT_NE(msg.find("restart: the pressure series " + file), std::string::npos) << msg;
  EXPECT_NE(msg.find("has 3 probes at z = 0.001875, 0.005625, 0.009375 m"), std::string::npos) << msg;
  EXPECT_NE(msg.find("(-output_pressure_probes 2) would append rows of 2 probes at z = 0.001875, 0.009375 m"),
            std::string::npos)
      << msg;
  EXPECT_NE(msg.find("restart with the file's -output_pressure_probes 3, or into another -output_dir, or with "
                     "-output_pressure_series false"),
            std::string::npos)
      << msg;
  EXPECT_EQ(read_series(dir).text, before);
  // the floor on the box's bottom: the first probe moves to cell 0 (0.625 mm), which no probe count undoes
  msg = restart_error("-output_pressure_probes 3 -dem_floor_height 0 -restart_accept dem_floor_height");
  EXPECT_NE(msg.find("would append rows of 3 probes at z = 0.000625, 0.005625, 0.009375 m"), std::string::npos)
      << msg;
  EXPECT_NE(msg.find("no -output_pressure_probes gives the file's heights"), std::string::npos) << msg;
  EXPECT_NE(msg.find("restart into another -output_dir, or with -output_pressure_series false"), std::string::npos)
      << msg;
  EXPECT_EQ(read_series(dir).text, before);
}
