#pragma once
// The gas phase's case keys (gas_*, and the pressure_ passthrough of its Poisson solver), declared and read once
// here and handed to GasSolver::setup as a struct. Gravity and the particle diameter (for the cell-size check)
// are not gas keys: the run passes them.
#include "fluidbed/core/params.hpp"

namespace fb::gas {

enum class WallBc { NoSlip, FreeSlip }; // gas_wall_bc
enum class Convection { Upwind, None }; // gas_convection
// gas_amg_reuse: what of the GAMG pressure preconditioner the steps between two rebuilds keep
enum class AmgReuse { Preconditioner, Interpolation };

struct GasParams {
  double pressure = 1e5;         // gas_pressure [Pa], absolute
  double temperature = 293.15;   // gas_temperature [K]
  double molar_mass = 0.02897;   // gas_molar_mass [kg/mol]
  double viscosity = 1.8e-5;     // gas_viscosity [Pa s]
  double inflow_velocity = 0.265; // gas_inflow_velocity [m/s], superficial
  double inflow_ramp = 0.0;      // gas_inflow_ramp [s]
  double flow_step = 1e-4;       // gas_flow_step [s]
  bool implicit_drag = true;     // gas_drag_scheme: implicit (true) or explicit
  bool allow_unstable = false;   // gas_allow_unstable
  WallBc wall_bc = WallBc::NoSlip;
  Convection convection = Convection::Upwind;
  bool allow_small_cells = false;  // gas_allow_small_cells
  double min_cell_diameters = 1.5; // gas_min_cell_diameters
  double dp_warn = 0.01;           // gas_dp_warn
  long amg_rebuild_interval = 20;  // gas_amg_rebuild_interval [flow steps]
  AmgReuse amg_reuse = AmgReuse::Preconditioner; // gas_amg_reuse

  static void declare(fb::Params &P); // gas_* keys and the pressure_ passthrough
  static PetscErrorCode parse(MPI_Comm comm, const fb::Params &P, GasParams *out);
};

} // namespace fb::gas
