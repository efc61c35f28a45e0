// fluidbed-test: ranks=1,2 timeout=300 labels=input
// Bad input never crashes and never silently runs: each case below stops before the run starts with a message
// that names the key and the allowed range (issue: case input). Every message is checked for those words.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "run_case.hpp"

using namespace fb;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;
using fb::testing::run_case;

namespace {
const std::string kOk = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 -grid_nz 8 "
                        "-bed_count 200 -run_time 1e-5 -checkpoint_at_end false ";

// Runs with the options; returns the error message ("" when the run succeeded).
std::string error_of(const std::string &options, const std::string &case_file = "") {
  const std::string dir = fb::testing::scratch_dir("input");
  PetscErrorCode ierr = expect_petsc_error(
      [&] { return run_case(options + " -output_dir " + dir, nullptr, nullptr, PETSC_COMM_WORLD, case_file); });
  return ierr ? last_error_message() : std::string();
}

std::string write_case(const std::string &name, const std::string &text) {
  const std::string path = fb::testing::scratch_dir("cases") + "/" + name;
  if (fb::testing::comm_rank() == 0) std::ofstream(path) << text;
  MPI_Barrier(PETSC_COMM_WORLD);
  return path;
}

#define EXPECT_MENTIONS(msg, text) EXPECT_NE((msg).find(text), std::string::npos) << "message: " << (msg)
} // namespace

TEST(CaseInput, TheReferenceSceneRuns) { EXPECT_EQ(error_of(kOk), ""); }

TEST(CaseInput, UnknownKeyInCaseFileIsRefusedWithSuggestion) {
  const std::string path = write_case("misspelt.yaml", "domain: {lx: 0.01, ly: 0.01, lz: 0.01}\n"
                                                       "grid: {nx: 8, ny: 8, nz: 8}\n"
                                                       "dem:\n  diamter: 0.5e-3\nbed: {count: 200}\n");
  std::string m = error_of("-run_time 1e-5", path);
  EXPECT_MENTIONS(m, "unknown key 'dem_diamter'");
  EXPECT_MENTIONS(m, "Did you mean 'dem_diameter'");
  EXPECT_MENTIONS(m, path);
}

TEST(CaseInput, MisspeltCommandLineOptionIsRefused) {
  std::string m = error_of(kOk + "-dem_frction 0.2");
  EXPECT_MENTIONS(m, "unknown key 'dem_frction' on the command line");
  EXPECT_MENTIONS(m, "dem_friction");
}

TEST(CaseInput, CommandLineOverridesTheCaseFile) {
  // the file asks for an impossible e_n; the command line corrects it, so the run goes
  const std::string path = write_case("override.yaml", "dem: {e_n: 1.7}\n");
  EXPECT_MENTIONS(error_of(kOk, path), "'dem_e_n' = 1.7");
  EXPECT_EQ(error_of(kOk + "-dem_e_n 0.9", path), "");
}

TEST(CaseInput, MissingRequiredKey) {
  std::string m = error_of("-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 -grid_nz 8 "
                           "-bed_source random -run_time 1e-5");
  EXPECT_MENTIONS(m, "no case given"); // nothing names a bed at all
  m = error_of("-domain_lx 0.01 -grid_nx 8 -bed_zmax 0.005 -run_time 1e-5", write_case("nobed.yaml", "case: {name: x}\n"));
  EXPECT_MENTIONS(m, "bed_count is required");
}

TEST(CaseInput, ValuesOutOfRange) {
  std::string m = error_of(kOk + "-dem_diameter -0.5e-3");
  EXPECT_MENTIONS(m, "'dem_diameter' = -0.0005 is out of range");
  EXPECT_MENTIONS(m, "0 < dem_diameter");
  m = error_of(kOk + "-dem_diameter 0");
  EXPECT_MENTIONS(m, "0 < dem_diameter");
  for (const char *e : {"1.2", "0", "-0.1"}) {
    m = error_of(kOk + "-dem_e_n " + e);
    EXPECT_MENTIONS(m, "0 < dem_e_n <= 1");
  }
  m = error_of(kOk + "-dem_e_t 1.01");
  EXPECT_MENTIONS(m, "0 < dem_e_t <= 1");
  m = error_of(kOk + "-dem_friction -0.1");
  EXPECT_MENTIONS(m, "0 <= dem_friction");
  m = error_of(kOk + "-gas_drag stokes");
  EXPECT_MENTIONS(m, "'gas_drag' = 'stokes' is not one of: koch_hill, gidaspow, beetstra");
}

// Whole numbers beyond 32 bits wrapped without a word (-grid_nx 4294967304 ran with 8 cells, -bed_count 4294968296
// with 1000 particles): they are refused with the value as typed, or, where the key holds 64 bits (bed_count),
// reach the check that refuses them by what they mean.
TEST(CaseInput, WholeNumbersDoNotWrap) {
  std::string m = error_of(kOk + "-grid_nx 4294967304");
  EXPECT_MENTIONS(m, "'grid_nx' = 4294967304 is out of range: at most 2147483647");
  EXPECT_MENTIONS(m, "(on the command line)");
  m = error_of(kOk + "-grid_nx -4294967288");
  EXPECT_MENTIONS(m, "'grid_nx' = -4294967288 is out of range: it must satisfy 1 <= grid_nx");
  m = error_of(kOk + "-bed_count 4294968296");
  EXPECT_MENTIONS(m, "bed_count = 4294968296");
  m = error_of(kOk + "-bed_count 99999999999");
  EXPECT_MENTIONS(m, "bed_count = 99999999999");
  m = error_of(kOk + "-bed_count 99999999999999999999");
  EXPECT_MENTIONS(m, "'bed_count' = 99999999999999999999 is out of range: at most 9223372036854775807");
  m = error_of(kOk + "-bed_seed 99999999999999999999");
  EXPECT_MENTIONS(m, "'bed_seed' = 99999999999999999999 is out of range: at most 9223372036854775807");
  // a seed beyond 32 bits is a seed (its type holds 64 bits): the run goes
  EXPECT_EQ(error_of(kOk + "-bed_seed 99999999999"), "");
}

// dem_floor_height between -1 and 0 was taken as -1, the automatic floor, without a word: -1 is the one value
// below 0 that means anything.
TEST(CaseInput, FloorHeightIsMinusOneOrAHeight) {
  for (const char *bad : {"-0.5", "-0.0001", "-1.5"}) {
    const std::string m = error_of(kOk + "-dem_floor_height " + bad);
    EXPECT_MENTIONS(m, std::string("'dem_floor_height' = ") + bad + " is out of range");
    EXPECT_MENTIONS(m, "dem_floor_height = -1 or 0 <= dem_floor_height [m]");
    EXPECT_MENTIONS(m, "-1 is the automatic floor");
    EXPECT_MENTIONS(m, "(on the command line)");
  }
  EXPECT_EQ(error_of(kOk + "-dem_floor_height -1"), "");
  EXPECT_EQ(error_of(kOk + "-dem_floor_height 0"), "");
}

// A pressure in bar (-gas_pressure 16) ran, and blew up later with advice to lower the DEM step: pressures are
// absolute, in Pa, within 1e3 .. 1e8.
TEST(CaseInput, GasPressureIsInPascal) {
  std::string m = error_of(kOk + "-gas_enabled -run_time 1e-4 -gas_pressure 16");
  EXPECT_MENTIONS(m, "'gas_pressure' = 16 is out of range: it must satisfy 1000 <= gas_pressure <= 100000000 [Pa]");
  EXPECT_MENTIONS(m, "(on the command line)");
  EXPECT_MENTIONS(m, "pressures are absolute, in Pa: 16 bar is 16e5");
  m = error_of(kOk + "-gas_pressure 999");
  EXPECT_MENTIONS(m, "'gas_pressure' = 999 is out of range");
  m = error_of(kOk + "-gas_pressure 1.6e9");
  EXPECT_MENTIONS(m, "'gas_pressure' = 1600000000 is out of range");
  EXPECT_MENTIONS(m, "1000 bar is 1e8");
  EXPECT_EQ(error_of(kOk + "-gas_pressure 1e3"), "");
  EXPECT_EQ(error_of(kOk + "-gas_pressure 1e8"), "");
}

TEST(CaseInput, MoreParticlesThanFit) {
  std::string m = error_of(kOk + "-bed_count 1000000");
  EXPECT_MENTIONS(m, "bed_count = 1000000");
  EXPECT_MENTIONS(m, "packing fraction");
  EXPECT_MENTIONS(m, "bed_zmax");
}

TEST(CaseInput, DemStepAboveStabilityLimitIsRefusedUnlessForced) {
  std::string m = error_of(kOk + "-dem_steps_per_collision 4");
  EXPECT_MENTIONS(m, "stability limit");
  EXPECT_MENTIONS(m, "dem_steps_per_collision");
  EXPECT_MENTIONS(m, "dem_allow_unstable_step");
  m = error_of(kOk + "-dem_dt 2e-5"); // t_c / 2
  EXPECT_MENTIONS(m, "stability limit");
  EXPECT_EQ(error_of(kOk + "-dem_steps_per_collision 4 -dem_allow_unstable_step"), "");
  EXPECT_EQ(error_of(kOk + "-dem_steps_per_collision 5.5"), ""); // just inside the limit
}

TEST(CaseInput, GasGuards) {
  // cells finer than 1.5 particle diameters: volume averaging needs several particles per cell
  std::string m = error_of(kOk + "-gas_enabled -grid_nx 16 -grid_ny 16 -grid_nz 16");
  EXPECT_MENTIONS(m, "grid_n");
  EXPECT_MENTIONS(m, "gas_allow_small_cells");
  // an explicit drag past its stability limit (B dt / (eps rho) > 2) is refused
  // (run_time: one flow step; a run shorter than one flow step is refused before the guard could see it)
  m = error_of(kOk + "-bed_count 2000 -bed_zmax 0.006 -gas_enabled -gas_drag_scheme explicit -gas_flow_step 3e-3 "
                     "-run_time 3e-3");
  EXPECT_MENTIONS(m, "gas_drag_scheme");
  EXPECT_MENTIONS(m, "gas_flow_step");
}

TEST(CaseInput, MissingCaseFile) {
  std::string m = error_of("", "/nonexistent/case.yaml");
  EXPECT_MENTIONS(m, "case file '/nonexistent/case.yaml' cannot be opened");
}

// Every case shipped in cases/ is valid input: its keys are known, its values in range, and the run sets up and
// takes a step (with 100 particles instead of the case's bed, so that the full seed cases stay cheap here; run_time
// 1e-4 s is one flow step of the coupled cases, a run shorter than one step being refused).
TEST(CaseInput, EveryShippedCaseIsValid) {
  std::vector<std::string> cases;
  for (const auto &e : std::filesystem::directory_iterator(fb::testing::source_path("cases")))
    if (e.path().extension() == ".yaml") cases.push_back(e.path().string());
  std::sort(cases.begin(), cases.end());
  ASSERT_GE(cases.size(), 17u); // demo, settle, bench_coupled, five seed, five scaled and five medium cases
  for (const auto &c : cases) {
    SCOPED_TRACE(c);
    EXPECT_EQ(error_of("-bed_count 100 -bed_source random -run_time 1e-4 -output_interval 0 -checkpoint_at_end false", c), "");
  }
}
