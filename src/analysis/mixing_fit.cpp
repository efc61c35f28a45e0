// Fitting the damped oscillator M = 1 - A e^{-gamma t} cos(omega t) (paper eq. 6) with PETSc TAO, t95 (eq. 7),
// analysis windows and window statistics.
#include "fluidbed/analysis/mixing.hpp"

#include <petsctao.h>

#include <algorithm>
#include <cstdio>
#include <limits>
#include <numeric>

namespace fb::analysis::mixing {

using namespace fb::io; // snapshots, h5, the id ranges

// ---- initial guess ---------------------------------------------------------------------------------------
FitParams initial_guess(const std::vector<double> &t, const std::vector<double> &M) {
  const size_t n = t.size();
  FitParams g;
  const double T = n > 1 ? t.back() - t.front() : 1.0;
  std::vector<double> y(n);
  for (size_t j = 0; j < n; ++j) y[j] = 1.0 - M[j]; // = A e^{-gamma t} cos(omega t)
  double ymax = 0;
  for (double v : y) ymax = std::max(ymax, std::fabs(v));
  g.A = (n && y[0] > 0.05) ? y[0] : std::max(ymax, 0.1);

  // Zero crossings of y (linear interpolation): consecutive ones are half a period apart.
  std::vector<double> zc;
  for (size_t j = 1; j < n; ++j)
    if ((y[j - 1] > 0) != (y[j] > 0) && y[j - 1] != y[j])
      zc.push_back(t[j - 1] + (t[j] - t[j - 1]) * y[j - 1] / (y[j - 1] - y[j]));
  const double t0 = n ? t[0] : 0.0;
  if (zc.size() >= 2) g.omega = M_PI * (zc.size() - 1) / (zc.back() - zc.front());
  else if (zc.size() == 1) g.omega = M_PI / (2.0 * std::max(zc[0] - t0, 1e-12));
  else g.omega = 0.5 * M_PI / T; // over-damped: a quarter period beyond the window (omega = 0 is a saddle)

  // Envelope: the peak of |y| in each half cycle lies close to A e^{-gamma t}; fit its logarithm linearly.
  std::vector<double> pt, pl;
  size_t seg = 0;
  double best = 0, tbest = 0;
  for (size_t j = 0; j <= n; ++j) {
    double tj = j < n ? t[j] : 0;
    bool end_seg = j == n || (seg < zc.size() && tj > zc[seg]);
    if (end_seg) {
      if (best > 1e-3 * g.A) pt.push_back(tbest), pl.push_back(std::log(best));
      best = 0;
      ++seg;
      if (j == n) break;
    }
    if (std::fabs(y[j]) > best) best = std::fabs(y[j]), tbest = tj;
  }
  double gamma = 0;
  if (pt.size() >= 2) {
    double mt = std::accumulate(pt.begin(), pt.end(), 0.0) / pt.size();
    double ml = std::accumulate(pl.begin(), pl.end(), 0.0) / pl.size();
    double sxy = 0, sxx = 0;
    for (size_t i = 0; i < pt.size(); ++i) sxy += (pt[i] - mt) * (pl[i] - ml), sxx += (pt[i] - mt) * (pt[i] - mt);
    if (sxx > 0) gamma = -sxy / sxx;
  }
  if (!(gamma > 0)) { // no usable peaks: where |y| first falls below A/e
    for (size_t j = 0; j < n; ++j)
      if (std::fabs(y[j]) < g.A / M_E && t[j] > t0) {
        gamma = 1.0 / (t[j] - t0);
        break;
      }
  }
  if (!(gamma > 0)) gamma = 3.0 / T; // decays to 5 % within the window
  g.gamma = gamma;
  return g;
}

std::vector<FitParams> initial_guesses(const std::vector<double> &t, const std::vector<double> &M) {
  const FitParams g0 = initial_guess(t, M);
  std::vector<FitParams> base{g0};
  // omega from the first crossing of M = 1: for M = 1 - A e^{-gamma t} cos(omega t) it lies at a quarter period.
  const size_t n = t.size();
  for (size_t j = 1; j < n; ++j) {
    const double y0 = 1.0 - M[j - 1], y1 = 1.0 - M[j];
    if ((y0 > 0) != (y1 > 0) && y0 != y1) {
      const double t1 = t[j - 1] + (t[j] - t[j - 1]) * y0 / (y0 - y1) - t[0];
      if (t1 > 0) base.push_back({g0.A, g0.gamma, M_PI / (2.0 * t1)});
      break;
    }
  }
  std::vector<FitParams> starts;
  for (const FitParams &b : base)
    for (const FitParams &q : {b, FitParams{b.A, b.gamma, 2.0 * b.omega}, FitParams{b.A, b.gamma, 0.5 * b.omega},
                               FitParams{b.A, 2.0 * b.gamma, b.omega}, FitParams{b.A, 0.5 * b.gamma, b.omega}}) {
      bool dup = false;
      for (const FitParams &o : starts) dup = dup || (o.A == q.A && o.gamma == q.gamma && o.omega == q.omega);
      if (!dup) starts.push_back(q);
    }
  return starts;
}

const char *status_name(FitStatus s) {
  switch (s) {
  case FitStatus::Measured: return "measured";
  case FitStatus::NotConverged: return "not_converged";
  case FitStatus::OutOfRange: return "out_of_range";
  case FitStatus::Extrapolated: return "extrapolated";
  }
  return "?";
}

double t95_of(double A, double gamma, std::string *note) {
  if (A <= 0.05) {
    if (note) *note = "A <= 0.05: 95 % mixed at the window start, t95 = 0";
    return 0.0;
  }
  return -std::log(0.05 / A) / gamma;
}

// ---- TAO callbacks ---------------------------------------------------------------------------------------
namespace {

struct Data {
  const std::vector<double> *t, *M;
};

PetscErrorCode residual(Tao, Vec X, Vec R, void *ctx) {
  PetscFunctionBeginUser;
  const Data *d = static_cast<const Data *>(ctx);
  const PetscScalar *p;
  PetscScalar *r;
  PetscCall(VecGetArrayRead(X, &p));
  PetscCall(VecGetArray(R, &r));
  for (size_t j = 0; j < d->t->size(); ++j) r[j] = model(p[0], p[1], p[2], (*d->t)[j]) - (*d->M)[j];
  PetscCall(VecRestoreArray(R, &r));
  PetscCall(VecRestoreArrayRead(X, &p));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// d model / d(A, gamma, omega) at each sample.
inline void derivs(double A, double g, double w, double t, double out[3]) {
  const double e = std::exp(-g * t), c = std::cos(w * t), s = std::sin(w * t);
  out[0] = -e * c;
  out[1] = A * t * e * c;
  out[2] = A * t * e * s;
}

PetscErrorCode jacobian(Tao, Vec X, Mat J, Mat, void *ctx) {
  PetscFunctionBeginUser;
  const Data *d = static_cast<const Data *>(ctx);
  const PetscScalar *p;
  PetscCall(VecGetArrayRead(X, &p));
  PetscScalar *a; // dense, column-major with leading dimension n
  PetscCall(MatDenseGetArray(J, &a));
  const size_t n = d->t->size();
  for (size_t j = 0; j < n; ++j) {
    double dm[3];
    derivs(p[0], p[1], p[2], (*d->t)[j], dm);
    for (int c = 0; c < 3; ++c) a[c * n + j] = dm[c];
  }
  PetscCall(MatDenseRestoreArray(J, &a));
  PetscCall(VecRestoreArrayRead(X, &p));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// f = 1/2 sum r^2 and its analytic gradient, for TAO types that want an objective (blmvm, bnls, ...).
PetscErrorCode objective_gradient(Tao, Vec X, PetscReal *f, Vec G, void *ctx) {
  PetscFunctionBeginUser;
  const Data *d = static_cast<const Data *>(ctx);
  const PetscScalar *p;
  PetscScalar *g;
  PetscCall(VecGetArrayRead(X, &p));
  PetscCall(VecGetArray(G, &g));
  double sum = 0, gg[3] = {0, 0, 0};
  for (size_t j = 0; j < d->t->size(); ++j) {
    const double t = (*d->t)[j], r = model(p[0], p[1], p[2], t) - (*d->M)[j];
    double dm[3];
    derivs(p[0], p[1], p[2], t, dm);
    sum += r * r;
    for (int c = 0; c < 3; ++c) gg[c] += r * dm[c];
  }
  *f = 0.5 * sum;
  for (int c = 0; c < 3; ++c) g[c] = gg[c];
  PetscCall(VecRestoreArray(G, &g));
  PetscCall(VecRestoreArrayRead(X, &p));
  PetscFunctionReturn(PETSC_SUCCESS);
}

double sum_squares(const std::vector<double> &t, const std::vector<double> &M, const FitParams &q) {
  double s = 0;
  for (size_t j = 0; j < t.size(); ++j) {
    double r = model(q.A, q.gamma, q.omega, t[j]) - M[j];
    s += r * r;
  }
  return s;
}

// One TAO solve from `start`; returns the solution, iterations and converged reason.
PetscErrorCode solve_from(const std::vector<double> &t, const std::vector<double> &M, const FitParams &start,
                          FitParams *sol, int *its, int *reason) {
  PetscFunctionBeginUser;
  const PetscInt n = (PetscInt)t.size();
  Data data{&t, &M};
  Vec x, r, lb, ub;
  Mat J;
  Tao tao;
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, 3, &x));
  PetscCall(VecDuplicate(x, &lb));
  PetscCall(VecDuplicate(x, &ub));
  PetscCall(VecCreateSeq(PETSC_COMM_SELF, n, &r));
  PetscCall(MatCreateSeqDense(PETSC_COMM_SELF, n, 3, nullptr, &J));
  PetscScalar *px;
  PetscCall(VecGetArray(x, &px));
  px[0] = start.A, px[1] = start.gamma, px[2] = start.omega;
  PetscCall(VecRestoreArray(x, &px));
  // Bounds: A >= 0 (A < 0 is the same curve shifted by half a period), gamma > 0 (eq. 7 needs decay),
  // omega >= 0 (cos is even).
  PetscCall(VecSetValue(lb, 0, 0.0, INSERT_VALUES));
  PetscCall(VecSetValue(lb, 1, 1e-8, INSERT_VALUES));
  PetscCall(VecSetValue(lb, 2, 0.0, INSERT_VALUES));
  PetscCall(VecAssemblyBegin(lb));
  PetscCall(VecAssemblyEnd(lb));
  PetscCall(VecSet(ub, PETSC_INFINITY));

  PetscCall(TaoCreate(PETSC_COMM_SELF, &tao));
  PetscCall(TaoSetOptionsPrefix(tao, "mixing_fit_"));
  PetscCall(TaoSetType(tao, TAOBRGN));
  PetscCall(TaoSetSolution(tao, x));
  PetscCall(TaoSetResidualRoutine(tao, r, residual, &data));
  PetscCall(TaoSetJacobianResidualRoutine(tao, J, J, jacobian, &data));
  PetscCall(TaoSetObjectiveAndGradient(tao, nullptr, objective_gradient, &data));
  PetscCall(TaoSetVariableBounds(tao, lb, ub));
  PetscCall(TaoSetTolerances(tao, 1e-11, 1e-11, 0.0));
  PetscCall(TaoSetMaximumIterations(tao, 500));
  PetscCall(TaoSetFromOptions(tao));
  PetscCall(TaoSolve(tao));
  PetscInt it;
  TaoConvergedReason why;
  PetscCall(TaoGetIterationNumber(tao, &it));
  PetscCall(TaoGetConvergedReason(tao, &why));
  const PetscScalar *pr;
  PetscCall(VecGetArrayRead(x, &pr));
  *sol = FitParams{pr[0], pr[1], pr[2]};
  PetscCall(VecRestoreArrayRead(x, &pr));
  *its = (int)it;
  *reason = (int)why;
  PetscCall(TaoDestroy(&tao));
  PetscCall(MatDestroy(&J));
  PetscCall(VecDestroy(&r));
  PetscCall(VecDestroy(&lb));
  PetscCall(VecDestroy(&ub));
  PetscCall(VecDestroy(&x));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

namespace {
std::string fmt(double v);
}

// Each start is solved; the smallest sum of squares wins, except that a solution above the Nyquist frequency of
// the samples (an alias of a slower one, as good at the samples) only when there is no other. Then the status.

PetscErrorCode fit_mixing_curve(const std::vector<double> &t, const std::vector<double> &M, double window_length,
                                Fit *fit) {
  PetscFunctionBeginUser;
  PetscCheck(t.size() == M.size() && t.size() >= 4, PETSC_COMM_SELF, PETSC_ERR_ARG_SIZ,
             "mixing fit: needs at least 4 samples of M(t) for 3 parameters, got %zu", t.size());
  // The sum of squares is multi-modal in omega (aliasing) and gamma: start from several guesses, keep the best.
  const std::vector<FitParams> starts = initial_guesses(t, M);
  const double dt = (t.back() - t.front()) / (double)(t.size() - 1); // mean snapshot interval
  const double nyquist = dt > 0 ? M_PI / dt : std::numeric_limits<double>::infinity();
  double best = std::numeric_limits<double>::infinity();
  bool best_aliased = true;
  *fit = Fit();
  fit->starts = (int)starts.size();
  for (const auto &s : starts) {
    FitParams sol;
    int its, reason;
    PetscCall(solve_from(t, M, s, &sol, &its, &reason));
    const double ss = sum_squares(t, M, sol);
    const bool aliased = sol.omega > nyquist;
    if (std::isfinite(ss) && ((best_aliased && !aliased) || (aliased == best_aliased && ss < best))) {
      best = ss, best_aliased = aliased;
      fit->A = sol.A, fit->gamma = sol.gamma, fit->omega = sol.omega;
      fit->iterations = its, fit->reason = reason;
    }
  }
  fit->converged = fit->reason > 0;
  fit->rms = std::sqrt(best / t.size());
  fit->t95 = t95_of(fit->A, fit->gamma, &fit->note);
  auto add = [&](const std::string &s) { fit->note += (fit->note.empty() ? "" : "; ") + s; };
  // The status: the first that applies of not converged, out of range, extrapolated; else measured. The note
  // lists every reason.
  bool range = false, beyond = false;
  if (!fit->converged) add("TAO did not report convergence (reason " + std::to_string(fit->reason) + ")");
  if (!(fit->A >= kAMin && fit->A <= kAMax))
    add("A = " + fmt(fit->A) + " outside [" + fmt(kAMin) + ", " + fmt(kAMax) + "]"), range = true;
  if (window_length > 0 && !(fit->gamma >= kGammaMinWindows / window_length))
    add("gamma = " + fmt(fit->gamma) + " 1/s below " + fmt(kGammaMinWindows) + "/window = " +
        fmt(kGammaMinWindows / window_length) + " 1/s: no decay seen in the window"),
        range = true;
  if (dt > 0 && !(fit->gamma <= 1.0 / dt))
    add("gamma = " + fmt(fit->gamma) + " 1/s above 1/(snapshot interval) = " + fmt(1.0 / dt) +
        " 1/s: the decay is faster than the snapshots resolve, write snapshots more often"),
        range = true;
  if (best_aliased)
    add("omega = " + fmt(fit->omega) + " rad/s above the Nyquist frequency pi/(snapshot interval) = " + fmt(nyquist) +
        " rad/s"),
        range = true;
  if (window_length > 0 && fit->t95 > window_length)
    add("t95 = " + fmt(fit->t95) + " s lies beyond the window (" + fmt(window_length) + " s)"),
        beyond = true;
  fit->status = !fit->converged ? FitStatus::NotConverged
                : range         ? FitStatus::OutOfRange
                : beyond        ? FitStatus::Extrapolated
                                : FitStatus::Measured;
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---- windows ---------------------------------------------------------------------------------------------
namespace {
std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}
} // namespace

double snapshot_interval(const std::vector<double> &times) {
  if (times.size() < 2) return 0;
  std::vector<double> dt(times.size() - 1);
  for (size_t i = 1; i < times.size(); ++i) dt[i - 1] = times[i] - times[i - 1];
  // the median, not the mean or the smallest: an odd snapshot off the output grid (written at a run's end or on
  // a signal) or a gap of missing files must not make the series look finer or coarser than it is
  std::nth_element(dt.begin(), dt.begin() + (dt.size() - 1) / 2, dt.end());
  return dt[(dt.size() - 1) / 2];
}

namespace {

PetscErrorCode make_windows(double t_first, double t_last, const WindowOptions &opt,
                            const std::vector<double> *times, const std::string &run, std::vector<Window> *windows,
                            std::string *description) {
  PetscFunctionBeginUser;
  const double T = t_last - t_first;
  PetscCheck(T > 0, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
             "mixing windows: the run covers no time (first and last snapshot at t = %g s)", t_first);
  const double tol = 1e-9 * std::max(1.0, std::fabs(t_last));
  const bool paper = t_first <= 1.0 + tol && t_last >= 10.0 - tol;
  double start = paper ? 1.0 : t_first + 0.1 * T;
  double length = paper ? 2.0 : 0.2 * T;
  double stride = paper ? 1.0 : 0.1 * T;
  const bool user = opt.length > 0 || opt.start >= 0 || opt.stride > 0;
  if (opt.length > 0) length = opt.length;
  if (opt.start >= 0) start = opt.start;
  if (opt.stride > 0) stride = opt.stride;
  int max_count = opt.max_count > 0 ? opt.max_count : (user ? INT32_MAX : 8);
  const char *r = run.c_str();
  // A window starts at the first snapshot at or after its nominal start (analyse_run), so windows less than one
  // snapshot apart start at the same snapshot: they repeat each other's samples, and the statistics would count
  // them as independent (2 sigma and the standard error 0). A stride below the snapshot interval is refused before
  // any window is made (at 1e-12 s it asked for 10^9 of them).
  const double interval = times ? snapshot_interval(*times) : 0;
  PetscCheck(!times || opt.stride <= 0 || opt.stride >= interval - tol, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
             "run '%s': -mixing_window_stride %g s is shorter than the snapshot interval, %g s (the median spacing of "
             "the run's snapshot times): windows closer than one snapshot start at the same snapshot and repeat each "
             "other's samples; give -mixing_window_stride %g or longer",
             r, opt.stride, interval, interval);
  windows->clear();
  int64_t prev_first = -1;
  for (int k = 0; k < max_count; ++k) {
    Window w{start + k * stride, length};
    if (w.end() > t_last + tol) break;
    if (times) { // also bounds the loop: every window takes a snapshot of its own
      const int64_t first = std::lower_bound(times->begin(), times->end(), w.start - tol) - times->begin();
      PetscCheck(first != prev_first, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
                 "run '%s': windows %d and %d (nominal starts %g s and %g s) would both start at the snapshot at "
                 "t = %g s and repeat each other's samples: the snapshots are further apart there than the windows' "
                 "stride (-mixing_window_stride %g s; the run's snapshot interval is %g s); give a longer "
                 "-mixing_window_stride",
                 r, k - 1, k, windows->back().start, w.start, (*times)[first], stride, interval);
      prev_first = first;
    }
    windows->push_back(w);
  }
  PetscCheck(start >= t_first - tol, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
             "mixing windows: the first window starts at %g s, before the first snapshot (t = %g s); raise "
             "-mixing_window_start",
             start, t_first);
  PetscCheck(!windows->empty(), PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
             "mixing windows: no window fits: the run covers t = %g .. %g s but the first window is %g .. %g s; "
             "shorten -mixing_window_length or lower -mixing_window_start",
             t_first, t_last, start, start + length);
  auto text = [](const Window &w) { return fmt(w.start) + "-" + fmt(w.end()) + " s"; };
  std::string list;
  const size_t nw = windows->size();
  for (size_t i = 0; i < nw; ++i) {
    if (nw > 5 && i == 3) {
      list += ", ..., " + text(windows->back());
      break;
    }
    list += (i ? ", " : "") + text((*windows)[i]);
  }
  std::string how;
  if (paper && !user && windows->size() == 8) how = "the paper's eight 2-s windows";
  else if (!paper && !user)
    how = "the run (" + fmt(t_first) + " .. " + fmt(t_last) +
          " s) is shorter than the paper's 1-10 s, so its pattern is scaled to the run: " +
          std::to_string(windows->size()) + " windows of " + fmt(length) + " s every " + fmt(stride) + " s";
  else
    how = std::to_string(windows->size()) + " windows of " + fmt(length) + " s every " + fmt(stride) + " s from " +
          fmt(start) + " s (options)";
  *description = how + ": " + list;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

PetscErrorCode choose_windows(double t_first, double t_last, const WindowOptions &opt, std::vector<Window> *windows,
                              std::string *description) {
  return make_windows(t_first, t_last, opt, nullptr, "", windows, description);
}

PetscErrorCode choose_windows(const std::vector<double> &times, const std::string &run, const WindowOptions &opt,
                              std::vector<Window> *windows, std::string *description) {
  PetscFunctionBeginUser;
  PetscCheck(!times.empty(), PETSC_COMM_SELF, PETSC_ERR_ARG_WRONG, "choose_windows: no snapshot times");
  PetscCall(make_windows(times.front(), times.back(), opt, &times, run, windows, description));
  PetscFunctionReturn(PETSC_SUCCESS);
}

Stats mean_two_sigma(const std::vector<double> &v) {
  Stats s;
  s.n = (int)v.size();
  if (v.empty()) return s;
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  if (v.size() == 1) return s; // no spread from one value: two_sigma and std_error stay NaN
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  const double sigma = std::sqrt(ss / (v.size() - 1));
  s.two_sigma = 2.0 * sigma;
  s.std_error = sigma / std::sqrt((double)v.size());
  return s;
}

} // namespace fb::analysis::mixing
