// fluidbed-test: ranks=1 timeout=60 labels=gas;drag
// Drag closures against values computed independently from the published formulas.
//
// The reference table below was made by this python3/mpmath script (40 digits, from the exact double inputs),
// written from the papers (as docs/design.md §2 and docs/gas.md §8 give them), not from src/gas/drag.cpp. Each row: law, eps, slip |u - v| [m/s],
// beta [kg m^-3 s^-1], for mu = 1.8e-5 Pa s, rho = 1.2 kg/m^3, d = 5e-4 m. Slips were chosen to give
// Re = eps rho |u-v| d / mu in {0, 1, 20, 300} (Koch-Hill, Ergun/Wen-Yu), {0, 0.5, 10, 200, 1000}
// (Beetstra) and 999.999 / 1000.001 / 5000 for the Wen-Yu Cd switch.
//
// # Independent reference values for tests/unit/test_drag.cpp, written from the published formulas
// # (not from src/gas/drag.cpp), evaluated in 40-digit arithmetic with mpmath from the exact double inputs.
// from mpmath import mp, mpf, sqrt, log, power
// mp.dps = 40
// mu, rho, d = mpf(1.8e-5), mpf(1.2), mpf(5e-4)
//
// def Re(eps, s): return eps*rho*s*d/mu
// # Koch & Hill as docs/design.md section 2
// def kh(eps, s):
//     phi = 1 - eps; re = Re(eps, s)
//     if phi == 0: F0 = mpf(1)
//     elif phi < mpf('0.4'):
//         F0 = (1 + 3*sqrt(phi/2) + mpf(135)/64*phi*log(phi) + mpf('16.14')*phi) / (1 + mpf('0.681')*phi - mpf('8.48')*phi**2 + mpf('8.16')*phi**3)
//     else: F0 = 10*phi/eps**3
//     F3 = mpf('0.0673') + mpf('0.212')*phi + mpf('0.0232')/eps**5
//     return 18*mu*eps**2*phi*(F0 + F3*re/2)/d**2
// # Gidaspow (1994): Ergun eps <= 0.8, Wen & Yu eps > 0.8 (as MFiX: IF(EP_g .LE. 0.8)). The switch is decided
// # on the double input: the double 0.8 stands for eps = 0.8, though mpf(0.8) = 0.80000000000000004 > mpf('0.8')
// # (an mpf comparison put the old table's eps = 0.8 rows on the Wen-Yu side, the same edge as the old code).
// def gid(eps, s):
//     phi = 1 - eps; re = Re(eps, s)
//     if float(eps) <= 0.8:
//         return 150*phi**2*mu/(eps*d**2) + mpf('1.75')*phi*rho*s/d
//     if re == 0: return mpf('0.75')*24*mu*phi*power(eps, mpf('-2.65'))/d**2
//     Cd = 24/re*(1 + mpf('0.15')*power(re, mpf('0.687'))) if re < 1000 else mpf('0.44')
//     return mpf('0.75')*Cd*eps*phi*rho*s*power(eps, mpf('-2.65'))/d
// # Beetstra, van der Hoef, Kuipers (2007), beta = 18 mu eps phi F / d^2
// def bvk(eps, s):
//     phi = 1 - eps; re = Re(eps, s)
//     F = 10*phi/eps**2 + eps**2*(1 + mpf('1.5')*sqrt(phi))
//     if re > 0:
//         F += mpf('0.413')*re/(24*eps**2)*(1/eps + 3*eps*phi + mpf('8.4')*power(re, mpf('-0.343')))/(1 + power(10, 3*phi)*power(re, -(1 + 4*phi)/2))
//     return 18*mu*eps*phi*F/d**2
//
// def slip_for(eps, re):  # slip giving Re in double precision, printed as a literal for the C++ test
//     return float(mpf(re)*mu/(mpf(eps)*rho*d))
//
// cases = []
// for eps in [0.4, 0.5, 0.600000001, 0.6, 0.9, 0.99, 1.0]:
//     for re in [0, 1, 20, 300]:
//         cases.append(('KochHill', eps, re))
// for eps in [0.4, 0.7, 0.799999999, 0.8, 0.800000001, 0.95]:
//     for re in [0, 1, 20, 300]:
//         cases.append(('Gidaspow', eps, re))
// for re in [999.999, 1000.001, 5000]:
//     cases.append(('Gidaspow', 0.9, re))
// for eps in [0.4, 0.6, 0.9, 0.99]:
//     for re in [0, 0.5, 10, 200, 1000]:
//         cases.append(('Beetstra', eps, re))
// f = {'KochHill': kh, 'Gidaspow': gid, 'Beetstra': bvk}
// for law, eps, re in cases:
//     s = slip_for(eps, re)
//     b = f[law](mpf(eps), mpf(s))
//     print('    {Law::%s, %r, %r, %s},' % (law, eps, s, mp.nstr(b, 17, min_fixed=-30, max_fixed=30)))
//
// The eps = 0.8 rows by hand from Ergun (phi = 0.2): 150 phi^2 mu / (eps d^2) = 150 * 0.04 * 1.8e-5 / (0.8 * 2.5e-7)
// = 540, plus 1.75 phi rho s / d = 840 s: 540, 571.5, 1170, 9990 at s = 0, 0.0375, 0.75, 11.25 m/s; the table's
// values differ from these in the 15th digit only because 1 - 0.8 in double is 0.19999999999999996. Checked with
//   python3 -c "print([150*(1-.8)**2*1.8e-5/(.8*5e-4**2)+1.75*(1-.8)*1.2*s/5e-4 for s in (0,.0375,.75,11.25)])"
// -> [539.9999999999998, 571.4999999999998, 1169.9999999999995, 9989.999999999998].
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <vector>

#include "fluidbed/coupling/drag.hpp"

using fb::coupling::drag::Law;

namespace {
constexpr double kMu = 1.8e-5, kRho = 1.2, kD = 5e-4;
// Same formula in double precision against 40-digit arithmetic: a few ulps per operation, pow() included.
constexpr double kRelTol = 1e-12;

struct Row {
  Law law;
  double eps, slip, beta;
};
const std::vector<Row> kTable = {
    {Law::KochHill, 0.4, 0.0, 11663.999999999998},
    {Law::KochHill, 0.4, 0.075, 11817.039455999998},
    {Law::KochHill, 0.4, 1.5, 14724.789119999998},
    {Law::KochHill, 0.4, 22.5, 57575.83679999999},
    {Law::KochHill, 0.5, 0.0, 6479.9999999999999},
    {Law::KochHill, 0.5, 0.060000000000000005, 6554.1716999999999},
    {Law::KochHill, 0.5, 1.2, 7963.4339999999998},
    {Law::KochHill, 0.5, 18.0, 28731.509999999999},
    {Law::KochHill, 0.600000001, 0.0, 3420.3546974882894},
    {Law::KochHill, 0.600000001, 0.049999999916666676, 3462.3874524715345},
    {Law::KochHill, 0.600000001, 0.9999999983333334, 4261.0097971531926},
    {Law::KochHill, 0.600000001, 14.999999975000001, 16030.181192461838},
    {Law::KochHill, 0.6, 0.0, 3456.0000000000005},
    {Law::KochHill, 0.6, 0.05, 3498.0327552000005},
    {Law::KochHill, 0.6, 1.0, 4296.6551040000005},
    {Law::KochHill, 0.6, 15.000000000000002, 16065.826560000002},
    {Law::KochHill, 0.9, 0.0, 296.37131141773571},
    {Law::KochHill, 0.9, 0.03333333333333333, 303.07872163995793},
    {Law::KochHill, 0.9, 0.6666666666666666, 430.51951586218011},
    {Law::KochHill, 0.9, 10.0, 2308.5943780844018},
    {Law::KochHill, 0.99, 0.0, 16.116631366105539},
    {Law::KochHill, 0.99, 0.030303030303030304, 16.71245892609591},
    {Law::KochHill, 0.99, 0.6060606060606061, 28.033182565912946},
    {Law::KochHill, 0.99, 9.090909090909092, 194.86489936321665},
    {Law::KochHill, 1.0, 0.0, 0.0},
    {Law::KochHill, 1.0, 0.030000000000000002, 0.0},
    {Law::KochHill, 1.0, 0.6, 0.0},
    {Law::KochHill, 1.0, 9.0, 0.0},
    {Law::Gidaspow, 0.4, 0.0, 9719.9999999999986},
    {Law::Gidaspow, 0.4, 0.075, 9908.9999999999986},
    {Law::Gidaspow, 0.4, 1.5, 13499.999999999998},
    {Law::Gidaspow, 0.4, 22.5, 66419.999999999993},
    {Law::Gidaspow, 0.7, 0.0, 1388.571428571429},
    {Law::Gidaspow, 0.7, 0.042857142857142864, 1442.5714285714291},
    {Law::Gidaspow, 0.7, 0.8571428571428572, 2468.5714285714292},
    {Law::Gidaspow, 0.7, 12.857142857142858, 17588.571428571431},
    {Law::Gidaspow, 0.799999999, 0.0, 540.00000607500025},
    {Law::Gidaspow, 0.799999999, 0.037500000046875, 571.50000627187525},
    {Law::Gidaspow, 0.799999999, 0.7500000009375001, 1170.0000100125004},
    {Law::Gidaspow, 0.799999999, 11.2500000140625, 9990.000065137502},
    {Law::Gidaspow, 0.8, 0.0, 539.99999999999972}, // Ergun at the switch itself (eps <= 0.8)
    {Law::Gidaspow, 0.8, 0.0375, 571.49999999999971},
    {Law::Gidaspow, 0.8, 0.75, 1169.9999999999995},
    {Law::Gidaspow, 0.8, 11.25, 9989.9999999999971},
    {Law::Gidaspow, 0.800000001, 0.0, 468.21629930492868}, // Wen-Yu just above
    {Law::Gidaspow, 0.800000001, 0.037499999953125, 538.44874420066798},
    {Law::Gidaspow, 0.800000001, 0.7499999990625, 1018.1943965231682},
    {Law::Gidaspow, 0.800000001, 11.2499999859375, 4002.6520311574532},
    {Law::Gidaspow, 0.95, 0.0, 74.23478445255276},
    {Law::Gidaspow, 0.95, 0.031578947368421054, 85.370002120435673},
    {Law::Gidaspow, 0.95, 0.6315789473684211, 161.43274309096393},
    {Law::Gidaspow, 0.95, 9.473684210526317, 634.61270189151282},
    {Law::Gidaspow, 0.9, 33.3333, 3129.0359055614226},
    {Law::Gidaspow, 0.9, 33.33336666666666, 3141.2624334611182},
    {Law::Gidaspow, 0.9, 166.66666666666666, 15706.296461009131},
    {Law::Beetstra, 0.4, 0.0, 11771.589731520207},
    {Law::Beetstra, 0.4, 0.0375, 11772.716300184155},
    {Law::Beetstra, 0.4, 0.75, 12813.140787374867},
    {Law::Beetstra, 0.4, 15.0, 42210.418400839373},
    {Law::Beetstra, 0.4, 75.0, 145708.50811241307},
    {Law::Beetstra, 0.6, 0.0, 3674.2026430892279},
    {Law::Beetstra, 0.6, 0.025, 3676.6248490754704},
    {Law::Beetstra, 0.6, 0.5, 4187.9228836200696},
    {Law::Beetstra, 0.6, 10.0, 14651.676250916572},
    {Law::Beetstra, 0.6, 50.00000000000001, 50747.632515538081},
    {Law::Beetstra, 0.9, 0.0, 283.29344005326773},
    {Law::Beetstra, 0.9, 0.016666666666666666, 286.80935748599741},
    {Law::Beetstra, 0.9, 0.3333333333333333, 375.35561628211164},
    {Law::Beetstra, 0.9, 6.666666666666667, 1580.6629845276528},
    {Law::Beetstra, 0.9, 33.333333333333336, 5568.9799072448542},
    {Law::Beetstra, 0.99, 0.0, 15.770427205090924},
    {Law::Beetstra, 0.99, 0.015151515151515152, 16.289724105983948},
    {Law::Beetstra, 0.99, 0.30303030303030304, 24.02997422005313},
    {Law::Beetstra, 0.99, 6.0606060606060606, 117.19076935706585},
    {Law::Beetstra, 0.99, 30.303030303030305, 415.22641981136101},
};

double rel(double a, double b) { return b == 0.0 ? std::fabs(a) : std::fabs(a - b) / std::fabs(b); }
} // namespace

TEST(Drag, MatchesIndependentReference) {
  for (const Row &r : kTable) {
    double b = fb::coupling::drag::beta(r.law, r.eps, r.slip, kD, kRho, kMu);
    EXPECT_LE(rel(b, r.beta), kRelTol) << fb::coupling::drag::law_name(r.law) << " eps=" << r.eps << " slip=" << r.slip
                                       << " beta=" << b << " ref=" << r.beta;
  }
}

// The DEM sub-step form must give the same number as the full evaluation (it is the same formula with the
// slip-independent pieces hoisted; only the order of a few multiplications differs).
TEST(Drag, PreparedFormEqualsFullEvaluation) {
  for (const Row &r : kTable) {
    auto s = fb::coupling::drag::prepare(r.law, r.eps, kD, kRho, kMu);
    for (double slip : {r.slip, 0.5 * r.slip, 2.0 * r.slip + 1e-3}) {
      double full = fb::coupling::drag::beta(r.law, r.eps, slip, kD, kRho, kMu);
      EXPECT_LE(rel(s.beta(slip), full), 1e-13) << fb::coupling::drag::law_name(r.law) << " eps=" << r.eps << " slip=" << slip;
    }
  }
  // Koch-Hill and Ergun are affine in |u - v|: c0 + c1 s exactly.
  auto kh = fb::coupling::drag::prepare(Law::KochHill, 0.4, kD, kRho, kMu);
  EXPECT_LE(rel(kh.beta(0.0), 11663.999999999998), kRelTol);
  EXPECT_LE(rel(kh.beta(1.5) - kh.beta(0.0), 14724.789119999998 - 11663.999999999998), 1e-11);
}

// Branch points: which side each law takes, and the size of the jump the published law has there.
TEST(Drag, BranchPointsAndContinuity) {
  auto B = [](Law l, double eps, double slip) { return fb::coupling::drag::beta(l, eps, slip, kD, kRho, kMu); };
  // Koch-Hill at phi = 0.4: the Pade fit (below) and 10 phi/eps^3 (at and above) differ by 1.04 % in the
  // Stokes limit: F0(0.4-) = 18.327518000824629, F0(0.4) = 18.518518518518519 (mpmath, 30 digits).
  double below = B(Law::KochHill, 0.6 + 1e-12, 0.0), at = B(Law::KochHill, 0.6, 0.0);
  // The 1e-12 offset in eps moves the ratio by ~1e-11.
  EXPECT_NEAR(at / below, 1.0104215157603608, 1e-10);
  // ... while each branch on its own is continuous: eps = 0.6 and 0.6 - 1e-9 agree to O(1e-8).
  EXPECT_LE(rel(B(Law::KochHill, 0.6 - 1e-9, 1.0), B(Law::KochHill, 0.6, 1.0)), 1e-7);
  // Gidaspow at eps = 0.8: Ergun 540.0 at and below the switch, Wen-Yu 468.2 above it (Stokes limit) -- a 13 % jump.
  EXPECT_NEAR(B(Law::Gidaspow, 0.8, 0.0) / B(Law::Gidaspow, 0.8 + 1e-12, 0.0), 540.0 / 468.21630319697658, 1e-9);
  EXPECT_LE(rel(B(Law::Gidaspow, 0.8, 0.0), B(Law::Gidaspow, 0.8 - 1e-12, 0.0)), 1e-10); // Ergun on both sides
  // Wen-Yu at Re = 1000: Schiller-Naumann gives Cd = 0.43836, Newton 0.44: a 0.37 % jump.
  double s_lo = 1000.0 * kMu / (0.9 * kRho * kD) * (1.0 - 1e-12), s_hi = s_lo * (1.0 + 2e-12);
  EXPECT_NEAR(B(Law::Gidaspow, 0.9, s_hi) / B(Law::Gidaspow, 0.9, s_lo), 0.44 / (0.024 * (1.0 + 0.15 * std::pow(1000.0, 0.687))),
              1e-9);
  // Beetstra is smooth: no jump anywhere, e.g. across eps = 0.6 and Re = 1000.
  EXPECT_LE(rel(B(Law::Beetstra, 0.6 + 1e-9, 0.5), B(Law::Beetstra, 0.6, 0.5)), 1e-7);
}

// Limits every law must have: no drag without particles, and the Carman-Kozeny dense limit
// -dp/dz = 180 mu U phi^2 / (eps^3 d^2) = beta U / eps^2 (Koch-Hill at phi >= 0.4 is exactly that; Beetstra's
// Stokes part is 10 phi/eps^2 + eps^2 (1 + 1.5 sqrt(phi)), i.e. Carman-Kozeny times 1 + eps^4 (1 + 1.5 sqrt phi)/(10 phi)).
TEST(Drag, PhysicalLimits) {
  for (Law l : {Law::KochHill, Law::Gidaspow, Law::Beetstra}) EXPECT_EQ(fb::coupling::drag::beta(l, 1.0, 0.3, kD, kRho, kMu), 0.0);
  double eps = 0.4, phi = 0.6;
  double ck = 180.0 * kMu * phi * phi / (eps * kD * kD); // beta of Carman-Kozeny in this convention
  EXPECT_LE(rel(fb::coupling::drag::beta(Law::KochHill, eps, 0.0, kD, kRho, kMu), ck), 1e-14);
  double bvk_excess = eps * eps * eps * eps * (1.0 + 1.5 * std::sqrt(phi)) / (10.0 * phi);
  EXPECT_LE(rel(fb::coupling::drag::beta(Law::Beetstra, eps, 0.0, kD, kRho, kMu), ck * (1.0 + bvk_excess)), 1e-14);
  // Invalid states give NaN (caught by the solvers' guards), never a number.
  EXPECT_TRUE(std::isnan(fb::coupling::drag::beta(Law::KochHill, 0.0, 0.1, kD, kRho, kMu)));
  EXPECT_TRUE(std::isnan(fb::coupling::drag::beta(Law::Beetstra, 1.2, 0.1, kD, kRho, kMu)));
  EXPECT_TRUE(std::isnan(fb::coupling::drag::beta(Law::Gidaspow, 0.5, -1.0, kD, kRho, kMu)));
  EXPECT_TRUE(std::isnan(fb::coupling::drag::prepare(Law::KochHill, -0.1, kD, kRho, kMu).beta(0.1)));
}

TEST(Drag, ParseLaw) {
  EXPECT_EQ(fb::coupling::drag::parse_law("koch_hill"), Law::KochHill);
  EXPECT_EQ(fb::coupling::drag::parse_law("gidaspow"), Law::Gidaspow);
  EXPECT_EQ(fb::coupling::drag::parse_law("beetstra"), Law::Beetstra);
  try {
    fb::coupling::drag::parse_law("ergun");
    FAIL() << "unknown law accepted";
  } catch (const std::invalid_argument &e) {
    EXPECT_NE(std::string(e.what()).find("gas_drag"), std::string::npos);
  }
}
