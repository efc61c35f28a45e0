// fluidbed: CFD-DEM of dense gas-fluidized beds.   mpiexec -n 2 fluidbed -case cases/demo.yaml [-key value ...]
//
// This file is the whole run, top to bottom: read the case, set up the grid and the DEM, then the time loop.
// Physics lives in the modules (include/fluidbed/...); here is only the order in which they are called.
#include <petscsys.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/core/params.hpp"
#include "fluidbed/core/progress.hpp"
#include "fluidbed/coupling/coupling.hpp"
#include "fluidbed/dem/dem_system.hpp"
#include "fluidbed/gas/gas_solver.hpp"

static const char kHelp[] =
    "fluidbed: soft-sphere CFD-DEM of dense gas-fluidized beds.\n"
    "usage: mpiexec -n N fluidbed -case CASE.yaml [-key value ...]   (or: fluidbed CASE.yaml ...)\n"
    "Every case key is also an option (-dem_e_n 0.9 overrides dem: e_n: in the file). -help lists them all.\n";

namespace {

void declare_run(fb::Params &P) {
  P.text("case_name", "-", "Name of the case (for output and logs)", std::string("fluidbed"));
  P.real("run_time", "s", "Simulated time to run", 0.1, fb::Range::positive());
  P.real("run_progress_interval", "s", "Wall time between progress lines (0: none)", 5.0, fb::Range::nonnegative());
  P.integer("run_id_check_interval", "steps", "DEM steps between global particle count/id checks (Debug: every rebuild)",
            10000, fb::Range::at_least(1));
}

// User-input errors (a bad key, a value out of range) are collective and final: one clean line on rank 0
// instead of PETSc's traceback. Everything else keeps PETSc's full report.
PetscErrorCode input_error_handler(MPI_Comm comm, int line, const char *fun, const char *file, PetscErrorCode n,
                                   PetscErrorType p, const char *mess, void *ctx) {
  if (n == PETSC_ERR_USER_INPUT || n == PETSC_ERR_FILE_OPEN || n == PETSC_ERR_FILE_UNEXPECTED) {
    if (p == PETSC_ERROR_INITIAL) {
      int rank = 0;
      MPI_Comm_rank(comm, &rank);
      if (rank == 0) std::fprintf(stderr, "fluidbed: error: %s\n", mess ? mess : "(no message)");
    }
    return n;
  }
  return PetscTraceBackErrorHandler(comm, line, fun, file, n, p, mess, ctx);
}

std::string case_file_from_args(int argc, char **argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "-case") == 0 && i + 1 < argc) return argv[i + 1];
  if (argc > 1 && argv[1][0] != '-') return argv[1]; // positional
  return "";
}

PetscErrorCode run(int argc, char **argv) {
  PetscFunctionBeginUser;
  MPI_Comm comm = PETSC_COMM_WORLD;
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm, &size));

  // ---- case ----
  fb::Params P;
  declare_run(P);
  fb::Grid::declare(P);
  fb::DemSystem::declare(P);
  fb::gas::GasSolver::declare(P);
  fb::GasParticleCoupling::declare(P);
  P.passthrough("case", "the case file itself (-case PATH)");
  const std::string case_file = case_file_from_args(argc, argv);
  if (!case_file.empty()) PetscCall(P.load_case_file(comm, case_file));
  PetscBool help = PETSC_FALSE;
  PetscCall(PetscOptionsHasHelp(nullptr, &help));
  PetscCall(P.read(comm));
  if (help) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCheck(!case_file.empty() || P.is_set("bed_count") || P.is_set("bed_file"), comm, PETSC_ERR_USER_INPUT,
             "no case given: run 'fluidbed -case cases/demo.yaml' (or give the keys as options; -help lists them)");

  // ---- set-up ----
  const bool with_gas = P.get_flag("gas_enabled"); // a granular scene does not create the gas solver at all
  fb::Grid grid;
  PetscCall(grid.create(comm, P));
  fb::DemSystem dem;
  const double flow_dt = with_gas ? P.get_real("gas_flow_step") : 0.0;
  PetscCall(dem.setup(comm, P, grid, flow_dt));
  std::vector<fb::ParticleInit> initial;
  PetscCall(fb::BedInsertion::create(comm, P, dem.model(), grid.box(), initial));
  PetscCall(dem.add_particles(initial));
  initial = {};
  PetscCall(dem.initialize());
  fb::gas::GasSolver gas;
  fb::GasParticleCoupling coupling;
  if (with_gas) {
    PetscCall(gas.setup(grid, P));
    PetscCall(coupling.setup(P, grid, gas, dem));
  }

  // A macro step is one flow step with its DEM sub-steps, or one DEM step in a granular scene.
  const int n_sub = with_gas ? dem.substeps() : 1;
  const double macro_dt = n_sub * dem.dt();
  const auto &cm = dem.model();
  const double t_end = P.get_real("run_time");
  const long n_macro = (long)std::ceil(t_end / macro_dt - 1e-9);
  PetscCall(PetscPrintf(comm,
                        "fluidbed %s | case '%s' (%s) | %d ranks, process grid %d x %d x %d\n"
                        "  box %.4g x %.4g x %.4g m, gas grid %d x %d x %d, %d x %d x %d ownership blocks\n"
                        "  %lld particles, d = %.4g m, rho = %.4g kg/m^3; k_n = %.4g N/m, e_n = %.3g, e_t = %.3g, mu = %.3g\n"
                        "  t_c = %.4g s, DEM dt = %.4g s (%.3g steps per collision), %ld DEM steps to t = %.4g s\n",
                        FLUIDBED_VERSION, P.get_text("case_name").c_str(),
                        case_file.empty() ? "options only" : case_file.c_str(), size, grid.procs[0], grid.procs[1],
                        grid.procs[2], grid.box().length(0), grid.box().length(1), grid.box().length(2), grid.n[0],
                        grid.n[1], grid.n[2], dem.map().nb[0], dem.map().nb[1], dem.map().nb[2],
                        (long long)dem.n_global(), cm.d, cm.rho, cm.pp.kn, cm.e_n, cm.e_t, cm.mu, cm.pp.t_contact,
                        dem.dt(), cm.pp.t_contact / dem.dt(), n_macro * n_sub, t_end));
  if (with_gas)
    PetscCall(PetscPrintf(comm,
                          "  gas: p = %.4g Pa, rho = %.4g kg/m^3, mu = %.3g Pa s, U = %.4g m/s, drag %s (%s), flow step "
                          "%.3g s with %d DEM sub-steps, coupling %s\n",
                          gas.operating_pressure(), gas.density(), gas.viscosity(), gas.inflow_velocity(),
                          fb::drag::law_name(gas.drag_law()), gas.implicit_drag() ? "implicit" : "explicit", flow_dt,
                          n_sub, coupling.two_way() ? "two-way" : "one-way"));
  else PetscCall(PetscPrintf(comm, "  granular scene: no gas phase (gas_enabled: false)\n"));

  PetscLogStage stage_dem, stage_gas, stage_coupling;
  PetscCall(PetscLogStageRegister("DEM", &stage_dem));
  PetscCall(PetscLogStageRegister("Gas", &stage_gas));
  PetscCall(PetscLogStageRegister("Coupling", &stage_coupling));

  // ---- time loop ----
  fb::Progress progress(comm, P.get_real("run_progress_interval"), t_end, (long)dem.n_global());
  const long id_check = std::max<long>(1, P.get_int("run_id_check_interval") / n_sub);
  double t = 0.0;
  long dem_steps = 0, last_steps = 0;
  double last_wall = 0;
  fb::DemStats st;
  for (long macro = 1; macro <= n_macro; ++macro) {
    if (with_gas) { // gas first, with the drag implicit; then the particles feel the new gas field
      PetscCall(PetscLogStagePush(stage_coupling));
      PetscCall(coupling.deposit());
      PetscCall(PetscLogStagePop());
      PetscCall(PetscLogStagePush(stage_gas));
      PetscCall(gas.step(flow_dt));
      PetscCall(PetscLogStagePop());
      PetscCall(PetscLogStagePush(stage_coupling));
      PetscCall(coupling.interpolate());
      PetscCall(PetscLogStagePop());
    }
    PetscCall(PetscLogStagePush(stage_dem));
    for (int sub = 0; sub < n_sub; ++sub) {
      dem.kick_drift();
      PetscCall(dem.update_neighbours());
      dem.compute_forces();
      dem.kick();
    }
    PetscCall(PetscLogStagePop());
    dem_steps += n_sub;
    t = macro * macro_dt;

    if (macro % id_check == 0) PetscCall(dem.check_ids("during the run"));
    if (progress.due(macro)) {
      PetscCall(dem.stats(&st));
      const double now = progress.elapsed();
      const double rate = dem.n_global() * (double)(dem_steps - last_steps) / std::max(1e-9, now - last_wall);
      last_steps = dem_steps, last_wall = now;
      std::string gas_part;
      if (with_gas) {
        char b[160];
        std::snprintf(b, sizeof b, "  dp_bed %.4g Pa  eps %.3f..%.3f  ksp %d", coupling.bed_pressure_drop(),
                      coupling.stats().eps_min, coupling.stats().eps_max, gas.last_stats().ksp_iterations);
        gas_part = b;
      }
      PetscCall(PetscPrintf(comm,
                            "step %8ld  t %.5f s (%5.1f %%)  %.3g particle-steps/s (%.3g /core)  contacts/particle "
                            "%.2f  KE %.3e J%s  ETA %s\n",
                            dem_steps, t, 100.0 * t / t_end, rate, rate / size,
                            2.0 * st.pair_contacts / std::max<double>(1, st.n_global), st.ke_translational,
                            gas_part.c_str(), progress.eta(t).c_str()));
    }
  }
  const long n_steps = dem_steps;

  // ---- summary ----
  PetscCall(dem.check_ids("at the end of the run"));
  PetscCall(dem.stats(&st));
  const double wall = progress.elapsed(), rate = progress.particle_steps_per_second(n_steps);
  const double weight = dem.n_global() * cm.mass * std::fabs(dem.gravity()[2]);
  PetscCall(PetscPrintf(comm,
                        "done: %ld steps, t = %.5f s in %s wall (%.3g particle-steps/s, %.3g per core)\n"
                        "  particles %lld (owned per rank %ld..%ld, ghosts %ld), list rebuilds %ld\n"
                        "  contacts per particle %.2f, wall contacts %ld, largest overlap %.2e d\n"
                        "  kinetic energy %.3e J (rotation %.3e J), highest centre z = %.4g m\n"
                        "  force on the floor %.5g N = %.4f x the bed weight N m g (%.5g N)\n",
                        n_steps, t, fb::format_duration(wall).c_str(), rate, rate / size, (long long)st.n_global,
                        st.owned_min, st.owned_max, st.ghosts, st.rebuilds,
                        2.0 * st.pair_contacts / std::max<double>(1, st.n_global), st.wall_contacts, st.max_overlap,
                        st.ke_translational, st.ke_rotational, st.z_max, st.floor_force,
                        weight > 0 ? st.floor_force / weight : 0.0, weight));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

int main(int argc, char **argv) {
  PetscCall(PetscInitialize(&argc, &argv, nullptr, kHelp));
  PetscCall(PetscPushErrorHandler(input_error_handler, nullptr));
  PetscErrorCode ierr = run(argc, argv);
  if (ierr == PETSC_ERR_USER_INPUT || ierr == PETSC_ERR_FILE_OPEN || ierr == PETSC_ERR_FILE_UNEXPECTED) {
    PetscFinalize(); // input errors are found on every rank alike: a clean collective exit
    return 1;
  }
  if (ierr) PETSCABORT(PETSC_COMM_WORLD, ierr); // anything else may have hit some ranks only
  PetscCall(PetscFinalize());
  return 0;
}
