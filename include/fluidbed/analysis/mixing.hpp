#pragma once
// Solids mixing analysis of a run's snapshots, after Godlieb, Deen & Kuipers (Fluidization XII, 2007), eqs. 4-7
// (docs/mixing.md). For each analysis window and direction i:
//   - at the window start the first floor(N/2) particles in (x_i, id) order are coloured white (tie rule),
//   - xbar_white,i(t) = mean(x_i of white) / mean(x_i of all), positions measured from the particles' own lower
//     wall (0 .. L_i; the floor above the plenum, from the snapshot's particles_lo/hi),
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
#include "fluidbed/analysis/bubbles.hpp"
#include "fluidbed/analysis/pressure_spectrum.hpp"
#include "fluidbed/analysis/slice_pictures.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace fb::analysis::mixing {

using io::SnapshotInfo; // the snapshot reader (io)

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
// The starts of the fit: initial_guess(), the same with omega = pi / (2 t1) from the first crossing of M = 1
// (cos(omega t1) = 0 there), and each with omega and gamma doubled and halved.
std::vector<FitParams> initial_guesses(const std::vector<double> &t, const std::vector<double> &M);

// What a window's fit is worth (docs/mixing.md "Fit status"). Only measured windows enter the statistics.
enum class FitStatus {
  Measured = 0,     // converged, A and gamma in range, t95 inside the window
  NotConverged = 1, // TAO did not report convergence from the best start
  OutOfRange = 2,   // A outside [kAMin, kAMax] or gamma outside [kGammaMinWindows / window, 1 / snapshot interval]
  Extrapolated = 3, // t95 lies beyond the window: the data do not reach 95 % mixing
};
const char *status_name(FitStatus s); // "measured", "not_converged", "out_of_range", "extrapolated"
// Sane ranges. A = 1 - M_fit(0), and M(0) = 0 by construction of the colouring (white is the lower half at the
// window start, x_white = 0.5 for a bed of even density): A far from 1 means the model does not describe the
// start of the window. gamma below 0.1 / window: the envelope falls by less than 10 % over the window, the decay
// is not seen (t95 would be > 23 windows); above 1 / (snapshot interval): it decays between two snapshots.
inline constexpr double kAMin = 0.5, kAMax = 1.5, kGammaMinWindows = 0.1;

struct Fit {
  double A = 0, gamma = 0, omega = 0, t95 = 0;
  double rms = 0;        // root-mean-square residual of the fit
  int iterations = 0;    // TAO iterations of the best start
  int reason = 0;        // TaoConvergedReason of the best start (> 0: converged)
  int starts = 0;        // starts tried (initial_guesses)
  bool converged = false;
  FitStatus status = FitStatus::NotConverged;
  std::string note;      // "", or why the window is not measured / what needs care, "; "-separated
};
// Least-squares fit of M = 1 - A e^{-gamma t} cos(omega t) with PETSc TAO on PETSC_COMM_SELF (default TAOBRGN,
// Gauss-Newton with bounds A >= 0, gamma > 0, omega >= 0; options prefix -mixing_fit_, e.g.
// -mixing_fit_tao_type blmvm) from every start of initial_guesses(); the smallest sum of squares is kept (a
// solution above the Nyquist frequency pi / dt only when no other is found). window_length (> 0): the window,
// for the status (t95 beyond it: extrapolated; gamma range); <= 0 skips those checks.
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
// The same for a run's sorted snapshot times (what analyse_run uses): besides, refuses a stride (opt.stride) below
// snapshot_interval(times), and windows of which two would start at the same snapshot (a window starts at the
// first snapshot at or after its nominal start), naming `run`: they would repeat each other's samples.
PetscErrorCode choose_windows(const std::vector<double> &times, const std::string &run, const WindowOptions &opt,
                              std::vector<Window> *windows, std::string *description);
// The snapshot interval of a series: the median spacing of its sorted times (0 for fewer than two).
double snapshot_interval(const std::vector<double> &times);

struct Stats {
  int n = 0;
  // sigma: sample standard deviation (n - 1); std_error = sigma / sqrt(n). A single value has no spread: NaN.
  double mean = NAN, two_sigma = NAN, std_error = NAN;
};
Stats mean_two_sigma(const std::vector<double> &v);

// ---- the particles' frame ----------------------------------------------------------------------------------
// Where positions are measured from: the particles' own walls (the snapshots' particles_lo/hi: in a coupled run
// the floor lies one gas cell above the box bottom) when the snapshots record them, else the box (domain_lo/hi)
// of files written before those attributes existed. The tool does not re-derive solver rules.
struct Walls {
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};
  bool recorded = false;     // from particles_lo/hi
  int snapshots_without = 0; // snapshots lacking particles_lo/hi (when recorded, the others' walls serve them)
  std::string note;          // one line saying which origin is used
};
Walls particle_walls(const std::vector<SnapshotInfo> &snapshots);
// The z-planes of s's gas grid whose cell centre lies below floor_z: the plenum of a coupled run, where no
// particle is (porosity 1). Gas-field statistics (porosity PDF, ...) use the planes from this one up.
int plenum_planes(const SnapshotInfo &s, double floor_z);

// ---- the analysis ------------------------------------------------------------------------------------------
// The most porosity PDF bins (-mixing_pdf_bins). A PDF over a few thousand cells times a few thousand snapshots
// (10^6 .. 10^7 samples) cannot fill more: at 10^5 bins of width 10^-5 most bins already hold a handful of
// samples or none. The cap keeps a mistyped count from asking for gigabytes (2e9 bins were 16 GB of counts per
// rank) before a single field is read.
inline constexpr int kMaxPdfBins = 100000;

struct Options {
  std::vector<std::string> runs;            // snapshot directories
  std::string out_dir = "mixing_results";   // CSV (and PNG) output
  WindowOptions windows;
  std::array<bool, 3> directions{true, true, true};
  int pdf_bins = 50;                        // porosity histogram bins over [0, 1], 1 .. kMaxPdfBins
  // instantaneous: every cell of every analysed snapshot is a sample (the PDF over time, whose emulsion peak
  // at 0.40-0.45 and bubble peak above 0.95 the paper's Fig. 2 shows); cell_mean: each cell's time average is one
  // sample (a map of where the bed is on average; bubbles blur into the 0.5-0.9 range)
  bool pdf_cell_mean = false;
  bool plot = true;
  std::string plot_script;                  // default: plot_mixing.py in default_tools_dir() (mixing_params.hpp)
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
  Walls walls; // the origin of the positions (particles_lo/hi, or domain_lo/hi for older files)
  std::vector<WindowFit> fits;   // window-major, then direction
  // Over the measured windows, per direction (n = 0: none measured, or the direction not analysed).
  std::array<Stats, 3> t95, A, gamma, omega;
  std::array<int, 3> n_windows{0, 0, 0};                 // windows fitted per direction (0: not analysed)
  std::array<std::array<int, 4>, 3> status_count{};      // [direction][FitStatus]
  std::array<std::string, 3> fit_summary;                // "measured k of n" (+ why the others are not)
  // Porosity PDF of the time-averaged porosity over the analysed period
  bool has_pdf = false;
  std::string pdf_note;
  int pdf_snapshots = 0;
  double pdf_t0 = 0, pdf_t1 = 0;
  int pdf_plenum_planes = 0;     // z-planes below the particles' floor, left out of the PDF
  int64_t pdf_cells = 0;         // cells per field the PDF used (nx ny (nz - plenum planes))
  int64_t pdf_samples = 0;       // samples in the histogram (cells x fields, or cells for cell_mean)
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
// With two or more runs: per direction the trend of t95 with the runs' gas_pressure (pressure_trend.hpp), printed
// and written to OUT/t95_pressure_trend.csv.
PetscErrorCode write_pressure_trend(MPI_Comm comm, const std::vector<RunResult> &runs, const Options &opt);
// Everything the executable does: analyse each run, write the CSVs, call the plotting script.
PetscErrorCode run_tool(MPI_Comm comm, const Options &opt, std::vector<RunResult> *results);
// Fills Options from -run DIR (repeatable, or comma-separated), leading positional DIRs and the -mixing_* options
// (declared and read by MixingParams, mixing_params.hpp: -help lists them; one out of range or misspelt is an
// error naming it, and so is any other option nothing reads).
PetscErrorCode options_from_command_line(MPI_Comm comm, int argc, char **argv, Options *opt);
// Refuses an option nothing reads (-mixing_outdir, -bogus), naming the nearest one that is read: with solvers =
// false every option but those of the fit's TAO solver (-mixing_fit_*, read at the first fit), with true those
// too. options_from_command_line() makes the first check, the executable the second after the analysis.
PetscErrorCode check_unused_options(MPI_Comm comm, bool solvers);

} // namespace fb::analysis::mixing
