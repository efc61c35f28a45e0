#pragma once
// Does the mixing time change with the operating pressure, beyond its scatter? A straight line
//   t95 = a + b log2(p / 1 bar)
// through the runs' mean t95, by weighted least squares with weights 1 / SE^2 (SE: the standard error of a run's
// mean over its windows, t95_summary.csv). b is the change per doubling of the pressure: the paper's series
// (1, 2, 4, 8, 16 bar) is evenly spaced in log2 p. The slope's standard error comes from the SEs and, when the
// points scatter about the line more than their SEs allow (chi^2 per degree of freedom > 1), is scaled up by
// sqrt(chi^2 / dof) (the Birge ratio), so that a trend is not claimed from SEs that understate the scatter
// between runs. docs/mixing.md, "The trend with pressure".
#include <cmath>
#include <string>
#include <vector>

namespace fb::analysis::mixing {

struct Trend {
  int n = 0;                 // points used
  double slope = NAN;  // b [units of y per unit of x]
  double intercept = NAN; // a, at x = 0
  double slope_se = NAN;  // standard error of b, scaled by sqrt(max(1, chi2_dof))
  double slope_se_raw = NAN; // from the SEs alone
  double chi2_dof = NAN;     // chi^2 / (n - 2)
  std::string note;             // "" or why there is no trend, or which points were left out
  bool valid() const { return n >= 3 && slope_se > 0; }
  double t_ratio() const { return slope / slope_se; } // slope in standard errors
};

// Weighted straight line through (x, y) with standard errors se. Points with a non-finite value or se <= 0 are
// left out (named in note); fewer than 3 points, or all at one x, give no trend (n < 3 or NaN slope, a note).
Trend weighted_line(const std::vector<double> &x, const std::vector<double> &y, const std::vector<double> &se);

} // namespace fb::analysis::mixing
