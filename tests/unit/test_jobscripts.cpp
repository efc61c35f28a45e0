// fluidbed-test: ranks=1 timeout=180 labels=jobscripts
// The cluster scripts (jobscripts/, docs/jobscripts.md): every script passes `bash -n`; the driver's dry run
// prints the submissions it would make (five seed cases, restart chains when the estimate passes the queue's
// limit, SLURM and PBS, strong and weak scaling points) and refuses bad arguments; the job scripts themselves,
// run outside a batch system on a small granular scene, forward the pre-limit signal to fluidbed, which
// writes a checkpoint and stops, and the next link of the chain restarts from it and finishes; collect.sh turns
// the runs' summaries (summary.json) into a scaling table.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "run_case.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;

namespace {
const std::string kSrc = FLUIDBED_SOURCE_DIR;

int sh(const std::string &cmd, std::string *out) { return fb::testing::run_shell(cmd, out, kSrc); }

int count(const std::string &s, const std::string &what) {
  int n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

std::string slurp(const std::string &path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string fluidbed_binary() {
  // tests live in BUILD/tests, the solver in BUILD/bin
  return (fs::canonical("/proc/self/exe").parent_path().parent_path() / "bin" / "fluidbed").string();
}
} // namespace

TEST(Jobscripts, EveryScriptPassesBashSyntaxCheck) {
  int checked = 0;
  for (const auto &e : fs::recursive_directory_iterator(kSrc + "/jobscripts")) {
    const std::string p = e.path().string();
    if (!e.is_regular_file() || !(p.ends_with(".sh") || p.ends_with(".sbatch") || p.ends_with(".pbs"))) continue;
    std::string out;
    EXPECT_EQ(sh("bash -n '" + p + "'", &out), 0) << p << ":\n" << out;
    ++checked;
  }
  EXPECT_GE(checked, 5); // submit.sh, lib.sh, collect.sh, slurm/fluidbed.sbatch, pbs/fluidbed.pbs
  EXPECT_NE(slurp(kSrc + "/jobscripts/slurm/fluidbed.sbatch").find("#SBATCH --signal=B:USR1@300"), std::string::npos);
}

TEST(Jobscripts, DryRunPrintsTheSubmissions) {
  std::string out;
  // the five seed cases, one job each at the defaults (64 ranks, 24 h limit)
  ASSERT_EQ(sh("bash jobscripts/submit.sh --dry-run --scheduler slurm seed", &out), 0) << out;
  EXPECT_EQ(count(out, "[dry-run] sbatch"), 5) << out;
  for (const char *c : {"01", "02", "04", "08", "16"})
    EXPECT_NE(out.find(std::string("FB_CASE=cases/seed_") + c + "bar.yaml"), std::string::npos) << c << "\n" << out;
  EXPECT_NE(out.find("--ntasks=64"), std::string::npos);
  EXPECT_NE(out.find("-partition_map metis"), std::string::npos);
  EXPECT_EQ(count(out, "--dependency"), 0);
  // a 1-hour queue limit turns a run into a restart chain of dependent jobs
  ASSERT_EQ(sh("bash jobscripts/submit.sh --dry-run --scheduler slurm --max-walltime 1:00:00 seed --cases 16 --ranks 32",
               &out), 0) << out;
  const int links = count(out, "[dry-run] sbatch");
  EXPECT_GT(links, 1) << out;
  EXPECT_EQ(count(out, "--dependency=afterany:"), links - 1) << out;
  EXPECT_NE(out.find("--time=1:00:00"), std::string::npos) << out;
  // PBS
  ASSERT_EQ(sh("bash jobscripts/submit.sh --dry-run --scheduler pbs --max-walltime 2:00:00 seed --cases 04", &out), 0) << out;
  EXPECT_GE(count(out, "[dry-run] qsub"), 1) << out;
  EXPECT_NE(out.find("walltime="), std::string::npos) << out;
  EXPECT_NE(out.find("FB_WALL="), std::string::npos) << out;
  EXPECT_NE(out.find("pbs/fluidbed.pbs"), std::string::npos) << out;
  // strong scaling: ranks x maps points with -log_view
  ASSERT_EQ(sh("bash jobscripts/submit.sh --dry-run --scheduler slurm strong --case cases/seed_01bar.yaml "
               "--ranks 8,16,32 --run-time 0.05", &out), 0) << out;
  EXPECT_EQ(count(out, "[dry-run] sbatch"), 6) << out;
  EXPECT_EQ(count(out, "-log_view"), 6);
  EXPECT_EQ(count(out, "-partition_map metis"), 3);
  EXPECT_NE(out.find("strong/seed_01bar_np32_dmda"), std::string::npos) << out;
  // weak scaling: the cross-section and the bed grow with the ranks
  ASSERT_EQ(sh("bash jobscripts/submit.sh --dry-run --scheduler slurm weak --case cases/scaled_01bar.yaml "
               "--ranks 1,2,4 --maps dmda", &out), 0) << out;
  EXPECT_EQ(count(out, "[dry-run] sbatch"), 3) << out;
  EXPECT_NE(out.find("-domain_lx 0.01 -domain_ly 0.005 -grid_nx 8 -grid_ny 4 -bed_count 4576"), std::string::npos) << out;
  EXPECT_NE(out.find("-domain_lx 0.01 -domain_ly 0.01 -grid_nx 8 -grid_ny 8 -bed_count 9152"), std::string::npos) << out;
  // local (this machine, no batch system): the point runner, repeats interleaved
  ASSERT_EQ(sh("bash jobscripts/submit.sh --dry-run --scheduler local --repeats 2 strong --case cases/scaled_01bar.yaml "
               "--ranks 1,2 --maps dmda", &out), 0) << out;
  EXPECT_EQ(count(out, "jobscripts/local/run-point.sh"), 4) << out;
  EXPECT_LT(out.find("np2_dmda_r1"), out.find("np1_dmda_r2")) << "repeats must alternate:\n" << out;
  // bad input is refused with a message
  EXPECT_NE(sh("bash jobscripts/submit.sh --dry-run seed --bogus", &out), 0);
  EXPECT_NE(out.find("unknown argument"), std::string::npos) << out;
  EXPECT_NE(sh("bash jobscripts/submit.sh --dry-run seed --cases 03", &out), 0);
  EXPECT_NE(sh("bash jobscripts/submit.sh --dry-run strong --ranks 2", &out), 0);
  EXPECT_NE(out.find("--case"), std::string::npos) << out;
}

namespace {
// Starts a job script as the batch system would (its own process), sends it `sig` once fluidbed has set up
// (sig 0: none), waits for it. Returns its exit status.
int run_job(const std::string &script, const std::vector<std::string> &vars, int sig, const std::string &log) {
  std::vector<std::string> args = {"env", "-i", "PATH=" + std::string(getenv("PATH") ? getenv("PATH") : "/usr/bin:/bin"),
                                   "OMPI_ALLOW_RUN_AS_ROOT=1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1",
                                   "OMPI_MCA_btl_vader_single_copy_mechanism=none", "FB_SRC=" + kSrc};
  args.insert(args.end(), vars.begin(), vars.end());
  args.push_back("bash");
  args.push_back(kSrc + "/" + script);
  std::vector<char *> argv;
  for (auto &a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid == 0) {
    execvp("env", argv.data());
    _exit(127);
  }
  if (sig) { // once fluidbed has set up (its start-up lines are in the log), the "batch system" signals the job
    for (int i = 0; i < 600 && slurp(log).find("checkpoints in") == std::string::npos; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    kill(pid, sig);
  }
  int st = 0;
  waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
} // namespace

TEST(Jobscripts, RestartChainThroughThePreLimitSignal) {
  const std::string bin = fluidbed_binary();
  ASSERT_TRUE(fs::exists(bin)) << bin;
  // 500 particles falling in the settle scene: long enough to be signalled in the middle
  const std::string scene = "-bed_count 500 -run_progress_interval 0 -output_interval 0";
  for (const std::string sched : {"slurm", "pbs"}) {
    const std::string out = fb::testing::scratch_dir("jobscripts_" + sched);
    fs::remove_all(out);
    const std::string script = sched == "slurm" ? "jobscripts/slurm/fluidbed.sbatch" : "jobscripts/pbs/fluidbed.pbs";
    const std::string log = out + "/fluidbed.log";
    std::vector<std::string> vars = {"FB_CASE=cases/settle.yaml", "FB_OUT=" + out, "FB_BIN=" + bin, "FB_LAUNCH="};
    // link 1: stopped before its limit. SLURM: the batch shell gets SIGUSR1 (--signal=B:USR1@300) and forwards
    // it; PBS: the script's own clock (timeout) signals fluidbed, here after half of a 6 s "wall time".
    auto v1 = vars;
    v1.push_back("FB_OPTS=" + scene + " -run_time 0.5");
    if (sched == "pbs") v1.push_back("FB_WALL=6");
    EXPECT_EQ(run_job(script, v1, sched == "slurm" ? SIGUSR1 : 0, log), 0) << slurp(log);
    std::string text = slurp(log);
    EXPECT_NE(text.find("received SIGUSR1"), std::string::npos) << sched << ":\n" << text;
    EXPECT_TRUE(fs::exists(out + "/checkpoint.latest")) << sched;
    EXPECT_FALSE(fs::exists(out + "/FINISHED")) << sched << ": a signalled run is not finished";
    // link 2: restarts from the checkpoint and finishes (2 ms past the stop, so the test stays short)
    const size_t at = text.find("received SIGUSR1 at t = ");
    ASSERT_NE(at, std::string::npos);
    const double t_stop = std::stod(text.substr(at + 24));
    auto v2 = vars;
    v2.push_back("FB_OPTS=" + scene + " -run_time " + std::to_string(t_stop + 0.002));
    EXPECT_EQ(run_job(script, v2, 0, log), 0) << slurp(log);
    text = slurp(log);
    EXPECT_NE(text.find("-restart " + out), std::string::npos) << sched << ":\n" << text;
    EXPECT_NE(text.find("restart: "), std::string::npos) << sched << ":\n" << text;
    EXPECT_TRUE(fs::exists(out + "/FINISHED")) << sched << ":\n" << text;
    // the second link continued the run (it did steps of its own) and reached the end: its summary says so
    std::string summary;
    EXPECT_EQ(sh("/usr/bin/python3 -c 'import json, sys; d = json.load(open(sys.argv[1])); "
                 "print(d[\"time\"][\"steps\"], d[\"finished\"], d[\"time\"][\"start_s\"] > 0)' " + out +
                     "/summary.json",
                 &summary),
              0)
        << summary;
    int steps = 0;
    char finished[8] = "", restarted[8] = "";
    ASSERT_EQ(std::sscanf(summary.c_str(), "%d %7s %7s", &steps, finished, restarted), 3) << summary;
    EXPECT_GT(steps, 0) << "the second link must continue the run:\n" << text;
    EXPECT_STREQ(finished, "True") << summary;
    EXPECT_STREQ(restarted, "True") << summary;
    // link 3: nothing left to do
    std::string o;
    EXPECT_EQ(sh("FB_CASE=cases/settle.yaml FB_OUT=" + out + " bash " + script, &o), 0);
    EXPECT_NE(o.find("nothing to do"), std::string::npos) << o;
  }
}

TEST(Jobscripts, CollectMakesTheScalingTable) {
  // two finished runs of a scaling study (1 and 2 ranks, the DMDA map, -log_view): the table has both and the
  // efficiency from the -log_view totals; a third point without a summary (unfinished) is reported and left out
  const std::string dir = fb::testing::scratch_dir("jobscripts_collect");
  fs::remove_all(dir);
  for (const char *p : {"/p1", "/p2", "/p4"}) fs::create_directories(dir + p);
  auto write = [](const std::string &path, int ranks, double secs) {
    std::ofstream f(path);
    f << "{\"format\": \"fluidbed-run-summary-1\", \"case\": {\"name\": \"scaled_01bar\", \"file\": null}, "
      << "\"ranks\": " << ranks << ", \"finished\": true, "
      << "\"time\": {\"steps\": 26000, \"end_s\": 0.7}, \"wall_s\": " << 0.9 * secs << ", "
      << "\"throughput\": {\"particle_steps_per_s\": 8.29e6}, "
      << "\"particles\": {\"count\": 7720, \"owned_min\": " << 7720 / ranks << ", \"owned_max\": " << 7720 / ranks
      << ", \"ghosts\": 0}, \"partition\": {\"map\": \"dmda\", \"rebalances\": 0}, \"log_view\": true, "
      << "\"stages\": {\"DEM\": {\"avg_s\": " << 0.8 * secs << ", \"max_s\": " << 0.8 * secs << "}}, "
      << "\"stages_total_s\": " << secs << "}\n";
  };
  write(dir + "/p1/summary.json", 1, 24.0);
  write(dir + "/p2/summary.json", 2, 15.0);
  std::ofstream(dir + "/p4/fluidbed.log") << "fluidbed 0.1.0 | case 'scaled_01bar' (cases/scaled_01bar.yaml) | 4 ranks\n";
  std::string out;
  ASSERT_EQ(sh("bash jobscripts/collect.sh " + dir, &out), 0) << out;
  EXPECT_NE(out.find("| scaled_01bar | DMDA | strong | 2 | 7720 |"), std::string::npos) << out;
  EXPECT_NE(out.find("| 1.60 | 0.80 |"), std::string::npos) << out; // speed-up 24/15, efficiency 0.8
  EXPECT_NE(out.find("| 19.2 |"), std::string::npos) << out;         // the DEM stage of the 1-rank run
  EXPECT_NE(out.find("p4/summary.json (the run has not finished"), std::string::npos) << out;
  EXPECT_EQ(out.find("| 4 |"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(dir + "/scaling.csv"));
  EXPECT_TRUE(fs::exists(dir + "/scaling.md"));
  // a real run's summary is read the same way: this scene on 1 rank, granular, a few hundred steps
  const std::string real = dir + "/real";
  ASSERT_EQ(sh(fluidbed_binary() + " -case cases/settle.yaml -bed_count 200 -run_time 0.001 -run_progress_interval 0 "
               "-checkpoint_at_end false -case_name collect_real -output_dir " + real, &out), 0) << out;
  ASSERT_EQ(sh("bash jobscripts/collect.sh " + real, &out), 0) << out;
  EXPECT_NE(out.find("| collect_real | DMDA | strong | 1 | 200 |"), std::string::npos) << out;
}
