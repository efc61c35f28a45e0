// fluidbed-test: ranks=1 timeout=240 labels=bench
// The benchmark's own executable (tools/bench-dem runs it; docs/benchmark.md) still works end to end on a small
// bed (1000 particles in a 5 x 5 mm column, settled in 20,000 steps at 3 g then 1 g: ~4 contacts per particle):
// the settle mode writes a LAMMPS data file with every particle, and the timed mode reads it back, runs both
// phases and reports the same final state on 1 and 2 ranks (its state hash covers every particle's position,
// velocity and angular velocity bit for bit: the DEM is rank-count invariant, so any difference is a defect).
// Its -bench_json file holds the RESULT lines' numbers, and tools/bench-dem's table (bench_table.py, which reads
// that file) shows them. Not a timing test: the throughput it prints is not asserted.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "run_case.hpp"

namespace fs = std::filesystem;

namespace {
std::string bin(const char *name) {
  return (fs::canonical("/proc/self/exe").parent_path().parent_path() / "bin" / name).string();
}

int sh(const std::string &cmd, std::string *out) { return fb::testing::run_shell(cmd, out); }

std::string field(const std::string &text, const std::string &phase, const std::string &key) {
  std::smatch m;
  const std::regex re("RESULT code=fluidbed [^\\n]*phase=" + phase + "[^\\n]* " + key + "=([^ \\n]+)");
  return std::regex_search(text, m, re) ? m[1].str() : std::string();
}
const std::string kBox = " -domain_lx 0.005 -domain_ly 0.005 -grid_nx 4 -grid_ny 4";
} // namespace

TEST(BenchDem, SettlesAndTimesTheSameStateOnOneAndTwoRanks) {
  const std::string dir = fb::testing::scratch_dir("bench_dem");
  const std::string data = dir + "/bed_1000.data", exe = bin("fluidbed-bench-dem");
  std::string out;
  ASSERT_EQ(sh("mpiexec -n 2 " + exe + " -bench_write_settled " + data +
                   kBox + " -bed_count 1000 -bench_settle_steps1 15000 -bench_settle_steps2 5000",
               &out),
            0)
      << out;
  std::ifstream f(data);
  ASSERT_TRUE(f.good()) << data << "\n" << out;
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("1000 atoms"), std::string::npos) << text.substr(0, 400);

  const std::string timed = kBox + " -bench_data " + data + " -bench_warmup 20 -bench_steps 100 -bench_kick_interval 50";
  std::string one, two;
  ASSERT_EQ(sh("mpiexec -n 1 " + exe + timed + " -bench_json " + dir + "/np1.json", &one), 0) << one;
  ASSERT_EQ(sh("mpiexec -n 2 " + exe + timed + " -bench_json " + dir + "/np2.json", &two), 0) << two;
  for (const char *phase : {"static", "agitated"}) {
    EXPECT_EQ(field(one, phase, "n"), "1000") << one;
    EXPECT_EQ(field(two, phase, "n"), "1000") << two;
    const std::string h1 = field(one, phase, "state"), h2 = field(two, phase, "state");
    EXPECT_FALSE(h1.empty()) << one;
    EXPECT_EQ(h1, h2) << phase << ": the 1- and 2-rank runs end in different states";
    EXPECT_GT(std::stod(field(one, phase, "contacts")), 2.0) << "a settled bed has contacts: " << one;
  }

  // -bench_json holds the RESULT lines' numbers (tools/bench-dem reads the file, not the lines): printed in the
  // lines' formats, they are the lines' values
  for (const auto &[np, log] : {std::pair<int, std::string>{1, one}, {2, two}}) {
    std::string got;
    ASSERT_EQ(sh("python3 -c 'import json, sys\n"
                 "d = json.load(open(sys.argv[1]))\n"
                 "assert d[\"format\"] == \"fluidbed-bench-dem-1\"\n"
                 "for ph, p in d[\"phases\"].items():\n"
                 "    print(\"ranks=%d %s n=%d steps=%d ms_min=%.5f ms_median=%.5f psps=%.6g psps_core=%.6g contacts=%.4f "
                 "rebuilds=%d cpu_share=%.3f state=%s\" % (d[\"ranks\"], ph, d[\"particles\"], p[\"steps\"], "
                 "p[\"ms_min\"], p[\"ms_median\"], p[\"particle_steps_per_s\"], p[\"per_core\"], "
                 "p[\"contacts_per_particle\"], p[\"rebuilds\"], p[\"cpu_share\"], p[\"state\"]))' " +
                     dir + "/np" + std::to_string(np) + ".json",
                 &got),
              0)
        << got;
    for (const char *phase : {"static", "agitated"}) {
      std::string want = "ranks=" + std::to_string(np) + " " + phase; // (RESULT has ranks= before phase=)
      for (const char *key : {"n", "steps", "ms_min", "ms_median", "psps", "psps_core", "contacts",
                              "rebuilds", "cpu_share", "state"})
        want += std::string(" ") + key + "=" + field(log, phase, key);
      EXPECT_NE(got.find(want + "\n"), std::string::npos) << "JSON:\n" << got << "RESULT lines:\n" << log;
    }
  }

  // tools/bench-dem's table (tools/bench/bench_table.py) from a manifest of these two runs: its fluidbed rows are
  // the runs' numbers (to the table's 3 decimals)
  {
    std::ofstream m(dir + "/runs.tsv");
    m << "code\tranks\trepeat\tattempt\tlog\tcpu_share\tother_load\tbusy_before\n";
    for (int np : {1, 2})
      m << "fluidbed\t" << np << "\t1\tbest\t" << dir << "/np" << np << ".log\t1.00\t0.00\t-\n";
  }
  std::string table;
  ASSERT_EQ(sh("python3 " + std::string(FLUIDBED_SOURCE_DIR) + "/tools/bench/bench_table.py " + dir + "/runs.tsv",
               &table),
            0)
      << table;
  for (const auto &[np, log] : {std::pair<int, std::string>{1, one}, {2, two}})
    for (const char *phase : {"static", "agitated"}) {
      std::smatch r;
      const std::regex row("fluidbed +" + std::to_string(np) + " +" + phase +
                           " +([0-9.]+) +([0-9.]+) +([0-9.]+) +([0-9.]+) +([0-9]+) ");
      ASSERT_TRUE(std::regex_search(table, r, row)) << np << " " << phase << ":\n" << table;
      EXPECT_NEAR(std::stod(r[1]), std::stod(field(log, phase, "ms_min")), 6e-4) << table;
      EXPECT_NEAR(std::stod(r[2]), std::stod(field(log, phase, "ms_median")), 6e-4) << table;
      EXPECT_NEAR(std::stod(r[3]), std::stod(field(log, phase, "psps_core")) / 1e6, 6e-4) << table;
      EXPECT_NEAR(std::stod(r[4]), std::stod(field(log, phase, "contacts")), 6e-4) << table;
      EXPECT_EQ(r[5].str(), field(log, phase, "rebuilds")) << table;
    }
  EXPECT_NE(table.find("fluidbed/liggghts per-core throughput ratio: n/a"), std::string::npos) << table;
}

// a bad data file is refused with a message naming it, not a crash
TEST(BenchDem, MissingDataFileIsRefused) {
  std::string out;
  EXPECT_NE(sh("mpiexec -n 1 " + bin("fluidbed-bench-dem") + " -bench_data /nonexistent/bed.data", &out), 0);
  EXPECT_NE(out.find("/nonexistent/bed.data"), std::string::npos) << out;
  EXPECT_EQ(out.find("Signal"), std::string::npos) << out;
}
