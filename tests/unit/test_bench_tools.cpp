// fluidbed-test: ranks=1 timeout=60 labels=bench;io
// tools/bench-coupled's table comes from the two runs' OUT/summary.json (tools/bench/bench_coupled_report.py),
// not from their logs. Here the summaries are written by the run's own writer (run_summary_json) from known
// numbers, the script reads them, and every number of its table and of the core-hours line must be the one the
// summary holds, printed in the formats: a key the writer renames or the script misreads fails here.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "fluidbed/core/collective.hpp"
#include "fluidbed/run/run_summary.hpp"
#include "run_case.hpp"

// RunSummary and its writer: fb today, fb::run once the modules have their namespaces (issue 12 item 8); the
// empty declaration lets this file compile with either
namespace fb::run {}
using namespace fb;
using namespace fb::run;

namespace {

run::RunSummary summary(long steps, double rate, int ranks, long pair_contacts, bool coupled) {
  run::RunSummary s;
  s.case_name = "bench_coupled";
  s.ranks = ranks;
  s.coupled = coupled;
  s.finished = true;
  s.steps = steps;
  s.clock.t = 0.27;
  s.t_start = 0.25, s.t_end = 0.27, s.dem_dt = 2e-6;
  s.particle_steps_per_s = rate;
  s.wall_seconds = 28600.0 * steps / rate;
  s.dem.n_global = 28600;
  s.dem.pair_contacts = pair_contacts;
  return s;
}

std::string write(const std::string &dir, const std::string &name, const run::RunSummary &s,
                  const std::vector<run::StageTime> &stages) {
  const std::string path = dir + "/" + name;
  std::ofstream(path) << run::run_summary_json(s, stages, 100.0, true).dump(2);
  return path;
}

} // namespace

TEST(BenchCoupled, TheTableIsTheSummariesNumbers) {
  const std::string dir = fb::testing::scratch_dir("bench_coupled_report");
  // the coupled run: 10,000 DEM steps on 2 ranks, its stages (avg over ranks, as -log_view prints them)
  const run::RunSummary c = summary(10000, 2.5e6, 2, 61776, true), d = summary(10000, 3.1e6, 2, 63206, false);
  const std::vector<run::StageTime> cs = {{"Main Stage", 0.5, 0.6}, {"DEM", 80.0, 81.0}, {"Gas", 12.5, 13.0},
                                     {"Coupling", 7.5, 8.0},   {"Output", 0.25, 0.3}};
  const std::vector<run::StageTime> ds = {{"Main Stage", 0.4, 0.5}, {"DEM", 76.0, 77.0}, {"Output", 0.2, 0.25}};
  const std::string cj = write(dir, "coupled.json", c, cs), dj = write(dir, "dem.json", d, ds);
  std::string out;
  const std::string script = std::string(FLUIDBED_SOURCE_DIR) + "/tools/bench/bench_coupled_report.py";
  ASSERT_EQ(fb::testing::run_shell("python3 " + script + " " + cj + " " + dj + " 2 286000 20 1.9e-06", &out), 0)
      << out;

  const double c_cpp = 2.0 * 61776 / 28600, d_cpp = 2.0 * 63206 / 28600;
  const double work = 80.0 + 12.5 + 7.5, per_coupled = work / 10000, per_dem = 76.0 / 10000;
  const double psteps = 286000 * 20 / 1.9e-6, core = 2.5e6 / 2;
  const std::string expected =
      "\n" +
      format_message("%-9s %8s %14s %12s %10s %10s %10s %10s\n", "run", "DEM steps", "part-steps/s", "per core",
                     "DEM s", "Gas s", "Coupling s", "contacts") +
      format_message("%-9s %8d %14.3g %12.3g %10.3f %10.3f %10.3f %10.2f\n", "coupled", 10000, 2.5e6, core, 80.0, 12.5,
                     7.5, c_cpp) +
      format_message("%-9s %8d %14.3g %12.3g %10.3f %10s %10s %10.2f\n", "DEM only", 10000, 3.1e6, 3.1e6 / 2, 76.0, "-",
                     "-", d_cpp) +
      format_message("time split of the coupled run: DEM %.1f %%, gas %.1f %%, coupling %.1f %%\n", 80.0, 12.5, 7.5) +
      format_message(
          "coupled DEM step / DEM-only step: %.3f (target <= 1.3); within the coupled run (all / DEM stage): "
          "%.3f\n",
          per_coupled / per_dem, per_coupled / (80.0 / 10000)) +
      format_message(
          "seed case (%d particles, %g s at DEM dt %.4g s: %.3g particle-steps) at %.3g particle-steps/s per "
          "core: %.1f core-hours\n",
          286000, 20.0, 1.9e-6, psteps, core, psteps / core / 3600);
  EXPECT_EQ(out, expected);
}

// --medians (tools/bench-coupled --repeats N): the median and the range over the repeats of the per-core
// throughput, of the ratio within the coupled run, of the coupled over the DEM-only step and of the core-hours.
TEST(BenchCoupled, MediansOverRepeats) {
  const std::string dir = fb::testing::scratch_dir("bench_coupled_report");
  const double rates[3] = {2.5e6, 2.2e6, 2.6e6}, dem_s[3] = {80.0, 82.0, 79.0}, gas_s[3] = {12.5, 12.0, 13.0};
  std::string args;
  for (int r = 0; r < 3; ++r) {
    const run::RunSummary c = summary(10000, rates[r], 2, 61776, true), d = summary(10000, 3.1e6, 2, 63206, false);
    const std::vector<run::StageTime> cs = {{"DEM", dem_s[r], dem_s[r]}, {"Gas", gas_s[r], gas_s[r]},
                                            {"Coupling", 7.5, 7.5}};
    const std::vector<run::StageTime> ds = {{"DEM", 76.0, 76.0}};
    args += " " + write(dir, "c" + std::to_string(r) + ".json", c, cs) + " " +
            write(dir, "d" + std::to_string(r) + ".json", d, ds);
  }
  std::string out;
  const std::string script = std::string(FLUIDBED_SOURCE_DIR) + "/tools/bench/bench_coupled_report.py";
  ASSERT_EQ(fb::testing::run_shell("python3 " + script + " --medians 2 286000 20 1.9e-06" + args, &out), 0) << out;
  // per core 1.25e6, 1.1e6, 1.3e6; within: (80+12.5+7.5)/80 = 1.25, (82+12+7.5)/82 = 1.2378, (79+13+7.5)/79 = 1.2595;
  // over DEM-only (76 s): 1.3158, 1.3355, 1.3092; core-hours 286000*20/1.9e-6/core/3600
  const double psteps = 286000 * 20 / 1.9e-6;
  const std::string expected =
      "\nover 3 repeats on 2 ranks, median (min-max):\n" +
      format_message("  per core: %.3g particle-steps/s (%.3g-%.3g)\n", 1.25e6, 1.1e6, 1.3e6) +
      format_message("  within the coupled run (all / DEM stage): %.3f (%.3f-%.3f)\n", 100.0 / 80, 101.5 / 82,
                     99.5 / 79) +
      format_message("  coupled DEM step / DEM-only step: %.3f (%.3f-%.3f)\n", 100.0 / 76, 99.5 / 76, 101.5 / 76) +
      format_message("  seed case: %.1f core-hours (%.1f-%.1f)\n", psteps / 1.25e6 / 3600, psteps / 1.3e6 / 3600,
                     psteps / 1.1e6 / 3600);
  EXPECT_EQ(out, expected);
  // an odd count of files is refused with the usage
  EXPECT_NE(fb::testing::run_shell("python3 " + script + " --medians 2 286000 20 1.9e-06 " + dir + "/c0.json", &out), 0);
  EXPECT_NE(out.find("--medians RANKS"), std::string::npos) << out;
}

TEST(BenchCoupled, ASummaryOfAnotherFormatIsRefused) {
  const std::string dir = fb::testing::scratch_dir("bench_coupled_report");
  std::ofstream(dir + "/other.json") << "{\"format\": \"fluidbed-run-summary-9\"}\n";
  std::string out;
  const std::string script = std::string(FLUIDBED_SOURCE_DIR) + "/tools/bench/bench_coupled_report.py";
  EXPECT_NE(fb::testing::run_shell("python3 " + script + " " + dir + "/other.json " + dir + "/other.json 2 1 1 1", &out),
            0);
  EXPECT_NE(out.find("not a fluidbed-run-summary-1 file"), std::string::npos) << out;
}
