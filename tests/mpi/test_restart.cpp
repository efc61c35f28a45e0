// fluidbed-test: ranks=1,2 timeout=600 labels=io;mpi
// Checkpoint and restart (issue: output/restart). 2T straight against T + restart + T, bit for bit on the same
// rank count; on another rank count the DEM is still bitwise (decomposition-independent sums) and a coupled run
// agrees to the pressure solver's tolerance. A signal makes the run write a checkpoint and stop; a restart from
// it continues the same trajectory. A kill during a write cannot hurt the last good checkpoint.
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "checkpoint_read.hpp"
#include "run_case.hpp"

using namespace fb;
using fb::testing::run_case;
namespace fs = std::filesystem;

namespace {
// 1500 particles with random velocities in a 10 mm box: collisions, friction, rebuilds in every interval.
const std::string kGranular = fb::testing::kCollidingBed;
// the same bed fluidized (flow step 1e-4 s; checkpoints on the 20-step preconditioner schedule)
const std::string kCoupled = kGranular + "-gas_enabled -gas_inflow_velocity 0.3 -pressure_ksp_rtol 1e-12 ";

double max_abs_diff(const std::vector<double> &a, const std::vector<double> &b) {
  double m = a.size() == b.size() ? 0.0 : 1e300;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

struct Runs {
  std::string straight, half;
};

// dirA: 2T straight; dirB: T, then a restart to 2T.
Runs straight_and_restarted(const std::string &scene, double T, const std::string &tag) {
  Runs r{fb::testing::scratch_dir(tag + "_straight"), fb::testing::scratch_dir(tag + "_half")};
  char t1[64], t2[64];
  std::snprintf(t1, sizeof t1, "-run_time %.17g ", T);
  std::snprintf(t2, sizeof t2, "-run_time %.17g ", 2 * T);
  EXPECT_EQ(run_case(scene + t2 + "-output_dir " + r.straight), 0);
  EXPECT_EQ(run_case(scene + t1 + "-output_dir " + r.half), 0);
  EXPECT_EQ(run_case(scene + t2 + "-output_dir " + r.half + " -restart " + r.half), 0);
  return r;
}
} // namespace

TEST(Restart, GranularContinuesBitForBit) {
  Runs r = straight_and_restarted(kGranular, 0.004, "granular");
  if (fb::testing::comm_rank() == 0) {
    auto a = fb::testing::read_particle_state(fb::testing::latest_checkpoint(r.straight));
    auto b = fb::testing::read_particle_state(fb::testing::latest_checkpoint(r.half));
    ASSERT_EQ(a.size(), 1500u * 27);
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double))) << "max diff " << max_abs_diff(a, b);
  }
}

TEST(Restart, CoupledContinuesBitForBit) {
  Runs r = straight_and_restarted(kCoupled, 0.004, "coupled"); // 40 flow steps each half
  if (fb::testing::comm_rank() == 0) {
    auto a = fb::testing::read_particle_state(fb::testing::latest_checkpoint(r.straight));
    auto b = fb::testing::read_particle_state(fb::testing::latest_checkpoint(r.half));
    ASSERT_EQ(a.size(), 1500u * 35);
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double))) << "max diff " << max_abs_diff(a, b);
  }
}

// The summary's time averages (bed pressure drop, floor and side-wall shares) span a restart: their sums are in
// every checkpoint, so T + restart + T ends with the summary of 2T straight, to the last bit. Averaging from
// t = 0.001 s in 0.5 ms blocks over 40 flow steps: 30 samples, 6 blocks (each closes at its first step at or past
// its end). Before the sums were checkpointed, the restarted summary averaged the last 20 steps and said "over
// t > 0.001 s". A restart with another averaging start cannot reuse them: it averages from the restart on, and
// says so in the summary (average_start 0.002 s, 20 samples).
TEST(Restart, SummaryAveragesSpanTheRestart) {
  const std::string avg = "-run_average_block 0.0005 ";
  const std::string scene = kCoupled + avg + "-run_average_start 0.001 ";
  const std::string a = fb::testing::scratch_dir("averages_straight"), b = fb::testing::scratch_dir("averages_half"),
                    c = fb::testing::scratch_dir("averages_other_start");
  run::RunSummary sa, sb, sc;
  ASSERT_EQ(run_case(scene + "-run_time 0.004 -output_dir " + a, &sa), 0);
  ASSERT_EQ(run_case(scene + "-run_time 0.002 -output_dir " + b), 0);
  ASSERT_EQ(run_case(scene + "-run_time 0.004 -output_dir " + b + " -restart " + b, &sb), 0);
  EXPECT_EQ(sa.average_samples, 30);
  EXPECT_EQ(sa.average_blocks, 6);
  EXPECT_EQ(sb.average_samples, sa.average_samples);
  EXPECT_EQ(sb.average_blocks, sa.average_blocks);
  EXPECT_EQ(sb.average_start, 0.001);
  EXPECT_EQ(sb.bed_pressure_drop, sa.bed_pressure_drop); // bit for bit
  EXPECT_EQ(sb.bed_pressure_drop_se, sa.bed_pressure_drop_se);
  EXPECT_EQ(sb.mean_floor_force, sa.mean_floor_force);
  EXPECT_EQ(sb.mean_side_wall_z, sa.mean_side_wall_z);
  ASSERT_GT(sa.bed_pressure_drop, 0.0);
  // another averaging start on the restart
  ASSERT_EQ(run_case(scene + "-run_time 0.002 -output_dir " + c), 0);
  ASSERT_EQ(run_case(kCoupled + avg + "-run_average_start 0.0015 -run_time 0.004 -output_dir " + c + " -restart " + c,
                     &sc),
            0);
  EXPECT_EQ(sc.average_start, 0.002);
  EXPECT_EQ(sc.average_samples, 20);
  EXPECT_GT(sc.bed_pressure_drop, 0.0);
}

TEST(Restart, OnAnotherRankCount) {
  // written on this run's ranks, read on one (each rank on its own, into its own directory)
  const std::string half = fb::testing::scratch_dir("other_half"), straight = fb::testing::scratch_dir("other_straight");
  const std::string mine = fb::testing::scratch_dir("other_self_" + std::to_string(fb::testing::comm_rank()));
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.002 -output_dir " + half), 0);
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.004 -output_dir " + straight), 0);
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.004 -output_dir " + mine + " -restart " + half, nullptr, nullptr,
                     PETSC_COMM_SELF),
            0);
  auto a = fb::testing::read_particle_state(fb::testing::latest_checkpoint(straight));
  auto b = fb::testing::read_particle_state(fb::testing::latest_checkpoint(mine));
  // Positions after 20 flow steps: the pressure solve converges to rtol 1e-12 on any rank count, so gas fields
  // differ by ~1e-12 relative (u ~ 0.3 m/s) and positions by ~ 1e-12 x 0.3 m/s x 0.002 s = 6e-16 m; chaotic
  // growth over 1000 DEM steps with collisions multiplies that by at most ~1e4: allow 1e-11 m.
  double dx = 0;
  for (size_t i = 0; i < a.size() / 35; ++i)
    for (int c = 0; c < 3; ++c) dx = std::max(dx, std::fabs(a[35 * i + c] - b[35 * i + c]));
  if (fb::testing::comm_rank() == 0)
    printf("  restart on 1 rank of a %d-rank checkpoint: largest position difference %.3e m\n",
           fb::testing::comm_size(), dx);
  EXPECT_LT(dx, 1e-11);
}

TEST(Restart, ChangedRoundOffKeysAreNotCalledBitForBit) {
  // dem_skin, dem_sort_plane_bins, gas_amg_reuse and gas_amg_rebuild_interval may change on a restart (no
  // restart_accept), but then the trajectory moves at round-off, and the restart must not claim bit for bit
  const std::string dir = fb::testing::scratch_dir("roundoff_keys");
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.002 -output_dir " + dir), 0); // 20 flow steps: on the schedule
  auto restart = [&](const std::string &extra) {
    fb::run::RunSummary s;
    const std::string to = fb::testing::scratch_dir("roundoff_keys_to");
    EXPECT_EQ(run_case(kCoupled + "-run_time 0.0025 -output_dir " + to + " -restart " + dir + " " + extra, &s), 0);
    EXPECT_TRUE(s.restarted) << extra;
    return s.restart_bit_for_bit;
  };
  EXPECT_TRUE(restart(""));
  EXPECT_FALSE(restart("-gas_amg_reuse interpolation"));
  EXPECT_FALSE(restart("-gas_amg_rebuild_interval 10"));
  EXPECT_FALSE(restart("-dem_skin 1.2e-4"));
  EXPECT_FALSE(restart("-dem_sort_plane_bins 40"));
  EXPECT_TRUE(restart("-gas_amg_reuse preconditioner")); // the default, given: no change
}

TEST(Restart, SignalWritesCheckpointAndStops) {
  const std::string dir = fb::testing::scratch_dir("signal"), straight = fb::testing::scratch_dir("signal_straight");
  run::RunHooks hooks;
  hooks.after_macro_step = [](const fb::io::RunClock &c, dem::DemSystem &) {
    if (c.macro == 1000) std::raise(SIGUSR1); // what a batch system sends before the wall-time limit
  };
  run::RunSummary s;
  ASSERT_EQ(run_case(kGranular + "-run_time 0.008 -output_dir " + dir, &s, &hooks), 0);
  fb::io::RunOutput::signal_received = 0;
  EXPECT_GE(s.clock.macro, 1000);
  EXPECT_LE(s.clock.macro, 1008); // signals are agreed on every 8 steps
  EXPECT_LT(s.clock.t, 0.008);
  ASSERT_TRUE(fs::exists(fb::testing::latest_checkpoint(dir)));
  // the stopped run continues to the same end state as one that was never stopped
  ASSERT_EQ(run_case(kGranular + "-run_time 0.008 -output_dir " + dir + " -restart " + dir), 0);
  ASSERT_EQ(run_case(kGranular + "-run_time 0.008 -output_dir " + straight), 0);
  if (fb::testing::comm_rank() == 0) {
    auto a = fb::testing::read_particle_state(fb::testing::latest_checkpoint(straight)), b = fb::testing::read_particle_state(fb::testing::latest_checkpoint(dir));
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double)));
  }
}

TEST(Restart, InterruptedWriteNeverReplacesTheLastGoodCheckpoint) {
  const std::string dir = fb::testing::scratch_dir("atomic");
  ASSERT_EQ(run_case(kGranular + "-run_time 0.001 -output_dir " + dir), 0);
  const std::string good = fb::testing::latest_checkpoint(dir);
  // a run killed while writing leaves a partial file: it has the temporary name, not the checkpoint's
  if (fb::testing::comm_rank() == 0) {
    std::ofstream(dir + "/checkpoint_000999999.h5.part") << "half a file";
    for (const auto &e : fs::directory_iterator(dir))
      EXPECT_FALSE(e.path().string().ends_with(".part") && e.path().string().find("999999") == std::string::npos)
          << "a completed write left " << e.path();
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  EXPECT_EQ(fb::testing::latest_checkpoint(dir), good);
  run::RunSummary s;
  ASSERT_EQ(run_case(kGranular + "-run_time 0.002 -output_dir " + dir + " -restart " + dir, &s), 0);
  EXPECT_GT(s.clock.macro, 0);
}

// -restart DIR when DIR/checkpoint.latest is gone, or names a file that is not there (moved, pruned by hand): the
// error names the checkpoints the directory does hold and the one to give, the newest.
TEST(Restart, DirectoryWithoutItsLatestNamesTheCheckpointsItHolds) {
  const std::string dir = fb::testing::scratch_dir("no_latest");
  ASSERT_EQ(run_case(kGranular + "-run_time 0.001 -checkpoint_interval 0.0005 -output_dir " + dir), 0);
  const std::string newest = fb::testing::latest_checkpoint(dir);
  const std::string name = fs::path(newest).filename().string();
  MPI_Barrier(PETSC_COMM_WORLD); // every rank has read checkpoint.latest before rank 0 removes it
  auto restart_error = [&] {
    const PetscErrorCode ierr = fb::testing::expect_petsc_error(
        [&] { return run_case(kGranular + "-run_time 0.002 -output_dir " + dir + " -restart " + dir); });
    return ierr ? fb::testing::last_error_message() : std::string("(no error)");
  };
  if (fb::testing::comm_rank() == 0) fs::remove(dir + "/checkpoint.latest");
  MPI_Barrier(PETSC_COMM_WORLD);
  std::string msg = restart_error();
  EXPECT_NE(msg.find("without checkpoint.latest"), std::string::npos) << msg;
  EXPECT_NE(msg.find("give one with -restart " + dir + "/" + name + " (the newest)"), std::string::npos) << msg;
  if (fb::testing::comm_rank() == 0) {
    std::ofstream(dir + "/checkpoint.latest") << "checkpoint_000999999.h5\n";
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  msg = restart_error();
  EXPECT_NE(msg.find("names 'checkpoint_000999999.h5', which is not in the directory"), std::string::npos) << msg;
  EXPECT_NE(msg.find(name), std::string::npos) << msg;
}
