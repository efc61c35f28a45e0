// The whole run, top to bottom: read the case, set up the grid, the DEM, the gas and the output, then the time
// loop. Physics lives in the modules (include/fluidbed/...); here is only the order in which they are called.
#include "fluidbed/run/simulation.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "fluidbed/core/domain_params.hpp"
#include "fluidbed/core/grid.hpp"
#include "fluidbed/core/params.hpp"
#include "fluidbed/core/progress.hpp"
#include "fluidbed/coupling/coupling.hpp"
#include "fluidbed/coupling/coupling_params.hpp"
#include "fluidbed/dem/dem_params.hpp"
#include "fluidbed/dem/dem_system.hpp"
#include "fluidbed/gas/gas_params.hpp"
#include "fluidbed/gas/gas_solver.hpp"
#include "fluidbed/io/output_params.hpp"
#include "fluidbed/io/pressure_log.hpp"
#include "fluidbed/io/run_output.hpp"
#include "fluidbed/parallel/partition_params.hpp"
#include "fluidbed/parallel/rebalance.hpp"
#include "fluidbed/run/run_summary.hpp"

namespace fb::run {

namespace {
// The run's own keys (case_name, run_*).
struct RunParams {
  std::string case_name = "fluidbed";
  double time = 0.1;              // run_time [s]
  double progress_interval = 5.0; // run_progress_interval [s]
  double average_block = 0.1;     // run_average_block [s]
  double average_start = 0.0;     // run_average_start [s], 0: half the run
  long id_check_interval = 10000; // run_id_check_interval [DEM steps]
  static void declare(Params &P);
  static PetscErrorCode parse(const Params &P, RunParams *out);
};

void RunParams::declare(Params &P) {
  P.text("case_name", "-", "Name of the case (for output and logs)", std::string("fluidbed"));
  P.real("run_time", "s", "Simulated time to run", 0.1, Range::positive());
  P.real("run_progress_interval", "s", "Wall time between progress lines (0: none)", 5.0, Range::nonnegative());
  P.real("run_average_block", "s",
         "Block length for the standard error of the time averages (longer than a bubble's passage)", 0.1,
         Range::positive());
  P.real("run_average_start", "s", "Start of the time averages in the summary (bed pressure drop); 0: half the run",
         0.0, Range::nonnegative());
  P.integer("run_id_check_interval", "steps", "DEM steps between global particle count/id checks (Debug: every rebuild)",
            10000, Range::at_least(1));
}

PetscErrorCode RunParams::parse(const Params &P, RunParams *out) {
  PetscFunctionBeginUser;
  out->case_name = P.get_text("case_name");
  out->time = P.get_real("run_time");
  out->progress_interval = P.get_real("run_progress_interval");
  out->average_block = P.get_real("run_average_block");
  out->average_start = P.get_real("run_average_start");
  out->id_check_interval = P.get_int("run_id_check_interval");
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Every module's values as its own struct, parsed once from the case (read_case). The run owns the loop, so it is
// the one that hands the values two modules share (gravity, the flow step, the floor, gas on or off, restart or
// not) from one struct to another module's set-up.
struct Case {
  RunParams run;
  DomainParams domain;
  dem::DemParams dem;
  gas::GasParams gas;
  coupling::CouplingParams coupling;
  io::OutputParams output;
  io::PressureLogParams pressure_log;
  parallel::PartitionParams partition;
};

// Keys that do nothing in this configuration (gas keys with the gas off, bed keys on a restart, ...): a warning at
// the start, since a person toggling one switch of a complete case file means to go on.
PetscErrorCode warn_idle_keys(MPI_Comm comm, const Params &P, const Case &C, bool with_gas, bool restarting) {
  PetscFunctionBeginUser;
  std::vector<std::pair<std::string, std::string>> idle; // key, why
  const bool from_file = C.dem.bed.source == dem::BedSource::File;
  for (const auto &[k, spec] : P.specs()) {
    if (!P.is_set(k)) continue;
    if (!with_gas && (spec.section == "gas" || spec.section == "coupling") && k != "gas_enabled")
      idle.emplace_back(k, "gas_enabled is false");
    else if (restarting && spec.section == "bed") {
      // the case file that started the run is the one its restarts read: its bed keys are expected
      if (P.origin(k) == "on the command line") idle.emplace_back(k, "a restart takes its particles from the checkpoint");
    }
    else if (!restarting && from_file && (k == "bed_count" || k == "bed_insertion" || k == "bed_zmin" || k == "bed_zmax" ||
                                          k == "bed_gap"))
      idle.emplace_back(k, "bed_source is file");
    else if (!restarting && !from_file && k == "bed_file") idle.emplace_back(k, "bed_source is random");
  }
  for (const auto &[k, why] : idle)
    PetscCall(PetscPrintf(comm, "  WARNING: '%s' (%s) does nothing in this run: %s\n", k.c_str(), P.origin(k).c_str(),
                          why.c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// A -log_view stage, registered once per process (tests run several simulations in one process).
PetscErrorCode log_stage(const char *name, PetscLogStage *stage) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogStageGetId(name, stage));
  if (*stage < 0) PetscCall(PetscLogStageRegister(name, stage));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Every module declares its keys; the case file, then the command line, give them values.
PetscErrorCode read_case(MPI_Comm comm, const std::string &case_file, Params &P, Case *C, bool *help) {
  PetscFunctionBeginUser;
  RunParams::declare(P);
  DomainParams::declare(P);
  dem::DemParams::declare(P);
  gas::GasParams::declare(P);
  coupling::CouplingParams::declare(P);
  io::OutputParams::declare(P);
  io::PressureLogParams::declare(P);
  parallel::PartitionParams::declare(P);
  P.passthrough("case", "the case file itself (-case PATH)");
  if (!case_file.empty()) PetscCall(P.load_case_file(comm, case_file));
  PetscBool h = PETSC_FALSE;
  PetscCall(PetscOptionsHasHelp(nullptr, &h));
  PetscCall(P.read(comm));
  *help = h == PETSC_TRUE;
  if (*help) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCheck(!case_file.empty() || P.is_set("bed_count") || P.is_set("bed_file") || P.is_set("restart"), comm,
             PETSC_ERR_USER_INPUT,
             "no case given: run 'fluidbed -case cases/demo.yaml' (or give the keys as options; -help lists them)");
  PetscCall(RunParams::parse(P, &C->run));
  PetscCall(DomainParams::parse(comm, P, &C->domain));
  PetscCall(dem::DemParams::parse(comm, P, &C->dem));
  PetscCall(gas::GasParams::parse(comm, P, &C->gas));
  PetscCall(coupling::CouplingParams::parse(comm, P, &C->coupling));
  PetscCall(io::OutputParams::parse(comm, P, &C->output));
  PetscCall(io::PressureLogParams::parse(comm, P, &C->pressure_log));
  PetscCall(parallel::PartitionParams::parse(comm, P, &C->partition));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// The run ends on a whole macro step, at or just before run_time (never a flow step past it); the step count
// stays exactly representable (a double's 2^53) so that times and counters never wrap.
PetscErrorCode count_macro_steps(MPI_Comm comm, const Params &P, double t_end, bool with_gas, double dem_dt,
                                 double macro_dt, int n_sub, long *n_macro) {
  PetscFunctionBeginUser;
  const double steps_wanted = t_end / macro_dt;
  PetscCheck(steps_wanted * n_sub < 1e15, comm, PETSC_ERR_USER_INPUT,
             "'run_time' = %g s is %.3g DEM steps of %.3g s, more than a run can count (1e15): lower run_time "
             "(%s)",
             t_end, steps_wanted * n_sub, dem_dt, P.origin("run_time").c_str());
  *n_macro = (long)std::floor(steps_wanted + 1e-6);
  PetscCheck(*n_macro >= 1, comm, PETSC_ERR_USER_INPUT,
             "'run_time' = %g s is shorter than one %s (%g s), so the run would do nothing: raise run_time (%s) "
             "to at least %g s",
             t_end, with_gas ? "flow step (gas_flow_step)" : "DEM step", macro_dt, P.origin("run_time").c_str(),
             macro_dt);
  if (t_end - *n_macro * macro_dt > 1e-3 * t_end) // a coarse flow step: say where the run ends
    PetscCall(PetscPrintf(comm, "  WARNING: run_time %g s is not a whole number of %s (%g s): the run ends at t = %.9g s\n",
                          t_end, with_gas ? "flow steps" : "DEM steps", macro_dt, *n_macro * macro_dt));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode print_banner(MPI_Comm comm, const RunParams &R, const std::string &case_file, const Grid &grid,
                            const dem::DemSystem &dem, const gas::GasSolver *gas, const coupling::GasParticleCoupling &coupling,
                            bool restarting, long n_dem_steps, double flow_dt) {
  PetscFunctionBeginUser;
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  const auto &cm = dem.model();
  PetscCall(PetscPrintf(comm,
                        "fluidbed %s | case '%s' (%s) | %d ranks, process grid %d x %d x %d\n"
                        "  box %.4g x %.4g x %.4g m, gas grid %d x %d x %d, %d x %d x %d ownership blocks\n"
                        "  %s particles, d = %.4g m, rho = %.4g kg/m^3; k_n = %.4g N/m, e_n = %.3g, e_t = %.3g, mu = %.3g\n"
                        "  t_c = %.4g s, DEM dt = %.4g s (%.3g steps per collision), %ld DEM steps to t = %.4g s\n",
                        FLUIDBED_VERSION, R.case_name.c_str(),
                        case_file.empty() ? "options only" : case_file.c_str(), size, grid.procs[0], grid.procs[1],
                        grid.procs[2], grid.box().length(0), grid.box().length(1), grid.box().length(2), grid.n[0],
                        grid.n[1], grid.n[2], dem.map().nb[0], dem.map().nb[1], dem.map().nb[2],
                        restarting ? "the checkpoint's" : std::to_string(dem.n_global()).c_str(), cm.d, cm.rho, cm.pp.kn, cm.e_n, cm.e_t, cm.mu, cm.pp.t_contact,
                        dem.dt(), cm.pp.t_contact / dem.dt(), n_dem_steps, R.time));
  if (gas)
    PetscCall(PetscPrintf(comm,
                          "  gas: p = %.4g Pa, rho = %.4g kg/m^3, mu = %.3g Pa s, U = %.4g m/s%s, drag %s (%s), flow step "
                          "%.3g s with %d DEM sub-steps, coupling %s\n",
                          gas->operating_pressure(), gas->density(), gas->viscosity(), gas->inflow_velocity(),
                          gas->inflow_ramp() > 0 ? (" (reached after a " + std::to_string(gas->inflow_ramp()).substr(0, 5) +
                                                    " s ramp)").c_str() : "",
                          coupling::drag::law_name(coupling.drag_law()), gas->implicit_drag() ? "implicit" : "explicit", flow_dt,
                          dem.substeps(), coupling.two_way() ? "two-way" : "one-way"));
  else PetscCall(PetscPrintf(comm, "  granular scene: no gas phase (gas_enabled: false)\n"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// The -log_view stages; each call of the step below is pushed on the one it belongs to.
struct Stages {
  PetscLogStage dem = -1, gas = -1, coupling = -1, output = -1;
  PetscErrorCode registered() {
    PetscFunctionBeginUser;
    PetscCall(log_stage("DEM", &dem));
    PetscCall(log_stage("Gas", &gas));
    PetscCall(log_stage("Coupling", &coupling));
    PetscCall(log_stage("Output", &output));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
};

// One macro step. Coupled: the gas first, with the drag implicit (deposit the particles' volume and drag
// coefficients on the grid -> the gas flow step -> interpolate the new gas field back to the particles), then
// the DEM sub-steps feel that field through the held drag. Granular: one DEM step.
PetscErrorCode advance_macro_step(bool with_gas, int n_sub, double flow_dt, const Stages &stage,
                                  coupling::GasParticleCoupling &coupling, gas::GasSolver &gas, dem::DemSystem &dem) {
  PetscFunctionBeginUser;
  if (with_gas) {
    PetscCall(PetscLogStagePush(stage.coupling));
    PetscCall(coupling.deposit());
    PetscCall(PetscLogStagePop());
    PetscCall(PetscLogStagePush(stage.gas));
    PetscCall(gas.step(flow_dt));
    PetscCall(PetscLogStagePop());
    PetscCall(PetscLogStagePush(stage.coupling));
    PetscCall(coupling.interpolate());
    PetscCall(PetscLogStagePop());
  }
  PetscCall(PetscLogStagePush(stage.dem));
  if (!dem.frozen()) dem.kick_drift();
  for (int sub = 0; sub < n_sub && !dem.frozen(); ++sub) {
    PetscCall(dem.update_neighbours());
    // the held gas force (the drag at the sub-step's velocities) is coupling work: logged as such
    if (with_gas) PetscCall(PetscLogStagePush(stage.coupling));
    if (with_gas) coupling.add_particle_forces();
    if (with_gas) PetscCall(PetscLogStagePop());
    dem.add_contact_forces();
    // this sub-step's kick and the next one's kick_drift in one pass (nothing reads the particles in between)
    if (sub + 1 < n_sub) dem.kick_and_kick_drift();
    else dem.kick();
  }
  PetscCall(PetscLogStagePop());
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Time averages over t > start of the bed pressure drop, the floor force and the side-wall friction (z), with
// the statistical error of the mean pressure drop: block means over block s (longer than a bubble's passage, so
// that the blocks are nearly independent); standard error = std of the block means / sqrt(blocks). The sums go
// into every checkpoint (io::LoopSums), so that a restarted run's summary averages over the whole run.
struct BedAverages {
  double start = 0, block_len = 0;
  double from = 0; // the first time the samples may have: start, or a restart's time when the sums were lost
  double dp_sum = 0, floor_sum = 0, side_sum = 0;
  long n = 0;
  double block_sum = 0, block_t0 = 0, blocks_sum = 0, blocks_sq = 0;
  long block_n = 0, n_blocks = 0;

  BedAverages(double start_, double block) : start(start_), block_len(block), from(start_), block_t0(start_) {}
  // collective: the wall forces are summed over the ranks
  PetscErrorCode add(MPI_Comm comm, double t, double dp_bed, const dem::DemSystem &dem) {
    PetscFunctionBeginUser;
    const double local[2] = {dem.tally().wall_normal[dem::ForceTally::kFloor], dem.tally().side_wall_z};
    double walls[2];
    PetscCallMPI(MPI_Allreduce(local, walls, 2, MPI_DOUBLE, MPI_SUM, comm));
    dp_sum += dp_bed, floor_sum += walls[0], side_sum += walls[1], ++n;
    block_sum += dp_bed, ++block_n;
    if (t >= block_t0 + block_len - 1e-12) {
      const double m = block_sum / block_n;
      blocks_sum += m, blocks_sq += m * m, ++n_blocks;
      block_sum = 0, block_n = 0, block_t0 = t;
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  double standard_error() const { // -1: fewer than 3 blocks
    if (n_blocks < 3) return -1;
    const double mb = blocks_sum / n_blocks, var = std::max(0.0, blocks_sq / n_blocks - mb * mb) * n_blocks / (n_blocks - 1);
    return std::sqrt(var / n_blocks);
  }
  double mean(double sum) const { return n > 0 ? sum / n : 0.0; }

  // As the checkpoints keep them (the counts are exact in a double)
  static std::vector<std::string> names() {
    return {"start_s", "block_s", "from_s", "dp_sum", "floor_sum", "side_sum", "n",
            "block_sum", "block_t0", "blocks_sum", "blocks_sq", "block_n", "n_blocks"};
  }
  void save(io::LoopSums *s) const {
    s->values = {start, block_len, from, dp_sum, floor_sum, side_sum, (double)n,
                 block_sum, block_t0, blocks_sum, blocks_sq, (double)block_n, (double)n_blocks};
  }
  // A restart: the checkpoint's sums when they were taken with this start and block; otherwise the averages
  // begin at the restart (t_restart) if they had begun before it. *lost: what the summary then leaves out.
  void resume(const io::LoopSums &s, double t_restart, std::string *lost) {
    lost->clear();
    const auto &v = s.values;
    if (s.restored && v.size() == names().size() && v[0] == start && v[1] == block_len) {
      from = v[2], dp_sum = v[3], floor_sum = v[4], side_sum = v[5], n = (long)v[6];
      block_sum = v[7], block_t0 = v[8], blocks_sum = v[9], blocks_sq = v[10];
      block_n = (long)v[11], n_blocks = (long)v[12];
      return;
    }
    if (start >= t_restart) return; // not begun yet: nothing is lost
    *lost = s.restored ? "run_average_start or run_average_block is not the checkpoint's" : s.missing;
    from = block_t0 = t_restart;
  }
};

// step, simulated time, particle-steps/s, contacts, energy, the gas' state, ETA
PetscErrorCode print_progress(MPI_Comm comm, const io::RunClock &clock, double t_run0, double t_end, double rate,
                              double area, dem::DemSystem &dem, const coupling::GasParticleCoupling *coupling, const gas::GasSolver *gas,
                              const Progress &progress, dem::DemStats *st) {
  PetscFunctionBeginUser;
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  PetscCall(dem.stats(st));
  std::string gas_part;
  if (coupling) {
    char b[160];
    const auto &cs = coupling->stats();
    std::snprintf(b, sizeof b, "  dp_bed %.4g Pa (drag %.3g, grad-p %.3g Pa)  eps %.3f..%.3f  ksp %d",
                  coupling->bed_pressure_drop(), cs.drag_on_particles[2] / area, cs.pressure_on_particles[2] / area,
                  cs.eps_min, cs.eps_max, gas->last_stats().ksp_iterations);
    gas_part = b;
  }
  PetscCall(PetscPrintf(comm,
                        "step %8ld  t %.5f s (%5.1f %%)  %.3g particle-steps/s (%.3g /core)  contacts/particle "
                        "%.2f  KE %.3e J%s  ETA %s\n",
                        clock.dem_steps, clock.t, 100.0 * clock.t / t_end, rate, rate / size,
                        2.0 * st->pair_contacts / std::max<double>(1, st->n_global), st->ke_translational,
                        gas_part.c_str(), progress.eta(clock.t - t_run0).c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

PetscErrorCode run_simulation(MPI_Comm comm, const std::string &case_file, const RunHooks *hooks, RunSummary *summary) {
  PetscFunctionBeginUser;
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  io::RunOutput::catch_stop_signals(); // from the start: a signal during the set-up stops the run at its first step

  // ---- case ----
  Params P;
  Case C;
  bool help = false;
  PetscCall(read_case(comm, case_file, P, &C, &help));
  if (help) PetscFunctionReturn(PETSC_SUCCESS);

  // ---- set-up: grid, particles, gas, coupling, output, partition ----
  const bool with_gas = C.coupling.gas_enabled; // a granular scene does not create the gas solver at all
  const double gravity = C.domain.gravity;      // one gravity for the particles, the gas and the coupling
  Grid grid;
  PetscCall(grid.create(comm, C.domain));
  dem::DemSystem dem;
  const double flow_dt = with_gas ? C.gas.flow_step : 0.0;
  PetscCall(dem.setup(comm, C.dem, grid, gravity, C.dem.floor(with_gas, grid.h[2]), flow_dt));
  const bool restarting = !C.output.restart.empty();
  PetscCall(warn_idle_keys(comm, P, C, with_gas, restarting));
  if (!restarting) { // a new bed; a restart reads its particles from the checkpoint instead
    std::vector<dem::ParticleInit> initial;
    PetscCall(dem::BedInsertion::create(comm, C.dem.bed, dem.model(), dem.box(), initial)); // above the particles' floor
    PetscCall(dem.add_particles(initial));
    PetscCall(dem.initialize());
  }
  gas::GasSolver gas;
  coupling::GasParticleCoupling coupling;
  if (with_gas) {
    PetscCall(gas.setup(grid, C.gas, gravity, dem.model().d)); // the cells are checked against the particles
    PetscCall(coupling.setup(C.coupling, gravity, grid, gas, dem));
    dem.set_weight_written_by_gas(true); // every sub-step's held gas pass starts f (advance_macro_step)
  }
  // A macro step is one flow step with its DEM sub-steps, or one DEM step in a granular scene.
  const int n_sub = with_gas ? dem.substeps() : 1;
  const double macro_dt = n_sub * dem.dt();
  const double t_end = C.run.time;
  long n_macro = 0;
  PetscCall(count_macro_steps(comm, P, t_end, with_gas, dem.dt(), macro_dt, n_sub, &n_macro));
  PetscCall(print_banner(comm, C.run, case_file, grid, dem, with_gas ? &gas : nullptr, coupling, restarting,
                         n_macro * n_sub, flow_dt));

  io::RunOutput output;
  PetscCall(output.setup(comm, C.output, P, C.run.case_name, grid, dem, with_gas ? &gas : nullptr, macro_dt, t_end));
  parallel::PartitionBalancer balancer; // partition_map, partition_rebalance_*: the particles' block -> rank map
  output.add_partition(&balancer); // saved in the checkpoints; a restart loads it for the balancer's set-up
  // the summary's time averages (bed pressure drop, wall forces), kept in the checkpoints
  BedAverages averages(C.run.average_start > 0 ? C.run.average_start : 0.5 * t_end, C.run.average_block);
  io::LoopSums loop_sums;
  loop_sums.names = BedAverages::names();
  averages.save(&loop_sums);
  if (with_gas) output.add_loop_sums(&loop_sums);
  io::RunClock clock;
  bool restarted = false;
  // a misspelt option stops the run before the restart plans anything for OUT (the solvers' options are checked
  // after the first step, when the solvers have read theirs)
  PetscCall(P.check_unused(comm, false));
  PetscCall(output.restart(&clock, &restarted));
  n_macro = output.last_macro(); // on the checkpoint's clock (another step renumbers it)
  PetscCheck(clock.macro < n_macro, comm, PETSC_ERR_USER_INPUT,
             "restart: the checkpoint is at t = %.9g s and run_time is %g s (%s), so there is nothing to do: "
             "run_time is the end time counted from t = 0, and a run ends on its last whole %s at or before it; "
             "to go on, give run_time at least %.9g s (one %s more)",
             clock.t, t_end, P.origin("run_time").c_str(), with_gas ? "flow step" : "DEM step",
             clock.time_at(clock.macro + 1, macro_dt), with_gas ? "flow step" : "DEM step");
  if (restarted && with_gas) {
    std::string lost;
    averages.resume(loop_sums, clock.t, &lost);
    averages.save(&loop_sums);
    if (!lost.empty())
      PetscCall(PetscPrintf(comm,
                            "  WARNING: the summary's time averages (bed pressure drop, wall forces) cover t > %.6g s "
                            "only, not t > %.6g s: %s\n",
                            averages.from, averages.start, lost.c_str()));
  }
  io::PressureLog pressure_log; // OUT/pressure_series.csv: the bed pressure drop at every flow step
  if (with_gas) PetscCall(pressure_log.open(comm, C.pressure_log, grid, dem.box().lo[2], output.dir(), clock.t,
                                            macro_dt));
  PetscCall(output.commit()); // every check passed: what the restart found to remove from OUT goes now
  if (!restarted) PetscCall(output.start(clock));
  // a new map moves particles between ranks: the coupling's particle <-> gas transfers are rebuilt for it
  std::function<PetscErrorCode()> rebuild_transfers;
  if (with_gas) rebuild_transfers = [&coupling] { return coupling.rebuild_transfers(); };
  PetscCall(balancer.setup(C.partition, dem, rebuild_transfers, clock.macro));
  Stages stage; // -log_view splits the run by these
  PetscCall(stage.registered());

  // ---- time loop ----
  Progress progress(comm, C.run.progress_interval, t_end - clock.t, (long)dem.n_global());
  const long id_check = std::max<long>(1, C.run.id_check_interval / n_sub);
  const long macro0 = clock.macro, steps0 = clock.dem_steps;
  const double t0 = clock.t;
  const double area = grid.box().length(0) * grid.box().length(1);
  long last_steps = steps0;
  double last_wall = 0;
  dem::DemStats st;
  for (long macro = macro0 + 1; macro <= n_macro; ++macro) {
    PetscCall(advance_macro_step(with_gas, n_sub, flow_dt, stage, coupling, gas, dem));
    PetscCall(balancer.after_macro_step(macro)); // a METIS rebalance when the particle imbalance passed the threshold
    clock.dem_steps += n_sub;
    clock.macro = macro;
    clock.t = clock.time_at(macro, macro_dt);

    // the id set: every step in a Debug build; in Release every run_id_check_interval steps and at every output
    // (snapshots and checkpoints check it as they redistribute the particles by id)
#if !defined(NDEBUG)
    PetscCall(dem.check_ids("at a step (Debug build: every step)"));
#else
    if (macro % id_check == 0) PetscCall(dem.check_ids("during the run"));
#endif
    // this step's bed pressure drop, in the log and the averages before a checkpoint of this step saves them
    if (with_gas) {
      const double dp_bed = coupling.bed_pressure_drop();
      PetscCall(pressure_log.record(clock.t, dp_bed, gas.pressure()));
      if (clock.t > averages.from) {
        PetscCall(averages.add(comm, clock.t, dp_bed, dem));
        averages.save(&loop_sums);
      }
    }
    bool stop = false; // a signal asked for a checkpoint and a stop
    PetscCall(PetscLogStagePush(stage.output));
    PetscCall(output.after_step(clock, &stop));
    PetscCall(PetscLogStagePop());
    if (macro == macro0 + 1) PetscCall(P.check_unused(comm, true)); // now the solvers have read theirs
    if (hooks && hooks->after_macro_step) hooks->after_macro_step(clock, dem);
    if (progress.due(macro)) {
      const double now = progress.elapsed();
      const double rate = dem.n_global() * (double)(clock.dem_steps - last_steps) / std::max(1e-9, now - last_wall);
      last_steps = clock.dem_steps, last_wall = now;
      PetscCall(print_progress(comm, clock, t0, t_end, rate, area, dem, with_gas ? &coupling : nullptr,
                               with_gas ? &gas : nullptr, progress, &st));
    }
    if (stop) break;
  }
  PetscCall(output.finish(clock));
  const long n_steps = clock.dem_steps - steps0;
  const double t = clock.t;

  // ---- summary ----
  const auto &cm = dem.model();
  PetscCall(dem.check_ids("at the end of the run"));
  PetscCall(dem.stats(&st));
  const double wall = progress.elapsed(), rate = progress.particle_steps_per_second(n_steps);
  const double weight = dem.n_global() * cm.mass * std::fabs(dem.gravity()[2]);
  const double buoyant = weight * (with_gas ? 1.0 - gas.density() / cm.rho : 1.0);
  PetscCall(PetscPrintf(comm,
                        "done: %ld steps, t = %.5f s in %s wall (%.3g particle-steps/s, %.3g per core)\n"
                        "  particles %lld (owned per rank %ld..%ld, ghosts %ld), list rebuilds %ld\n"
                        "  contacts per particle %.2f, wall contacts %ld, largest overlap %.2e d\n"
                        "  kinetic energy %.3e J (rotation %.3e J), highest centre z = %.4g m\n"
                        "  force on the floor %.5g N = %.4f x the bed weight N m g (%.5g N)\n",
                        n_steps, t, format_duration(wall).c_str(), rate, rate / size, (long long)st.n_global,
                        st.owned_min, st.owned_max, st.ghosts, st.rebuilds,
                        2.0 * st.pair_contacts / std::max<double>(1, st.n_global), st.wall_contacts, st.max_overlap,
                        st.ke_translational, st.ke_rotational, st.z_max, st.floor_force,
                        weight > 0 ? st.floor_force / weight : 0.0, weight));
  const double dp_se = averages.standard_error(); // of the mean bed pressure drop; -1: fewer than 3 blocks
  const long dp_n = averages.n, n_blocks = averages.n_blocks;
  const double dp_mean = averages.mean(averages.dp_sum), block_len = averages.block_len, avg_start = averages.from;
  if (with_gas && dp_n > 0 && dp_se >= 0)
    PetscCall(PetscPrintf(comm, "  dp_bed standard error %.3g Pa (%.2f %%) from %ld blocks of %.3g s\n",
                          dp_se, 100 * dp_se / std::max(1e-300, std::fabs(dp_mean)), n_blocks, block_len));
  if (with_gas && dp_n > 0)
    PetscCall(PetscPrintf(comm,
                          "  bed pressure drop (mean over t > %.4g s) %.5g Pa; bed weight less buoyancy per area %.5g Pa "
                          "(ratio %.4f); the floor carries %.4f of it, side-wall friction %.4f; largest dp/p %.2e\n",
                          avg_start, dp_mean, buoyant / area, dp_mean / (buoyant / area),
                          averages.mean(averages.floor_sum) / buoyant, averages.mean(averages.side_sum) / buoyant,
                          gas.last_stats().dp_over_p));
  RunSummary rs; // what the lines above print, as data: OUT/summary.json (run/run_summary.hpp)
  rs.clock = clock;
  rs.dem = st;
  rs.wall_seconds = wall;
  rs.bed_pressure_drop = dp_mean;
  rs.bed_pressure_drop_se = dp_se;
  rs.mean_floor_force = averages.mean(averages.floor_sum);
  rs.mean_side_wall_z = averages.mean(averages.side_sum);
  rs.bed_weight_per_area = buoyant / area;
  rs.output_dir = output.dir();
  rs.case_name = C.run.case_name;
  rs.case_file = case_file;
  rs.ranks = size;
  rs.substeps = n_sub;
  rs.coupled = with_gas;
  rs.finished = clock.macro >= n_macro;
  rs.steps = n_steps;
  rs.t_start = t0;
  rs.t_end = t_end;
  rs.dem_dt = dem.dt();
  rs.particle_steps_per_s = rate;
  rs.bed_weight = weight;
  rs.buoyant_weight = buoyant;
  rs.average_start = avg_start;
  rs.average_block = block_len;
  rs.average_samples = dp_n;
  rs.average_blocks = n_blocks;
  rs.dp_over_p = with_gas ? gas.last_stats().dp_over_p : 0.0;
  rs.metis_map = balancer.metis_map();
  rs.rebalances = balancer.rebalances();
  rs.restarted = restarted;
  rs.restart_bit_for_bit = restarted && output.bit_for_bit();
  PetscCall(write_run_summary(comm, rs, &rs.summary_path));
  PetscCall(PetscPrintf(comm, "  summary: %s\n", rs.summary_path.c_str()));
  if (summary) *summary = rs;
  PetscFunctionReturn(PETSC_SUCCESS);
}


} // namespace fb::run
