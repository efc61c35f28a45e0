#include "fluidbed/run/run_summary.hpp"

#include <petscversion.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "fluidbed/core/collective.hpp"

namespace fb::run {

namespace {

// PETSc's own record of a stage: the time banked so far on this rank [s]. The stage that is running when this is
// called has banked only up to its last interruption, so the caller first pushes a stage of its own (below).
struct RawStage {
  std::string name;
  double time = 0;
  bool used = false;
};

PetscErrorCode raw_stages(std::vector<RawStage> *out) {
  PetscFunctionBeginUser;
  out->clear();
#if defined(PETSC_USE_LOG) && PETSC_VERSION_LT(3, 20, 0)
  PetscStageLog log;
  PetscCall(PetscLogGetStageLog(&log));
  for (int i = 0; i < log->numStages; ++i)
    out->push_back({log->stageInfo[i].name ? log->stageInfo[i].name : "", log->stageInfo[i].perfInfo.time,
                    log->stageInfo[i].used == PETSC_TRUE});
#elif defined(PETSC_USE_LOG)
  // PETSc 3.20 replaced the stage log by log handlers; the public call is PetscLogStageGetPerfInfo, by stage id,
  // which reports zeros unless -log_view (or PetscLogDefaultBegin) started the default handler. The stages are
  // the ones the run registers (src/run/simulation.cpp, src/parallel/rebalance.cpp).
  for (const char *name : {"Main Stage", "DEM", "Gas", "Coupling", "Output", "Partition"}) {
    PetscLogStage id = -1;
    PetscCall(PetscLogStageGetId(name, &id));
    if (id < 0) continue;
    PetscEventPerfInfo info;
    PetscCall(PetscLogStageGetPerfInfo(id, &info));
    out->push_back({name, info.time, info.count > 0 || info.time > 0});
  }
#endif
  PetscFunctionReturn(PETSC_SUCCESS);
}

json::Value number_or_null(bool has, double v) { return has ? json::Value(v) : json::Value(); }

} // namespace

PetscErrorCode log_stage_times(MPI_Comm comm, std::vector<StageTime> *stages, double *total) {
  PetscFunctionBeginUser;
  stages->clear();
  *total = 0;
  // Pushing a stage banks the running one's time (Main Stage at the end of a run) into its record.
  PetscLogStage self = -1;
  PetscCall(PetscLogStageGetId("Summary", &self));
  if (self < 0) PetscCall(PetscLogStageRegister("Summary", &self));
  PetscCall(PetscLogStagePush(self));
  std::vector<RawStage> raw;
  const PetscErrorCode ierr = raw_stages(&raw);
  PetscCall(PetscLogStagePop());
  PetscCall(ierr);
  // our own stage is running: its record holds minus its start time, not a duration
  for (auto &r : raw)
    if (r.name == "Summary") r.time = 0, r.used = false;
  // every rank registers the same stages in the same order; if not, report none rather than mix them up
  int n = (int)raw.size(), nmin = 0, nmax = 0;
  PetscCallMPI(MPI_Allreduce(&n, &nmin, 1, MPI_INT, MPI_MIN, comm));
  PetscCallMPI(MPI_Allreduce(&n, &nmax, 1, MPI_INT, MPI_MAX, comm));
  if (nmin != nmax || n == 0) PetscFunctionReturn(PETSC_SUCCESS);
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  std::vector<double> t(n + 1, 0.0), sum(n + 1), mx(n + 1); // the last entry: this rank's total
  std::vector<int> used(n), any(n);
  for (int i = 0; i < n; ++i) t[i] = raw[i].time, t[n] += raw[i].time, used[i] = raw[i].used;
  PetscCallMPI(MPI_Allreduce(t.data(), sum.data(), n + 1, MPI_DOUBLE, MPI_SUM, comm));
  PetscCallMPI(MPI_Allreduce(t.data(), mx.data(), n + 1, MPI_DOUBLE, MPI_MAX, comm));
  PetscCallMPI(MPI_Allreduce(used.data(), any.data(), n, MPI_INT, MPI_MAX, comm));
  if (mx[n] <= 0) PetscFunctionReturn(PETSC_SUCCESS); // PETSc kept no times
  *total = mx[n];
  for (int i = 0; i < n; ++i)
    if (any[i]) stages->push_back({raw[i].name, sum[i] / size, mx[i]});
  PetscFunctionReturn(PETSC_SUCCESS);
}

json::Value run_summary_json(const RunSummary &s, const std::vector<StageTime> &stages, double stages_total,
                             bool log_view) {
  using json::Value;
  const dem::DemStats &st = s.dem;
  const double n = (double)st.n_global;
  Value doc = Value::object();
  doc.set("format", kRunSummaryFormat);
  doc.set("fluidbed_version", FLUIDBED_VERSION);
  doc.set("case", Value::object().set("name", s.case_name).set("file", s.case_file.empty() ? Value() : Value(s.case_file)));
  doc.set("ranks", s.ranks);
  doc.set("coupled", s.coupled);
  doc.set("finished", s.finished);
  doc.set("output_dir", s.output_dir);

  doc.set("time", Value::object()
                      .set("start_s", s.t_start)
                      .set("end_s", s.clock.t)
                      .set("run_time_s", s.t_end)
                      .set("steps", s.steps)
                      .set("total_steps", s.clock.dem_steps)
                      .set("macro_steps", s.clock.macro)
                      .set("dem_dt_s", s.dem_dt)
                      .set("substeps", s.substeps));
  doc.set("wall_s", s.wall_seconds);
  doc.set("throughput", Value::object()
                            .set("particle_steps_per_s", s.particle_steps_per_s)
                            .set("per_core", s.particle_steps_per_s / std::max(1, s.ranks)));

  doc.set("particles", Value::object()
                           .set("count", (long long)st.n_global)
                           .set("owned_min", st.owned_min)
                           .set("owned_max", st.owned_max)
                           .set("ghosts", st.ghosts)
                           .set("list_rebuilds", st.rebuilds)
                           .set("contacts_per_particle", 2.0 * st.pair_contacts / std::max(1.0, n))
                           .set("pair_contacts", st.pair_contacts)
                           .set("wall_contacts", st.wall_contacts)
                           .set("max_overlap_over_d", st.max_overlap)
                           .set("kinetic_energy_J", st.ke_translational)
                           .set("rotational_energy_J", st.ke_rotational)
                           .set("max_speed_m_s", st.max_speed)
                           .set("z_max_m", st.z_max)
                           .set("mean_z_m", st.mean_z)
                           .set("mean_velocity_m_s",
                                Value::array({st.mean_velocity[0], st.mean_velocity[1], st.mean_velocity[2]})));
  doc.set("floor", Value::object()
                       .set("force_N", st.floor_force)
                       .set("bed_weight_N", s.bed_weight)
                       .set("ratio_to_bed_weight", s.bed_weight > 0 ? st.floor_force / s.bed_weight : 0.0));

  if (s.coupled && s.average_samples > 0) {
    // time averages over t > average_start; the shares are of (W - B), the bed weight less buoyancy
    const double dp = s.bed_pressure_drop, se = s.bed_pressure_drop_se, wb = s.buoyant_weight;
    doc.set("bed", Value::object()
                       .set("average_start_s", s.average_start)
                       .set("samples", s.average_samples)
                       .set("pressure_drop_Pa", dp)
                       .set("pressure_drop_se_Pa", number_or_null(se >= 0, se))
                       .set("pressure_drop_se_relative", number_or_null(se >= 0 && dp != 0, se / std::fabs(dp)))
                       .set("blocks", s.average_blocks)
                       .set("block_s", s.average_block)
                       .set("weight_less_buoyancy_per_area_Pa", s.bed_weight_per_area)
                       .set("ratio_to_weight_per_area",
                            s.bed_weight_per_area > 0 ? dp / s.bed_weight_per_area : 0.0)
                       .set("floor_share", wb > 0 ? s.mean_floor_force / wb : 0.0)
                       .set("side_wall_share", wb > 0 ? s.mean_side_wall_z / wb : 0.0)
                       .set("dp_over_p_last_step", s.dp_over_p));
  } else doc.set("bed", Value());

  doc.set("partition", Value::object().set("map", s.metis_map ? "metis" : "dmda").set("rebalances", s.rebalances));
  if (s.restarted) doc.set("restart", Value::object().set("bit_for_bit", s.restart_bit_for_bit));

  // the -log_view stages: "Summary of Stages" (avg over ranks) and the slowest rank; the total is "Time (sec)"
  Value stage_obj = Value::object();
  for (const auto &g : stages) stage_obj.set(g.name, Value::object().set("avg_s", g.avg).set("max_s", g.max));
  doc.set("log_view", log_view);
  doc.set("stages", stage_obj);
  doc.set("stages_total_s", stages.empty() ? Value() : Value(stages_total));
  return doc;
}

PetscErrorCode write_run_summary(MPI_Comm comm, const RunSummary &s, std::string *path) {
  PetscFunctionBeginUser;
  std::vector<StageTime> stages;
  double total = 0;
  PetscCall(log_stage_times(comm, &stages, &total));
  PetscBool log_view = PETSC_FALSE; // -log_view prints the same stages at the end (collect.py takes its total then)
  PetscCall(PetscOptionsHasName(nullptr, nullptr, "-log_view", &log_view));
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  const std::string file = (s.output_dir.empty() ? std::string(".") : s.output_dir) + "/" + kRunSummaryFile;
  std::string err;
  if (rank == 0) {
    // a temporary name in the same directory, then a rename: a reader sees the old file or the whole new one
    const std::string tmp = file + ".part";
    const std::string text = run_summary_json(s, stages, total, log_view == PETSC_TRUE).dump(2);
    FILE *f = std::fopen(tmp.c_str(), "w");
    if (!f) err = std::strerror(errno);
    else {
      const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size();
      const int e = errno;
      if (std::fclose(f) != 0 || !ok) err = std::strerror(ok ? errno : e);
      else if (std::rename(tmp.c_str(), file.c_str()) != 0) err = std::strerror(errno);
      if (!err.empty()) std::remove(tmp.c_str());
    }
  }
  PetscCall(collective_check(comm, err.empty(),
                             "cannot write the run summary '" + file + "' (" + err +
                                 "): free space there (a full disk) or check the output directory, or choose another "
                                 "with -output_dir",
                             PETSC_ERR_FILE_WRITE));
  if (path) *path = file;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::run
