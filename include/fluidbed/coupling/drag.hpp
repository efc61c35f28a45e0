#pragma once
// Gas-particle drag closures (the law of all drag, which lives in coupling/ whole: the law and its
// linearisation here, the deposit on the gas and the force on the particles in coupling.hpp): the interphase momentum-transfer coefficient beta [kg m^-3 s^-1].
//
// Convention (docs/design.md §2, the one the Kuipers group uses with the seed paper):
//   gas momentum sink     S_p = beta (u - v)                     (continuum limit of paper eq. 2)
//   force on one particle F_d = V_p beta / (1 - eps) (u - v)     (paper eq. 3, beside -V_p grad p)
// u is the interstitial gas velocity, v the particle velocity, eps the gas volume fraction (porosity),
// phi = 1 - eps the solids fraction. In a fixed bed the mixture balance then reads
//   -dp/dz = beta U / eps^2  (U = eps u the superficial velocity),
// which is the relation the packed-bed test checks.
//
// Every law is defined for 0 < eps <= 1 and slip >= 0; outside that range beta() returns NaN so that the
// callers' non-finite guards stop the run instead of silently continuing.
#include <string>

namespace fb::coupling::drag {

enum class Law { KochHill, Gidaspow, Beetstra };

// "koch_hill" | "gidaspow" | "beetstra" (the values of the case key gas_drag); throws std::invalid_argument
// naming the accepted spellings otherwise.
Law parse_law(const std::string &name);
const char *law_name(Law law);

// beta for a particle of diameter d [m] in gas of density rho_g [kg/m^3] and viscosity mu_g [Pa s] at
// porosity eps and slip speed |u - v| [m/s].
double beta(Law law, double eps, double slip_speed, double d, double rho_g, double mu_g);

// The particle Reynolds number every law here uses: Re = eps rho_g |u - v| d / mu_g (superficial slip).
inline double reynolds(double eps, double slip_speed, double d, double rho_g, double mu_g) {
  return eps * rho_g * slip_speed * d / mu_g;
}

// The pieces of beta that do not depend on the slip speed, for the DEM sub-steps: eps, d and the gas
// properties are held through a flow step while the particle velocity (hence |u - v|) changes every DEM
// step. For Koch-Hill and Ergun beta is affine in |u - v| (beta = c0 + c1 |u - v|), so re-evaluation is one
// multiply-add; Wen-Yu and Beetstra keep their pow() calls but nothing else.
struct SlipDrag {
  Law law = Law::KochHill;
  int branch = 0;        // Gidaspow: 0 Ergun (eps <= 0.8), 1 Wen-Yu (eps > 0.8)
  double c0 = 0, c1 = 0; // affine laws: beta = c0 + c1 |u - v|
  double re_per_slip = 0; // Re / |u - v| = eps rho d / mu
  double k = 0;          // law-specific prefactor (Wen-Yu: 0.75 mu phi eps^-2.65 / d^2; Beetstra: 18 mu eps phi / d^2)
  double f_stokes = 0;   // Beetstra: low-Re part of F
  double b_a = 0, b_pow10 = 0, b_expo = 0; // Beetstra: 0.413/(24 eps^2), 10^(3 phi), (1 + 4 phi)/2
  double b_lin = 0;      // Beetstra: 1/eps + 3 eps phi
  bool valid = false;

  double beta(double slip_speed) const;
};

SlipDrag prepare(Law law, double eps, double d, double rho_g, double mu_g);

// beta as the DEM sub-steps use it, beta(s) ~ c0 + c1 s in the slip speed s, fixed through a flow step at its
// start: exact for the affine laws (Koch-Hill, Ergun), the tangent at the current slip for the others (Wen-Yu,
// Beetstra), so that the drag follows the particle's own velocity change within the flow step (docs/coupling.md).
struct Linear {
  double c0, c1;
};
// (inline: the coupling's per-particle loop compiles it in place, as it did when the choice was written there)
inline Linear linearise(const SlipDrag &sd, double slip) {
  const bool affine = sd.law == Law::KochHill || (sd.law == Law::Gidaspow && sd.branch == 0);
  if (affine) return {sd.c0, sd.c1};
  // tangent of beta(slip) at the current slip, by a one-sided difference small against the slip
  const double b0 = sd.beta(slip), ds = 1e-6 + 1e-3 * slip;
  const double c1 = (sd.beta(slip + ds) - b0) / ds;
  return {b0 - c1 * slip, c1};
}

// The individual published pieces, exposed for tests and for the docs' tables.
namespace detail {
double koch_hill_F0(double phi);   // low-Re normalised drag, both branches
double koch_hill_F3(double phi);   // inertial coefficient
double wen_yu_CdRe(double re);     // Cd * Re of the single sphere (Schiller-Naumann below Re = 1000, 0.44 Re above)
double beetstra_F(double phi, double re); // normalised drag F(phi, Re) of Beetstra et al. (2007)
} // namespace detail

} // namespace fb::coupling::drag
