#pragma once
// Gas phase: volume-averaged incompressible Navier-Stokes (paper eq. 1) on a staggered MAC grid distributed by
// PETSc DMDAs, advanced by a pressure-correction (projection) step with the interphase drag implicit.
//
// Grids (both share the process grid of fb::Grid's cell DMDA, so every rank owns the faces of its own cells):
//  * cell DM (fb::Grid::dm(), dof 1): porosity eps and gauge pressure p at the cell centres.
//  * face DM (face_dm(), dof 3): (nx+1) x (ny+1) x (nz+1) points. Point (i,j,k) holds
//        dof 0 = u on the x-face at x = lo_x + i dx, between cells (i-1,j,k) and (i,j,k)  (valid for j<ny, k<nz)
//        dof 1 = v on the y-face at y = lo_y + j dy, between cells (i,j-1,k) and (i,j,k)  (valid for i<nx, k<nz)
//        dof 2 = w on the z-face at z = lo_z + k dz, between cells (i,j,k-1) and (i,j,k)  (valid for i<nx, j<ny)
//    The padding entries (dof 0 at j = ny or k = nz, etc.) are not faces and stay 0. Face point (i,j,k) is owned
//    by the rank owning cell (min(i,nx-1), min(j,ny-1), min(k,nz-1)): each rank has its cells' lower faces and
//    the last rank of a direction also the closing layer (i = nx, ...). Wall faces of velocity() hold 0, the
//    inflow faces (k = 0, dof 2) U/eps.
//    velocity() is the INTERSTITIAL gas velocity u (superficial = eps_f u); drag_coefficient() and drag_source()
//    use the same layout and are written by the coupling layer.
//
// Equations per velocity face f (eps_f = mean of the two adjacent cells, B_f, (Bv)_f from the particles):
//   eps_f rho (u* - u^n)/dt + conv(u^n) = visc(u^n) - eps_f grad p^n - B_f u* + (Bv)_f + eps_f rho g
//   div(eps_f a_f grad p') = div(eps_f u*) + (eps^{n+1} - eps^n)/dt,   a_f = eps_f dt / (eps_f rho + B_f dt)
//   u^{n+1} = u* - a_f grad p',   p^{n+1} = p^n + p'
// (docs/gas.md derives it and gives the boundary conditions and stability limits).
#include <petscdmda.h>
#include <petscksp.h>

#include <array>
#include <string>
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/gas/gas_params.hpp"
#include "fluidbed/gas/padded_field.hpp"

namespace fb::h5 {
class File;
}

namespace fb::gas {

class GasSolver {
public:
  struct Stats {
    int ksp_iterations = 0;
    double mass_residual = 0; // max over cells of |div(eps u) + d eps/dt| V / (U_ref A_z): fraction of one
                              // cell's inflow flux (U_ref = max(gas_inflow_velocity, 1 mm/s))
    double dp_over_p = 0;     // (max p - min p) / gas_pressure over the domain
    double max_velocity = 0;  // max |u|, |v|, |w| over all faces [m/s]
    double solve_seconds = 0; // wall time of the pressure solve (PC set-up included) [s]
  };
  // Volume balance of the last step [m^3/s]: inflow through z = 0, outflow through the top, and the rate at
  // which gas volume is stored, sum V (eps^{n+1} - eps^n)/dt. Continuity: inflow = outflow + storage.
  struct Balance {
    double inflow = 0, outflow = 0, storage = 0;
  };

  GasSolver() = default;
  ~GasSolver();
  GasSolver(const GasSolver &) = delete;
  GasSolver &operator=(const GasSolver &) = delete;

  // Creates the face DM, vectors, the pressure matrix and KSP (options prefix "pressure_"). The grid must
  // outlive the solver. Porosity starts at 1, velocity and pressure at 0, drag fields at 0. p: the gas_* keys
  // (GasParams::parse); gravity [m/s^2] (domain_gravity, along -z) is the particles' too; particle_diameter > 0
  // [m] (dem_diameter in a coupled run) is checked against the cell size (check_cell_size), 0 skips that.
  PetscErrorCode setup(const fb::Grid &grid, const GasParams &p, double gravity, double particle_diameter = 0.0);

  // Cell DM. The coupling writes eps^{n+1} into porosity() before step(); the solver keeps eps^n itself
  // (porosity_old() is copied from porosity() at the end of every step and before the first one).
  Vec porosity() { return eps_; }
  Vec porosity_old() { return eps_old_; }
  // Face DM, dof 3: B_f = sum kernel-weighted V_p beta_p/(1-eps_p) / V_cell [kg m^-3 s^-1] and
  // (Bv)_f = the same sum with each term times the particle velocity component v_p [N m^-3].
  // Values on wall and inflow faces are ignored (those velocities are prescribed).
  Vec drag_coefficient() { return B_; }
  Vec drag_source() { return Bv_; }

  // One flow step of length dt [s] (normally gas_flow_step).
  PetscErrorCode step(double dt);

  Vec velocity() { return u_; }  // face DM, dof 3, interstitial [m/s]
  Vec pressure() { return p_; }  // cell DM, gauge pressure p - p_top [Pa] (top boundary p = 0)
  // Cell-centred interstitial velocity (mean of the two faces per component) into `out`, a global vector of
  // cell_dm3() (make one with create_cell_velocity()).
  PetscErrorCode create_cell_velocity(Vec *out) const;
  PetscErrorCode cell_centred_velocity(Vec out);
  // Restart: after velocity(), pressure(), porosity() and porosity_old() have been loaded from a checkpoint,
  // continue as if the solver had done `steps_done` steps (porosity_old() is then kept, not reset). The step
  // itself holds no other state (the pressure solve starts from p' = 0) except the GAMG preconditioner (its
  // aggregates, and with gas_amg_reuse: preconditioner its coarse operators and smoothers too), which is rebuilt
  // every gas_amg_rebuild_interval steps: resumed on a multiple of it, the run continues bit for bit, elsewhere to
  // solver tolerance.
  void resume(long steps_done) { nsteps_ = steps_done, first_step_ = false; }
  // The gas's own time at the end of its steps so far (the gas_inflow_ramp's clock): origin_t + (steps since the
  // origin) x the flow step. The origin is (0, 0) until the flow step changes, so that in a run of one step size
  // the ramp sees (n + 1) dt bit for bit; a change of step (a restart with another gas_flow_step) moves the origin
  // to the time reached, so the ramp goes on from there instead of jumping. Checkpointed with the fields.
  double elapsed_time() const { return ramp_t0_ + (double)(nsteps_ - ramp_n0_) * last_dt_; }
  // The GAMG hierarchy of a resumed run: built, as the uninterrupted run built it, from the pressure matrix of
  // the last rebuild step (amg_matrix(), 7 coefficients per owned cell: diagonal, -x, +x, -y, +y, -z, +z). With
  // it a restart from any step continues bit for bit (on the rank counts docs/gas.md names). No-op without GAMG.
  PetscErrorCode resume_amg(long rebuild_step, const std::vector<double> &matrix);
  // Step whose matrix built the current aggregates (-1: none yet, or GAMG not in use), and that matrix.
  long amg_rebuild_step() const { return gamg_ ? amg_step_ : -1; }
  bool uses_gamg() const { return gamg_; }
  const std::vector<double> &amg_matrix() const { return amg_rows_; }
  // The checkpoint's gas group (docs/output.md): porosity, porosity_old, pressure (cell fields [nz][ny][nx]),
  // face_velocity ([nz+1][ny+1][nx+1][3], the face DM's layout), the attribute steps_done and, once GAMG has built
  // its aggregates, amg_matrix ([nz][ny][nx][7]) with amg_rebuild_step. Collective.
  PetscErrorCode save(const fb::h5::File &f, const std::string &group);
  // What a restart from such a group continues with.
  struct Resumed {
    long steps_done = 0;
    bool amg_restored = false; // the GAMG aggregates rebuilt from the checkpoint's matrix
    bool on_schedule = true;   // steps_done on the gas_amg_rebuild_interval schedule
  };
  // Loads the group's fields into this solver and resumes it (resume(), resume_amg()): the next step() continues
  // the checkpointed run. A group without amg_matrix (older checkpoints) rebuilds the aggregates at the first step.
  PetscErrorCode load(const fb::h5::File &f, const std::string &group, Resumed *r);
  // Initial condition consistent with the inflow: w = U / eps_f on every z-face, u = v = 0.
  PetscErrorCode set_uniform_flow();

  // The particles' floor lies on z-face k (> 0): the cell layers below are a particle-free plenum, and that
  // face takes the porosity of the cell above it instead of the mean of the two.
  void set_distributor_face(int k) { distributor_ = k; }
  int distributor_face() const { return distributor_; }

  double density() const { return rho_; }
  double viscosity() const { return mu_; }
  double operating_pressure() const { return p_op_; }
  double inflow_velocity() const { return U_target_; }    // the case's superficial velocity
  double current_inflow_velocity() const { return U_in_; } // during a gas_inflow_ramp: the ramp's value
  double inflow_ramp() const { return ramp_; }              // [s], 0: none
  double flow_step() const { return dt_default_; }
  long amg_rebuild_interval() const { return amg_rebuild_; } // gas_amg_rebuild_interval [flow steps]
  bool amg_reuses_preconditioner() const { return amg_reuse_pc_; } // gas_amg_reuse: preconditioner in force
  bool implicit_drag() const { return implicit_; }
  Stats last_stats() const { return stats_; }
  Balance last_balance() const { return balance_; }
  long steps_done() const { return nsteps_; }

  DM cell_dm() const { return cell_; }
  DM face_dm() const { return face_; }
  Mat pressure_matrix() const { return A_; } // the pressure-correction matrix of the last step (tests)
  DM cell_dm3() const { return cell3_; }
  KSP pressure_ksp() const { return ksp_; }

  // Refuses gas cells smaller than min_ratio particle diameters (volume averaging needs several particles per
  // cell) unless allow; the message names grid_nx/ny/nz and gas_allow_small_cells. setup() calls it with
  // the particle diameter it is given.
  static PetscErrorCode check_cell_size(const fb::Grid &grid, double d, bool allow, double min_ratio = 1.5);

  // Largest B dt/(eps rho) the explicit drag update survives: u^{n+1} = (1 - B dt/(eps rho)) u^n needs |.| <= 1.
  static constexpr double kExplicitDragLimit = 2.0;

private:
  PetscErrorCode create_dms();
  PetscErrorCode load_ghosted(); // eps, p, u, B -> padded arrays with boundary ghosts
  PetscErrorCode check_inputs(double dt);
  PetscErrorCode predictor(double dt);
  PetscErrorCode assemble_pressure(double dt);
  PetscErrorCode correct();
  PetscErrorCode diagnostics(double dt);
  void fill_face_ghosts(int c, PaddedField &f) const;
  void fill_cell_ghosts(PaddedField &f, bool top_dirichlet) const;
  PetscErrorCode copy_face_local(Vec local, std::array<PaddedField, 3> &out) const;
  PetscErrorCode copy_cell_local(Vec local, PaddedField &out) const;
  PetscErrorCode set_matrix_pattern();
  PetscErrorCode set_up_pressure_solver(); // the first KSPSetUp, a failure named with the -pressure_* options

  const fb::Grid *grid_ = nullptr;
  MPI_Comm comm_ = MPI_COMM_NULL;
  DM cell_ = nullptr;  // fb::Grid's (not owned)
  DM face_ = nullptr;  // owned
  DM pdm_ = nullptr;   // star stencil width 1, same ownership: preallocates the 7-point pressure matrix
  DM cell3_ = nullptr; // cell DM with dof 3, for output
  Vec eps_ = nullptr, eps_old_ = nullptr, p_ = nullptr, dp_ = nullptr, rhs_ = nullptr;
  Vec u_ = nullptr, ustar_ = nullptr, B_ = nullptr, Bv_ = nullptr;
  Vec cell_loc_ = nullptr, face_loc_ = nullptr; // scratch local (ghosted) vectors
  Mat A_ = nullptr;
  KSP ksp_ = nullptr;

  // Physical and numerical settings.
  double rho_ = 0, mu_ = 0, p_op_ = 0, U_in_ = 0, U_target_ = 0, ramp_ = 0, g_ = 9.81, dt_default_ = 1e-4, dp_warn_ = 0.01;
  bool implicit_ = true, allow_unstable_ = false, no_slip_ = true, upwind_ = true;
  long amg_rebuild_ = 20, solves_ = 0; // GAMG interpolation rebuild schedule; solves by this object
  long amg_step_ = -1;                  // the step whose matrix built the aggregates
  // The pressure matrix as rows of 7 (diagonal, then lower and upper neighbour per direction, 0 where there is
  // none): the values MatSetValuesCOO takes in the order set_matrix_pattern gave PETSc, as assembled this step
  // and at the last GAMG rebuild (the checkpoint's amg_matrix).
  std::vector<double> asm_rows_, amg_rows_;
  PetscBool gamg_ = PETSC_FALSE;         // default GAMG in use and its reuse left to us
  bool amg_reuse_pc_ = true;             // gas_amg_reuse: preconditioner, and -pressure_ksp_reuse_preconditioner unset
  double flux_scale_ = 1; // 1/(U_ref A_z): pressure system and residuals in units of one cell's inflow flux

  // Ownership: cells [lo, hi), faces [lo, fhi) (fhi = hi + 1 on the last rank of a direction).
  std::array<int, 3> n_{}, lo_{}, hi_{}, fhi_{};
  std::array<double, 3> h_{};
  static constexpr int kGhost = 2;
  PaddedField eps_p_, p_p_, dp_p_, div_p_;       // cell fields with boundary ghosts (div_p_: div u, scratch)
  std::array<PaddedField, 3> u_p_, us_p_, ef_p_; // face fields per component; ef = face porosity
  std::array<PaddedField, 3> b_p_;               // drag coefficient per face component
  std::array<PaddedField, 3> a_p_, cf_p_; // per face: eps dt/(eps rho + B dt) (assembly, correct); pressure coefficient

  Stats stats_;
  Balance balance_;
  long nsteps_ = 0;
  double ramp_t0_ = 0, last_dt_ = 0; // the gas clock's origin time and the flow step of the last step taken
  double storage_dt_ = 0;            // the time between eps_old and eps: the step before this one's length
  long ramp_n0_ = 0;                  // the gas clock's origin step
  int distributor_ = 0;
  bool first_step_ = true;
  bool warned_unstable_ = false;
  long last_dp_warn_ = -1000000, last_cfl_warn_ = -1000000;
};

} // namespace fb::gas
