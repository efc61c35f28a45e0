// fluidbed-mixing's analyses besides the mixing numbers (docs/bubbles.md): per run, the bubbles of the porosity
// fields; over runs, their summary and charts.
#include "fluidbed/analysis/bed_analysis.hpp"

#include "fluidbed/analysis/mixing_params.hpp" // default_tools_dir
#include "text.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>

namespace fb::analysis::mixing {

using namespace fb::io; // snapshots, h5, the id ranges

using namespace text;

void analysed_period(const RunResult &run, double *t0, double *t1) {
  *t0 = run.t_first, *t1 = run.t_last;
  if (run.windows.empty()) return;
  double a = run.windows.front().start, b = run.windows.front().end();
  for (const auto &w : run.windows) a = std::min(a, w.start), b = std::max(b, w.end());
  *t0 = std::max(a, run.t_first), *t1 = std::min(b, run.t_last);
}

PetscErrorCode analyse_extras(MPI_Comm comm, const Options &opt, const RunResult &run, ExtraResult *out) {
  PetscFunctionBeginUser;
  double t0, t1;
  analysed_period(run, &t0, &t1);
  std::vector<SnapshotInfo> snaps; // listed once for the bubbles and the pictures
  if (opt.bubbles.enabled || opt.pictures.enabled) PetscCall(list_run(comm, run.dir, &snaps));
  if (opt.bubbles.enabled) {
    out->bubbles.label = run.label;
    PetscCall(bubbles::analyse_run(comm, run.dir, opt.bubbles, t0, t1, &out->bubbles, &snaps));
    PetscCall(bubbles::write_run_csv(comm, out->bubbles, opt.out_dir));
    if (opt.verbose) {
      const auto &s = out->bubbles.summary;
      if (!out->bubbles.note.empty()) // no porosity fields, or no bubbles: said in words (the sizes are undefined)
        PetscCall(PetscPrintf(comm, "  bubbles: %s\n", out->bubbles.note.c_str()));
      else {
        // the parts that can be undefined with bubbles found: the width (no particles' box), the rise velocity
        // (no bubble seen in two consecutive snapshots)
        std::string line = "  bubbles (eps > " + fmt(opt.bubbles.threshold, "%g") + ", " + fmt(t0, "%g") + " .. " +
                           fmt(t1, "%g") + " s, " + std::to_string(s.n_frames) + " fields): " +
                           fmt(s.bubbles_per_snapshot, "%.3g") + " per snapshot, d_eq median " +
                           fmt(1e3 * s.d_median, "%.3g") + " mm (10-90 %: " + fmt(1e3 * s.d_p10, "%.3g") + "-" +
                           fmt(1e3 * s.d_p90, "%.3g") + " mm), largest " + fmt(1e3 * s.d_max, "%.3g") + " mm";
        if (std::isfinite(s.d_max_over_width)) line += " = " + fmt(s.d_max_over_width, "%.2f") + " of the column width";
        line += s.n_tracked > 0 ? ", rise velocity " + fmt(s.rise_velocity_mean, "%.3g") + " m/s (" +
                                      std::to_string(s.n_tracked) + " tracked)"
                                : std::string(", rise velocity: none tracked (no bubble in two consecutive snapshots)");
        line += ", solids inside " + fmt(s.solids_mean, "%.3g");
        PetscCall(PetscPrintf(comm, "%s\n", line.c_str()));
      }
    }
  }
  if (opt.spectrum.enabled) {
    auto &sp = out->spectrum;
    sp.label = run.label, sp.gas_pressure = run.gas_pressure;
    PetscCall(spectrum::analyse_run(comm, run.dir, opt.spectrum, t0, t1, &sp));
    PetscCall(spectrum::write_run_csv(comm, sp, opt.out_dir));
    if (opt.verbose) {
      std::string line = "  pressure fluctuations: " + sp.note;
      if (std::isfinite(sp.dp_std)) {
        line = "  bed pressure drop (" + fmt(sp.t_first) + " .. " + fmt(sp.t_last) + " s, " +
               std::to_string(sp.n_samples) + " flow steps): mean " + fmt(sp.dp_mean, "%.4g") + " Pa, std " +
               fmt(sp.dp_std, "%.3g") + " Pa (" + fmt(100 * sp.dp_std / std::fabs(sp.dp_mean), "%.2g") + " %)";
        if (sp.has_spectrum)
          line += ", dominant frequency " + fmt(sp.f_dominant, "%.3g") + " Hz (Welch, " +
                  std::to_string(sp.welch.segments) + " segments of " + fmt(sp.segment_length, "%.3g") + " s, bin " +
                  fmt(sp.welch.df, "%.2g") + " Hz)";
        if (!sp.note.empty()) line += "; " + sp.note;
      }
      PetscCall(PetscPrintf(comm, "%s\n", line.c_str()));
    }
  }
  if (opt.pictures.enabled) {
    auto &pc = out->pictures;
    pc.label = run.label, pc.gas_pressure = run.gas_pressure;
    // Fig. 3's window: the colouring snapshot and length the mixing analysis used for it.
    double ws = -1, wl = 0;
    for (const auto &f : run.fits)
      if (f.window == opt.pictures.window) {
        ws = f.t_start, wl = f.length;
        break;
      }
    PetscCall(pictures::analyse_run(comm, run.dir, opt.pictures, t0, t1, ws, wl, &pc, &snaps));
    if (ws < 0)
      pc.note += std::string(pc.note.empty() ? "" : "; ") + "window " + std::to_string(opt.pictures.window) +
                 " is not among the run's " + std::to_string(run.windows.size()) +
                 " windows (-mixing_picture_window): no Fig. 3";
    PetscCall(pictures::write_run_csv(comm, pc, opt.out_dir));
    if (opt.verbose && !pc.note.empty()) PetscCall(PetscPrintf(comm, "  pictures: %s\n", pc.note.c_str()));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

namespace {

std::string quote(const std::string &s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// A barrier that sleeps while it waits: the other ranks wait here while rank 0 runs a plotting script, and a
// spinning MPI wait would take a core from the script on a small machine.
PetscErrorCode sleepy_barrier(MPI_Comm comm) {
  PetscFunctionBeginUser;
  MPI_Request req;
  PetscCallMPI(MPI_Ibarrier(comm, &req));
  for (int done = 0;;) {
    PetscCallMPI(MPI_Test(&req, &done, MPI_STATUS_IGNORE));
    if (done) break;
    usleep(2000);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Runs tools/<name> (or the one beside -mixing_plot_script) on rank 0; a missing interpreter, matplotlib or script
// is reported, never an error: the CSV files are the result, the charts a view of them.
PetscErrorCode run_script(MPI_Comm comm, const Options &opt, const std::string &name,
                          const std::vector<std::string> &labels) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank != 0) PetscFunctionReturn(PETSC_SUCCESS);
  std::string python = opt.python;
  if (python.empty()) python = access("/usr/bin/python3", X_OK) == 0 ? "/usr/bin/python3" : "python3";
  std::string dir = default_tools_dir(); // mixing_params.hpp
  if (!opt.plot_script.empty()) {
    const auto p = opt.plot_script.rfind('/');
    dir = p == std::string::npos ? "." : opt.plot_script.substr(0, p);
  }
  const std::string script = dir + "/" + name;
  if (access(script.c_str(), R_OK) != 0) {
    PetscCall(PetscPrintf(PETSC_COMM_SELF, "fluidbed-mixing: plotting script '%s' not found; its charts are skipped\n",
                          script.c_str()));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  static std::string probed;
  static bool have_matplotlib = false;
  if (probed != python) { // once per interpreter
    have_matplotlib = std::system((quote(python) + " -c 'import matplotlib' > /dev/null 2>&1").c_str()) == 0;
    probed = python;
  }
  if (!have_matplotlib) PetscFunctionReturn(PETSC_SUCCESS); // plot_mixing's call has said so already
  std::string cmd = quote(python) + " " + quote(script) + " " + quote(opt.out_dir);
  for (const auto &l : labels) cmd += " " + quote(l);
  if (std::system(cmd.c_str()) != 0)
    PetscCall(PetscPrintf(PETSC_COMM_SELF, "fluidbed-mixing: the plotting script failed (%s); the CSV files are in '%s'\n",
                          cmd.c_str(), opt.out_dir.c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

PetscErrorCode finish_extras(MPI_Comm comm, const Options &opt, const std::vector<RunResult> &runs,
                             const std::vector<ExtraResult> &extras) {
  PetscFunctionBeginUser;
  PetscCall(sleepy_barrier(comm)); // while rank 0 runs plot_mixing.py
  std::vector<std::string> labels;
  for (const auto &r : runs) labels.push_back(r.label);
  if (opt.bubbles.enabled) {
    std::vector<bubbles::RunBubbles> b;
    for (const auto &e : extras) b.push_back(e.bubbles);
    PetscCall(bubbles::write_summary_csv(comm, b, opt.bubbles, opt.out_dir));
  }
  if (opt.spectrum.enabled) {
    std::vector<spectrum::RunSpectrum> sp;
    for (const auto &e : extras) sp.push_back(e.spectrum);
    PetscCall(spectrum::write_summary_csv(comm, sp, opt.out_dir));
  }
  if (opt.plot && (opt.bubbles.enabled || opt.spectrum.enabled)) {
    PetscCall(run_script(comm, opt, "plot_bubbles.py", labels));
    PetscCall(sleepy_barrier(comm));
  }
  if (opt.plot && opt.pictures.enabled) PetscCall(run_script(comm, opt, "plot_pictures.py", labels));
  PetscCall(sleepy_barrier(comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::analysis::mixing
