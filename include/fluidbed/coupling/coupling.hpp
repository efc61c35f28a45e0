#pragma once
// Two-way coupling of the particles and the gas (paper eqs. 2 and 3, docs/design.md §2, docs/coupling.md).
//
// Per flow step, in the time loop's order:
//   deposit():     porosity eps = 1 - sum w V_p / V_cell on the cells; per particle beta from the held slip;
//                  B_f = sum w V_p beta/(1-eps) / V_cell and (Bv)_f on the velocity faces -> GasSolver inputs
//   (gas.step())   the gas advances with the drag implicit in B
//   interpolate(): gas velocity u, pressure-gradient force -V grad p and the drag coefficients of
//                  F = (c0 + c1 |u - v|)(u - v) at every particle, held through the DEM sub-steps (HeldGas)
//   add_particle_forces(): in each DEM sub-step, that force at the particle's current velocity
// All of drag is here: the law and its linearisation (drag.hpp), the deposit on the gas, the particles' force.
// The kernel (particle_kernel.hpp) is the same both ways. Fields cross from the DMDA partition to the particle
// partition through FieldTransfer (PetscSF), built once per block map.
#include "fluidbed/coupling/coupling_params.hpp"
#include "fluidbed/coupling/drag.hpp"
#include "fluidbed/dem/dem_system.hpp"
#include "fluidbed/gas/gas_solver.hpp"
#include "fluidbed/parallel/field_transfer.hpp"

namespace fb::coupling {

class GasParticleCoupling {
public:
  struct Stats {
    long clipped = 0;          // cells whose porosity was raised to coupling_min_porosity (the guard)
    double eps_min = 1, eps_max = 0, eps_mean = 1;
    double drag_on_particles[3] = {0, 0, 0};     // sum over particles of the drag at the start of the step [N]
    double pressure_on_particles[3] = {0, 0, 0}; // sum of -V grad p at the particles [N]
  };
  // p: the coupling_* keys (CouplingParams::parse); gravity [m/s^2] (domain_gravity) for the gas's hydrostatic
  // head in bed_pressure_drop().
  PetscErrorCode setup(const CouplingParams &p, double gravity, const Grid &grid, gas::GasSolver &gas,
                       dem::DemSystem &dem);
  PetscErrorCode rebuild_transfers(); // after the block map changed
  PetscErrorCode deposit();
  PetscErrorCode interpolate();
  // In every DEM sub-step, after kick_drift() reset the forces and before the contacts: f += the held gas force
  // (-V grad p and the drag at the particle's current velocity). Same order on every rank count.
  void add_particle_forces();
  drag::Law drag_law() const { return law_; }
  const Stats &stats() const { return stats_; }
  bool two_way() const { return two_way_; }
  // Momentum check at the current state: drag the particles feel (sum c_p (u_p - v_p)) against the sink the
  // gas gets (sum over interior faces of V_cell (B u - Bv)), both with the gas velocity u of the gas solver.
  PetscErrorCode momentum_balance(double particles[3], double gas[3]);
  // Gauge pressure of the bottom cell layer averaged over the cross-section, less the gas's hydrostatic head:
  // with p = 0 at the top, the pressure drop the particles cause [Pa]. Collective.
  double bed_pressure_drop() const;

private:
  PetscErrorCode particle_drag(bool deposit_to_faces);
  void face_fields(bool with_eps, bool with_gradp); // epsf_, gradp_ on the face box from eps_, p_
  const Grid *grid_ = nullptr;
  gas::GasSolver *gas_ = nullptr;
  dem::DemSystem *dem_ = nullptr;
  parallel::FieldTransfer cells_, faces_;
  std::vector<double> solid_, eps_, p_, u_, B_, Bv_; // box arrays
  std::vector<double> epsf_, gradp_;                  // face box: face porosity, pressure gradient (face_fields)
  // What deposit() found per local particle (porosity, the drag law's c0, c1 before the V/(1 - eps) factor), for
  // the interpolate() that follows it at the same porosity; valid from deposit() to interpolate().
  struct Held {
    std::vector<double> eps, c0, c1;
    bool valid = false;
  } held_;
  Vec solid_vec_ = nullptr;
  double eps_min_ = 0.2, vcell_ = 0, vp_ = 0, gravity_ = 9.81;
  drag::Law law_ = drag::Law::KochHill;
  bool two_way_ = true;
  int kfloor_ = 0; // first cell layer above the particles' floor
  Stats stats_;
};

} // namespace fb::coupling
