#pragma once
// Solids mixing analysis of a run's snapshots, after Godlieb, Deen & Kuipers (Fluidization XII, 2007), eqs. 4-7
// (docs/mixing.md). For each analysis window and direction i:
//   - at the window start the first floor(N/2) particles in (x_i, id) order are coloured white (tie rule),
//   - xbar_white,i(t) = mean(x_i of white) / mean(x_i of all), positions measured from the lower wall (0 .. L_i),
//   - M_i(t) = 2 (xbar_white,i - 0.5), t from the window start,
//   - M = 1 - A exp(-gamma t) cos(omega t) fitted by least squares (PETSc TAO), t95 = -ln(0.05 / A) / gamma,
// and mean +- 2 sigma of t95 over the windows. Plus the PDF of the time-averaged porosity (paper Fig. 2).
//
// Parallel shape: each rank holds one id range of particles for the whole analysis and reads only those rows;
// the median is a distributed selection and the sums are integer (fixed-point) reductions, so no rank gathers
// particles and M(t) is bitwise the same on any number of ranks.
#include <petscsys.h>

#include "fluidbed/core/petsc_compat.hpp"
#include "fluidbed/io/snapshot_reader.hpp"
// bubbles, pressure fluctuations, pictures: their options live in Options (docs/bubbles.md)
#include "fluidbed/io/bubbles.hpp"
#include "fluidbed/io/pressure_spectrum.hpp"
#include "fluidbed/io/slice_pictures.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace fb::io::mixing {

// ---- colouring by the median -------------------------------------------------------------------------------
// The total order used for colouring: by coordinate, ties broken by particle id.
struct Key {
  double x = 0;
  int64_t id = 0;
};
inline bool operator<(const Key &a, const Key &b) { return a.x < b.x || (a.x == b.x && a.id < b.id); }
inline bool operator==(const Key &a, const Key &b) { return a.x == b.x && a.id == b.id; }

// The key at 0-based position floor(N/2) of all N keys (over every rank) in (x, id) order, found by a
// distributed selection (weighted median of the ranks' medians, O(log N) rounds of one allgather + allreduce).
// White are exactly the keys below it: the first floor(N/2) particles (for odd N the middle one is black).
// x[i*stride] is particle i's coordinate, id[i] its id; ids must be unique and x finite. Needs N >= 2.
// scratch holds this rank's sorted keys on return (reusable between calls).
PetscErrorCode median_threshold(MPI_Comm comm, int64_t n_local, const double *x, int stride, const int64_t *id,
                                std::vector<Key> *scratch, Key *threshold);

// ---- order-independent sums --------------------------------------------------------------------------------
// Positions enter the sums as fixed-point integers u * 2^bits with u = (x - lo) / L, so the sums (and M) do not
// depend on how particles are spread over ranks. bits depends only on N (no overflow for |u| <= 2).
struct FixedPoint {
  int bits = 0;
  double scale = 1;
  int64_t operator()(double u) const { return std::llround(u * scale); }
};
FixedPoint fixed_point_for(int64_t n_global);

// ---- fit ---------------------------------------------------------------------------------------------------
inline double model(double A, double gamma, double omega, double t) {
  return 1.0 - A * std::exp(-gamma * t) * std::cos(omega * t);
}
struct FitParams {
  double A = 0, gamma = 0, omega = 0;
};
// A starting point from the data: A from 1 - M(0), omega from the zero crossings of 1 - M, gamma from the
// decay of the half-cycle peaks of |1 - M| (or from where it first falls below A/e).
FitParams initial_guess(const std::vector<double> &t, const std::vector<double> &M);

struct Fit {
  double A = 0, gamma = 0, omega = 0, t95 = 0;
  double rms = 0;        // root-mean-square residual of the fit
  int iterations = 0;    // TAO iterations of the best start
  int reason = 0;        // TaoConvergedReason of the best start (> 0: converged)
  bool converged = false;
  std::string note;      // "", or why t95 needs care (A <= 0.05, beyond the window, not converged)
};
// Least-squares fit of M = 1 - A e^{-gamma t} cos(omega t) with PETSc TAO on PETSC_COMM_SELF (default TAOBRGN,
// Gauss-Newton with bounds A >= 0, gamma > 0, omega >= 0; options prefix -mixing_fit_, e.g.
// -mixing_fit_tao_type blmvm). A few starts around initial_guess(); the best is kept. window_length (> 0) only
// serves the note when t95 lies beyond the window.
PetscErrorCode fit_mixing_curve(const std::vector<double> &t, const std::vector<double> &M, double window_length,
                                Fit *fit);
// t95 = -ln(0.05 / A) / gamma; 0 with a note when A <= 0.05 (already 95 % mixed at the window start).
double t95_of(double A, double gamma, std::string *note);

// ---- windows and statistics --------------------------------------------------------------------------------
struct Window {
  double start = 0, length = 0;
  double end() const { return start + length; }
};
struct WindowOptions { // values <= 0 mean "default"
  double length = 0, start = -1, stride = 0;
  int max_count = 0;
};
// Default: the paper's eight 2-s windows 1-3 s ... 8-10 s when the run covers 1..10 s; otherwise the same
// pattern scaled to the run (start at 10 %, length 20 %, stride 10 % of its duration, eight windows). Options
// replace single values; then as many windows as fit (up to max_count). *description says what was chosen.
PetscErrorCode choose_windows(double t_first, double t_last, const WindowOptions &opt, std::vector<Window> *windows,
                              std::string *description);

struct Stats {
  int n = 0;
  double mean = NAN, two_sigma = NAN; // sigma: sample standard deviation (n - 1); 0 for a single window
};
Stats mean_two_sigma(const std::vector<double> &v);

// ---- the analysis ------------------------------------------------------------------------------------------
struct Options {
  std::vector<std::string> runs;            // snapshot directories
  std::string out_dir = "mixing_results";   // CSV (and PNG) output
  WindowOptions windows;
  std::array<bool, 3> directions{true, true, true};
  int pdf_bins = 50;                        // porosity histogram bins over [0, 1]
  // instantaneous: every cell of every analysed snapshot is a sample (the PDF over time, whose emulsion peak
  // at 0.40-0.45 and bubble peak above 0.95 the paper's Fig. 2 shows); cell_mean: each cell's time average is one
  // sample (a map of where the bed is on average; bubbles blur into the 0.5-0.9 range)
  bool pdf_cell_mean = false;
  bool plot = true;
  std::string plot_script;                  // default: tools/plot_mixing.py of the source tree
  std::string python = "";                  // default: /usr/bin/python3 when present, else python3
  bool verbose = true;                      // progress lines on rank 0
  // ---- besides the mixing numbers (bed_analysis.hpp, docs/bubbles.md) ----
  bubbles::Options bubbles;                 // -mixing_bubble*
  spectrum::Options spectrum;               // -mixing_pressure*
  pictures::Options pictures;               // -mixing_picture*
};

struct WindowFit {
  int window = 0, direction = 0;
  double t_start = 0, length = 0; // actual start (time of the colouring snapshot)
  std::vector<double> t_abs, t, M; // samples: absolute time, time from the window start, mixing number
  Fit fit;
};

struct RunResult {
  std::string dir, label, gas_pressure; // gas_pressure: /parameters value as text ("" when absent)
  int64_t n_particles = 0;
  int n_snapshots = 0;
  double t_first = 0, t_last = 0;
  std::vector<Window> windows;
  std::string window_note;
  std::vector<WindowFit> fits;   // window-major, then direction
  std::array<Stats, 3> t95, A, gamma, omega; // over the windows, per direction (n = 0: not analysed)
  // Porosity PDF of the time-averaged porosity over the analysed period
  bool has_pdf = false;
  std::string pdf_note;
  int pdf_snapshots = 0;
  double pdf_t0 = 0, pdf_t1 = 0;
  std::vector<double> pdf_edges, pdf;
};

// The snapshots of a run directory (snap_*.h5) sorted by their time attribute. Stops when two have the same
// time, when the time order disagrees with the file index or step order, when the particle count or the
// domain changes, or when there is none.
PetscErrorCode list_run(MPI_Comm comm, const std::string &dir, std::vector<SnapshotInfo> *snapshots);
PetscErrorCode analyse_run(MPI_Comm comm, const std::string &dir, const Options &opt, RunResult *out);
// CSV files of one run in out_dir/<label>/ and the summary over runs in out_dir/t95_summary.csv (rank 0 writes).
PetscErrorCode write_run_csv(MPI_Comm comm, const RunResult &r, const std::string &out_dir);
PetscErrorCode write_summary_csv(MPI_Comm comm, const std::vector<RunResult> &runs, const std::string &out_dir);
// Everything the executable does: analyse each run, write the CSVs, call the plotting script.
PetscErrorCode run_tool(MPI_Comm comm, const Options &opt, std::vector<RunResult> *results);
// Fills Options from -run DIR (repeatable, or comma-separated), leading positional DIRs and -mixing_* options.
PetscErrorCode options_from_command_line(MPI_Comm comm, int argc, char **argv, Options *opt);

} // namespace fb::io::mixing
