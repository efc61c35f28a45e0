// fluidbed-test: ranks=1,2 timeout=120 labels=io;mpi;restart
// A full output disk (issue 13), as a user meets it: fluidbed on 1 and 2 ranks (the rank count of this entry)
// writes into a small tmpfs that fills during the run. Every rank stops with one message that names the file, the
// full disk and what to do; exit status 1, no PETSc traceback, no MPI_ABORT banner, no crash in MPI_Finalize, no
// hang; the last complete checkpoint stays named in checkpoint.latest, and after space is freed -restart
// continues from it. Also without the space claim (a disk another program fills while HDF5 writes: the write
// itself fails), and for pressure_series.csv and summary.json. Needs root (mount); skipped otherwise.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "checkpoint_read.hpp"
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/io/run_output.hpp"
#include "run_case.hpp"

using namespace fb;
using fb::testing::expect_clean_error;
using fb::testing::Outcome;

namespace {
// 600 particles fluidized in an 8 mm box: a checkpoint is 229 KB, a snapshot 73 KB
const std::string kCase = "-domain_lx 0.008 -domain_ly 0.008 -domain_lz 0.012 -grid_nx 6 -grid_ny 6 -grid_nz 9 "
                          "-bed_count 600 -bed_zmax 0.006 -bed_seed 5 -gas_enabled -gas_inflow_velocity 0.3 "
                          "-run_progress_interval 0 ";
const int kWidth = 35;   // checkpoint state columns of a coupled run
const int kTimeout = 40; // s: a run takes 2-5 s; a hang ends here (status 124)

bool is_rank0() { return fb::testing::comm_rank() == 0; }

// The other ranks wait for rank 0 without spinning (the machine's cores run rank 0's mpiexec).
void sleeping_barrier() {
  MPI_Request r;
  MPI_Ibarrier(PETSC_COMM_WORLD, &r);
  for (int done = 0; !done; usleep(10000)) MPI_Test(&r, &done, MPI_STATUS_IGNORE);
}

// A tmpfs of a given size at DIR for the test's lifetime (rank 0 mounts it); unmounted also when a test fails.
class SmallDisk : public ::testing::Test {
protected:
  void SetUp() override {
    dir_ = fb::testing::scratch_dir("disk_full") + "/" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    int ok = 0;
    std::string why = "not root";
    if (is_rank0()) {
      std::filesystem::create_directories(dir_);
      if (geteuid() == 0) ok = fb::testing::run_shell("mount -t tmpfs -o size=16k tmpfs " + dir_, &why) == 0;
    }
    MPI_Bcast(&ok, 1, MPI_INT, 0, PETSC_COMM_WORLD);
    mounted_ = ok;
    if (!ok) GTEST_SKIP() << "cannot mount a tmpfs (" << why << "): this test needs root";
  }
  void TearDown() override {
    if (mounted_ && is_rank0()) {
      std::string out;
      if (fb::testing::run_shell("umount " + dir_ + " || umount -l " + dir_, &out) != 0)
        ADD_FAILURE() << "umount " << dir_ << ": " << out;
    }
    sleeping_barrier();
  }
  // Empties the disk and sets its size (rank 0).
  void resize(const std::string &size, bool wipe = true) {
    std::string out;
    if (wipe) std::filesystem::remove_all(dir_ + "/run");
    ASSERT_EQ(fb::testing::run_shell("mount -o remount,size=" + size + " " + dir_, &out), 0) << out;
  }
  // fluidbed on this entry's rank count, writing into DIR/run
  Outcome run(const std::string &options, const std::string &env = "") {
    return fb::testing::run_mpiexec(std::string(FLUIDBED_BIN_DIR) + "/fluidbed " + kCase + options + " -output_dir " +
                                        out(),
                                    fb::testing::comm_size(), "", kTimeout, env);
  }
  std::string out() const { return dir_ + "/run"; }
  std::string latest() const {
    std::ifstream in(out() + "/checkpoint.latest");
    std::string s;
    in >> s;
    return s;
  }
  // fb::run_main's clean error, and none of the ways the full disk used to end
  void expect_clean(const Outcome &o, const std::string &what) {
    EXPECT_NE(o.status, 124) << "the run hung (ended by the " << kTimeout << "-s timeout): " << o.text;
    expect_clean_error(o, "fluidbed", what);
    for (const char *bad : {"Segmentation", "signal 11", "core dumped", "HDF5-DIAG"})
      EXPECT_EQ(o.text.find(bad), std::string::npos) << bad << " in: " << o.text;
  }
  void expect_no_partial_files() {
    for (const auto &e : std::filesystem::directory_iterator(out()))
      EXPECT_NE(e.path().extension().string(), ".part") << "a partial file is left: " << e.path();
  }
  std::string dir_;
  bool mounted_ = false;
};

#define EXPECT_MENTIONS(text, what) EXPECT_NE((text).find(what), std::string::npos) << "expected '" << (what) << "' in: " << (text)

// the checkpoint checkpoint.latest names is complete: the format attribute and every particle's state
void expect_readable_checkpoint(const std::string &path) {
  fb::h5::File f;
  ASSERT_EQ(f.open_read(PETSC_COMM_SELF, path), 0) << path;
  std::string format;
  ASSERT_EQ(fb::h5::read_attribute(f, "/", "format", &format), 0);
  EXPECT_EQ(format, fb::io::kCheckpointFormat);
  ASSERT_EQ(f.close(), 0);
  EXPECT_EQ(fb::testing::read_particle_state(path).size(), 600u * kWidth);
}
} // namespace

// The second checkpoint (t = 2 ms) does not fit: refused before HDF5 writes, the first one kept, and a restart
// after space is freed continues from it to the end.
TEST_F(SmallDisk, ACheckpointThatDoesNotFitStopsEveryRankAndARestartContinues) {
  if (is_rank0()) {
    resize("400k");
    const Outcome o = run("-run_time 0.004 -checkpoint_interval 0.002");
    expect_clean(o, "'" + out() + "/checkpoint_000000040.h5.part'");
    EXPECT_MENTIONS(o.text, "No space left on device");
    EXPECT_MENTIONS(o.text, "-output_dir");
    EXPECT_MENTIONS(o.text, "checkpoint.latest names it");
    EXPECT_MENTIONS(o.text, "continue with -restart " + out() + "/checkpoint_000000020.h5");
    EXPECT_EQ(latest(), "checkpoint_000000020.h5");
    expect_readable_checkpoint(out() + "/" + latest());
    expect_no_partial_files();

    resize("2M", false); // space freed
    const Outcome r = run("-run_time 0.004 -checkpoint_interval 0.002 -restart " + out());
    EXPECT_EQ(r.status, 0) << r.text;
    EXPECT_MENTIONS(r.text, "continues bit for bit");
    EXPECT_EQ(latest(), "checkpoint_000000040.h5");
    expect_readable_checkpoint(out() + "/" + latest());
  }
  sleeping_barrier();
}

// Without the space claim the disk fills while HDF5 writes the checkpoint: the failed write is agreed on, the file
// abandoned (no crash in MPI_Finalize, no hang) and removed.
TEST_F(SmallDisk, AWriteThatFailsInsideHdf5StopsCleanly) {
  if (is_rank0()) {
    resize("400k");
    const Outcome o = run("-run_time 0.004 -checkpoint_interval 0.002", "FLUIDBED_IO_RESERVE=0");
    expect_clean(o, "HDF5 file '" + out() + "/checkpoint_000000040.h5.part'");
    EXPECT_MENTIONS(o.text, "no space left on the device");
    EXPECT_MENTIONS(o.text, "checkpoint.latest names it");
    EXPECT_EQ(latest(), "checkpoint_000000020.h5");
    expect_readable_checkpoint(out() + "/" + latest());
    expect_no_partial_files();
  }
  sleeping_barrier();
}

// A snapshot that does not fit, before any checkpoint: the message says so.
TEST_F(SmallDisk, ASnapshotThatDoesNotFitSaysNoCheckpointIsComplete) {
  if (is_rank0()) {
    resize("300k");
    const Outcome o = run("-run_time 0.004 -output_interval 0.0005");
    expect_clean(o, "'" + out() + "/snap_000003.h5.part'");
    EXPECT_MENTIONS(o.text, "No space left on device");
    EXPECT_MENTIONS(o.text, "No checkpoint of this run is complete yet");
    EXPECT_TRUE(std::filesystem::exists(out() + "/snap_000002.h5"));
    expect_no_partial_files();
  }
  sleeping_barrier();
}

// pressure_series.csv (long rows: 8 probes) fills the disk: a warning, the file cut back to its last complete row, the run goes on;
// then summary.json cannot be written: the error.
TEST_F(SmallDisk, ThePressureSeriesStopsAtARowAndTheSummaryFails) {
  if (is_rank0()) {
    resize("4k");
    const Outcome o = run("-run_time 0.004 -output_pressure_probes 8 -checkpoint_at_end false");
    expect_clean(o, "cannot write the run summary '" + out() + "/summary.json' (No space left on device)");
    EXPECT_MENTIONS(o.text, "WARNING: cannot write " + out() + "/pressure_series.csv");
    EXPECT_MENTIONS(o.text, "the pressure series stops at its last complete row");
    std::ifstream in(out() + "/pressure_series.csv");
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string csv = ss.str();
    ASSERT_FALSE(csv.empty());
    EXPECT_EQ(csv.back(), '\n') << "a partial last row";
    size_t rows = 0;
    long columns = -1; // every row as many as the header (t, dp_bed, the probes)
    for (std::string line; std::getline(ss, line);) {
      if (line.empty() || line[0] == '#') continue;
      const long c = std::count(line.begin(), line.end(), ',');
      if (line[0] == 't') {
        columns = c;
        continue;
      }
      ++rows;
      EXPECT_EQ(c, columns) << line;
    }
    EXPECT_GT(rows, 3u);
  }
  sleeping_barrier();
}
