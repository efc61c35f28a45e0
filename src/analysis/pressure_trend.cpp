#include "fluidbed/analysis/pressure_trend.hpp"

#include <algorithm>
#include <cmath>

namespace fb::analysis::mixing {

Trend weighted_line(const std::vector<double> &x, const std::vector<double> &y, const std::vector<double> &se) {
  Trend t;
  std::vector<size_t> use;
  std::string skipped;
  for (size_t i = 0; i < x.size() && i < y.size() && i < se.size(); ++i) {
    if (std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(se[i]) && se[i] > 0) use.push_back(i);
    else skipped += (skipped.empty() ? "" : ", ") + std::to_string(i + 1);
  }
  if (!skipped.empty()) t.note = "left out (no finite value or standard error): point " + skipped;
  auto add_note = [&](const std::string &s) { t.note += (t.note.empty() ? "" : "; ") + s; };
  t.n = (int)use.size();
  if (t.n < 3) {
    add_note("a trend needs 3 or more points with a standard error, " + std::to_string(t.n) + " given");
    return t;
  }
  // One pressure gives no slope: tested on the x themselves, since their weighted mean need not equal them to the
  // last bit (log2 of 3 bar, unequal weights), which would leave a sum of squares of round-off to divide by.
  const auto [lo, hi] = std::minmax_element(use.begin(), use.end(), [&](size_t a, size_t b) { return x[a] < x[b]; });
  if (!(x[*hi] > x[*lo])) {
    add_note("all points at one pressure: no slope");
    t.n = 0; // not valid
    return t;
  }
  // Centred sums (x about its weighted mean) keep the normal equations well conditioned.
  double S = 0, Sx = 0, Sy = 0;
  for (size_t i : use) {
    const double w = 1.0 / (se[i] * se[i]);
    S += w, Sx += w * x[i], Sy += w * y[i];
  }
  const double xm = Sx / S, ym = Sy / S;
  double Stt = 0, Sty = 0;
  for (size_t i : use) {
    const double w = 1.0 / (se[i] * se[i]), d = x[i] - xm;
    Stt += w * d * d, Sty += w * d * (y[i] - ym);
  }
  t.slope = Sty / Stt;
  t.intercept = ym - t.slope * xm;
  double chi2 = 0;
  for (size_t i : use) {
    const double r = (y[i] - t.intercept - t.slope * x[i]) / se[i];
    chi2 += r * r;
  }
  t.chi2_dof = chi2 / (t.n - 2);
  t.slope_se_raw = std::sqrt(1.0 / Stt);
  t.slope_se = t.slope_se_raw * std::sqrt(std::max(1.0, t.chi2_dof));
  return t;
}

} // namespace fb::analysis::mixing
