// fluidbed-test: ranks=1,2 timeout=900 labels=coupling
// Coupled gas-particle physics against analytic or published values (docs/design.md §4, rungs 2 and 4).
#include <array>
#include <cmath>
#include <fstream>

#include "run_case.hpp"

using namespace fb;
using fb::testing::run_case;

namespace {
bool root() { return fb::testing::comm_rank() == 0; }
constexpr double kPi = 3.14159265358979323846;
constexpr double kR = 8.314462618, kM = 0.02897;

// Koch-Hill written out again from docs/design.md §2 (independently of src/gas/drag.cpp), beta / (1 - eps).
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
  run::RunSummary s;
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

#include "checkpoint_read.hpp"

using fb::testing::latest_checkpoint;
using fb::testing::read_whole_dataset;

TEST(PackedBed, PressureDropMatchesTheDragLawAtTheMeasuredPorosity) {
  // 3000 particles settle into a bed 10 cells tall (DEM only), then are frozen and gas flows through at
  // U = 0.05 m/s (below minimum fluidization, 0.088 m/s). In steady flow through a fixed bed, -dp/dz =
  // beta(eps) U / eps^2 per cell (drag.hpp), and the cells of a layer are parallel paths: a layer's gradient is
  // U / mean(eps^2 / beta) over its cells, which the looser packing at the walls lowers. Checked across the bed's
  // core, the layers whose neighbours are bed too: at the bed's top and bottom the kernel spreads the porosity
  // over two cells and "the" porosity of a boundary layer is not defined. Within 5 % (issue).
  const std::array<int, 3> n = {4, 4, 24};
  const std::string geometry = "-domain_lx 0.005 -domain_ly 0.005 -domain_lz 0.03 -grid_nx 4 -grid_ny 4 -grid_nz 24 "
                               "-dem_floor_height 0.00125 ";
  const std::string dir = fb::testing::scratch_dir("packed");
  ASSERT_EQ(run_case(geometry + "-bed_count 3000 -bed_zmax 0.024 -bed_insertion lattice -run_time 0.12 -output_dir " +
                     dir),
            0);
  const double U = 0.05;
  run::RunSummary s;
  char gas[256];
  std::snprintf(gas, sizeof gas, "-gas_enabled -dem_frozen -gas_inflow_velocity %g -run_time 0.14 -run_average_start 0.13 ", U);
  ASSERT_EQ(run_case(geometry + gas + "-output_dir " + dir + " -restart " + dir, &s), 0);
  if (fb::testing::comm_rank() != 0) return;
  const auto eps = read_whole_dataset(latest_checkpoint(dir), "/gas/porosity");
  const auto p = read_whole_dataset(latest_checkpoint(dir), "/gas/pressure");
  const double d = 5e-4, mu = 1.8e-5, rho = 1e5 * kM / (kR * 293.15), h = 0.03 / n[2];
  std::vector<double> e_layer(n[2]), p_layer(n[2]), grad_pred(n[2]);
  double ergun = 0;
  for (int k = 0; k < n[2]; ++k) {
    double e = 0, pk = 0, conductance = 0; // layer means: porosity, pressure, eps^2/beta
    for (int j = 0; j < n[1]; ++j)
      for (int i = 0; i < n[0]; ++i) {
        const int c = i + n[0] * (j + n[1] * k);
        const double ec = eps[c];
        e += ec, pk += p[c];
        conductance += ec < 0.999 ? ec * ec / (koch_hill_beta_over_phi(ec, U / ec, d, rho, mu) * (1 - ec)) : 1e30;
      }
    const double m = n[0] * n[1];
    e_layer[k] = e / m, p_layer[k] = pk / m, grad_pred[k] = U / (conductance / m);
    const double phi = 1 - e_layer[k], ek = e_layer[k];
    if (ek < 0.999) ergun += (150 * mu * U * phi * phi / (ek * ek * ek * d * d) + 1.75 * rho * U * U * phi / (ek * ek * ek * d)) * h;
  }
  double meas = 0, pred = 0, core = 0, eps_core = 0;
  for (int k = 1; k + 2 < n[2]; ++k) {
    const bool bed = e_layer[k - 1] < 0.6 && e_layer[k] < 0.6 && e_layer[k + 1] < 0.6 && e_layer[k + 2] < 0.6;
    if (!bed) continue;
    meas += p_layer[k] - p_layer[k + 1];                // across the face between layers k and k + 1
    pred += 0.5 * (grad_pred[k] + grad_pred[k + 1]) * h; // half of each layer
    core += h, eps_core += 0.5 * (e_layer[k] + e_layer[k + 1]) * h;
  }
  printf("  packed bed core (%.1f mm at eps %.3f): dp %.4g Pa measured, %.4g Pa Koch-Hill at the measured eps "
         "(%+.2f %%); whole bed %.4g Pa, Ergun at the layer porosities %.4g Pa\n",
         1e3 * core, eps_core / core, meas, pred, 100 * (meas / pred - 1), s.bed_pressure_drop, ergun);
  ASSERT_GT(core, 4 * h); // a real core: at least four faces
  EXPECT_NEAR(meas, pred, 0.05 * pred);
  EXPECT_LT(eps_core / core, 0.5); // it is a packed bed
}

TEST(FluidizedBed, PressureDropCarriesTheBed) {
  // 2000 seed particles fluidized at 1 bar, u = 0.265 m/s (3 u_mf), in a 5 x 5 mm column. Averaged over a
  // bubbling period of 0.35 s, the gas pressure drop over the bed equals (bed weight - buoyancy) / area
  // (~47.5 Pa here, 272 Pa for the seed's bed) less what the distributor and the side walls carry. Two checks:
  //  * the momentum balance of the bed over the window [t0, t1]:
  //      mean(dp A + F_floor + F_walls) - (W - B) = M (v_cm(t1) - v_cm(t0)) / (t1 - t0),
  //    within 2 % of W - B: the gas and the particles exchange their momentum consistently. The bed's momentum
  //    change is measured (a slugging bed's centre of mass moves at ~0.1 m/s, which over 0.35 s is a few
  //    per cent of the weight, so it must be accounted, not bounded); what is left is the sampling of the floor
  //    force once per flow step (impacts last t_c ~ 5e-5 s, the flow step is 1e-4 s): 3500 samples of a force
  //    that is 4 % of the weight, a relative scatter ~ 1, give ~ 0.1 %; dp A also carries the gas's shear on
  //    the side walls (laminar duct flow at the interstitial velocity over the bed height: ~0.5 %), so 1 and 2
  //    ranks measure 1.010-1.013; 2 % is that plus the sampling;
  //  * dp itself within its noise of (W - B) / A less what the distributor carries: in a column 10 particles wide
  //    the distributor carries 2-5 % of the weight (particles rain onto it behind each slug); docs/coupling.md.
  const double t_avg = 0.25;
  double v0 = 0, v1 = 0, t0 = -1, t1 = 0;
  fb::run::RunHooks hooks;
  hooks.after_macro_step = [&](const fb::io::RunClock &clock, fb::dem::DemSystem &dem) {
    if (clock.t <= t_avg) return;
    fb::dem::DemStats st;
    if (dem.stats(&st) != PETSC_SUCCESS) return;
    if (t0 < 0) t0 = clock.t, v0 = st.mean_velocity[2];
    t1 = clock.t, v1 = st.mean_velocity[2];
  };
  run::RunSummary s;
  ASSERT_EQ(run_case("-domain_lx 0.005 -domain_ly 0.005 -domain_lz 0.04 -grid_nx 4 -grid_ny 4 -grid_nz 32 "
                     "-bed_count 2000 -bed_zmax 0.022 -bed_insertion lattice -gas_enabled -run_time 0.6 "
                     "-run_average_start 0.25 -checkpoint_at_end false -output_dir " +
                         fb::testing::scratch_dir("fluidized"),
                     &s, &hooks),
            0);
  const double A = 0.005 * 0.005, wb = s.bed_weight_per_area;
  const double m = 925 * 3.14159265358979 / 6 * 1.25e-10, weight = 2000 * m * 9.81;
  ASSERT_GT(t1, t0 + 0.3);
  // the samples of the mean start one flow step after t0's state: the window's momentum change is v1 - v0 over
  // t1 - t0 (the first sample's force acts over the step that ends at t0)
  const double dP_dt = 2000 * m * (v1 - v0) / (t1 - t0);
  const double sum = s.bed_pressure_drop * A + s.mean_floor_force + s.mean_side_wall_z;
  const double balance = (sum - dP_dt) / (wb * A);
  if (root())
    printf("  fluidized bed: dp %.3f Pa against (W - B)/A = %.3f Pa (%.3f); distributor %.3f, side walls %.3f; "
           "bed momentum change %.4f (v_cm %.4f -> %.4f m/s); balance %.4f (%.4f without the momentum change)\n",
           s.bed_pressure_drop, wb, s.bed_pressure_drop / wb, s.mean_floor_force / (wb * A),
           s.mean_side_wall_z / (wb * A), dP_dt / (wb * A), v0, v1, balance, sum / (wb * A));
  EXPECT_NEAR(balance, 1.0, 0.02);
  // dp alone: the distributor carries 2-5 % on average, and the mean over this 0.35 s window scatters by its
  // standard error (the summary's, from 0.1-s blocks: 3.5-5 % here), so dp lies in [1 - 0.04 - 2 SE, 1 + 2 SE]
  // of (W - B)/A with SE up to 5 %: [0.85, 1.10]. The balance above is the sharp check.
  if (root()) printf("  dp standard error %.3f Pa (%.2f %%)\n", s.bed_pressure_drop_se, 100 * s.bed_pressure_drop_se / wb);
  EXPECT_GT(s.bed_pressure_drop_se, 0.0);
  EXPECT_GT(s.bed_pressure_drop, 0.85 * wb);
  EXPECT_LT(s.bed_pressure_drop, 1.10 * wb);
  EXPECT_NEAR(wb, weight * (1 - 1.1887 / 925) / A, 1e-3 * wb);
}
