#include "fluidbed/io/run_output.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "fluidbed/core/collective.hpp"
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/io/model_keys.hpp"
#include "fluidbed/core/redistribute.hpp"
#include "checkpoint_v1.hpp"
#include "internal.hpp"

namespace fb::io {

volatile std::sig_atomic_t RunOutput::signal_received = 0;

double RunClock::time_at(long m, double macro_dt) const { return origin_t + (double)(m - origin_macro) * macro_dt; }

long RunClock::last_macro(double t_end, double macro_dt) const {
  return origin_macro + (long)std::floor((t_end - origin_t) / macro_dt + 1e-6);
}

namespace {
extern "C" void on_stop_signal(int sig) { RunOutput::signal_received = sig; }

const char *signal_name(int s) {
  switch (s) {
  case SIGTERM: return "SIGTERM";
  case SIGUSR1: return "SIGUSR1";
  case SIGINT: return "SIGINT";
  default: return "a signal";
  }
}

bool is_directory(const std::string &p) {
  struct stat st;
  return stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

std::string checkpoint_name(long macro) {
  char b[64];
  std::snprintf(b, sizeof b, "checkpoint_%09ld.h5", macro);
  return b;
}

// Nothing non-finite reaches a file: the particles' state and the gas fields are checked before every write.
PetscErrorCode check_finite(MPI_Comm comm, const dem::DemSystem &dem, gas::GasSolver *gas, const RunClock &clock,
                            const char *what) {
  PetscFunctionBeginUser;
  const dem::ParticleStore &S = dem.particles();
  int64_t bad = -1;
  for (size_t i = 0; i < S.n_local && bad < 0; ++i) {
    if (!S.owned[i]) continue;
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(S.x[c][i]) || !std::isfinite(S.v[c][i]) || !std::isfinite(S.w[c][i])) bad = S.id[i];
  }
  int gas_bad = 0;
  if (gas)
    for (Vec v : {gas->porosity(), gas->pressure(), gas->velocity()}) {
      PetscReal norm;
      PetscCall(VecNorm(v, NORM_INFINITY, &norm));
      if (!std::isfinite((double)norm)) gas_bad = 1;
    }
  int64_t gbad;
  int ggas;
  PetscCallMPI(MPI_Allreduce(&bad, &gbad, 1, MPI_INT64_T, MPI_MAX, comm));
  PetscCallMPI(MPI_Allreduce(&gas_bad, &ggas, 1, MPI_INT, MPI_MAX, comm));
  PetscCheck(gbad < 0 && !ggas, comm, PETSC_ERR_FP,
             "non-finite %s at t = %.6g s (step %ld): the %s was not written. The run is unstable: lower the DEM step "
             "(dem_steps_per_collision) or the flow step (gas_flow_step), or check the case",
             gbad >= 0 ? ("state of particle " + std::to_string(gbad)).c_str() : "gas field", clock.t, clock.dem_steps,
             what);
  PetscFunctionReturn(PETSC_SUCCESS);
}
// Keys that change the model a checkpoint continues (physics and the numerical model: diameter, density,
// springs, time steps, the box, the gas and its grid). Run control (times, output, checkpoints, partition,
// tolerances of the guards, the solver's schedule) may change on a restart, and so may the two switches of the
// staged workflows: gas_enabled (settle, then fluidize: the gas starts from uniform inflow) and dem_frozen (settle,
// then freeze the bed and blow through it).
bool is_model_key(const std::string &k, bool gas_in_both) {
  if (restart_may_change(k)) return false;
  const std::string sec = key_section(k);
  if (sec == "domain" || sec == "dem") return true;
  return gas_in_both && (sec == "gas" || sec == "coupling" || sec == "grid");
}

bool same_value(const std::string &a, const std::string &b) {
  if (a == b) return true;
  char *ea = nullptr, *eb = nullptr;
  const double x = std::strtod(a.c_str(), &ea), y = std::strtod(b.c_str(), &eb);
  return ea && eb && *ea == 0 && *eb == 0 && ea != a.c_str() && x == y;
}
} // namespace

PetscErrorCode RunOutput::setup(MPI_Comm comm, const OutputParams &p, const Params &P, const std::string &case_name,
                                const Grid &grid, dem::DemSystem &dem, gas::GasSolver *gas, double macro_dt, double t_end) {
  PetscFunctionBeginUser;
  comm_ = comm, P_ = &P, grid_ = &grid, dem_ = &dem, gas_ = gas, macro_dt_ = macro_dt;
  out_ = p;
  dir_ = p.dir.empty() ? "out/" + case_name : p.dir;
  restart_ = p.restart;
  keep_ = p.checkpoint_keep;
  gas_fields_ = gas && p.gas_fields;
  final_checkpoint_ = p.checkpoint_at_end;
  auto every = [&](double interval) {
    return interval > 0 ? std::max<long>(1, std::lround(interval / macro_dt)) : 0L;
  };
  snap_every_ = every(p.interval);
  ckpt_every_ = every(p.checkpoint_interval);
  if (gas && ckpt_every_ > 0) {
    // on the gas solver's preconditioner schedule a restart continues bit for bit (gas_solver.hpp, resume())
    const long amg = gas->amg_rebuild_interval();
    ckpt_every_ = (ckpt_every_ + amg - 1) / amg * amg;
  }
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  const std::string mk = rank == 0 ? detail::make_dirs(dir_) : "";
  PetscCall(collective_check(comm, mk.empty(),
                             "cannot use the output directory '" + dir_ + "' (" + mk +
                                 "): choose another with -output_dir (" + P.origin("output_dir") + ")",
                             PETSC_ERR_FILE_OPEN));
  t_end_ = t_end;
  n_macro_ = RunClock().last_macro(t_end, macro_dt); // a new run's; restart() sets it from the checkpoint's clock
  // the series is opened by restart(): continued after a checkpoint, or started anew
  // the snapshots' disk estimate waits for the particles (a restart loads them): print_plan()
  PetscCall(PetscPrintf(comm, "  checkpoints in %s/: %s%s; SIGTERM/SIGUSR1/SIGINT write one and stop cleanly\n",
                        dir_.c_str(),
                        ckpt_every_ ? ("every " + std::to_string(ckpt_every_ * macro_dt) + " s").c_str() : "none periodic",
                        final_checkpoint_ ? ", one at the end" : ""));
  if (gas_fields_) PetscCall(gas->create_cell_velocity(&ucc_));
  catch_stop_signals();
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode RunOutput::commit() {
  PetscFunctionBeginUser;
  PetscCall(series_.remove_planned());
  if (!removal_note_.empty()) PetscCall(PetscPrintf(comm_, "%s", removal_note_.c_str()));
  removal_note_.clear();
  PetscFunctionReturn(PETSC_SUCCESS);
}

void RunOutput::catch_stop_signals() {
  std::signal(SIGTERM, on_stop_signal);
  std::signal(SIGUSR1, on_stop_signal);
  std::signal(SIGINT, on_stop_signal);
}

// The snapshots still to come (after the checkpoint's step on a restart), their size with the particles as loaded,
// and whether they fit on the disk.
PetscErrorCode RunOutput::print_plan(long macro0) {
  PetscFunctionBeginUser;
  if (snap_every_ <= 0) {
    PetscCall(PetscPrintf(comm_, "  output: no snapshots (output_interval 0)\n"));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  // a new run writes one at t = 0 and one every snap_every_ steps; a restart those after its step
  const long n_snap = n_macro_ / snap_every_ - macro0 / snap_every_ + (macro0 == 0 ? 1 : 0);
  const uint64_t bytes = estimate_snapshot_bytes(dem_->n_global(), grid_->n, gas_fields_, gas_fields_, gas_fields_,
                                                 P_->values_as_text().size());
  DiskSpace ds;
  PetscCall(check_disk_space(comm_, dir_, bytes, std::max(0L, n_snap), &ds));
  PetscCall(PetscPrintf(comm_, "  output: a snapshot every %.4g s (%ld macro steps) in %s/; %s\n",
                        snap_every_ * macro_dt_, snap_every_, dir_.c_str(), ds.message.c_str()));
  if (!ds.enough)
    PetscCall(PetscPrintf(comm_, "  WARNING: the planned snapshots do not fit on the disk of %s: raise "
                                 "output_interval or free space\n",
                          dir_.c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode RunOutput::gas_view(GasView *v) {
  PetscFunctionBeginUser;
  v->grid = grid_;
  v->porosity = gas_->porosity();
  v->pressure = gas_->pressure();
  PetscCall(gas_->cell_centred_velocity(ucc_));
  v->velocity_cc = ucc_;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode RunOutput::write_snapshot(const RunClock &clock) {
  PetscFunctionBeginUser;
  PetscCall(check_finite(comm_, *dem_, gas_, clock, "snapshot"));
  const dem::ParticleStore &S = dem_->particles();
  ids_.clear();
  for (int c = 0; c < 3; ++c) xs_[c].clear(), vs_[c].clear(), ws_[c].clear();
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    ids_.push_back(S.id[i]);
    for (int c = 0; c < 3; ++c) xs_[c].push_back(S.x[c][i]), vs_[c].push_back(S.v[c][i]), ws_[c].push_back(S.w[c][i]);
  }
  ParticleView pv;
  pv.n_global = dem_->n_global();
  pv.n_local = (int64_t)ids_.size();
  pv.id = ids_.data();
  for (int c = 0; c < 3; ++c) pv.x[c] = xs_[c].data(), pv.v[c] = vs_[c].data(), pv.w[c] = ws_[c].data();
  pv.box = &dem_->box();
  GasView gv;
  if (gas_fields_) PetscCall(gas_view(&gv));
  const Box box = grid_->box();
  series_.set_error_note(recovery_note());
  PetscCall(series_.write(clock.t, clock.dem_steps, pv, gas_fields_ ? &gv : nullptr, P_->values_as_text(), nullptr,
                          &box));
  last_snapshot_macro_ = clock.macro;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode RunOutput::write_checkpoint(const RunClock &clock, std::string *out_path) {
  PetscFunctionBeginUser;
  PetscCall(check_finite(comm_, *dem_, gas_, clock, "checkpoint"));
  const std::string name = checkpoint_name(clock.macro), path = dir_ + "/" + name, tmp = path + ".part";
  PetscCall(dem_->save_state(ids_, rows_, rec_count_, recs_));
  const int W = dem_->state_width();
  PayloadIn in;
  in.n_local = (int64_t)ids_.size();
  in.id = ids_.data();
  in.width = W;
  in.rows = rows_.data();
  in.record_width = dem::DemSystem::kRecordWidth;
  in.record_count = rec_count_.data();
  in.records = recs_.data();
  PayloadOut out;
  const int64_t N = dem_->n_global();
  PetscCall(redistribute_by_id(comm_, N, in, &out, "checkpoint at step " + std::to_string(clock.dem_steps)));
  PetscMPIInt size, rank;
  PetscCallMPI(MPI_Comm_size(comm_, &size));
  PetscCallMPI(MPI_Comm_rank(comm_, &rank));
  // the space it takes, claimed before anything is written: the particles' datasets (state columns, id, contact
  // count, offset, partner and spring), the gas fields and the GAMG matrix, the partition map and its history;
  // about 45 groups and datasets, 60 attributes and the parameters
  int64_t local_recs = (int64_t)out.records.size() / dem::DemSystem::kRecordWidth, all_recs = 0;
  PetscCallMPI(MPI_Allreduce(&local_recs, &all_recs, 1, MPI_INT64_T, MPI_SUM, comm_));
  uint64_t raw = 8 * ((uint64_t)N * W + 3 * (uint64_t)N + 4 * (uint64_t)all_recs);
  if (gas_) {
    PetscInt nc, nf;
    PetscCall(VecGetSize(gas_->porosity(), &nc));
    PetscCall(VecGetSize(gas_->velocity(), &nf));
    raw += 8 * ((uint64_t)nc * (3 + 7) + (uint64_t)nf);
  }
  if (balancer_ && balancer_->is_set_up())
    raw += 8 * ((uint64_t)dem_->map().n_blocks() + 10 * (uint64_t)(balancer_->history().size()));
  const size_t n_sums = sums_ ? sums_->names.size() : 0;
  PetscErrorCode ierr = write_checkpoint_file(
      clock, tmp, h5::file_bytes_bound(raw, 46, 63 + n_sums + P_->values_as_text().size()), out, size);
  if (ierr) { // leave no partial file behind; the error is already every rank's
    if (rank == 0) std::remove(tmp.c_str());
    PetscCall(ierr);
  }
  // publish: rename the complete file, then point checkpoint.latest at it (also by rename), then prune
  std::string err;
  if (rank == 0) {
    if (std::rename(tmp.c_str(), path.c_str()) != 0)
      err = "cannot rename the checkpoint '" + tmp + "' to '" + path + "': " + std::strerror(errno);
    else err = detail::write_atomically(dir_ + "/checkpoint.latest", name + "\n");
  }
  PetscCall(collective_check(comm_, err.empty(), "checkpoint output: " + err + ". " + recovery_note(),
                             PETSC_ERR_FILE_WRITE));
  last_checkpoint_macro_ = clock.macro;
  last_good_checkpoint_ = path;
  // once in the list, as the newest (a renumbered restart can write a name an earlier file of OUT had)
  std::erase(written_checkpoints_, path);
  written_checkpoints_.push_back(path);
  while ((int)written_checkpoints_.size() > keep_) {
    if (rank == 0) std::remove(written_checkpoints_.front().c_str());
    written_checkpoints_.erase(written_checkpoints_.begin());
  }
  PetscCall(PetscPrintf(comm_, "checkpoint: %s (t = %.6f s, step %ld)\n", path.c_str(), clock.t, clock.dem_steps));
  if (out_path) *out_path = path;
  PetscFunctionReturn(PETSC_SUCCESS);
}

// The checkpoint file itself, under its temporary name: claims `reserve` bytes, then asks each module to write its
// group.
PetscErrorCode RunOutput::write_checkpoint_file(const RunClock &clock, const std::string &tmp, uint64_t reserve,
                                                const PayloadOut &out, int size) {
  PetscFunctionBeginUser;
  const int64_t N = dem_->n_global();
  h5::File f;
  PetscCall(f.create(comm_, tmp, reserve, recovery_note()));
  PetscCall(h5::write_attribute(f, "/", "format", std::string(kCheckpointFormat)));
  PetscCall(h5::write_attribute(f, "/", "fluidbed_version", std::string(FLUIDBED_VERSION)));
  const int64_t ranks = size;
  PetscCall(h5::write_attribute(f, "/", "n_ranks", &ranks, 1));
  PetscCall(h5::create_group(f, "/clock"));
  const int64_t steps[2] = {clock.dem_steps, clock.macro};
  PetscCall(h5::write_attribute(f, "/clock", "time", &clock.t, 1));
  PetscCall(h5::write_attribute(f, "/clock", "dem_steps", &steps[0], 1));
  PetscCall(h5::write_attribute(f, "/clock", "macro_steps", &steps[1], 1));
  const int64_t origin_macro = clock.origin_macro;
  PetscCall(h5::write_attribute(f, "/clock", "origin_time", &clock.origin_t, 1));
  PetscCall(h5::write_attribute(f, "/clock", "origin_macro_steps", &origin_macro, 1));
  PetscCall(h5::create_group(f, "/parameters"));
  for (const auto &kv : P_->values_as_text()) PetscCall(h5::write_attribute(f, "/parameters", kv.first, kv.second));
  PetscCall(dem_->save(f, "/particles", N, out.range.begin, out.range.size(), out.rows.data(),
                       out.record_count.data(), out.records.data()));
  if (gas_) PetscCall(gas_->save(f, "/gas"));
  if (balancer_ && balancer_->is_set_up()) PetscCall(balancer_->save(f, "/partition"));
  if (sums_) { // the loop's sums, one attribute each (the same on every rank)
    PetscCall(h5::create_group(f, "/run_averages"));
    for (size_t k = 0; k < sums_->names.size(); ++k)
      PetscCall(h5::write_attribute(f, "/run_averages", sums_->names[k], &sums_->values[k], 1));
  }
  PetscCall(f.close());
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::string RunOutput::recovery_note() const {
  const std::string where = "free space in '" + dir_ + "' or choose another -output_dir";
  if (last_good_checkpoint_.empty())
    return "No checkpoint of this run is complete yet: " + where + ", and run again";
  return "The last complete checkpoint, '" + last_good_checkpoint_ + "', is kept" +
         (last_good_checkpoint_.rfind(dir_ + "/", 0) == 0 ? " (checkpoint.latest names it)" : "") + ": " + where +
         ", then continue with -restart " + last_good_checkpoint_;
}

PetscErrorCode RunOutput::after_step(const RunClock &clock, bool *stop) {
  PetscFunctionBeginUser;
  *stop = false;
  if (snap_every_ > 0 && clock.macro % snap_every_ == 0) PetscCall(write_snapshot(clock));
  if (ckpt_every_ > 0 && clock.macro % ckpt_every_ == 0) PetscCall(write_checkpoint(clock));
  // signals arrive per rank: agree (cheaply, every 8 macro steps, and at the run's first, for a signal that came
  // during the set-up) so that all ranks stop at the same step
  if (clock.macro % 8 == 0 || !signal_checked_) {
    signal_checked_ = true;
    int mine = (int)signal_received, any = 0;
    PetscCallMPI(MPI_Allreduce(&mine, &any, 1, MPI_INT, MPI_MAX, comm_));
    if (any) {
      PetscCall(PetscPrintf(comm_, "received %s at t = %.6f s: writing a checkpoint and stopping\n", signal_name(any),
                            clock.t));
      if (snap_every_ > 0 && last_snapshot_macro_ != clock.macro) PetscCall(write_snapshot(clock));
      std::string path;
      PetscCall(write_checkpoint(clock, &path));
      PetscCall(PetscPrintf(comm_, "stopped cleanly; continue with: -restart %s\n", dir_.c_str()));
      *stop = true;
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode RunOutput::finish(const RunClock &clock) {
  PetscFunctionBeginUser;
  if (snap_every_ > 0 && last_snapshot_macro_ != clock.macro) PetscCall(write_snapshot(clock));
  if (final_checkpoint_ && last_checkpoint_macro_ != clock.macro) PetscCall(write_checkpoint(clock));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode RunOutput::restart(RunClock *clock, bool *restarted) {
  PetscFunctionBeginUser;
  *restarted = false;
  if (restart_.empty()) {
    if (snap_every_ > 0) { // a new run replaces the series an earlier run left in OUT (never mixed with it)
      std::vector<std::string> removed;
      PetscCall(series_.resume(comm_, dir_, -1.0, &removed)); // snapshot times are >= 0: none is kept
      if (!removed.empty())
        removal_note_ = "  output: removed " + std::to_string(removed.size()) + " snapshot" +
                        (removed.size() > 1 ? "s" : "") + " of an earlier run from " + dir_ +
                        "/ (a new run starts its own series there; to continue that run instead, give -restart " +
                        dir_ + ")\n";
    }
    PetscCall(print_plan(0));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  std::string path = restart_;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm_, &rank));
  PetscCallMPI(MPI_Comm_size(comm_, &size));
  if (is_directory(path)) {
    char name[4096] = {0}, why[4096] = {0};
    int found = 0;
    if (rank == 0) {
      std::ifstream in(path + "/checkpoint.latest");
      std::string s, problem;
      const bool named = static_cast<bool>(in >> s);
      const bool sane = named && s.rfind("checkpoint_", 0) == 0 && s.size() > 14 && s.substr(s.size() - 3) == ".h5" &&
                        s.find('/') == std::string::npos &&
                        std::all_of(s.begin(), s.end(), [](char c) { return std::isprint((unsigned char)c); });
      if (!named && !std::filesystem::exists(path + "/checkpoint.latest"))
        problem = path + " is a directory without checkpoint.latest (the file a run writes beside its checkpoints)";
      else if (!sane)
        problem = path + "/checkpoint.latest does not name a checkpoint_NNNNNNNNN.h5 file (it is empty or damaged)";
      else if (!std::filesystem::exists(path + "/" + s))
        problem = path + "/checkpoint.latest names '" + s + "', which is not in the directory";
      else found = 1, std::snprintf(name, sizeof name, "%s", s.c_str());
      if (!found) { // what the directory does hold, the newest last (the names carry the zero-padded step)
        std::vector<std::string> held;
        std::error_code ec;
        for (const auto &e : std::filesystem::directory_iterator(path, ec)) {
          const std::string n = e.path().filename().string();
          if (n.rfind("checkpoint_", 0) == 0 && n.size() > 14 && n.substr(n.size() - 3) == ".h5") held.push_back(n);
        }
        std::sort(held.begin(), held.end());
        if (held.empty()) problem += ", and it holds no checkpoint_*.h5 either: the run there wrote no checkpoint";
        else {
          const size_t first = held.size() > 4 ? held.size() - 4 : 0; // the newest four
          problem += "; it holds " + std::string(first ? "..., " : "");
          for (size_t k = first; k < held.size(); ++k) problem += (k > first ? ", " : "") + held[k];
          problem += ": give one with -restart " + path + "/" + held.back() + " (the newest)";
        }
      }
      std::snprintf(why, sizeof why, "%s", problem.c_str());
    }
    PetscCallMPI(MPI_Bcast(&found, 1, MPI_INT, 0, comm_));
    PetscCallMPI(MPI_Bcast(name, sizeof name, MPI_CHAR, 0, comm_));
    PetscCallMPI(MPI_Bcast(why, sizeof why, MPI_CHAR, 0, comm_));
    PetscCheck(found, comm_, PETSC_ERR_FILE_OPEN, "restart: %s", why);
    path += std::string("/") + name;
  } else {
    int exists = rank == 0 ? (int)std::filesystem::exists(path) : 0;
    PetscCallMPI(MPI_Bcast(&exists, 1, MPI_INT, 0, comm_));
    PetscCheck(exists, comm_, PETSC_ERR_FILE_OPEN,
               "restart: '%s' (-restart, %s) does not exist: give a checkpoint_*.h5 file, or the output directory "
               "that holds checkpoint.latest",
               path.c_str(), P_->origin("restart").c_str());
  }
  h5::File f;
  PetscCall(f.open_read(comm_, path));
  std::string format;
  if (h5::has_attribute(f, "/", "format")) PetscCall(h5::read_attribute(f, "/", "format", &format));
  const bool v1 = format == kCheckpointFormatV1;
  if (format != kCheckpointFormat && !v1) {
    PetscCheck(format.rfind("fluidbed-checkpoint-", 0) != 0, comm_, PETSC_ERR_FILE_UNEXPECTED,
               "restart: %s is a checkpoint of format '%s', which fluidbed %s cannot read (it reads '%s' and converts "
               "'%s'): a newer fluidbed wrote it; continue the run with that version",
               path.c_str(), format.c_str(), FLUIDBED_VERSION, kCheckpointFormat, kCheckpointFormatV1);
    SETERRQ(comm_, PETSC_ERR_FILE_UNEXPECTED,
            "restart: %s is not a fluidbed checkpoint (format '%s'; fluidbed %s reads '%s' and converts '%s'): give a "
            "checkpoint_*.h5 file, or the output directory that holds checkpoint.latest",
            path.c_str(), format.empty() ? "none" : format.c_str(), FLUIDBED_VERSION, kCheckpointFormat,
            kCheckpointFormatV1);
  }
  if (v1) PetscCall(PetscPrintf(comm_, "restart: %s is a %s checkpoint (rows by position): converted as it is read\n",
                                path.c_str(), kCheckpointFormatV1));
  int64_t steps, macro, N, ranks;
  const char *clock_group = v1 ? "/" : "/clock";
  PetscCall(h5::read_attribute(f, clock_group, "time", &clock->t, 1));
  PetscCall(h5::read_attribute(f, clock_group, "dem_steps", &steps, 1));
  PetscCall(h5::read_attribute(f, clock_group, "macro_steps", &macro, 1));
  PetscCall(h5::read_attribute(f, v1 ? "/" : "/particles", v1 ? "n_particles" : "count", &N, 1));
  PetscCall(h5::read_attribute(f, "/", "n_ranks", &ranks, 1));
  double origin_t = 0; // the clock's origin (RunClock): (0, 0) in checkpoints from before it was kept
  int64_t origin_macro = 0;
  if (!v1 && h5::has_attribute(f, "/clock", "origin_time")) {
    PetscCall(h5::read_attribute(f, "/clock", "origin_time", &origin_t, 1));
    PetscCall(h5::read_attribute(f, "/clock", "origin_macro_steps", &origin_macro, 1));
  }
  // A granular checkpoint may start a coupled run (settle, then fluidize): its particles have no held gas data
  // (zeros; the first flow step fills it) and the gas starts from uniform flow. The other way round the gas data
  // is dropped.
  const int Wrun = dem_->state_width();
  const bool file_gas = h5::link_exists(f, "/gas");
  if (file_gas != (gas_ != nullptr))
    PetscCall(PetscPrintf(comm_, "restart: %s was written %s the gas phase, this run has gas_enabled %s: %s\n",
                          path.c_str(), file_gas ? "with" : "without", gas_ ? "true" : "false",
                          gas_ ? "the gas starts from uniform inflow" : "the gas state is not used"));
  // The model must be the checkpoint's: every changed key is named, and refused unless -restart_accept lists it.
  // (Keys a checkpoint does not hold, from an older fluidbed, are not compared.)
  // numerical keys a restart may change, at the price of round-off: the lists' skin and order, the pressure
  // preconditioner's schedule
  std::string roundoff_changed, accepted_changed;
  double resolved_floor_file = 0; // the checkpoint's particles' floor above the box's bottom [m]
  {
    std::vector<std::pair<std::string, std::string>> saved;
    if (h5::link_exists(f, "/parameters")) PetscCall(h5::read_string_attributes(f, "/parameters", &saved));
    std::map<std::string, std::string> was(saved.begin(), saved.end());
    std::set<std::string> accept;
    {
      std::stringstream ss(out_.restart_accept);
      for (std::string k; std::getline(ss, k, ',');)
        if (!k.empty()) accept.insert(k);
    }
    std::string changed, keys, unknown;
    for (const auto &k : accept)
      if (k != "all" && !P_->is_declared(k)) unknown += (unknown.empty() ? "" : ", ") + k;
    PetscCheck(unknown.empty(), comm_, PETSC_ERR_USER_INPUT,
               "restart_accept names %s, which %s no key (%s): give model keys such as dem_diameter, or 'all'",
               unknown.c_str(), unknown.find(',') == std::string::npos ? "is" : "are",
               P_->origin("restart_accept").c_str());
    const bool gas_in_both = file_gas && gas_;
    for (const auto &[k, now] : P_->values_as_text()) {
      auto it = was.find(k);
      const bool dem_key = k == "dem_skin" || k == "dem_sort_plane_bins";
      const bool gas_key = k == "gas_amg_reuse" || k == "gas_amg_rebuild_interval";
      if ((dem_key || (gas_in_both && gas_key)) && it != was.end() && !same_value(it->second, now))
        roundoff_changed += (roundoff_changed.empty() ? "" : ", ") + k + " " + it->second + " -> " + now;
    }
    // the particles' floor as it was resolved (dem_floor_height -1: one gas cell with the gas, 0 without), so
    // that a settled granular bed fluidized with -dem_floor_height 0 keeps its floor without restart_accept
    auto resolved_floor = [&](const std::string &text, bool gas) {
      const double v = std::strtod(text.c_str(), nullptr);
      return v >= 0 ? v : (gas ? grid_->h[2] : 0.0);
    };
    {
      auto it = was.find("dem_floor_height");
      resolved_floor_file = resolved_floor(it != was.end() ? it->second : "-1", file_gas);
    }
    for (const auto &[k, now] : P_->values_as_text()) {
      auto it = was.find(k);
      if (it == was.end() || !is_model_key(k, gas_in_both) || same_value(it->second, now)) continue;
      if (k == "dem_floor_height" && resolved_floor(it->second, file_gas) == resolved_floor(now, gas_ != nullptr))
        continue;
      if (accept.count(k) || accept.count("all")) {
        PetscCall(PetscPrintf(comm_, "restart: %s changes from %s to %s (accepted by restart_accept)\n", k.c_str(),
                              it->second.c_str(), now.c_str()));
        accepted_changed += (accepted_changed.empty() ? "" : ", ") + k + " " + it->second + " -> " + now;
        continue;
      }
      changed += "\n  " + k + ": " + it->second + " in the checkpoint, " + now + " " + P_->origin(k);
      keys += (keys.empty() ? "" : ",") + k;
    }
    PetscCheck(changed.empty(), comm_, PETSC_ERR_USER_INPUT,
               "restart: this run's model differs from the one %s was written with:%s\n"
               "A restart continues the checkpoint's physics: remove these keys (or give the checkpoint's values), or "
               "accept the change with -restart_accept %s",
               path.c_str(), changed.c_str(), keys.c_str());
  }
  // The clock goes on from the checkpoint's time. With the checkpoint's macro step (its time is the clock's
  // formula at its count, bit for bit) the count and the origin go on as they were; with another one (a time step
  // changed by restart_accept; a granular checkpoint counts DEM steps, a coupled run flow steps) the count is
  // renumbered to this run's step and the origin put at the checkpoint (RunClock).
  clock->dem_steps = steps;
  clock->macro = macro, clock->origin_t = origin_t, clock->origin_macro = origin_macro;
  const bool same_step = file_gas == (gas_ != nullptr) && clock->time_at(macro, macro_dt_) == clock->t;
  if (!same_step) {
    clock->macro = std::lround(clock->t / macro_dt_);
    clock->origin_t = clock->t, clock->origin_macro = clock->macro;
    if (file_gas == (gas_ != nullptr))
      PetscCall(PetscPrintf(comm_,
                            "restart: the %s changed (%.6g s in this run), so the steps are counted anew from the "
                            "checkpoint's t = %.9g s (as step %ld)\n",
                            gas_ ? "flow step" : "DEM step", macro_dt_, clock->t, clock->macro));
  }
  n_macro_ = clock->last_macro(t_end_, macro_dt_);
  const IdRange range = id_range(N, rank, size);
  std::vector<int64_t> counts;
  if (v1) PetscCall(detail::read_v1_particles(f, range.begin, range.size(), Wrun, &rows_, &counts, &recs_));
  else {
    bool held_gas; // absent in a granular run's checkpoint: zeros, which the first flow step replaces
    PetscCall(dem_->load(f, "/particles", range.begin, range.size(), &rows_, &counts, &recs_, &held_gas));
  }
  // every particle inside this run's box (a box changed with restart_accept may not hold the bed)
  {
    const Box &b = dem_->box();
    int64_t out_id = -1;
    double out_x[3] = {0, 0, 0};
    for (int64_t k = 0; k < range.size() && out_id < 0; ++k)
      for (int c = 0; c < 3; ++c) {
        const double x = rows_[(size_t)k * Wrun + c];
        if (!(x >= b.lo[c] && x <= b.hi[c])) out_id = range.begin + k, std::copy(&rows_[(size_t)k * Wrun], &rows_[(size_t)k * Wrun] + 3, out_x);
      }
    int64_t first = out_id < 0 ? INT64_MAX : out_id, gfirst;
    PetscCallMPI(MPI_Allreduce(&first, &gfirst, 1, MPI_INT64_T, MPI_MIN, comm_));
    if (gfirst != INT64_MAX) { // the owner of that particle tells the others where it is
      double where[3] = {0, 0, 0}, gwhere[3];
      if (gfirst == out_id) std::copy(out_x, out_x + 3, where);
      PetscCallMPI(MPI_Allreduce(where, gwhere, 3, MPI_DOUBLE, MPI_SUM, comm_));
      PetscCheck(!(gwhere[2] < b.lo[2] && !file_gas && gas_), comm_, PETSC_ERR_USER_INPUT,
                 "restart: particle %lld of %s lies at z = %g m, below this run's particles' floor at z = %g m. The "
                 "checkpoint was written without the gas, on a floor at z = %g m; with the gas on, the floor "
                 "(dem_floor_height -1) is one gas cell up, above the plenum. Fluidize on the settled bed's floor "
                 "with -dem_floor_height %g, or settle the bed on the coupled run's floor (give the granular run "
                 "-dem_floor_height %g)",
                 (long long)gfirst, path.c_str(), gwhere[2], b.lo[2], grid_->box().lo[2] + resolved_floor_file,
                 resolved_floor_file, b.lo[2] - grid_->box().lo[2]);
      SETERRQ(comm_, PETSC_ERR_USER_INPUT,
              "restart: particle %lld of %s lies at (%g, %g, %g) m, outside this run's box [%g, %g] x [%g, %g] x "
              "[%g, %g] m (domain_lx/ly/lz, dem_floor_height): restart into the checkpoint's box",
              (long long)gfirst, path.c_str(), gwhere[0], gwhere[1], gwhere[2], b.lo[0], b.hi[0], b.lo[1], b.hi[1],
              b.lo[2], b.hi[2]);
    }
  }
  // a damaged file can hold NaN or inf where a state was: refused here, not found as an instability later
  {
    int64_t bad = INT64_MAX;
    for (size_t k = 0; k < rows_.size() && bad == INT64_MAX; ++k)
      if (!std::isfinite(rows_[k])) bad = range.begin + (int64_t)(k / (size_t)Wrun);
    int64_t gbad;
    PetscCallMPI(MPI_Allreduce(&bad, &gbad, 1, MPI_INT64_T, MPI_MIN, comm_));
    PetscCheck(gbad == INT64_MAX, comm_, PETSC_ERR_FILE_UNEXPECTED,
               "restart: %s holds a non-finite state for particle %lld (the file is damaged, or was written by an "
               "unstable run): restart from another checkpoint",
               path.c_str(), (long long)gbad);
  }
  ids_.resize(range.size());
  for (int64_t k = 0; k < range.size(); ++k) ids_[k] = range.begin + k;
  PetscCall(dem_->load_state(N, range.size(), ids_.data(), rows_.data(), counts.data(), recs_.data()));
  bool amg_restored = false, on_schedule = true;
  if (gas_ && file_gas) { // the gas group of both formats
    gas::GasSolver::Resumed r;
    PetscCall(gas_->load(f, "/gas", &r));
    amg_restored = r.amg_restored, on_schedule = r.on_schedule;
  }
  // the map in force at the checkpoint, for the balancer's set-up (a v1 run kept it in partition_history.bin)
  if (balancer_) {
    if (!v1 && h5::link_exists(f, "/partition")) PetscCall(balancer_->load(f, "/partition"));
    else if (v1) {
      const size_t slash = path.find_last_of('/');
      const std::string dir = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
      parallel::PartitionBalancer::Saved saved;
      PetscCall(detail::read_v1_partition(comm_, dir, clock->macro, (int)ranks,
                                          dem_->map().n_blocks(), &saved));
      balancer_->resume_from(std::move(saved));
    }
  }
  if (sums_) { // the loop's sums, when the checkpoint has all of them (older checkpoints and v1 files have none)
    sums_->restored = false;
    sums_->missing = "";
    if (v1 || !h5::link_exists(f, "/run_averages"))
      sums_->missing = "the checkpoint holds no run averages (a granular run or an older fluidbed wrote it)";
    for (size_t k = 0; k < sums_->names.size() && sums_->missing.empty(); ++k)
      if (!h5::has_attribute(f, "/run_averages", sums_->names[k]))
        sums_->missing = "the checkpoint's run averages have no '" + sums_->names[k] + "'";
    std::vector<double> v(sums_->names.size());
    for (size_t k = 0; k < v.size() && sums_->missing.empty(); ++k)
      PetscCall(h5::read_attribute(f, "/run_averages", sums_->names[k], &v[k], 1));
    if (sums_->missing.empty()) sums_->values = v, sums_->restored = true;
  }
  PetscCall(f.close());
  if (snap_every_ > 0) { // the series goes on after its last snapshot at or before the checkpoint
    std::vector<std::string> removed;
    PetscCall(series_.resume(comm_, dir_, clock->t, &removed));
    if (!removed.empty()) {
      char b[256];
      std::snprintf(b, sizeof b, "%.9g", clock->t);
      removal_note_ = "restart: removed " + std::to_string(removed.size()) + " snapshot" +
                      (removed.size() > 1 ? "s" : "") + " after t = " + b + " s from " + dir_ + "/ (" +
                      removed.front() + (removed.size() > 1 ? " ... " + removed.back() : "") +
                      ": the trajectory this restart replaces); the series goes on from " +
                      SnapshotSeries::file_name(series_.next_index()) + "\n";
    }
  }
  // checkpoint_keep counts OUT's checkpoints up to this one (a chain of restarts keeps no more than one run)
  {
    std::string listed, later;
    // by each file's time, not the count in its name (a renumbered run's counts are not the earlier run's), and
    // only this run's phase: a granular bed's checkpoint that coupled runs start from is never pruned by them
    if (rank == 0) {
      std::vector<std::pair<double, std::string>> mine;
      std::error_code ec;
      const double tol = 1e-12 * std::max(1.0, std::fabs(clock->t));
      for (const auto &e : std::filesystem::directory_iterator(dir_, ec)) {
        const std::string n = e.path().filename().string();
        if (n.size() < checkpoint_name(0).size() || n.rfind("checkpoint_", 0) != 0 || n.substr(n.size() - 3) != ".h5")
          continue;
        bool with_gas = false;
        // /clock, or the root of a format-1 file; NaN: not readable as a checkpoint
        const double t = h5::peek_double(dir_ + "/" + n, {"/clock", "/"}, "time", "/gas", &with_gas);
        if (std::isnan(t) || with_gas != (gas_ != nullptr)) continue;
        if (t > clock->t + tol) later += (later.empty() ? "" : ", ") + n;
        else mine.emplace_back(t, n);
      }
      std::sort(mine.begin(), mine.end());
      for (const auto &tn : mine) listed += dir_ + "/" + tn.second + "\n";
    }
    for (std::string *t : {&listed, &later}) {
      int len = (int)t->size();
      PetscCallMPI(MPI_Bcast(&len, 1, MPI_INT, 0, comm_));
      t->resize((size_t)len);
      PetscCallMPI(MPI_Bcast(t->data(), len, MPI_CHAR, 0, comm_));
    }
    written_checkpoints_.clear();
    std::stringstream ss(listed);
    for (std::string l; std::getline(ss, l);) written_checkpoints_.push_back(l);
    if (!later.empty())
      PetscCall(PetscPrintf(comm_,
                            "restart: %s/ also holds %s, later than this checkpoint: of the trajectory this restart "
                            "replaces (kept, not counted in checkpoint_keep; checkpoint.latest names this run's)\n",
                            dir_.c_str(), later.c_str()));
  }
  // "bit for bit" only where it holds: the same rank count and phases, and with the default GAMG pressure
  // preconditioner its aggregates restored (or the checkpoint on their rebuild schedule) on at most 2 ranks
  // (docs/gas.md: on 3 or more a GAMG restart agrees to solver tolerance)
  const bool gamg = gas_ && gas_->uses_gamg();
  const bool exact = ranks == size && file_gas == (gas_ != nullptr) && same_step && accepted_changed.empty() &&
                     roundoff_changed.empty() &&
                     (!gas_ || !gamg || ((amg_restored || on_schedule) && size <= 2));
  std::string why;
  if (!exact)
    why = ranks != size ? " (another rank count)"
          : file_gas != (gas_ != nullptr) ? " (the gas phase switched)"
          : !accepted_changed.empty() ? " (the model changed: " + accepted_changed + ")"
          : !same_step ? " (another time step)"
          : !roundoff_changed.empty() ? " (" + roundoff_changed + ")"
          : size > 2 ? " (GAMG on 3 or more ranks, docs/gas.md)"
                     : " (a checkpoint from before amg_matrix, off the gas_amg_rebuild_interval schedule)";
  PetscCall(PetscPrintf(comm_, "restart: %s at t = %.6f s, step %lld, %lld particles (written on %lld rank%s, read on %d): %s%s\n",
                        path.c_str(), clock->t, (long long)steps, (long long)N, (long long)ranks, ranks > 1 ? "s" : "", (int)size,
                        exact                        ? "continues bit for bit"
                        : accepted_changed.empty() && same_step ? "continues to round-off"
                                                                : "continues, not as the checkpoint's run would",
                        why.c_str()));
  bit_for_bit_ = exact;
  last_good_checkpoint_ = path;
  *restarted = true;
  PetscCall(print_plan(clock->macro));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::io
