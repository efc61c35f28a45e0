#pragma once
// The analytic binary collision of the linear spring-dashpot law: the overlap is a damped oscillator
// delta(t) = v0/wd exp(-b t) sin(wd t) with b = eta/(2 m_eff), wd^2 = k/m_eff - b^2, for 0 <= t <= pi/wd.
#include <cmath>

namespace fb::testing {

struct AnalyticContact {
  double m_eff, kn, eta;
  static constexpr double kPi = 3.14159265358979323846;
  double b() const { return eta / (2 * m_eff); }
  double wd() const { return std::sqrt(kn / m_eff - b() * b()); }
  double t_contact() const { return kPi / wd(); }
  double e() const { return std::exp(-b() * t_contact()); }
  double peak(double v0) const {
    double ts = std::atan(wd() / b()) / wd();
    return v0 / wd() * std::exp(-b() * ts) * std::sin(wd() * ts);
  }
  // integral of |F_n| over the contact (the short attractive end of the linear dashpot counts), by quadrature
  double abs_impulse(double v0) const {
    const int n = 200000;
    double s = 0, h = t_contact() / n;
    for (int i = 0; i < n; ++i) {
      double t = (i + 0.5) * h, e = std::exp(-b() * t);
      double d = v0 / wd() * e * std::sin(wd() * t);
      double dd = v0 * e * (std::cos(wd() * t) - b() / wd() * std::sin(wd() * t));
      s += std::fabs(kn * d + eta * dd) * h;
    }
    return s;
  }
};

} // namespace fb::testing
