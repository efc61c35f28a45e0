// fluidbed-test: ranks=1,2,3 timeout=60 labels=io
// Runs the mixing analysis cannot use: snapshots out of time order or duplicated, a particle count that changes,
// a truncated snapshot, an empty or missing directory, windows with too few samples, a non-finite position,
// misspelt options, a window stride below the snapshot interval or windows that would start at one snapshot, a
// PDF of too many bins, an output directory that cannot be one, snapshots of two runs in one directory. Each stops
// with a message naming the file (or option) and what is wrong.
#include "test_mixing_support.hpp"

#include <hdf5.h>
#include <unistd.h>

#include <fstream>
#include <functional>

using namespace fb::analysis::mixing;
using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;
using fb::testing::ScopedOptions;
using fb::testing::mixing::Held;
using fb::testing::mixing::TempDir;

namespace {

// A small valid run: S snapshots 0.1 s apart, N particles; `tweak` may change the particles of snapshot j,
// `params_of` give snapshot j its /parameters (none by default).
PetscErrorCode write_run(const std::string &dir, int S, int64_t N,
                         const std::function<void(int, Held &, int64_t &)> &tweak = nullptr,
                         const std::function<fb::io::ParamList(int)> &params_of = nullptr) {
  PetscFunctionBeginUser;
  fb::Box box;
  box.hi = {1, 1, 1};
  fb::io::SnapshotSeries series;
  PetscCall(series.open(PETSC_COMM_WORLD, dir));
  for (int j = 0; j < S; ++j) {
    Held h;
    int64_t n = N;
    h.deal(n, 40 + j);
    for (size_t i = 0; i < h.id.size(); ++i)
      for (int d = 0; d < 3; ++d) h.x[d][i] = 0.05 + 0.9 * ((h.id[i] * 7 + j * 3 + d) % 11) / 10.0;
    if (tweak) tweak(j, h, n);
    PetscCall(series.write(0.1 * j, 10 * j, h.view(n), nullptr, params_of ? params_of(j) : fb::io::ParamList{},
                           nullptr, &box));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

void set_time(const std::string &path, double t) {
  MPI_Barrier(PETSC_COMM_WORLD);
  if (comm_rank() == 0) {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t a = H5Aopen(f, "time", H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_DOUBLE, &t);
    H5Aclose(a);
    H5Fclose(f);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
}

// One window over the whole 8-snapshot run (the defaults would give windows of one or two snapshots).
Options quiet() {
  Options o;
  o.verbose = false, o.plot = false;
  o.windows.start = 0.0, o.windows.length = 0.7, o.windows.stride = 1.0;
  return o;
}

// The analysis must fail on every rank with a message containing each of `parts`.
void expect_fails(const std::string &dir, const Options &o, const std::vector<std::string> &parts) {
  RunResult r;
  PetscErrorCode ierr = expect_petsc_error([&] { return analyse_run(PETSC_COMM_WORLD, dir, o, &r); });
  EXPECT_TRUE(all_ranks(ierr != 0)) << "analysis of '" << dir << "' did not fail";
  for (const auto &p : parts) EXPECT_NE(last_error_message().find(p), std::string::npos) << p << " in: " << last_error_message();
}

} // namespace

TEST(MixingBadInput, SnapshotOutOfTimeOrder) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16), 0);
  RunResult ok;
  ASSERT_EQ(analyse_run(PETSC_COMM_WORLD, run, quiet(), &ok), 0); // fine before the damage
  set_time(run + "/snap_000003.h5", 0.45);                         // later than snap_000004 (t = 0.4)
  expect_fails(run, quiet(), {"snapshots out of time order", run + "/snap_000003.h5", run + "/snap_000004.h5"});
}

TEST(MixingBadInput, DuplicatedSnapshotTime) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16), 0);
  set_time(run + "/snap_000005.h5", 0.4);
  expect_fails(run, quiet(), {"have the same time", run + "/snap_000004.h5", run + "/snap_000005.h5"});
}

TEST(MixingBadInput, ParticleCountChanges) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  // Snapshot 5 has one particle fewer (the highest id is dropped, so it is still a valid snapshot).
  ASSERT_EQ(write_run(run, 8, 16,
                      [](int j, Held &h, int64_t &n) {
                        if (j != 5) return;
                        n = 15;
                        for (size_t i = 0; i < h.id.size(); ++i)
                          if (h.id[i] == 15) {
                            h.id.erase(h.id.begin() + i);
                            for (int d = 0; d < 3; ++d)
                              h.x[d].erase(h.x[d].begin() + i), h.v[d].erase(h.v[d].begin() + i),
                                  h.w[d].erase(h.w[d].begin() + i);
                            break;
                          }
                      }),
            0);
  expect_fails(run, quiet(), {"particle count changes from 16", "to 15", run + "/snap_000005.h5"});
}

TEST(MixingBadInput, TruncatedSnapshotInTheRun) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16), 0);
  const std::string victim = run + "/snap_000006.h5";
  MPI_Barrier(PETSC_COMM_WORLD);
  if (comm_rank() == 0) {
    EXPECT_EQ(truncate(victim.c_str(), 1000), 0);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  expect_fails(run, quiet(), {victim, "truncated"});
}

TEST(MixingBadInput, EmptyAndMissingDirectories) {
  TempDir tmp;
  expect_fails(tmp.path, quiet(), {tmp.path, "holds no snapshots"});
  expect_fails(tmp.path + "/nope", quiet(), {tmp.path + "/nope", "cannot be read"});
}

TEST(MixingBadInput, WindowWithTooFewSnapshots) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16), 0);
  Options o = quiet();
  o.windows.start = 0.0, o.windows.length = 0.3; // 4 samples
  expect_fails(run, o, {run, "holds only 4 snapshot(s)", "-mixing_window_length"});
  o.windows.length = 5.0;
  expect_fails(run, o, {"no window fits"});
}

TEST(MixingBadInput, NonFinitePosition) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16,
                      [](int j, Held &h, int64_t &) {
                        for (size_t i = 0; i < h.id.size(); ++i)
                          if (j == 2 && h.id[i] == 9) h.x[1][i] = NAN;
                      }),
            0);
  expect_fails(run, quiet(), {run + "/snap_000002.h5", "particle 9 has position", "nan"});
}

TEST(MixingBadInput, MisspeltOptionsAndDirections) {
  Options o;
  {
    ScopedOptions so("-mixing_windw_length 2");
    char prog[] = "fluidbed-mixing", dir[] = "runA";
    char *argv[] = {prog, dir, nullptr};
    PetscErrorCode ierr = expect_petsc_error([&] { return options_from_command_line(PETSC_COMM_WORLD, 2, argv, &o); });
    EXPECT_NE(ierr, 0);
    EXPECT_NE(last_error_message().find("unknown option(s) -mixing_windw_length"), std::string::npos)
        << last_error_message();
  }
  {
    ScopedOptions so("-mixing_directions x,w");
    char prog[] = "fluidbed-mixing";
    char *argv[] = {prog, nullptr};
    PetscErrorCode ierr = expect_petsc_error([&] { return options_from_command_line(PETSC_COMM_WORLD, 1, argv, &o); });
    EXPECT_NE(ierr, 0);
    EXPECT_NE(last_error_message().find("unknown direction 'w'"), std::string::npos) << last_error_message();
  }
  {
    // Positional directories, -run (repeated and comma lists) and window options all arrive.
    ScopedOptions so("-mixing_window_length 1.5 -mixing_directions z -mixing_out res");
    char prog[] = "fluidbed-mixing", a[] = "runA", b[] = "runB", r1[] = "-run", c[] = "runC,runD", r2[] = "-run",
         e[] = "runE";
    char *argv[] = {prog, a, b, r1, c, r2, e, nullptr};
    Options q;
    ASSERT_EQ(options_from_command_line(PETSC_COMM_WORLD, 7, argv, &q), 0);
    EXPECT_EQ(q.runs, (std::vector<std::string>{"runA", "runB", "runC", "runD", "runE"}));
    EXPECT_EQ(q.windows.length, 1.5);
    EXPECT_EQ(q.directions, (std::array<bool, 3>{false, false, true}));
    EXPECT_EQ(q.out_dir, "res");
  }
  std::vector<RunResult> res;
  Options none = quiet();
  PetscErrorCode ierr = expect_petsc_error([&] { return run_tool(PETSC_COMM_WORLD, none, &res); });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find("no run given"), std::string::npos);
}

// A stride far below the snapshot interval made ~10^9 windows (no output for minutes, then std::bad_alloc); with
// -mixing_windows 3 it made three windows that all started at the same snapshot and were averaged as if
// independent (standard error 0). The stride is measured against the snapshots' own spacing before any window is
// made.
TEST(MixingBadInput, WindowStrideShorterThanTheSnapshotInterval) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16), 0);
  Options o = quiet();
  o.windows.length = 0.5, o.windows.stride = 1e-12, o.windows.max_count = 3;
  expect_fails(run, o, {run, "-mixing_window_stride 1e-12", "shorter than the snapshot interval", "0.1 s"});
  o.windows.stride = 0.099;
  expect_fails(run, o, {"-mixing_window_stride 0.099", "0.1 s"});
}

// Without -mixing_windows the same strides asked for every window that fits (10^9 at 1e-12): refused as quickly.
TEST(MixingBadInput, WindowStrideShorterThanTheSnapshotIntervalWithoutACount) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16), 0);
  Options o = quiet();
  o.windows.length = 0.5;
  for (double stride : {1e-12, 1e-6}) {
    o.windows.stride = stride;
    expect_fails(run, o, {"-mixing_window_stride", "shorter than the snapshot interval"});
  }
}

// A stride of exactly one snapshot interval is the finest the series allows: every window starts one snapshot
// after the previous one.
TEST(MixingBadInput, AStrideOfOneSnapshotIntervalGivesDistinctWindows) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16), 0);
  Options o = quiet();
  o.windows.length = 0.5, o.windows.stride = 0.1;
  RunResult r;
  ASSERT_EQ(analyse_run(PETSC_COMM_WORLD, run, o, &r), 0);
  ASSERT_EQ(r.windows.size(), 3u); // 0-0.5, 0.1-0.6, 0.2-0.7
  ASSERT_EQ(r.fits.size(), 9u);
  for (int w = 0; w < 3; ++w) {
    EXPECT_NEAR(r.fits[3 * w].t_start, 0.1 * w, 1e-12);
    EXPECT_EQ(r.fits[3 * w].t.size(), 6u);
  }
}

// Where snapshots are missing, windows a stride apart can still land on the same first snapshot: refused, naming
// the windows, rather than fitting one window's samples twice.
TEST(MixingBadInput, WindowsThatWouldStartAtTheSameSnapshot) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 12, 16), 0);
  MPI_Barrier(PETSC_COMM_WORLD);
  if (comm_rank() == 0) {
    EXPECT_EQ(unlink((run + "/snap_000002.h5").c_str()), 0); // t = 0.2 s is missing
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  Options o = quiet();
  o.windows.length = 0.6, o.windows.stride = 0.1; // the median interval is still 0.1 s
  expect_fails(run, o, {run, "windows 2 and 3", "0.2 s and 0.3 s", "t = 0.3 s", "-mixing_window_stride 0.1"});
}

// -mixing_pdf_bins 2000000000 asked for a 16-GB histogram; the option's range refuses it on the command line and
// the analysis refuses it from Options as well.
TEST(MixingBadInput, TooManyPdfBins) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16), 0);
  Options o = quiet();
  o.pdf_bins = 2000000000;
  expect_fails(run, o, {"-mixing_pdf_bins 2000000000", "100000"});
}

// -mixing_out naming an existing file ran the whole analysis and only then failed, without naming the option.
TEST(MixingBadInput, OutputDirectoryThatIsAFile) {
  TempDir tmp;
  const std::string file = tmp.path + "/afile";
  MPI_Barrier(PETSC_COMM_WORLD);
  if (comm_rank() == 0) std::ofstream(file) << "not a directory\n";
  MPI_Barrier(PETSC_COMM_WORLD);
  for (const std::string &out : {file, file + "/gas2/deeper"}) {
    Options o = quiet();
    o.out_dir = out;
    o.runs = {tmp.path + "/nope"}; // the output is checked first: the missing run is not what stops
    std::vector<RunResult> res;
    const PetscErrorCode ierr = expect_petsc_error([&] { return run_tool(PETSC_COMM_WORLD, o, &res); });
    EXPECT_TRUE(all_ranks(ierr != 0));
    const std::string m = last_error_message();
    EXPECT_NE(m.find("-mixing_out '" + out + "'"), std::string::npos) << m;
    EXPECT_NE(m.find("'" + file + "' is not a directory"), std::string::npos) << m;
    EXPECT_EQ(m.find("nope"), std::string::npos) << m;
  }
  // a directory that does not exist yet is made, however deep
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16), 0);
  Options o = quiet();
  o.out_dir = tmp.path + "/new/deep/out";
  o.runs = {run};
  o.bubbles.enabled = o.spectrum.enabled = o.pictures.enabled = false;
  std::vector<RunResult> res;
  ASSERT_EQ(run_tool(PETSC_COMM_WORLD, o, &res), 0);
  EXPECT_TRUE(all_ranks(access((o.out_dir + "/t95_summary.csv").c_str(), R_OK) == 0));
}

// Two runs with different physics writing into one directory (a new run over an old one's files) were analysed
// as one. The model keys of every snapshot must agree with the first file's.
TEST(MixingBadInput, SnapshotsOfTwoRunsInOneDirectory) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16, nullptr,
                      [](int j) {
                        return fb::io::ParamList{{"dem_e_n", j < 5 ? "0.5" : "0.8"},
                                                 {"gas_pressure", "100000"},
                                                 {"run_time", "10"}};
                      }),
            0);
  expect_fails(run, quiet(),
               {"snap_000005.h5 has dem_e_n = 0.8, snap_000000.h5 0.5: two runs wrote into '" + run +
                "'; give the directory of one run"});
  // each section of the model: domain_, gas_, grid_, bed_count
  for (const char *key : {"domain_lx", "gas_pressure", "grid_nz", "bed_count"}) {
    const std::string k = key, r = tmp.path + "/run_" + k;
    ASSERT_EQ(write_run(r, 8, 16, nullptr,
                        [&](int j) { return fb::io::ParamList{{k, j == 7 ? "2" : "1"}, {"dem_e_n", "0.9"}}; }),
              0);
    expect_fails(r, quiet(), {"snap_000007.h5 has " + k + " = 2, snap_000000.h5 1", "two runs wrote into"});
  }
}

// What a restart continuing the same run writes may differ: run control (run_time, restart, output_dir), the
// numerical keys a restart may change (dem_skin), a model key its restart_accept lists, the staged workflows'
// gas_enabled (settle, then fluidize) and dem_frozen, keys an older version did not write, and the spelling of a
// number.
TEST(MixingBadInput, ARestartOfTheSameRunIsOneRun) {
  TempDir tmp;
  const std::string run = tmp.path + "/run";
  ASSERT_EQ(write_run(run, 8, 16, nullptr,
                      [](int j) {
                        fb::io::ParamList p{{"dem_e_n", j < 4 ? "0.5" : "5e-1"},
                                            {"dem_skin", j < 4 ? "0.2" : "0.3"},
                                            // a change the restart accepted, and the staged workflows' switches
                                            {"dem_kn", j < 4 ? "200" : "400"},
                                            {"restart_accept", j < 4 ? "" : "dem_diameter,dem_kn"},
                                            {"gas_enabled", j < 2 ? "false" : "true"},
                                            // across that switch (settle, then fluidize) the gas and the floor
                                            {"dem_floor_height", j < 2 ? "-1" : "0"},
                                            {"gas_inflow_velocity", j < 2 ? "0.1" : "0.3"},
                                            {"dem_frozen", j < 6 ? "false" : "true"},
                                            {"run_time", j < 4 ? "10" : "20"},
                                            {"restart", j < 4 ? "" : "out/run"}};
                        if (j >= 4) p.push_back({"gas_new_key", "1"});
                        return p;
                      }),
            0);
  RunResult r;
  EXPECT_EQ(analyse_run(PETSC_COMM_WORLD, run, quiet(), &r), 0);
}
