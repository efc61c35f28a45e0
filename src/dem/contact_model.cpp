#include "fluidbed/dem/contact_model.hpp"

#include <cmath>

namespace fb::dem {

namespace {
constexpr double kPi = 3.14159265358979323846;
double pi2_ln2(double e) { return kPi * kPi + std::log(e) * std::log(e); }
} // namespace

double ContactModel::eta_normal(double e_n, double m_eff, double kn) {
  if (e_n >= 1.0) return 0.0;
  return -2.0 * std::log(e_n) * std::sqrt(m_eff * kn) / std::sqrt(pi2_ln2(e_n));
}

double ContactModel::kt_from_restitution(double kn, double e_n, double e_t) {
  return 2.0 / 7.0 * kn * pi2_ln2(e_t) / pi2_ln2(e_n);
}

double ContactModel::eta_tangential(double e_t, double m_eff, double kt) {
  if (e_t >= 1.0) return 0.0;
  return -2.0 * std::log(e_t) * std::sqrt(2.0 / 7.0 * m_eff * kt / pi2_ln2(e_t));
}

double ContactModel::contact_time(double e_n, double m_eff, double kn) {
  return std::sqrt(m_eff * pi2_ln2(e_n) / kn);
}

ContactCoefficients ContactModel::coefficients(double m_eff, double kn, double e_n, double e_t, double mu) {
  ContactCoefficients c;
  c.kn = kn;
  c.eta_n = eta_normal(e_n, m_eff, kn);
  c.kt = kt_from_restitution(kn, e_n, e_t);
  c.eta_t = eta_tangential(e_t, m_eff, c.kt);
  c.mu = mu;
  c.t_contact = contact_time(e_n, m_eff, kn);
  return c;
}

PetscErrorCode ContactModel::setup(MPI_Comm, const ContactParams &p) {
  PetscFunctionBeginUser;
  d = p.diameter;
  R = 0.5 * d;
  rho = p.density;
  mass = rho * kPi / 6.0 * d * d * d;
  inertia = 0.4 * mass * R * R;
  e_n = p.e_n;
  e_t = p.e_t;
  mu = p.friction;
  double kn = p.kn;
  pp = coefficients(0.5 * mass, kn, e_n, e_t, mu);
  pw = coefficients(mass, kn, e_n, e_t, mu);
  if (p.tangential == TangentialModel::Ratio) {
    for (auto *c : {&pp, &pw}) {
      c->kt = p.kt_ratio * c->kn;
      c->eta_t = p.etat_ratio * c->eta_n;
    }
  }
  tangential = mu > 0.0 && pp.kt > 0.0;
  rotation = p.rotation;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemTimeStep::choose(MPI_Comm comm, const TimeStepParams &p, const ContactModel &cm,
                                   double flow_step, double *dt, int *n_sub) {
  PetscFunctionBeginUser;
  double tc = cm.pp.t_contact;
  double target = p.dt > 0 ? p.dt : tc / p.steps_per_collision;
  int sub = 1;
  if (flow_step > 0) {
    sub = (int)std::ceil(flow_step / target * (1.0 - 1e-12));
    if (sub < 1) sub = 1;
    target = flow_step / sub;
  }
  double nc = tc / target;
  PetscCheck(nc >= kMinStepsPerCollision || p.allow_unstable, comm, PETSC_ERR_USER_INPUT,
             "the DEM step %.4g s is %.3g steps per collision (t_c = %.4g s), above the stability limit of velocity "
             "Verlet in a packing (at least %.2f steps per collision). Raise dem_steps_per_collision (default 20) "
             "or lower dem_dt; set dem_allow_unstable_step: true only to study the instability.",
             target, nc, tc, kMinStepsPerCollision);
  *dt = target;
  if (n_sub) *n_sub = sub;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::dem
