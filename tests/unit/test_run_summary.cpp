// fluidbed-test: ranks=1,2 timeout=120 labels=io
// Every run leaves OUT/summary.json (run/run_summary.hpp): the numbers of its last lines as data, read back here
// by Python's json module (the tools' reader) and compared with the run's own RunSummary. The reals are written
// with 17 digits, so they must come back equal, not close. A granular and a coupled run, without snapshots
// (output_interval 0: the file is still there), a run stopped by a signal (finished: false) and its restart.
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "fluidbed/run/run_summary.hpp"
#include "run_case.hpp"

using namespace fb;
using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::comm_size;
using fb::testing::run_case;
namespace fs = std::filesystem;

namespace {

const std::string kScene = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 -grid_nz 8 "
                           "-bed_count 600 -bed_zmax 0.006 -bed_seed 3 -bed_velocity_rms 0.1 -checkpoint_at_end false ";

// The document flattened by Python: "time.steps" -> "1200", "bed" -> "None", reals as repr (round trip). Read on
// rank 0 and broadcast, so that every rank asserts the same.
std::map<std::string, std::string> read_summary(const std::string &path) {
  std::string text;
  const std::string script = fb::testing::scratch_dir("summary") + "/flatten.py"; // collective
  if (comm_rank() == 0) {
    std::ofstream(script) << R"PY(
import json, sys
def walk(prefix, v):
    if isinstance(v, dict):
        if not v: print(prefix + "={}")
        for k, x in v.items(): walk(prefix + "." + k if prefix else k, x)
    else:
        print(prefix + "=" + (repr(v) if not isinstance(v, str) else v))
walk("", json.load(open(sys.argv[1])))
)PY";
    if (fb::testing::run_shell("python3 '" + script + "' '" + path + "'", &text) != 0) text = "python-failed=" + text;
  }
  int n = (int)text.size();
  MPI_Bcast(&n, 1, MPI_INT, 0, PETSC_COMM_WORLD);
  text.resize(n);
  MPI_Bcast(text.data(), n, MPI_CHAR, 0, PETSC_COMM_WORLD);
  std::map<std::string, std::string> m;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const auto eq = line.find('=');
    if (eq != std::string::npos) m[line.substr(0, eq)] = line.substr(eq + 1);
  }
  return m;
}

double real(const std::map<std::string, std::string> &m, const std::string &k) {
  auto it = m.find(k);
  return it == m.end() ? -12345.678 : std::strtod(it->second.c_str(), nullptr);
}
long integer(const std::map<std::string, std::string> &m, const std::string &k) {
  auto it = m.find(k);
  return it == m.end() ? -12345 : std::strtol(it->second.c_str(), nullptr, 10);
}
std::string text(const std::map<std::string, std::string> &m, const std::string &k) {
  auto it = m.find(k);
  return it == m.end() ? "(missing)" : it->second;
}

} // namespace

TEST(RunSummary, GranularRunWritesItsSummary) {
  const std::string dir = fb::testing::scratch_dir("summary_granular");
  fs::remove(dir + "/summary.json");
  run::RunSummary s;
  ASSERT_EQ(run_case(kScene + "-case_name granular_summary -run_time 0.002 -output_interval 0 -output_dir " + dir, &s), 0);
  EXPECT_EQ(s.summary_path, dir + "/summary.json");
  ASSERT_TRUE(all_ranks(fs::exists(s.summary_path)));
  EXPECT_FALSE(fs::exists(s.summary_path + ".part")) << "the temporary file must be renamed into place";
  const auto m = read_summary(s.summary_path);
  ASSERT_EQ(m.count("python-failed"), 0u) << text(m, "python-failed");
  EXPECT_EQ(text(m, "format"), run::kRunSummaryFormat);
  EXPECT_EQ(text(m, "fluidbed_version"), FLUIDBED_VERSION);
  EXPECT_EQ(text(m, "case.name"), "granular_summary");
  EXPECT_EQ(text(m, "case.file"), "None"); // options only
  EXPECT_EQ(integer(m, "ranks"), comm_size());
  EXPECT_EQ(text(m, "coupled"), "False");
  EXPECT_EQ(text(m, "finished"), "True");
  EXPECT_EQ(text(m, "bed"), "None"); // no gas: no bed pressure drop
  EXPECT_EQ(integer(m, "time.steps"), s.steps);
  EXPECT_EQ(integer(m, "time.total_steps"), s.clock.dem_steps);
  EXPECT_GT(s.steps, 0);
  EXPECT_EQ(real(m, "time.end_s"), s.clock.t);
  EXPECT_EQ(real(m, "time.dem_dt_s"), s.dem_dt);
  if (comm_rank() == 0) { // the clock is rank 0's: the file is written there
    EXPECT_EQ(real(m, "wall_s"), s.wall_seconds);
    EXPECT_EQ(real(m, "throughput.particle_steps_per_s"), s.particle_steps_per_s);
    EXPECT_EQ(real(m, "throughput.per_core"), s.particle_steps_per_s / comm_size());
  }
  // the throughput is what the "done:" line prints: particles x steps / wall (the clock is read twice, a few
  // microseconds apart, on a run of a few hundred milliseconds)
  EXPECT_NEAR(s.particle_steps_per_s, 600.0 * s.steps / s.wall_seconds, 1e-3 * s.particle_steps_per_s);
  EXPECT_EQ(integer(m, "particles.count"), 600);
  EXPECT_EQ(integer(m, "particles.owned_max"), s.dem.owned_max);
  EXPECT_EQ(integer(m, "particles.ghosts"), s.dem.ghosts);
  EXPECT_EQ(integer(m, "particles.wall_contacts"), s.dem.wall_contacts);
  EXPECT_EQ(real(m, "particles.contacts_per_particle"), 2.0 * s.dem.pair_contacts / 600.0);
  EXPECT_EQ(real(m, "particles.kinetic_energy_J"), s.dem.ke_translational);
  EXPECT_EQ(real(m, "particles.max_overlap_over_d"), s.dem.max_overlap);
  EXPECT_EQ(real(m, "floor.force_N"), s.dem.floor_force);
  EXPECT_EQ(real(m, "floor.bed_weight_N"), s.bed_weight);
  EXPECT_GT(s.bed_weight, 0.0);
  EXPECT_EQ(text(m, "partition.map"), "dmda");
  // the -log_view stages, kept by PETSc without -log_view too: the DEM ran, and the stages add up to the total
  EXPECT_GT(real(m, "stages.DEM.max_s"), 0.0);
  EXPECT_GE(real(m, "stages.DEM.max_s"), real(m, "stages.DEM.avg_s"));
  EXPECT_GE(real(m, "stages_total_s"), real(m, "stages.DEM.max_s"));
}

TEST(RunSummary, CoupledRunHasTheBedPressureDrop) {
  const std::string dir = fb::testing::scratch_dir("summary_coupled");
  run::RunSummary s;
  // averages from 1 ms in blocks of 0.5 ms: 4 blocks, enough for a standard error
  ASSERT_EQ(run_case(kScene + "-gas_enabled -run_time 0.003 -run_average_start 0.001 -run_average_block 0.0005 "
                              "-output_dir " + dir, &s),
            0);
  const auto m = read_summary(s.summary_path);
  ASSERT_EQ(m.count("python-failed"), 0u) << text(m, "python-failed");
  EXPECT_EQ(text(m, "coupled"), "True");
  EXPECT_EQ(integer(m, "time.substeps"), s.substeps);
  EXPECT_GT(s.substeps, 1);
  EXPECT_EQ(real(m, "bed.pressure_drop_Pa"), s.bed_pressure_drop);
  ASSERT_GE(s.bed_pressure_drop_se, 0.0) << "4 blocks give a standard error";
  EXPECT_EQ(real(m, "bed.pressure_drop_se_Pa"), s.bed_pressure_drop_se);
  EXPECT_EQ(integer(m, "bed.blocks"), s.average_blocks);
  EXPECT_GE(s.average_blocks, 3);
  EXPECT_EQ(real(m, "bed.weight_less_buoyancy_per_area_Pa"), s.bed_weight_per_area);
  EXPECT_EQ(real(m, "bed.ratio_to_weight_per_area"), s.bed_pressure_drop / s.bed_weight_per_area);
  EXPECT_EQ(real(m, "bed.floor_share"), s.mean_floor_force / s.buoyant_weight);
  EXPECT_EQ(real(m, "bed.side_wall_share"), s.mean_side_wall_z / s.buoyant_weight);
  EXPECT_EQ(real(m, "bed.average_start_s"), 0.001);
  // (W - B)/A from the particles' own numbers: 600 spheres of d = 0.5 mm, 925 kg/m^3, in air at 1 bar, 1 cm^2
  const double V = M_PI / 6 * 0.5e-3 * 0.5e-3 * 0.5e-3, rho_g = 1e5 * 0.02897 / (8.314462618 * 293.15);
  // the defaults g = 9.81 m/s^2, T = 293.15 K, M = 0.02897 kg/mol: the same constants, so round-off only
  EXPECT_NEAR(s.bed_weight_per_area, 600 * V * (925 - rho_g) * 9.81 / 1e-4, 1e-9 * s.bed_weight_per_area);
  EXPECT_GT(real(m, "stages.Gas.max_s"), 0.0);
  EXPECT_GT(real(m, "stages.Coupling.max_s"), 0.0);
}

TEST(RunSummary, SignalledRunIsNotFinishedAndItsRestartIs) {
  const std::string dir = fb::testing::scratch_dir("summary_signal");
  run::RunHooks hooks;
  hooks.after_macro_step = [](const fb::io::RunClock &c, dem::DemSystem &) {
    if (c.macro == 40) std::raise(SIGUSR1);
  };
  run::RunSummary s;
  ASSERT_EQ(run_case(kScene + "-run_time 0.002 -output_dir " + dir, &s, &hooks), 0);
  fb::io::RunOutput::signal_received = 0;
  auto m = read_summary(s.summary_path);
  EXPECT_EQ(text(m, "finished"), "False") << "stopped at step " << s.clock.macro;
  EXPECT_EQ(integer(m, "time.total_steps"), s.clock.dem_steps);
  ASSERT_EQ(run_case(kScene + "-run_time 0.002 -output_dir " + dir + " -restart " + dir, &s), 0);
  m = read_summary(s.summary_path); // the restart's summary replaces the stopped run's
  EXPECT_EQ(text(m, "finished"), "True");
  EXPECT_GT(real(m, "time.start_s"), 0.0);
  EXPECT_EQ(integer(m, "time.steps"), s.steps);
  EXPECT_LT(s.steps, s.clock.dem_steps) << "the restart did only the steps after the checkpoint";
}
