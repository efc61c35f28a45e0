#include "fluidbed/coupling/drag.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace fb::coupling::drag {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
bool valid_state(double eps, double slip, double d, double rho, double mu) {
  return eps > 0.0 && eps <= 1.0 && slip >= 0.0 && d > 0.0 && rho > 0.0 && mu > 0.0 && std::isfinite(slip);
}
// Gidaspow's switch: Ergun for eps <= 0.8, Wen-Yu above (Gidaspow 1994; MFiX drag_gs.f: IF(EP_g .LE. 0.8)).
constexpr double kGidaspowSwitch = 0.8;
} // namespace

Law parse_law(const std::string &name) {
  if (name == "koch_hill") return Law::KochHill;
  if (name == "gidaspow") return Law::Gidaspow;
  if (name == "beetstra") return Law::Beetstra;
  throw std::invalid_argument("unknown drag law '" + name +
                              "': gas_drag must be one of koch_hill, gidaspow, beetstra");
}

const char *law_name(Law law) {
  switch (law) {
  case Law::KochHill: return "koch_hill";
  case Law::Gidaspow: return "gidaspow";
  case Law::Beetstra: return "beetstra";
  }
  return "?";
}

namespace detail {

// Koch & Hill (2001, J. Fluid Mech. 448) as written in docs/design.md §2: the Pade fit below phi = 0.4 and the
// Carman-Kozeny-like 10 phi / eps^3 above. F is normalised such that beta = 18 mu eps^2 phi F / d^2
// (F0 -> 1 as phi -> 0: Stokes drag on an isolated sphere).
double koch_hill_F0(double phi) {
  if (phi <= 0.0) return 1.0; // phi ln(phi) -> 0; avoids 0 * (-inf)
  if (phi < 0.4) {
    double num = 1.0 + 3.0 * std::sqrt(phi / 2.0) + (135.0 / 64.0) * phi * std::log(phi) + 16.14 * phi;
    double den = 1.0 + 0.681 * phi - 8.48 * phi * phi + 8.16 * phi * phi * phi;
    return num / den;
  }
  double eps = 1.0 - phi;
  return 10.0 * phi / (eps * eps * eps);
}

double koch_hill_F3(double phi) {
  double eps = 1.0 - phi;
  double e2 = eps * eps;
  return 0.0673 + 0.212 * phi + 0.0232 / (e2 * e2 * eps);
}

// Cd Re of a single sphere (Schiller & Naumann up to Re = 1000, Newton regime above), written as Cd*Re so
// that Re -> 0 has the finite Stokes limit 24 instead of 0 * inf.
double wen_yu_CdRe(double re) {
  if (re < 1000.0) return 24.0 * (1.0 + 0.15 * std::pow(re, 0.687));
  return 0.44 * re;
}

// Beetstra, van der Hoef & Kuipers (2007), AIChE J. 53(2), 489-501, eq. for monodisperse arrays:
//   F = 10 phi/eps^2 + eps^2 (1 + 1.5 sqrt(phi))
//     + 0.413 Re / (24 eps^2) * (1/eps + 3 eps phi + 8.4 Re^-0.343) / (1 + 10^(3 phi) Re^-(1 + 4 phi)/2)
// with Re = eps rho |u - v| d / mu (superficial). The last fraction is evaluated multiplied through by
// t = Re^((1 + 4 phi)/2) so that Re -> 0 gives 0 rather than 0 * inf / inf.
double beetstra_F(double phi, double re) {
  double eps = 1.0 - phi;
  double f = 10.0 * phi / (eps * eps) + eps * eps * (1.0 + 1.5 * std::sqrt(phi));
  if (re > 0.0) {
    double t = std::pow(re, 0.5 * (1.0 + 4.0 * phi));
    double num = re * (1.0 / eps + 3.0 * eps * phi) + 8.4 * std::pow(re, 1.0 - 0.343);
    f += 0.413 / (24.0 * eps * eps) * num * t / (t + std::pow(10.0, 3.0 * phi));
  }
  return f;
}

} // namespace detail

// Normalisations (checked against the Carman-Kozeny limit -dp/dz = 180 mu U phi^2 / (eps^3 d^2) and
// -dp/dz = beta U / eps^2 of this convention):
//  * Koch-Hill F0 = 10 phi / eps^3 is normalised by the total fluid force on a particle, hence
//    beta = 18 mu eps^2 phi F / d^2 (docs/design.md §2).
//  * Beetstra's F(phi -> dense) = 10 phi / eps^2 is normalised by the drag force alone (eps times the total),
//    hence beta = 18 mu eps phi F / d^2 -- one power of eps fewer. This is how van der Hoef et al. (2005,
//    J. Fluid Mech. 528, eq. 5) and Beetstra et al. (2007) use it and how MFiX evaluates its BVK law
//    (F_Stokes = 18 mu eps / d^2 per unit solids volume, "differs from Koch-Hill by a factor eps_g").
//    With the eps^2 form the dense limit would be off by the factor eps against Carman-Kozeny.
//  * Gidaspow (1994): Ergun  beta = 150 phi^2 mu / (eps d^2) + 1.75 phi rho |u-v| / d      (eps <= 0.8)
//                     Wen-Yu beta = 0.75 Cd eps phi rho |u-v| eps^-2.65 / d = 0.75 CdRe mu phi eps^-2.65 / d^2
double beta(Law law, double eps, double slip, double d, double rho, double mu) {
  if (!valid_state(eps, slip, d, rho, mu)) return kNaN;
  double phi = 1.0 - eps;
  double re = reynolds(eps, slip, d, rho, mu);
  switch (law) {
  case Law::KochHill:
    return 18.0 * mu * eps * eps * phi * (detail::koch_hill_F0(phi) + 0.5 * detail::koch_hill_F3(phi) * re) / (d * d);
  case Law::Gidaspow:
    if (eps <= kGidaspowSwitch) return 150.0 * phi * phi * mu / (eps * d * d) + 1.75 * phi * rho * slip / d;
    return 0.75 * detail::wen_yu_CdRe(re) * mu * phi * std::pow(eps, -2.65) / (d * d);
  case Law::Beetstra:
    return 18.0 * mu * eps * phi * detail::beetstra_F(phi, re) / (d * d);
  }
  return kNaN;
}

SlipDrag prepare(Law law, double eps, double d, double rho, double mu) {
  SlipDrag s;
  s.law = law;
  s.valid = valid_state(eps, 0.0, d, rho, mu);
  if (!s.valid) return s;
  double phi = 1.0 - eps;
  s.re_per_slip = eps * rho * d / mu;
  switch (law) {
  case Law::KochHill: {
    double pre = 18.0 * mu * eps * eps * phi / (d * d);
    s.c0 = pre * detail::koch_hill_F0(phi);
    s.c1 = pre * 0.5 * detail::koch_hill_F3(phi) * s.re_per_slip;
    break;
  }
  case Law::Gidaspow:
    if (eps <= kGidaspowSwitch) {
      s.branch = 0;
      s.c0 = 150.0 * phi * phi * mu / (eps * d * d);
      s.c1 = 1.75 * phi * rho / d;
    } else {
      s.branch = 1;
      s.k = 0.75 * mu * phi * std::pow(eps, -2.65) / (d * d);
    }
    break;
  case Law::Beetstra:
    s.k = 18.0 * mu * eps * phi / (d * d);
    s.f_stokes = 10.0 * phi / (eps * eps) + eps * eps * (1.0 + 1.5 * std::sqrt(phi));
    s.b_a = 0.413 / (24.0 * eps * eps);
    s.b_pow10 = std::pow(10.0, 3.0 * phi);
    s.b_expo = 0.5 * (1.0 + 4.0 * phi);
    s.b_lin = 1.0 / eps + 3.0 * eps * phi;
    break;
  }
  return s;
}

double SlipDrag::beta(double slip) const {
  if (!valid || !(slip >= 0.0) || !std::isfinite(slip)) return kNaN;
  switch (law) {
  case Law::KochHill: return c0 + c1 * slip;
  case Law::Gidaspow:
    if (branch == 0) return c0 + c1 * slip;
    return k * detail::wen_yu_CdRe(re_per_slip * slip);
  case Law::Beetstra: {
    double re = re_per_slip * slip;
    double f = f_stokes;
    if (re > 0.0) {
      double t = std::pow(re, b_expo);
      f += b_a * (re * b_lin + 8.4 * std::pow(re, 1.0 - 0.343)) * t / (t + b_pow10);
    }
    return k * f;
  }
  }
  return kNaN;
}

} // namespace fb::coupling::drag
