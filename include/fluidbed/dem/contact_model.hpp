#pragma once
// Linear spring-dashpot contact law with a tangential spring, history and Coulomb limit (Deen et al. 2007;
// docs/design.md §2, docs/dem.md), for one species of spheres. Coefficients follow from (k_n, e_n, e_t, mu) and the pair's
// effective mass: m/2 between two particles, m against a wall.
#include "fluidbed/dem/dem_params.hpp"

namespace fb::dem {

struct ContactCoefficients {
  double kn = 0, eta_n = 0; // normal spring [N/m] and dashpot [N s/m]
  double kt = 0, eta_t = 0; // tangential spring and dashpot
  double mu = 0;            // Coulomb friction coefficient
  double t_contact = 0;     // duration of a binary collision (damped half period) [s]
};

struct ContactModel {
  PetscErrorCode setup(MPI_Comm comm, const ContactParams &p); // dem_diameter .. dem_rotation

  // species
  double d = 0, R = 0, rho = 0;
  double mass = 0, inertia = 0; // m, I = 2/5 m R^2
  double e_n = 0, e_t = 0, mu = 0;
  ContactCoefficients pp, pw; // particle-particle (m_eff = m/2) and particle-wall (m_eff = m)
  bool tangential = true;     // friction and tangential spring (off when mu = 0: no history is kept)
  bool rotation = true;       // angular velocity integrated (off: no torque work)

  // The closed forms of docs/design.md §2, exposed for the tests.
  static double eta_normal(double e_n, double m_eff, double kn);
  static double kt_from_restitution(double kn, double e_n, double e_t);
  static double eta_tangential(double e_t, double m_eff, double kt);
  static double contact_time(double e_n, double m_eff, double kn);
  static ContactCoefficients coefficients(double m_eff, double kn, double e_n, double e_t, double mu);
};

// The DEM time step: dt = t_c / N_c with t_c the particle-particle contact time. Velocity Verlet is stable for
// omega_max dt < 2; in a packing omega_max <= sqrt(Z) omega_pair (Gershgorin bound on the stiffness with Z <= 12
// neighbours), so dt < 2 t_c / (pi sqrt(12)) = t_c / 5.44: N_c below kMinStepsPerCollision is refused unless
// dem_allow_unstable_step is set.
struct DemTimeStep {
  static constexpr double kMinStepsPerCollision = 5.45;
  // Returns dt for a stand-alone DEM run; with flow_step > 0 the DEM is sub-cycled and dt = flow_step / n_sub.
  static PetscErrorCode choose(MPI_Comm comm, const TimeStepParams &p, const ContactModel &cm, double flow_step,
                               double *dt, int *n_sub);
};

} // namespace fb::dem
