#include "fluidbed/dem/contact_model.hpp"

#include <cmath>

namespace fb {

namespace {
constexpr double kPi = 3.14159265358979323846;
double pi2_ln2(double e) { return kPi * kPi + std::log(e) * std::log(e); }
} // namespace

void ContactModel::declare(Params &P) {
  P.real("dem_diameter", "m", "Particle diameter", 0.5e-3, Range::positive());
  P.real("dem_density", "kg/m^3", "Particle density", 925.0, Range::positive());
  P.real("dem_kn", "N/m", "Normal spring stiffness k_n", 200.0, Range::positive());
  P.real("dem_e_n", "-", "Coefficient of normal restitution e_n", 0.8, Range::open_closed(0.0, 1.0));
  P.real("dem_e_t", "-", "Coefficient of tangential restitution e_t (sticking collisions)", 0.6,
         Range::open_closed(0.0, 1.0));
  P.real("dem_friction", "-", "Coulomb friction coefficient mu (0: frictionless, no tangential work)", 0.1,
         Range::nonnegative());
  P.choice("dem_tangential_model",
           "Tangential spring/dashpot: 'restitution' from e_t (docs/dem.md), 'ratio' k_t = kt_ratio k_n, "
           "eta_t = etat_ratio eta_n (the LIGGGHTS/LAMMPS peers' form)",
           {"restitution", "ratio"}, std::string("restitution"));
  P.real("dem_kt_ratio", "-", "k_t / k_n with dem_tangential_model ratio", 2.0 / 7.0, Range::nonnegative());
  P.real("dem_etat_ratio", "-", "eta_t / eta_n with dem_tangential_model ratio", 0.5, Range::nonnegative());
  P.flag("dem_rotation", "Integrate particle rotation (false: torques are not computed)", true);
}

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

PetscErrorCode ContactModel::setup(MPI_Comm comm, const Params &P) {
  PetscFunctionBeginUser;
  d = P.get_real("dem_diameter");
  R = 0.5 * d;
  rho = P.get_real("dem_density");
  mass = rho * kPi / 6.0 * d * d * d;
  inertia = 0.4 * mass * R * R;
  e_n = P.get_real("dem_e_n");
  e_t = P.get_real("dem_e_t");
  mu = P.get_real("dem_friction");
  double kn = P.get_real("dem_kn");
  pp = coefficients(0.5 * mass, kn, e_n, e_t, mu);
  pw = coefficients(mass, kn, e_n, e_t, mu);
  if (P.get_choice("dem_tangential_model") == "ratio") {
    for (auto *c : {&pp, &pw}) {
      c->kt = P.get_real("dem_kt_ratio") * c->kn;
      c->eta_t = P.get_real("dem_etat_ratio") * c->eta_n;
    }
  }
  tangential = mu > 0.0 && pp.kt > 0.0;
  rotation = P.get_flag("dem_rotation");
  PetscFunctionReturn(PETSC_SUCCESS);
}

void DemTimeStep::declare(Params &P) {
  P.real("dem_steps_per_collision", "-",
         "DEM steps per particle-particle contact time N_c (dt = t_c/N_c; 20 keeps e_n within 0.5 %)", 20.0,
         Range::positive());
  P.real("dem_dt", "s", "Explicit DEM time step (0: from dem_steps_per_collision)", 0.0, Range::nonnegative());
  P.flag("dem_allow_unstable_step",
         "Run even when the DEM step is above the velocity-Verlet stability limit t_c/5.45 (for stability studies)",
         false);
}

PetscErrorCode DemTimeStep::choose(MPI_Comm comm, const Params &P, const ContactModel &cm, double flow_step,
                                   double *dt, int *n_sub) {
  PetscFunctionBeginUser;
  double tc = cm.pp.t_contact;
  double target = P.get_real("dem_dt") > 0 ? P.get_real("dem_dt") : tc / P.get_real("dem_steps_per_collision");
  int sub = 1;
  if (flow_step > 0) {
    sub = (int)std::ceil(flow_step / target * (1.0 - 1e-12));
    if (sub < 1) sub = 1;
    target = flow_step / sub;
  }
  double nc = tc / target;
  PetscCheck(nc >= kMinStepsPerCollision || P.get_flag("dem_allow_unstable_step"), comm, PETSC_ERR_USER_INPUT,
             "the DEM step %.4g s is %.3g steps per collision (t_c = %.4g s), above the stability limit of velocity "
             "Verlet in a packing (at least %.2f steps per collision). Raise dem_steps_per_collision (default 20) "
             "or lower dem_dt; set dem_allow_unstable_step: true only to study the instability.",
             target, nc, tc, kMinStepsPerCollision);
  *dt = target;
  if (n_sub) *n_sub = sub;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb
