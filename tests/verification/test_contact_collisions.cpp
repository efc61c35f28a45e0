// fluidbed-test: ranks=1,2,4 timeout=180 labels=dem
// Binary collisions against the analytic linear spring-dashpot solution (docs/design.md §4, rung 1).
// The two particles straddle the rank boundary on 2 and 4 ranks, so the pair is computed through ghosts.
// Every case is run at several onset phases (where inside a step the contact begins), because the dashpot
// switches on and off inside a step and the error depends on that phase.
#include <cmath>

#include "analytic_contact.hpp"
#include "dem_scene.hpp"

using namespace fb;
using fb::testing::DemScene;
using fb::testing::ParticleState;

namespace {
constexpr int kPhases = 8;

// The seed's particles in a 10 mm box of 4^3 cells (2.5 mm >= cut-off), no gravity.
const std::string kBase =
    "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 4 -grid_ny 4 -grid_nz 4 -domain_gravity 0 ";

using Analytic = fb::testing::AnalyticContact;

struct Measured {
  double t_start = -1, t_end = -1, peak = 0; // peak: parabola through the three samples around the largest
  double sample_prev = 0, sample_max = 0, sample_next = -1;
  ParticleState a0, b0, a1, b1;          // before and after
  double n0[3] = {1, 0, 0}, n1[3] = {1, 0, 0}; // line of centres at contact start and end
  double Jn_abs = 0, Jt_abs = 0;          // integrals of |F_n| and |F_t| on particle 0, from the step forces
  bool slid_everywhere = true;            // |F_t| = mu |F_n| at every step in contact
};

// Contact-point velocity of a relative to b, tangential to n.
void contact_vt(const ParticleState &a, const ParticleState &b, const double n[3], double R, double out[3]) {
  double ws[3] = {a.w[0] + b.w[0], a.w[1] + b.w[1], a.w[2] + b.w[2]};
  double vr[3] = {a.v[0] - b.v[0] + R * (ws[1] * n[2] - ws[2] * n[1]),
                  a.v[1] - b.v[1] + R * (ws[2] * n[0] - ws[0] * n[2]),
                  a.v[2] - b.v[2] + R * (ws[0] * n[1] - ws[1] * n[0])};
  double vn = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
  for (int k = 0; k < 3; ++k) out[k] = vr[k] - vn * n[k];
}

// Particle 0 left of the centre moving +x with (vn/2, vt/2, 0), particle 1 mirrored, across the rank cut.
// The surfaces start (2 + phase) steps of approach apart.
Measured collide(const std::string &opts, double vn, double vt, double phase, dem::ContactModel *model = nullptr) {
  DemScene S(kBase + opts);
  PetscCallAbort(PETSC_COMM_WORLD, S.read());
  dem::ContactModel cm0;
  PetscCallAbort(PETSC_COMM_WORLD, cm0.setup(PETSC_COMM_WORLD, S.dem_params.contact));
  const double d = cm0.d;
  const double gap = (2.0 + phase) * vn * cm0.pp.t_contact / S.dem_params.time_step.steps_per_collision;
  const double c = 0.005;
  std::vector<dem::ParticleInit> p(2);
  p[0] = {{c - 0.5 * d - 0.5 * gap, c, c}, {0.5 * vn, 0.5 * vt, 0}, {0, 0, 0}};
  p[1] = {{c + 0.5 * d + 0.5 * gap, c, c}, {-0.5 * vn, -0.5 * vt, 0}, {0, 0, 0}};
  PetscCallAbort(PETSC_COMM_WORLD, S.create(p));
  const auto &cm = S.dem.model();
  if (model) *model = cm;
  Measured m;
  auto st = S.gather();
  m.a0 = st[0], m.b0 = st[1];
  const double dt = S.dem.dt();
  double r_prev = st[1].x[0] - st[0].x[0], t = 0;
  for (int k = 0; k < 5000 && m.t_end < 0; ++k) {
    PetscCallAbort(PETSC_COMM_WORLD, S.dem.step());
    t += dt;
    st = S.gather();
    double dx[3] = {st[1].x[0] - st[0].x[0], st[1].x[1] - st[0].x[1], st[1].x[2] - st[0].x[2]};
    double r = std::sqrt(dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]);
    if (m.t_start < 0 && r < d) {
      m.t_start = t - dt + dt * (r_prev - d) / (r_prev - r); // linear interpolation of the crossing
      for (int q = 0; q < 3; ++q) m.n0[q] = dx[q] / r;
    }
    if (m.t_start >= 0 && r >= d) {
      m.t_end = t - dt + dt * (d - r_prev) / (r - r_prev);
      for (int q = 0; q < 3; ++q) m.n1[q] = dx[q] / r;
    }
    if (r < d && m.sample_next < 0) { // track the samples around the maximum overlap
      if (d - r > m.sample_max) m.sample_prev = m.sample_max == 0 ? 0 : m.sample_max, m.sample_max = d - r;
      else m.sample_next = d - r;
    }
    if (r < d) {
      double n[3] = {dx[0] / r, dx[1] / r, dx[2] / r};
      double fn = st[0].f[0] * n[0] + st[0].f[1] * n[1] + st[0].f[2] * n[2];
      double ft2 = 0;
      for (int q = 0; q < 3; ++q) ft2 += std::pow(st[0].f[q] - fn * n[q], 2);
      m.Jn_abs += std::fabs(fn) * dt;
      m.Jt_abs += std::sqrt(ft2) * dt;
      if (std::fabs(std::sqrt(ft2) - cm.mu * std::fabs(fn)) > 1e-9 * std::fabs(fn) + 1e-18) m.slid_everywhere = false;
    }
    r_prev = r;
  }
  { // vertex of the parabola through (-1, y0), (0, y1), (1, y2): y1 + (y2 - y0)^2 / (8 (2 y1 - y0 - y2))
    double y0 = m.sample_prev, y1 = m.sample_max, y2 = m.sample_next;
    m.peak = y1 + (y2 - y0) * (y2 - y0) / (8.0 * (2 * y1 - y0 - y2));
  }
  st = S.gather();
  m.a1 = st[0], m.b1 = st[1];
  return m;
}

bool root() { return fb::testing::comm_rank() == 0; }
} // namespace

TEST(BinaryCollision, HeadOnRestitutionContactTimeAndPeakOverlap) {
  const double v0 = 0.2;
  double worst_e = 0, worst_t = 0, worst_p = 0;
  for (int k = 0; k < kPhases; ++k) {
    dem::ContactModel cm;
    Measured m = collide("", v0, 0.0, (k + 0.5) / kPhases, &cm);
    Analytic A{0.5 * cm.mass, cm.pp.kn, cm.pp.eta_n};
    ASSERT_NEAR(A.e(), cm.e_n, 1e-12); // the dashpot formula reproduces e_n exactly in continuous time
    ASSERT_NEAR(A.t_contact(), cm.pp.t_contact, 1e-12 * A.t_contact());
    double e = (m.b1.v[0] - m.a1.v[0]) / v0;
    worst_e = std::max(worst_e, std::fabs(e - cm.e_n) / cm.e_n);
    worst_t = std::max(worst_t, std::fabs(m.t_end - m.t_start - A.t_contact()) / A.t_contact());
    worst_p = std::max(worst_p, std::fabs(m.peak - A.peak(v0)) / A.peak(v0));
    EXPECT_NEAR(m.a1.v[0] + m.b1.v[0], 0.0, 1e-15); // equal and opposite pair forces: momentum kept
  }
  if (root()) printf("  worst over %d phases: e_n %.3f %%, t_c %.3f %%, peak overlap %.3f %%\n", kPhases,
                     100 * worst_e, 100 * worst_t, 100 * worst_p);
  EXPECT_LT(worst_e, 0.005); // issue: restitution within 0.5 % at the default N_c
  EXPECT_LT(worst_t, 0.01);  // contact time within 1 %
  // The peak is read off a parabola through the samples; the dashpot is switched on at the sub-step contact
  // time (contact_window in contact_forces.cpp), so what remains is the integrator's second-order error,
  // (omega dt)^2 / 24 = 0.1 % at N_c = 20: allow 0.5 %.
  EXPECT_LT(worst_p, 0.005);
}

TEST(BinaryCollision, ObliqueStickingRecoversTangentialRestitution) {
  // v_t / v_n = 0.005 with the seed's mu = 0.1: |F_t| < mu |F_n| except in a sliver where the dashpot takes F_n
  // through zero at the end (< 0.1 % of the impulse); v_n = 0.02 m/s keeps the turn of the line of centres
  // (v_n t_c / d) below 0.2 %. Then the tangential spring completes one damped half period in t_c (k_t, eta_t of
  // docs/design.md §2 are built for that) and the contact-point velocity reverses by e_t.
  const double vn = 0.02, vt = 1e-4;
  double sum = 0, worst = 0, e_t = 0, two_beta_t_dt = 0;
  for (int k = 0; k < kPhases; ++k) {
    dem::ContactModel cm;
    Measured m = collide("", vn, vt, (k + 0.5) / kPhases, &cm);
    double before[3], after[3];
    contact_vt(m.a0, m.b0, m.n0, cm.R, before);
    contact_vt(m.a1, m.b1, m.n1, cm.R, after);
    double e = -after[1] / before[1];
    sum += e, e_t = cm.e_t;
    two_beta_t_dt = cm.pp.eta_t / (2.0 / 7.0 * 0.5 * cm.mass) * cm.pp.t_contact / 20.0;
    worst = std::max(worst, std::fabs(e - cm.e_t) / cm.e_t);
    EXPECT_NEAR(m.a1.w[2], m.b1.w[2], 1e-12 * std::fabs(m.a1.w[2])); // both spheres get the same torque
  }
  double mean = sum / kPhases;
  if (root()) printf("  e_t mean over phases %.5f (case %.3f), worst %.2f %%\n", mean, e_t, 100 * worst);
  // The mean over onset phases is the integrator's error: within 1 %. One collision can be off by more: where a
  // force sample falls on the instant the dashpot takes F_n through zero (just before separation) the Coulomb
  // limit zeroes F_t for that whole step, a loss of up to eta_t dt / m_t = 2 beta_t dt of e_t (5 % at N_c = 20).
  EXPECT_NEAR(mean, e_t, 0.01 * e_t);
  EXPECT_LT(worst, two_beta_t_dt + 0.01);
}

TEST(BinaryCollision, ObliqueSlidingTangentialImpulseIsMuTimesNormal) {
  // v_t / v_n = 2: the contact slides from start to end. The Coulomb law then makes the tangential impulse
  // mu times the normal one at every step; the normal impulse itself (integral of |F_n|) is checked against
  // the analytic oscillator, with the turn of the line of centres (v_t t_c / d = 3 %) as the allowance.
  const double vn = 0.2, vt = 0.4;
  dem::ContactModel cm;
  Measured m = collide("", vn, vt, 0.5, &cm);
  Analytic A{0.5 * cm.mass, cm.pp.kn, cm.pp.eta_n};
  if (root())
    printf("  int|F_t| %.5e  mu int|F_n| %.5e  analytic mu int|F_n| %.5e\n", m.Jt_abs, cm.mu * m.Jn_abs,
           cm.mu * A.abs_impulse(vn));
  EXPECT_TRUE(m.slid_everywhere);
  EXPECT_NEAR(m.Jt_abs, cm.mu * m.Jn_abs, 1e-9 * m.Jt_abs);
  EXPECT_NEAR(m.Jn_abs, A.abs_impulse(vn), 0.05 * A.abs_impulse(vn));
}
