// fluidbed-test: ranks=1,2,4 timeout=120 labels=dem
// Particle-wall impacts on the floor against the analytic solution with m_eff = m (docs/design.md §2):
// normal restitution and contact time sqrt(2) t_c, oblique sticking (e_t of the contact point) and sliding
// (tangential impulse = mu times the integral of |F_n|). The wall normal is fixed, so these are exact 1-D
// problems up to the integrator's error.
#include <cmath>

#include "analytic_contact.hpp"
#include "dem_scene.hpp"

using namespace fb;
using fb::testing::AnalyticContact;
using fb::testing::DemScene;

namespace {
const std::string kBase =
    "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 4 -grid_ny 4 -grid_nz 4 -domain_gravity 0 ";
constexpr int kPhases = 8;

struct WallImpact {
  fb::testing::ParticleState before, after;
  double t_start = -1, t_end = -1, Jn_abs = 0;
};

// A particle above the floor at (x, y) = (2.3, 7.1) mm moving (vt, 0, -vn), (2 + phase) steps from contact.
WallImpact impact(double vn, double vt, double phase, dem::ContactModel *model) {
  DemScene S(kBase);
  PetscCallAbort(PETSC_COMM_WORLD, S.read());
  dem::ContactModel cm0;
  PetscCallAbort(PETSC_COMM_WORLD, cm0.setup(PETSC_COMM_WORLD, S.dem_params.contact));
  const double R = cm0.R, dt0 = cm0.pp.t_contact / S.dem_params.time_step.steps_per_collision;
  std::vector<dem::ParticleInit> p(1);
  p[0] = {{0.0023, 0.0071, R + (2.0 + phase) * vn * dt0}, {vt, 0, -vn}, {0, 0, 0}};
  PetscCallAbort(PETSC_COMM_WORLD, S.create(p));
  *model = S.dem.model();
  WallImpact m;
  m.before = S.gather()[0];
  const double dt = S.dem.dt();
  double z_prev = m.before.x[2], t = 0;
  for (int k = 0; k < 5000 && m.t_end < 0; ++k) {
    PetscCallAbort(PETSC_COMM_WORLD, S.dem.step());
    t += dt;
    auto st = S.gather()[0];
    double z = st.x[2];
    if (m.t_start < 0 && z < R) m.t_start = t - dt + dt * (z_prev - R) / (z_prev - z);
    if (m.t_start >= 0 && z >= R) m.t_end = t - dt + dt * (R - z_prev) / (z - z_prev);
    if (z < R) m.Jn_abs += std::fabs(st.f[2]) * dt;
    z_prev = z;
  }
  m.after = S.gather()[0];
  return m;
}
} // namespace

TEST(WallImpact, NormalRestitutionAndContactTime) {
  double worst_e = 0, worst_t = 0;
  for (int k = 0; k < kPhases; ++k) {
    dem::ContactModel cm;
    WallImpact m = impact(0.2, 0.0, (k + 0.5) / kPhases, &cm);
    AnalyticContact A{cm.mass, cm.pw.kn, cm.pw.eta_n};
    ASSERT_NEAR(A.e(), cm.e_n, 1e-12);
    ASSERT_NEAR(cm.pw.t_contact, std::sqrt(2.0) * cm.pp.t_contact, 1e-12 * cm.pw.t_contact); // m_eff = m
    worst_e = std::max(worst_e, std::fabs(m.after.v[2] / 0.2 - cm.e_n) / cm.e_n);
    worst_t = std::max(worst_t, std::fabs(m.t_end - m.t_start - A.t_contact()) / A.t_contact());
  }
  if (fb::testing::comm_rank() == 0)
    printf("  wall: worst e_n error %.3f %%, contact time %.3f %%\n", 100 * worst_e, 100 * worst_t);
  // a wall contact lasts sqrt(2) t_c, i.e. 28 steps at N_c = 20: the particle-particle tolerances hold
  EXPECT_LT(worst_e, 0.005);
  EXPECT_LT(worst_t, 0.01);
}

TEST(WallImpact, ObliqueStickingTangentialRestitution) {
  // contact-point velocity along x: v_x - R w_y (normal -z). v_t / v_n = 0.005: sticking with mu = 0.1.
  double sum = 0, et = 0;
  for (int k = 0; k < kPhases; ++k) {
    dem::ContactModel cm;
    WallImpact m = impact(0.02, 1e-4, (k + 0.5) / kPhases, &cm);
    double before = m.before.v[0] - cm.R * m.before.w[1], after = m.after.v[0] - cm.R * m.after.w[1];
    sum += -after / before, et = cm.e_t;
  }
  if (fb::testing::comm_rank() == 0) printf("  wall: e_t mean %.5f (case %.3f)\n", sum / kPhases, et);
  EXPECT_NEAR(sum / kPhases, et, 0.01 * et); // as for particle pairs: the phase error averages out
}

TEST(WallImpact, ObliqueSlidingImpulse) {
  // v_t / v_n = 2: sliding all through; J_t = m |dv_x| = mu integral |F_n| (analytic, m_eff = m)
  dem::ContactModel cm;
  WallImpact m = impact(0.2, 0.4, 0.5, &cm);
  AnalyticContact A{cm.mass, cm.pw.kn, cm.pw.eta_n};
  double Jt = cm.mass * std::fabs(m.after.v[0] - m.before.v[0]);
  double Jn = cm.mass * std::fabs(m.after.v[2] - m.before.v[2]);
  if (fb::testing::comm_rank() == 0)
    printf("  wall sliding: J_t %.5e  mu int|F_n| %.5e (analytic)  net J_n %.5e (analytic %.5e)\n", Jt,
           cm.mu * A.abs_impulse(0.2), Jn, cm.mass * (1 + cm.e_n) * 0.2);
  EXPECT_NEAR(Jn, cm.mass * (1 + cm.e_n) * 0.2, 0.005 * Jn);
  EXPECT_NEAR(Jt, cm.mu * A.abs_impulse(0.2), 0.01 * Jt);
  // friction turned the particle: the contact point still slides forward after the impact
  EXPECT_GT(m.after.v[0] - cm.R * m.after.w[1], 0.0);
}
