// fluidbed-test: ranks=1,2,3 timeout=300 labels=io;mpi;restart
// Every kind of stop restarts bit for bit on the same rank count (issue 13): a signal arriving at an arbitrary
// step (off the gas solver's GAMG rebuild schedule, gas_amg_rebuild_interval 20, and off the 8-step signal
// agreement), and the end of a run whose length is no multiple of the schedule. Each interrupted-and-restarted run
// ends identical to one that was never stopped, and the restart says "bit for bit" only then. Checkpoints of the
// format before amg_matrix (fluidbed 0.1.0 as of issue 13) still restart. A signal to mpiexec itself stops the
// run with a checkpoint. On 3 ranks the default GAMG preconditioner is not bitwise reproducible after a rebuild
// (docs/gas.md), so the 3-rank runs use Jacobi, which keeps no state.
#include <hdf5.h>

#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "checkpoint_read.hpp"
#include "run_case.hpp"

using namespace fb;
using fb::testing::run_case;

namespace {
// 600 particles fluidized in an 8 mm box: flow step 1e-4 s, collisions and rebuilds in every interval
const std::string kCoupled = "-domain_lx 0.008 -domain_ly 0.008 -domain_lz 0.012 -grid_nx 6 -grid_ny 6 -grid_nz 9 "
                             "-bed_count 600 -bed_zmax 0.006 -bed_seed 5 -bed_velocity_rms 0.2 -gas_enabled "
                             "-gas_inflow_velocity 0.3 -pressure_ksp_rtol 1e-12 ";
const int kWidth = 35; // checkpoint state columns of a coupled run

std::string scene() { return kCoupled + (fb::testing::comm_size() >= 3 ? "-pressure_pc_type jacobi " : ""); }

// Everything the runs print, while the object lives (the restart's "bit for bit" line), still printed.
struct Capture : fb::testing::Capture {
  Capture() : fb::testing::Capture(true) {}
};

// What fluidbed 0.1.0 wrote before this issue: a checkpoint without the GAMG matrix.
void strip_amg_matrix(const std::string &path) {
  MPI_Barrier(PETSC_COMM_WORLD);
  if (fb::testing::comm_rank() == 0) {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    H5Ldelete(f, "/gas/amg_matrix", H5P_DEFAULT);
    H5Adelete_by_name(f, "/gas", "amg_rebuild_step", H5P_DEFAULT);
    H5Fclose(f);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
}

double max_diff(const std::vector<double> &a, const std::vector<double> &b) {
  double m = a.size() == b.size() ? 0.0 : 1e300;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

std::vector<double> final_state(const std::string &dir) {
  return fb::testing::read_particle_state(fb::testing::latest_checkpoint(dir));
}

// The uninterrupted run and the stopped-and-restarted one end in the same state, to the bit (rank 0 reads both).
void expect_same_end(const std::string &straight, const std::string &stopped) {
  if (fb::testing::comm_rank() != 0) return;
  auto a = final_state(straight), b = final_state(stopped);
  ASSERT_EQ(a.size(), 600u * kWidth);
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double))) << "max difference " << max_diff(a, b);
}

} // namespace

TEST(RestartSignal, SignalOffTheScheduleContinuesBitForBit) {
  const std::string straight = fb::testing::scratch_dir("sig_straight"), dir = fb::testing::scratch_dir("sig_stopped");
  ASSERT_EQ(run_case(scene() + "-run_time 0.006 -output_dir " + straight), 0);
  run::RunHooks hooks;
  hooks.after_macro_step = [](const fb::io::RunClock &c, dem::DemSystem &) {
    if (c.macro == 13) std::raise(SIGTERM); // 13: neither a rebuild step (20) nor an agreement step (8)
  };
  run::RunSummary s;
  ASSERT_EQ(run_case(scene() + "-run_time 0.006 -output_dir " + dir, &s, &hooks), 0);
  fb::io::RunOutput::signal_received = 0;
  EXPECT_GT(s.clock.macro, 13);
  EXPECT_LT(s.clock.macro, 60) << "the signal did not stop the run";
  run::RunSummary r;
  ASSERT_EQ(run_case(scene() + "-run_time 0.006 -output_dir " + dir + " -restart " + dir, &r), 0);
  EXPECT_EQ(r.clock.macro, 60);
  expect_same_end(straight, dir);
}

TEST(RestartSignal, EndOfRunOffTheScheduleContinuesBitForBit) {
  const std::string straight = fb::testing::scratch_dir("end_straight"), dir = fb::testing::scratch_dir("end_stopped");
  ASSERT_EQ(run_case(scene() + "-run_time 0.006 -output_dir " + straight), 0);
  ASSERT_EQ(run_case(scene() + "-run_time 0.0037 -output_dir " + dir), 0); // 37 flow steps: off the schedule
  ASSERT_EQ(run_case(scene() + "-run_time 0.006 -output_dir " + dir + " -restart " + dir), 0);
  expect_same_end(straight, dir);
}

// The same with gas_amg_reuse: interpolation (the coarse operators recomputed every step from the aggregates the
// restart rebuilt), the mode before whole-preconditioner reuse became the default.
TEST(RestartSignal, EndOfRunOffTheScheduleWithInterpolationReuse) {
  const std::string straight = fb::testing::scratch_dir("interp_straight"), dir = fb::testing::scratch_dir("interp_stopped");
  const std::string s = scene() + "-gas_amg_reuse interpolation ";
  ASSERT_EQ(run_case(s + "-run_time 0.006 -output_dir " + straight), 0);
  ASSERT_EQ(run_case(s + "-run_time 0.0037 -output_dir " + dir), 0);
  ASSERT_EQ(run_case(s + "-run_time 0.006 -output_dir " + dir + " -restart " + dir), 0);
  expect_same_end(straight, dir);
}

TEST(RestartSignal, CheckpointsOfTheFormerFormatStillRestart) {
  const std::string straight = fb::testing::scratch_dir("old_straight"), on = fb::testing::scratch_dir("old_on"),
                    off = fb::testing::scratch_dir("old_off");
  ASSERT_EQ(run_case(scene() + "-run_time 0.006 -output_dir " + straight), 0);
  ASSERT_EQ(run_case(scene() + "-run_time 0.004 -output_dir " + on), 0);   // 40 flow steps: on the schedule
  ASSERT_EQ(run_case(scene() + "-run_time 0.0037 -output_dir " + off), 0); // 37: off it
  strip_amg_matrix(fb::testing::latest_checkpoint(on));
  strip_amg_matrix(fb::testing::latest_checkpoint(off));
  {
    Capture c;
    ASSERT_EQ(run_case(scene() + "-run_time 0.006 -output_dir " + on + " -restart " + on), 0);
    if (fb::testing::comm_rank() == 0) { // PetscPrintf prints on rank 0
      EXPECT_NE(Capture::text().find("continues bit for bit"), std::string::npos) << Capture::text();
    }
  }
  {
    Capture c;
    ASSERT_EQ(run_case(scene() + "-run_time 0.006 -output_dir " + off + " -restart " + off), 0);
    const bool gamg = fb::testing::comm_size() < 3;
    if (fb::testing::comm_rank() == 0) {
      EXPECT_NE(Capture::text().find(gamg ? "continues to round-off" : "continues bit for bit"), std::string::npos)
          << Capture::text();
    }
  }
  if (fb::testing::comm_rank() == 0) {
    auto a = final_state(straight), b = final_state(on), c = final_state(off);
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double))) << "max difference " << max_diff(a, b);
    // off the schedule the pressure solves differ by the solver's tolerance (rtol 1e-12); collisions amplify
    // that over the 23 flow steps left (1.3e-9 measured on 1 rank): the trajectory must still be the same
    // one, 1e-6 m being 0.2 % of a diameter
    EXPECT_LT(max_diff(a, c), 1e-6);
  }
}

// The ways a user or a batch system stops a job (docs/install.md): SIGUSR1 to mpiexec, which Open MPI forwards to
// the ranks, and SIGTERM to the ranks themselves (what tools/run-series.sh and a batch system's scancel do).
// SIGTERM to mpiexec is not among them: Open MPI 4 forwards it but kills the ranks odls_base_sigkill_timeout (1 s)
// later, so whether the checkpoint is written depends on the machine's load; this test once failed so at load 14.
TEST(RestartSignal, SignalToMpiexecCheckpointsAndStops) {
  if (fb::testing::comm_size() != 1) GTEST_SKIP() << "runs mpiexec itself: once, from the 1-rank entry";
  const std::string dir = fb::testing::scratch_dir("mpiexec_signal");
  for (const char *sig : {"USR1", "TERM"}) {
    SCOPED_TRACE(sig);
    const std::string out = dir + "/" + sig, log = out + ".log";
    // USR1 goes to mpiexec, TERM to its children (the ranks); first wait for the first progress line (the
    // handlers are installed by then), then wait for mpiexec
    const std::string to = std::string(sig) == "USR1" ? "$pid" : "$(cat /proc/$pid/task/*/children)";
    const std::string cmd = std::string(FLUIDBED_MPIEXEC) + " -n 2 " + FLUIDBED_BIN_DIR +
                            "/fluidbed -domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 "
                            "-grid_nz 8 -bed_count 300 -run_time 10 -run_progress_interval 0.2 -output_dir " +
                            out + " > " + log + " 2>&1 & pid=$!; for i in $(seq 600); do grep -q '^step' " + log +
                            " && break; sleep 0.1; done; kill -" + sig + " " + to + "; wait $pid; cat " + log;
    std::string text;
    fb::testing::run_shell(cmd, &text);
    EXPECT_NE(text.find(std::string("received SIG") + sig), std::string::npos) << text;
    EXPECT_NE(text.find("stopped cleanly"), std::string::npos) << text;
    EXPECT_TRUE(std::filesystem::exists(out + "/checkpoint.latest")) << text;
    EXPECT_EQ(text.find("done: "), text.rfind("done: ")) << text;
  }
}
