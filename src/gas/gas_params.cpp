#include "fluidbed/gas/gas_params.hpp"

#include <cstdio>

namespace fb::gas {

void GasParams::declare(Params &P) {
  P.real("gas_pressure", "Pa",
         "Operating (absolute) gas pressure; sets the gas density by the ideal gas law. In Pa: 1 bar = 1e5, "
         "16 bar = 16e5",
         1e5, Range::closed(1e3, 1e8));
  // An absolute pressure in Pa: 1e3 .. 1e8 Pa is 0.01 .. 1000 bar. A value below is most likely bar given as Pa
  // (-gas_pressure 16), which ran with a gas 1e5 times too thin and blew up later with advice about the DEM step.
  P.range_hint("gas_pressure", [](double p) {
    char b[160];
    if (p >= 0.01 && p <= 1000) std::snprintf(b, sizeof b, "pressures are absolute, in Pa: %g bar is %ge5", p, p);
    else if (p > 1e8) std::snprintf(b, sizeof b, "pressures are absolute, in Pa: 1000 bar is 1e8");
    else std::snprintf(b, sizeof b, "pressures are absolute, in Pa: 1 bar is 1e5");
    return std::string(b);
  });
  P.real("gas_temperature", "K", "Gas temperature", 293.15, Range::positive());
  P.real("gas_molar_mass", "kg/mol", "Molar mass of the gas (air: 0.02897)", 0.02897, Range::positive());
  P.real("gas_viscosity", "Pa s", "Dynamic viscosity of the gas", 1.8e-5, Range::positive());
  P.real("gas_inflow_velocity", "m/s",
         "Superficial gas velocity through the bottom, eps u = U at z = 0 (seed paper at 1 bar: 0.265)", 0.265,
         Range::nonnegative());
  P.real("gas_inflow_ramp", "s",
         "Start-up: the inflow rises linearly from 0 to gas_inflow_velocity over this time (0: full flow at once). "
         "A bed hit by the full flow at once can rise as a plug in a narrow column and lock against the lid",
         0.0, Range::nonnegative());
  P.real("gas_flow_step", "s", "Flow time step", 1e-4, Range::positive());
  P.choice("gas_drag_scheme",
           "Drag in the gas momentum predictor: implicit (stable at any B dt/(eps rho_g)) or explicit (unstable "
           "for B dt/(eps rho_g) > 2; kept to demonstrate that)",
           {"implicit", "explicit"}, "implicit");
  P.flag("gas_allow_unstable", "Run gas_drag_scheme: explicit even beyond its stability limit", false);
  P.choice("gas_wall_bc", "Side-wall condition for the gas", {"no_slip", "free_slip"}, "no_slip");
  P.choice("gas_convection", "Momentum convection: first-order upwind, or none (Stokes flow)", {"upwind", "none"},
           "upwind");
  P.flag("gas_allow_small_cells", "Accept gas cells smaller than gas_min_cell_diameters particle diameters", false);
  P.real("gas_min_cell_diameters", "-",
         "Smallest gas cell edge, in particle diameters (dem_diameter), accepted without gas_allow_small_cells", 1.5,
         Range::positive());
  P.real("gas_dp_warn", "-",
         "Warn when (max p - min p)/gas_pressure exceeds this: the constant-density assumption then no longer holds",
         0.01, Range::positive());
  P.integer("gas_amg_rebuild_interval", "steps",
            "With the default GAMG pressure preconditioner: rebuild it (aggregates and coarse operators) every this "
            "many flow steps and reuse it in between as gas_amg_reuse says. The checkpoint keeps the matrix of the last "
            "rebuild, so a restart from any step rebuilds the same hierarchy (docs/gas.md, Restart); 1 = always rebuild",
            20, Range::at_least(1));
  P.choice("gas_amg_reuse",
           "What the flow steps between two GAMG rebuilds (gas_amg_rebuild_interval) keep of the default pressure "
           "preconditioner: preconditioner = the whole hierarchy (aggregates, Galerkin coarse operators, coarse "
           "smoothers; the finest smoother follows the current matrix), interpolation = only the aggregates, the "
           "coarse operators recomputed every step. An explicit -pressure_ksp_reuse_preconditioner or "
           "-pressure_pc_gamg_reuse_interpolation takes precedence",
           {"preconditioner", "interpolation"}, "preconditioner");
  P.passthrough("pressure_", "PETSc options of the pressure Poisson solver, e.g. -pressure_ksp_type cg "
                             "-pressure_pc_type gamg -pressure_ksp_rtol 1e-10");
}

PetscErrorCode GasParams::parse(MPI_Comm, const Params &P, GasParams *out) {
  PetscFunctionBeginUser;
  GasParams g;
  g.pressure = P.get_real("gas_pressure");
  g.temperature = P.get_real("gas_temperature");
  g.molar_mass = P.get_real("gas_molar_mass");
  g.viscosity = P.get_real("gas_viscosity");
  g.inflow_velocity = P.get_real("gas_inflow_velocity");
  g.inflow_ramp = P.get_real("gas_inflow_ramp");
  g.flow_step = P.get_real("gas_flow_step");
  g.implicit_drag = P.get_choice("gas_drag_scheme") == "implicit";
  g.allow_unstable = P.get_flag("gas_allow_unstable");
  g.wall_bc = P.get_choice("gas_wall_bc") == "no_slip" ? WallBc::NoSlip : WallBc::FreeSlip;
  g.convection = P.get_choice("gas_convection") == "upwind" ? Convection::Upwind : Convection::None;
  g.allow_small_cells = P.get_flag("gas_allow_small_cells");
  g.min_cell_diameters = P.get_real("gas_min_cell_diameters");
  g.dp_warn = P.get_real("gas_dp_warn");
  g.amg_rebuild_interval = P.get_int("gas_amg_rebuild_interval");
  g.amg_reuse = P.get_choice("gas_amg_reuse") == "preconditioner" ? AmgReuse::Preconditioner : AmgReuse::Interpolation;
  *out = g;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::gas
