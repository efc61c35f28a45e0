// fluidbed-test: ranks=1,2 timeout=900 labels=coupling
// Coupled gas-particle physics against analytic or published values (DESIGN.md section 5, rungs 2 and 4).
#include <cmath>

#include "run_case.hpp"

using namespace fb;
using fb::testing::run_case;

namespace {
bool root() { return fb::testing::comm_rank() == 0; }
constexpr double kPi = 3.14159265358979323846;
constexpr double kR = 8.314462618, kM = 0.02897;

// Koch-Hill written out again from DESIGN.md (independently of src/gas/drag.cpp), beta / (1 - eps).
double koch_hill_beta_over_phi(double eps, double slip, double d, double rho, double mu) {
  const double phi = 1 - eps, re = eps * rho * slip * d / mu;
  const double F0 = phi < 0.4 ? (1 + 3 * std::sqrt(phi / 2) + 135.0 / 64 * phi * std::log(phi) + 16.14 * phi) /
                                    (1 + 0.681 * phi - 8.48 * phi * phi + 8.16 * phi * phi * phi)
                              : 10 * phi / (eps * eps * eps);
  const double F3 = 0.0673 + 0.212 * phi + 0.0232 / std::pow(eps, 5);
  return 18 * mu * eps * eps * (F0 + 0.5 * F3 * re) / (d * d);
}

// Wen-Yu (Gidaspow for eps >= 0.8) at eps -> 1: beta / (1 - eps) = 0.75 Cd rho slip / d, the Schiller-Naumann
// single-sphere drag.
double wen_yu_beta_over_phi(double slip, double d, double rho, double mu) {
  const double re = rho * slip * d / mu;
  const double cd = re < 1000 ? 24 / re * (1 + 0.15 * std::pow(re, 0.687)) : 0.44;
  return 0.75 * cd * rho * slip / d;
}

// One seed particle at 16 bar settles from rest in quiescent gas (the gas's hydrostatic pressure gives the
// buoyancy). With one-way coupling, as for a particle alone in a large volume, its speed tends to the v_t of the
// drag law, (rho_p - rho_g) V g = V beta/(1-eps) v_t. Relaxation time ~ v_t / g = 0.05 s; 0.5 s leaves e^-9.
void settle_one(const char *law, double (*beta_over_phi)(double, double, double, double)) {
  const double d = 5e-4, rho_p = 925, p = 16e5, T = 293.15, mu = 1.8e-5, g = 9.81;
  const double rho = p * kM / (kR * T), V = kPi / 6 * d * d * d;
  double lo = 0, hi = 10; // bisection on the force balance
  for (int i = 0; i < 200; ++i) {
    double s = 0.5 * (lo + hi);
    ((rho_p - rho) * V * g > V * beta_over_phi(s, d, rho, mu) * s ? lo : hi) = s;
  }
  const double vt = 0.5 * (lo + hi);
  char opts[1024];
  std::snprintf(opts, sizeof opts,
                "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.4 -grid_nx 2 -grid_ny 2 -grid_nz 80 -bed_source file "
                "-bed_file %s -gas_enabled -gas_pressure %g -gas_inflow_velocity 0 -gas_drag %s "
                "-coupling_mode one_way -run_time 0.5 -checkpoint_at_end false -output_dir %s",
                fb::testing::source_path("tests/data/one_particle_high.data").c_str(), p, law,
                fb::testing::scratch_dir(std::string("terminal_") + law).c_str());
  RunSummary s;
  ASSERT_EQ(run_case(opts, &s), 0);
  const double vp = -s.dem.mean_velocity[2];
  if (root()) printf("  %s: v_t %.5f m/s at 16 bar; the settling particle reached %.5f m/s\n", law, vt, vp);
  EXPECT_NEAR(vp, vt, 0.01 * vt);
  EXPECT_GT(s.dem.z_max, 0.05); // it never reached the floor
}
} // namespace

TEST(SingleParticle, TerminalVelocityKochHill) {
  settle_one("koch_hill", [](double s, double d, double rho, double mu) {
    return koch_hill_beta_over_phi(1 - 1e-9, s, d, rho, mu);
  });
}

TEST(SingleParticle, TerminalVelocityWenYu) { settle_one("gidaspow", wen_yu_beta_over_phi); }
