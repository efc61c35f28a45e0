// fluidbed-test: ranks=1,2 timeout=600 labels=io;mpi;restart
// What a restart leaves on disk when run control or an accepted model key changes (the snapshots' times and
// indices, the pressure series' times, checkpoint_keep, the clock). The runs are short, so every expected number
// is counted from the steps: a flow step of 1e-4 s, snapshots every 5e-4 s (5 flow steps).
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "checkpoint_read.hpp"
#include "run_case.hpp"

using namespace fb;
using fb::testing::run_case;
namespace fs = std::filesystem;

namespace {
const std::string kGranular = fb::testing::kCollidingBed;
const std::string kCoupled = kGranular + "-gas_enabled -gas_inflow_velocity 0.3 ";
const std::string kSnaps = "-output_interval 0.0005 ";

// snap_NNNNNN.h5 of a directory in index order, with their times (rank 0 reads them; serial HDF5)
std::vector<std::pair<int, double>> snapshot_times(const std::string &dir) {
  std::vector<std::pair<int, double>> out;
  for (const auto &e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind("snap_", 0) != 0 || !n.ends_with(".h5")) continue;
    double t = NAN;
    hid_t f = H5Fopen(e.path().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f >= 0) {
      hid_t a = H5Aopen_by_name(f, "/", "time", H5P_DEFAULT, H5P_DEFAULT);
      H5Aread(a, H5T_NATIVE_DOUBLE, &t);
      H5Aclose(a);
      H5Fclose(f);
    }
    out.emplace_back(std::stoi(n.substr(5, 6)), t);
  }
  std::sort(out.begin(), out.end());
  return out;
}

// the time column of OUT/pressure_series.csv
std::vector<double> series_times(const std::string &dir) {
  std::ifstream in(dir + "/pressure_series.csv");
  std::vector<double> t;
  std::string line;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#' && line[0] != 't') t.push_back(std::strtod(line.c_str(), nullptr));
  return t;
}

int count_checkpoints(const std::string &dir) {
  int n = 0;
  for (const auto &e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    n += name.rfind("checkpoint_", 0) == 0 && name.ends_with(".h5");
  }
  return n;
}

int xdmf_times(const std::string &path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string s = ss.str();
  int n = 0;
  for (size_t p = s.find("<Time "); p != std::string::npos; p = s.find("<Time ", p + 1)) ++n;
  return n;
}
} // namespace

// A flow step changed at a restart (accepted): before, the clock was recomputed as the checkpoint's step count
// times the new step, so time went back to 0.001 s, and snapshots 3 and 4 were overwritten by later states. Now it
// goes on from 0.002 s: 20 flow steps of 1e-4 s, then 40 of 5e-5 s to 0.004 s.
TEST(RestartOutput, AcceptedFlowStepChangeGoesOnFromTheCheckpointsTime) {
  const std::string dir = fb::testing::scratch_dir("flow_step_change");
  ASSERT_EQ(run_case(kCoupled + kSnaps + "-run_time 0.002 -output_dir " + dir), 0);
  run::RunSummary s;
  ASSERT_EQ(run_case(kCoupled + kSnaps + "-run_time 0.004 -output_dir " + dir + " -restart " + dir +
                         " -gas_flow_step 5e-5 -restart_accept gas_flow_step",
                     &s),
            0);
  EXPECT_TRUE(s.restarted);
  EXPECT_FALSE(s.restart_bit_for_bit); // another model: never "bit for bit"
  EXPECT_NEAR(s.t_start, 0.002, 1e-12);
  EXPECT_NEAR(s.clock.t, 0.004, 1e-12);
  EXPECT_TRUE(s.finished);
  if (fb::testing::comm_rank() == 0) {
    const auto snaps = snapshot_times(dir);
    ASSERT_EQ(snaps.size(), 9u); // 0, 0.0005, ..., 0.004
    for (size_t k = 0; k < snaps.size(); ++k) {
      EXPECT_EQ(snaps[k].first, (int)k);
      EXPECT_NEAR(snaps[k].second, 0.0005 * k, 1e-12) << "snapshot " << k;
    }
    const auto t = series_times(dir);
    ASSERT_EQ(t.size(), 60u); // 20 rows of the first run, 40 of the second
    for (size_t k = 1; k < t.size(); ++k) EXPECT_GT(t[k], t[k - 1]) << "row " << k;
    EXPECT_NEAR(t[19], 0.002, 1e-9);
    EXPECT_NEAR(t[20], 0.00205, 1e-9);
    EXPECT_NEAR(t.back(), 0.004, 1e-9);
  }
}

// The same for a DEM step changed by an accepted spring (granular: a macro step is one DEM step)
TEST(RestartOutput, AcceptedDemStepChangeGoesOnFromTheCheckpointsTime) {
  const std::string dir = fb::testing::scratch_dir("dem_step_change");
  run::RunSummary a, b;
  ASSERT_EQ(run_case(kGranular + "-run_time 0.001 -output_dir " + dir, &a), 0);
  ASSERT_EQ(run_case(kGranular + "-run_time 0.002 -output_dir " + dir + " -restart " + dir +
                         " -dem_kn 800 -restart_accept dem_kn",
                     &b),
            0);
  ASSERT_LT(b.dem_dt, 0.75 * a.dem_dt); // the stiffer spring shortened the step (t_c ~ 1/sqrt(kn))
  EXPECT_EQ(b.t_start, a.clock.t);     // the checkpoint's time, to the bit
  EXPECT_LE(b.clock.t, 0.002 + 1e-15);
  EXPECT_GT(b.clock.t, 0.002 - b.dem_dt);
  EXPECT_NEAR((double)b.steps * b.dem_dt, b.clock.t - a.clock.t, 1e-9); // its own steps span the time it covered
}

// output_interval changed at a restart: the series goes on after the snapshots on disk (before, the new
// interval's index overwrote snapshots 3 and 4).
TEST(RestartOutput, OutputIntervalChangeKeepsTheEarlierSnapshots) {
  const std::string dir = fb::testing::scratch_dir("interval_change");
  ASSERT_EQ(run_case(kCoupled + kSnaps + "-run_time 0.002 -output_dir " + dir), 0);
  ASSERT_EQ(run_case(kCoupled + "-output_interval 0.001 -run_time 0.004 -output_dir " + dir + " -restart " + dir), 0);
  if (fb::testing::comm_rank() == 0) {
    const auto snaps = snapshot_times(dir);
    const std::vector<double> want = {0, 0.0005, 0.001, 0.0015, 0.002, 0.003, 0.004};
    ASSERT_EQ(snaps.size(), want.size());
    for (size_t k = 0; k < want.size(); ++k) {
      EXPECT_EQ(snaps[k].first, (int)k);
      EXPECT_NEAR(snaps[k].second, want[k], 1e-12) << "snapshot " << k;
    }
    EXPECT_EQ(xdmf_times(dir + "/particles.xmf"), (int)want.size());
  }
}

// A restart from an earlier checkpoint replaces the trajectory after it: the later snapshots go (fluidbed-mixing
// reads every snap_*.h5 of a directory). A new run into a directory replaces the series there as well.
TEST(RestartOutput, EarlierCheckpointAndNewRunReplaceTheLaterSnapshots) {
  const std::string dir = fb::testing::scratch_dir("earlier_checkpoint");
  ASSERT_EQ(run_case(kCoupled + kSnaps + "-checkpoint_interval 0.002 -checkpoint_keep 3 -run_time 0.004 -output_dir " +
                     dir),
            0);
  const std::string mid = dir + "/checkpoint_000000020.h5"; // t = 0.002 s
  ASSERT_TRUE(fs::exists(mid));
  ASSERT_EQ(run_case(kCoupled + kSnaps + "-run_time 0.003 -output_dir " + dir + " -restart " + mid), 0);
  if (fb::testing::comm_rank() == 0) {
    const auto snaps = snapshot_times(dir);
    ASSERT_EQ(snaps.size(), 7u); // 0 ... 0.003: those at 0.0035 and 0.004 are gone
    EXPECT_NEAR(snaps.back().second, 0.003, 1e-12);
    EXPECT_EQ(snaps.back().first, 6);
    EXPECT_EQ(xdmf_times(dir + "/particles.xmf"), 7);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  ASSERT_EQ(run_case(kCoupled + kSnaps + "-run_time 0.001 -output_dir " + dir), 0);
  if (fb::testing::comm_rank() == 0) {
    const auto snaps = snapshot_times(dir);
    ASSERT_EQ(snaps.size(), 3u); // the new run's 0, 0.0005, 0.001 only
    EXPECT_NEAR(snaps.back().second, 0.001, 1e-12);
  }
}

// checkpoint_keep holds over a chain of restarts (a batch job resubmitted until the run ends): each run writes
// its end checkpoint, and no more than keep of them stay. Before, each run pruned only its own.
TEST(RestartOutput, CheckpointKeepHoldsOverAChainOfRestarts) {
  const std::string dir = fb::testing::scratch_dir("keep_chain");
  const std::string keep = "-checkpoint_keep 2 -output_dir " + dir;
  ASSERT_EQ(run_case(kGranular + keep + " -run_time 0.0005"), 0);
  for (const char *t : {"0.001", "0.0015", "0.002"})
    ASSERT_EQ(run_case(kGranular + keep + " -run_time " + t + " -restart " + dir), 0);
  if (fb::testing::comm_rank() == 0) {
    EXPECT_EQ(count_checkpoints(dir), 2);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  // the run has reached its end: the message gives a run_time that does go on
  const PetscErrorCode ierr = fb::testing::expect_petsc_error(
      [&] { return run_case(kGranular + keep + " -run_time 0.002 -restart " + dir); });
  ASSERT_NE(ierr, 0);
  const std::string msg = fb::testing::last_error_message();
  EXPECT_NE(msg.find("nothing to do"), std::string::npos) << msg;
  EXPECT_NE(msg.find("give run_time at least"), std::string::npos) << msg;
}

// A stop signal that arrives while the run is still setting up (reading the case, inserting the bed) stops it
// at its first step with a checkpoint, not eight steps later or by the default action (the process killed).
TEST(RestartOutput, SignalDuringTheSetUpStopsAtTheFirstStep) {
  const std::string dir = fb::testing::scratch_dir("signal_setup");
  fb::io::RunOutput::signal_received = SIGTERM; // as the handler leaves it
  run::RunSummary s;
  const PetscErrorCode ierr = run_case(kGranular + "-run_time 0.001 -output_dir " + dir, &s);
  fb::io::RunOutput::signal_received = 0;
  ASSERT_EQ(ierr, 0);
  EXPECT_EQ(s.clock.macro, 1);
  EXPECT_FALSE(s.finished);
  if (fb::testing::comm_rank() == 0) {
    EXPECT_TRUE(fs::exists(fb::testing::latest_checkpoint(dir)));
  }
}

namespace {
std::string restart_error(const std::string &options) {
  const PetscErrorCode ierr = fb::testing::expect_petsc_error([&] { return run_case(options); });
  return ierr ? fb::testing::last_error_message() : std::string("(no error)");
}
} // namespace

// What a user gives wrong at a restart: each stops before the run, naming what to do.
TEST(RestartOutput, DamagedOrMissingInputsAreNamed) {
  const std::string dir = fb::testing::scratch_dir("damaged");
  ASSERT_EQ(run_case(kGranular + "-run_time 0.0005 -output_dir " + dir), 0);
  const std::string latest = fb::testing::latest_checkpoint(dir);
  MPI_Barrier(PETSC_COMM_WORLD);
  const std::string go_on = kGranular + "-run_time 0.001 -output_dir " + dir + " -restart ";
  std::string msg = restart_error(go_on + dir + "/checkpoint_000000007.h5");
  EXPECT_NE(msg.find("does not exist"), std::string::npos) << msg;
  EXPECT_NE(msg.find("-restart"), std::string::npos) << msg;
  // checkpoint.latest overwritten with NUL bytes (a crash of the file system)
  if (fb::testing::comm_rank() == 0) {
    std::ofstream(dir + "/checkpoint.latest", std::ios::binary) << std::string(16, '\0');
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  msg = restart_error(go_on + dir);
  EXPECT_NE(msg.find("checkpoint.latest does not name a checkpoint"), std::string::npos) << msg;
  EXPECT_NE(msg.find(fs::path(latest).filename().string()), std::string::npos) << msg; // the one to give
  // a NaN in the state (HDF5 keeps the file readable): refused at the restart, not reported as an instability
  if (fb::testing::comm_rank() == 0) {
    hid_t f = H5Fopen(latest.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t d = H5Dopen2(f, "/particles/velocity", H5P_DEFAULT);
    std::vector<double> v(1500 * 3);
    H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    v[3 * 700 + 1] = NAN;
    H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
    H5Dclose(d);
    H5Fclose(f);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  msg = restart_error(go_on + latest);
  EXPECT_NE(msg.find("non-finite state for particle 700"), std::string::npos) << msg;
  // an output directory that is a file
  const std::string file = dir + "/a_file";
  if (fb::testing::comm_rank() == 0) {
    std::ofstream(file) << "x";
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  msg = restart_error(kGranular + "-run_time 0.0005 -output_dir " + file);
  EXPECT_NE(msg.find("-output_dir"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not a directory"), std::string::npos) << msg;
}

// Settle without gas (floor at z = 0), then fluidize: with the default floor (one gas cell up, above the plenum)
// the settled particles lie below it, and the error says why and both ways on; -dem_floor_height 0 keeps the
// settled bed's floor and needs no restart_accept (the floor it resolves to is the checkpoint's).
TEST(RestartOutput, SettledBedFluidizedOnItsOwnFloor) {
  const std::string settled = fb::testing::scratch_dir("settled"), fluid = fb::testing::scratch_dir("fluidized");
  const std::string bed = "-domain_lx 0.005 -domain_ly 0.005 -domain_lz 0.012 -grid_nx 4 -grid_ny 4 -grid_nz 10 "
                          "-bed_count 300 -bed_zmax 0.004 -bed_seed 2 ";
  run::RunSummary g;
  ASSERT_EQ(run_case(bed + "-run_time 0.03 -output_dir " + settled, &g), 0); // falls ~2 mm: settled on z = 0
  const std::string msg =
      restart_error(bed + "-gas_enabled -run_time 0.031 -output_dir " + fluid + " -restart " + settled);
  EXPECT_NE(msg.find("below this run's particles' floor at z = 0.0012"), std::string::npos) << msg;
  EXPECT_NE(msg.find("-dem_floor_height 0"), std::string::npos) << msg;
  run::RunSummary s;
  ASSERT_EQ(run_case(bed + "-gas_enabled -dem_floor_height 0 -run_time 0.031 -output_dir " + fluid + " -restart " +
                         settled,
                     &s),
            0);
  EXPECT_TRUE(s.restarted);
  EXPECT_TRUE(s.coupled);
  // the granular checkpoint's time (whole DEM steps), not rounded to a whole flow step of 1e-4 s as before
  ASSERT_NE(g.clock.t, 0.03);
  EXPECT_EQ(s.t_start, g.clock.t);
  EXPECT_NEAR(s.clock.t - s.t_start, 0.001, 1e-12); // ten flow steps from there
}

// A longer flow step renumbers the steps down (0.002 s is step 20 at 1e-4 s, step 10 at 2e-4 s), so the
// restarted run writes checkpoint names an earlier file of OUT had (its t = 0.004 s checkpoint is step 20).
// That file must be the one kept, and checkpoint.latest must name it (before, the pruning removed it).
TEST(RestartOutput, LongerFlowStepKeepsItsNewestCheckpoint) {
  const std::string dir = fb::testing::scratch_dir("longer_step");
  const std::string ck = "-checkpoint_interval 0.001 -gas_amg_rebuild_interval 5 -checkpoint_keep 2 -output_dir " + dir;
  ASSERT_EQ(run_case(kCoupled + ck + " -run_time 0.002"), 0);
  run::RunSummary s;
  ASSERT_EQ(run_case(kCoupled + ck + " -run_time 0.004 -restart " + dir +
                         " -gas_flow_step 2e-4 -restart_accept gas_flow_step",
                     &s),
            0);
  EXPECT_NEAR(s.clock.t, 0.004, 1e-12);
  if (fb::testing::comm_rank() == 0) {
    const std::string latest = fb::testing::latest_checkpoint(dir);
    ASSERT_TRUE(fs::exists(latest)) << latest;
    double t = 0;
    hid_t f = H5Fopen(latest.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    hid_t a = H5Aopen_by_name(f, "/clock", "time", H5P_DEFAULT, H5P_DEFAULT);
    H5Aread(a, H5T_NATIVE_DOUBLE, &t);
    H5Aclose(a);
    H5Fclose(f);
    EXPECT_NEAR(t, 0.004, 1e-12);
    EXPECT_EQ(count_checkpoints(dir), 2);
  }
}

// A run refused at its set-up leaves OUT as it was: a misspelt option, or a run_time already reached, must not
// cost the snapshots or the pressure series (before, the removal came first and the check after).
TEST(RestartOutput, ARefusedRunLeavesOutAsItWas) {
  const std::string dir = fb::testing::scratch_dir("refused");
  ASSERT_EQ(run_case(kCoupled + kSnaps + "-checkpoint_interval 0.002 -checkpoint_keep 3 -run_time 0.004 -output_dir " +
                     dir),
            0);
  auto series = [&] {
    std::ifstream in(dir + "/pressure_series.csv");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const std::string before = fb::testing::comm_rank() == 0 ? series() : "";
  MPI_Barrier(PETSC_COMM_WORLD);
  // a new run into OUT (the restart misspelt) and a restart whose run_time is already behind it
  EXPECT_NE(restart_error(kCoupled + kSnaps + "-run_time 0.004 -output_dir " + dir + " -restrat " + dir), "(no error)");
  EXPECT_NE(restart_error(kCoupled + kSnaps + "-run_time 0.0015 -output_dir " + dir + " -restart " + dir +
                          "/checkpoint_000000020.h5"),
            "(no error)");
  if (fb::testing::comm_rank() == 0) {
    EXPECT_EQ(snapshot_times(dir).size(), 9u);
    EXPECT_EQ(series(), before);
  }
}
