// fluidbed-bench-dem: the DEM benchmark protocol shared with the LIGGGHTS/LAMMPS peers (docs/benchmark.md).
//
//   mpiexec -n 2 fluidbed-bench-dem -bench_data settled_28600.data [-bench_steps 2000 ...] [-key value ...]
//   mpiexec -n 2 fluidbed-bench-dem -bench_write_settled settled.data [-bed_count 28600 -bed_zmax 0.010]
//
// Timing mode: read a LAMMPS 'sphere' data file, run bench_warmup untimed steps, then two timed phases of
// bench_steps each: 'static' (the settled bed as it is) and 'agitated' (every bench_kick_interval steps all
// velocities are redrawn from a Gaussian with rms speed bench_kick_rms). Each phase is timed in blocks of
// bench_kick_interval steps with MPI_Wtime between barriers; the redraw and all bookkeeping are outside the
// timed loops (as LIGGGHTS' 'run N every M' command is outside its "Loop time").
// Settle mode: random insertion (bed_* keys), bench_settle_steps1 steps at bench_settle_gmul g, then
// bench_settle_steps2 at 1 g, written as a LAMMPS data file with velocities (both codes read it).
#include <petscsys.h>
#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/core/json.hpp"
#include "fluidbed/core/params.hpp"
#include "fluidbed/core/rng.hpp"
#include "fluidbed/dem/dem_system.hpp"

// Under valgrind --tool=callgrind --instr-atstart=no only the timed loops are instrumented (no-ops otherwise).
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#else
#define CALLGRIND_START_INSTRUMENTATION
#define CALLGRIND_STOP_INSTRUMENTATION
#endif

static const char kHelp[] =
    "fluidbed-bench-dem: the DEM benchmark shared with the LIGGGHTS/LAMMPS peers (docs/benchmark.md).\n"
    "usage: mpiexec -n N fluidbed-bench-dem -bench_data BED.data [-bench_* ...] [-case CASE.yaml] [-key value ...]\n"
    "       mpiexec -n N fluidbed-bench-dem -bench_write_settled OUT.data [-bed_count 28600 -bed_zmax 0.010]\n"
    "Protocol defaults (unless given): dem_tangential_model ratio, dem_dt 1.93248e-6 s. -help lists every key.\n";

namespace {

// The peers' time step: t_c/20 with their undamped t_c = pi sqrt(m_eff/k_n) (fluidbed's t_c is the damped one).
constexpr const char *kProtocolDefaults[][2] = {{"-dem_tangential_model", "ratio"}, {"-dem_dt", "1.93248e-6"}};
constexpr const char *kSettleDefaults[][2] = {{"-bed_count", "28600"}, {"-bed_zmax", "0.010"}};

void declare_bench(fb::Params &P) {
  P.text("bench_data", "path", "LAMMPS data file (atom_style sphere) of the settled bed to time", std::string(""));
  P.integer("bench_warmup", "steps", "Untimed steps before the timed phases (the contact history builds up)", 200,
            fb::Range::at_least(0));
  P.integer("bench_steps", "steps", "Steps of each timed phase (static, then agitated)", 2000, fb::Range::at_least(1));
  P.integer("bench_kick_interval", "steps",
            "Steps between velocity redraws in the agitated phase; also the timing block of both phases", 200,
            fb::Range::at_least(1));
  P.real("bench_kick_rms", "m/s", "RMS speed of the redrawn velocities (sigma = rms/sqrt(3) per component)", 0.1,
         fb::Range::nonnegative());
  P.integer("bench_seed", "-", "Seed of the velocity redraws (hashed with the particle id: rank-count independent)", 1,
            fb::Range::at_least(0), fb::Params::IntType::Int64); // a uint64_t, like bed_seed
  P.choice("bench_phases", "Timed phases: 'both' (static then agitated), or one of them (profiling)",
           {"both", "static", "agitated"}, std::string("both"));
  P.flag("bench_peer_walls",
         "Walls with the pair coefficients (absolute eta_n, as in the peers' LIGGGHTS/LAMMPS inputs) instead of "
         "fluidbed's wall law with m_eff = m (sqrt(2) larger dashpots)",
         true);
  P.text("bench_json", "path",
         "Timing mode: also write the results (the RESULT lines' numbers and more) as JSON to this file "
         "(format fluidbed-bench-dem-1; tools/bench-dem reads it); empty: none",
         std::string(""));
  P.choice("bench_pair_kernel", "Pair kernel: 'batched' (vectorised contact evaluation, the default) or 'scalar'",
           {"batched", "scalar"}, std::string("batched"));
  P.text("bench_write_settled", "path",
         "Settle mode: insert bed_count particles at random below bed_zmax, settle, write this LAMMPS data file",
         std::string(""));
  P.real("bench_settle_gmul", "-", "Settle mode: gravity of the first stage in units of domain_gravity", 3.0,
         fb::Range::positive());
  P.integer("bench_settle_steps1", "steps", "Settle mode: steps of the first stage (bench_settle_gmul g)", 12000,
            fb::Range::at_least(0));
  P.integer("bench_settle_steps2", "steps", "Settle mode: steps of the second stage (1 g)", 8000,
            fb::Range::at_least(0));
}

void declare_all(fb::Params &P) {
  declare_bench(P);
  fb::DomainParams::declare(P);
  fb::dem::DemParams::declare(P);
  P.passthrough("case", "the case file itself (-case PATH)");
}

PetscErrorCode set_default_option(const char *name, const char *value) {
  PetscFunctionBeginUser;
  PetscBool has;
  PetscCall(PetscOptionsHasName(nullptr, nullptr, name, &has));
  if (!has) PetscCall(PetscOptionsSetValue(nullptr, name, value));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode input_error_handler(MPI_Comm comm, int line, const char *fun, const char *file, PetscErrorCode n,
                                   PetscErrorType p, const char *mess, void *ctx) {
  if (n == PETSC_ERR_USER_INPUT || n == PETSC_ERR_FILE_OPEN || n == PETSC_ERR_FILE_UNEXPECTED) {
    if (p == PETSC_ERROR_INITIAL) {
      int rank = 0;
      MPI_Comm_rank(comm, &rank);
      if (rank == 0) std::fprintf(stderr, "fluidbed-bench-dem: error: %s\n", mess ? mess : "(no message)");
    }
    return n;
  }
  return PetscTraceBackErrorHandler(comm, line, fun, file, n, p, mess, ctx);
}

double cpu_seconds() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + 1e-6 * u.ru_utime.tv_usec + u.ru_stime.tv_sec + 1e-6 * u.ru_stime.tv_usec;
}

// Touching pairs (overlap d - r > 0, as the pair kernel counts them) among the local particles, each counted
// once over all ranks: weight 1 for two owned particles, 1/2 for an owned-ghost pair (its other half is on the
// ghost's owner), 0 for two ghosts. Collective; O(N) with a cell list; used outside the timed loops only.
PetscErrorCode exact_pair_contacts(const fb::dem::DemSystem &dem, double *global) {
  PetscFunctionBeginUser;
  const fb::dem::ParticleStore &S = dem.particles();
  const size_t n = S.n_local;
  const double d = dem.model().d;
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], S.x[c][i]), hi[c] = std::max(hi[c], S.x[c][i]);
  int nb[3] = {1, 1, 1};
  double inv[3] = {0, 0, 0};
  for (int c = 0; c < 3 && n > 0; ++c) {
    nb[c] = std::max(1, (int)std::floor((hi[c] - lo[c]) / d));
    inv[c] = nb[c] / std::max(hi[c] - lo[c], 1e-300);
  }
  auto coord = [&](int c, double x) { return std::clamp((int)((x - lo[c]) * inv[c]), 0, nb[c] - 1); };
  const size_t ncell = (size_t)nb[0] * nb[1] * nb[2];
  std::vector<int32_t> start(ncell + 1, 0), order(n), cell(n);
  for (size_t i = 0; i < n; ++i) {
    cell[i] = coord(0, S.x[0][i]) + nb[0] * (coord(1, S.x[1][i]) + nb[1] * coord(2, S.x[2][i]));
    ++start[cell[i] + 1];
  }
  for (size_t k = 0; k < ncell; ++k) start[k + 1] += start[k];
  {
    std::vector<int32_t> fill(start.begin(), start.end() - 1);
    for (size_t i = 0; i < n; ++i) order[fill[cell[i]]++] = (int32_t)i;
  }
  double local = 0;
  for (size_t i = 0; i < n; ++i) {
    const int ci = coord(0, S.x[0][i]), cj = coord(1, S.x[1][i]), ck = coord(2, S.x[2][i]);
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int a = ci + di, b = cj + dj, e = ck + dk;
          if (a < 0 || b < 0 || e < 0 || a >= nb[0] || b >= nb[1] || e >= nb[2]) continue;
          const int32_t cc = a + nb[0] * (b + nb[1] * e);
          for (int32_t q = start[cc]; q < start[cc + 1]; ++q) {
            const size_t j = (size_t)order[q];
            if (j <= i) continue;
            const double dx = S.x[0][j] - S.x[0][i], dy = S.x[1][j] - S.x[1][i], dz = S.x[2][j] - S.x[2][i];
            if (d - std::sqrt(dx * dx + dy * dy + dz * dz) > 0.0) local += 0.5 * (S.owned[i] + S.owned[j]);
          }
        }
  }
  PetscCallMPI(MPI_Allreduce(&local, global, 1, MPI_DOUBLE, MPI_SUM, dem.comm()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Every velocity redrawn: v_c = sigma * hashed_normal(seed, id, 3 kick + c), sigma = rms / sqrt(3). Ghosts get
// the same values as their owners (the draw depends on the id only); w is kept, as LIGGGHTS' 'velocity set'.
void redraw_velocities(fb::dem::DemSystem &dem, uint64_t seed, long kick, double rms) {
  fb::dem::ParticleStore &S = dem.particles();
  const double sigma = rms / std::sqrt(3.0);
  for (size_t i = 0; i < S.n_local; ++i)
    for (int c = 0; c < 3; ++c) S.v[c][i] = sigma * fb::hashed_normal(seed, (uint64_t)S.id[i], 3 * (uint64_t)kick + c);
}

// An order-independent hash of every owned particle's (id, x, v, w) bit patterns, combined over ranks: equal
// hashes mean bitwise equal states, on any rank count (the DEM is bitwise rank-invariant). For checking that an
// optimisation leaves the trajectory unchanged. Collective.
PetscErrorCode state_hash(const fb::dem::DemSystem &dem, uint64_t *out) {
  PetscFunctionBeginUser;
  const fb::dem::ParticleStore &S = dem.particles();
  uint64_t h = 0;
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    uint64_t s = (uint64_t)S.id[i] * 0x9e3779b97f4a7c15ULL;
    for (const auto *a : {&S.x, &S.v, &S.w})
      for (int c = 0; c < 3; ++c) {
        uint64_t bits;
        std::memcpy(&bits, &(*a)[c][i], sizeof bits);
        s ^= bits + 0x632be59bd9b4e019ULL + (s << 6) + (s >> 2);
        s = fb::splitmix64(s);
      }
    h += s; // a sum: independent of the order and of the split over ranks
  }
  PetscCallMPI(MPI_Allreduce(&h, out, 1, MPI_UINT64_T, MPI_SUM, dem.comm()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

struct Phase {
  std::string name;
  std::vector<double> block_ms; // ms per step of each block
  long steps = 0;
  double seconds = 0;           // sum of the blocks' timed loops
  double cpu_share = 1;         // min over ranks of process CPU time / timed wall time
  double tally_contacts = 0;    // sum over the phase's steps of the kernel's pair-contact count (all ranks)
  double exact_at_ends = 0, tally_at_ends = 0; // at the block ends: the exact count and the kernel's
  long rebuilds = 0;
  fb::dem::DemStats end;
  uint64_t hash = 0;            // state_hash() at the end of the phase
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// One timed phase. Not inlined, so that a profiler can select it (perf report --parent, callgrind toggles).
__attribute__((noinline)) PetscErrorCode run_phase(fb::dem::DemSystem &dem, Phase &ph, long steps, long block,
                                                   bool agitated, uint64_t seed, double rms, long *kick) {
  PetscFunctionBeginUser;
  MPI_Comm comm = dem.comm();
  const long r0 = dem.rebuilds();
  double cpu = 0, local_tally = 0;
  for (long done = 0; done < steps;) {
    const long nb = std::min(block, steps - done);
    if (agitated) redraw_velocities(dem, seed, (*kick)++, rms);
    long tally = 0;
    PetscCallMPI(MPI_Barrier(comm));
    const double c0 = cpu_seconds(), t0 = MPI_Wtime();
    CALLGRIND_START_INSTRUMENTATION;
    PetscCall(dem.steps(nb, &tally)); // as the coupled sub-steps run: kick and next kick_drift in one pass
    CALLGRIND_STOP_INSTRUMENTATION;
    PetscCallMPI(MPI_Barrier(comm));
    const double t1 = MPI_Wtime(), c1 = cpu_seconds();
    double el = t1 - t0, gel;
    PetscCallMPI(MPI_Allreduce(&el, &gel, 1, MPI_DOUBLE, MPI_MAX, comm));
    ph.block_ms.push_back(1e3 * gel / nb);
    ph.seconds += gel;
    cpu += c1 - c0;
    local_tally += (double)tally;
    double exact, end_tally, lt = (double)dem.tally().pair_contacts;
    PetscCall(exact_pair_contacts(dem, &exact));
    PetscCallMPI(MPI_Allreduce(&lt, &end_tally, 1, MPI_DOUBLE, MPI_SUM, comm));
    ph.exact_at_ends += exact;
    ph.tally_at_ends += end_tally;
    done += nb;
  }
  ph.steps = steps;
  double share = ph.seconds > 0 ? cpu / ph.seconds : 1.0;
  PetscCallMPI(MPI_Allreduce(&share, &ph.cpu_share, 1, MPI_DOUBLE, MPI_MIN, comm));
  PetscCallMPI(MPI_Allreduce(&local_tally, &ph.tally_contacts, 1, MPI_DOUBLE, MPI_SUM, comm));
  ph.rebuilds = dem.rebuilds() - r0;
  PetscCall(dem.stats(&ph.end));
  PetscCall(state_hash(dem, &ph.hash));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Prints the phase's lines and adds its numbers to *phases (the JSON object of -bench_json, the same values as the
// RESULT line at full precision).
PetscErrorCode report(MPI_Comm comm, const Phase &ph, int64_t n, int size, fb::json::Value *phases) {
  PetscFunctionBeginUser;
  const double ms_min = *std::min_element(ph.block_ms.begin(), ph.block_ms.end()), ms_med = median(ph.block_ms);
  const double psps = (double)n * ph.steps / ph.seconds, per_core = psps / size;
  // The kernel counts a pair on every rank that holds it (owned-ghost pairs twice over all ranks): scale its
  // every-step count by exact/kernel at the block ends (exactly 1 on one rank).
  const double corr = ph.tally_at_ends > 0 ? ph.exact_at_ends / ph.tally_at_ends : 1.0;
  const double contacts = 2.0 * ph.tally_contacts * corr / ph.steps / (double)n;
  PetscCall(PetscPrintf(comm,
                        "phase %-8s: %ld steps in %zu blocks, ms/step min %.3f median %.3f | %.4g particle-steps/s, "
                        "%.4g per core | contacts/particle %.3f | rebuilds %ld | cpu share %.0f %%\n"
                        "                  end state: KE %.4e J, rotational %.4e J, max speed %.3g m/s, highest "
                        "centre %.4g m, largest overlap %.2e d, wall contacts %ld, ghosts %ld, owned per rank "
                        "%ld..%ld\n",
                        ph.name.c_str(), ph.steps, ph.block_ms.size(), ms_min, ms_med, psps, per_core, contacts,
                        ph.rebuilds, 100 * ph.cpu_share, ph.end.ke_translational, ph.end.ke_rotational,
                        ph.end.max_speed, ph.end.z_max, ph.end.max_overlap, ph.end.wall_contacts, ph.end.ghosts,
                        ph.end.owned_min, ph.end.owned_max));
  std::string blocks;
  for (double b : ph.block_ms) {
    char s[32];
    std::snprintf(s, sizeof s, "%s%.4f", blocks.empty() ? "" : ",", b);
    blocks += s;
  }
  PetscCall(PetscPrintf(comm,
                        "RESULT code=fluidbed ranks=%d phase=%s n=%lld steps=%ld ms_min=%.5f ms_median=%.5f "
                        "psps=%.6g psps_core=%.6g contacts=%.4f rebuilds=%ld cpu_share=%.3f count_scale=%.5f "
                        "state=%016llx blocks=%s\n",
                        size, ph.name.c_str(), (long long)n, ph.steps, ms_min, ms_med, psps, per_core, contacts,
                        ph.rebuilds, ph.cpu_share, corr, (unsigned long long)ph.hash, blocks.c_str()));
  char hash[32];
  std::snprintf(hash, sizeof hash, "%016llx", (unsigned long long)ph.hash);
  fb::json::Value block_ms = fb::json::Value::array();
  for (double b : ph.block_ms) block_ms.push(b);
  const auto &e = ph.end; // the DEM's statistics at the end of the phase
  phases->set(ph.name, fb::json::Value::object()
                           .set("steps", ph.steps)
                           .set("blocks", (long)ph.block_ms.size())
                           .set("ms_min", ms_min)
                           .set("ms_median", ms_med)
                           .set("block_ms", block_ms)
                           .set("particle_steps_per_s", psps)
                           .set("per_core", per_core)
                           .set("contacts_per_particle", contacts)
                           .set("rebuilds", ph.rebuilds)
                           .set("cpu_share", ph.cpu_share)
                           .set("count_scale", corr)
                           .set("state", std::string(hash))
                           .set("end", fb::json::Value::object()
                                           .set("kinetic_energy_J", e.ke_translational)
                                           .set("rotational_energy_J", e.ke_rotational)
                                           .set("max_speed_m_s", e.max_speed)
                                           .set("z_max_m", e.z_max)
                                           .set("max_overlap_over_d", e.max_overlap)
                                           .set("wall_contacts", e.wall_contacts)
                                           .set("ghosts", e.ghosts)
                                           .set("owned_min", e.owned_min)
                                           .set("owned_max", e.owned_max)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// -bench_json FILE: rank 0 writes the document through a temporary name and a rename (a reader never sees half a
// file); a failure is an error naming the file.
PetscErrorCode write_json(MPI_Comm comm, const std::string &path, const fb::json::Value &doc) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  int ok = 1;
  if (rank == 0) {
    const std::string tmp = path + ".part", text = doc.dump(2) + "\n";
    FILE *f = std::fopen(tmp.c_str(), "w");
    ok = f && std::fwrite(text.data(), 1, text.size(), f) == text.size();
    if (f) ok = std::fclose(f) == 0 && ok;
    ok = ok && std::rename(tmp.c_str(), path.c_str()) == 0;
    if (!ok) std::remove(tmp.c_str());
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  PetscCheck(ok, comm, PETSC_ERR_FILE_WRITE, "cannot write the results to '%s' (bench_json): check the directory",
             path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

// Every owned particle's (id, x, v, w), gathered on every rank, indexed by id.
PetscErrorCode gather_particles(const fb::dem::DemSystem &dem, std::vector<fb::dem::ParticleInit> &all) {
  PetscFunctionBeginUser;
  const fb::dem::ParticleStore &S = dem.particles();
  std::vector<double> mine;
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    mine.push_back((double)S.id[i]);
    for (const auto *a : {&S.x, &S.v, &S.w})
      for (int c = 0; c < 3; ++c) mine.push_back((*a)[c][i]);
  }
  int size, n = (int)mine.size();
  PetscCallMPI(MPI_Comm_size(dem.comm(), &size));
  std::vector<int> counts(size), displ(size);
  PetscCallMPI(MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, dem.comm()));
  int tot = 0;
  for (int r = 0; r < size; ++r) displ[r] = tot, tot += counts[r];
  std::vector<double> buf(tot);
  PetscCallMPI(MPI_Allgatherv(mine.data(), n, MPI_DOUBLE, buf.data(), counts.data(), displ.data(), MPI_DOUBLE,
                              dem.comm()));
  all.assign((size_t)dem.n_global(), fb::dem::ParticleInit{});
  for (size_t k = 0; k + 10 <= buf.size(); k += 10) {
    const size_t id = (size_t)buf[k];
    for (int c = 0; c < 3; ++c)
      all[id].x[c] = buf[k + 1 + c], all[id].v[c] = buf[k + 4 + c], all[id].w[c] = buf[k + 7 + c];
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

// One stage of the settle mode: the DEM under gravity g (no gas, so the floor is dem_floor_height or 0).
PetscErrorCode settle_stage(MPI_Comm comm, const fb::dem::DemParams &D, double g, const fb::Grid &grid, bool peer_walls,
                            std::vector<fb::dem::ParticleInit> &bed, long steps, const char *label) {
  PetscFunctionBeginUser;
  fb::dem::DemSystem dem;
  PetscCall(dem.setup(comm, D, grid, g, D.floor(false, grid.h[2])));
  if (peer_walls) dem.model().pw = dem.model().pp;
  PetscCall(dem.add_particles(bed));
  PetscCall(dem.initialize());
  const double t0 = MPI_Wtime();
  fb::dem::DemStats st;
  for (long s = 1; s <= steps; ++s) {
    PetscCall(dem.step());
    if (s % 1000 == 0 || s == steps) {
      PetscCall(dem.stats(&st));
      PetscCall(PetscPrintf(comm, "  %s step %6ld  KE %.4e J  highest centre %.5f m  contacts/particle %.2f  %.1f s\n",
                            label, s, st.ke_translational, st.z_max, 2.0 * st.pair_contacts / (double)st.n_global,
                            MPI_Wtime() - t0));
    }
  }
  PetscCall(gather_particles(dem, bed));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_lammps_data(MPI_Comm comm, const std::string &path, const std::vector<fb::dem::ParticleInit> &bed,
                                 const fb::dem::ContactModel &cm, const fb::Box &box) {
  PetscFunctionBeginUser;
  int rank, ok = 1;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (rank == 0) {
    const std::string tmp = path + ".tmp";
    FILE *f = std::fopen(tmp.c_str(), "w");
    if (!f) ok = 0;
    else {
      std::fprintf(f, "LAMMPS data file: bed settled by fluidbed-bench-dem (%zu spheres)\n\n%zu atoms\n1 atom types\n\n",
                   bed.size(), bed.size());
      std::fprintf(f, "%.17g %.17g xlo xhi\n%.17g %.17g ylo yhi\n%.17g %.17g zlo zhi\n\nAtoms # sphere\n\n",
                   box.lo[0], box.hi[0], box.lo[1], box.hi[1], box.lo[2], box.hi[2]);
      for (size_t i = 0; i < bed.size(); ++i)
        std::fprintf(f, "%zu 1 %.17g %.17g %.17g %.17g %.17g 0 0 0\n", i + 1, cm.d, cm.rho, bed[i].x[0], bed[i].x[1],
                     bed[i].x[2]);
      std::fprintf(f, "\nVelocities\n\n");
      for (size_t i = 0; i < bed.size(); ++i)
        std::fprintf(f, "%zu %.17g %.17g %.17g %.17g %.17g %.17g\n", i + 1, bed[i].v[0], bed[i].v[1], bed[i].v[2],
                     bed[i].w[0], bed[i].w[1], bed[i].w[2]);
      ok = std::fclose(f) == 0 && std::rename(tmp.c_str(), path.c_str()) == 0;
    }
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  PetscCheck(ok, comm, PETSC_ERR_FILE_OPEN, "cannot write the settled bed to '%s' (bench_write_settled)", path.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode settle(MPI_Comm comm, const fb::Params &P, const fb::dem::DemParams &D, double g, const fb::Grid &grid) {
  PetscFunctionBeginUser;
  const std::string out = P.get_text("bench_write_settled");
  const bool peer_walls = P.get_flag("bench_peer_walls");
  fb::dem::ContactModel cm;
  PetscCall(cm.setup(comm, D.contact));
  std::vector<fb::dem::ParticleInit> bed;
  PetscCall(fb::dem::BedInsertion::create(comm, D.bed, cm, grid.box(), bed));
  const std::string from = D.bed.source == fb::dem::BedSource::File
                               ? "read from " + D.bed.file
                               : "inserted at random below z = " + std::to_string(D.bed.zmax) + " m";
  PetscCall(PetscPrintf(comm, "fluidbed-bench-dem settle: %zu particles %s; %ld steps at %g g, then %ld at 1 g -> %s\n",
                        bed.size(), from.c_str(), P.get_int("bench_settle_steps1"), P.get_real("bench_settle_gmul"),
                        P.get_int("bench_settle_steps2"), out.c_str()));
  PetscCall(settle_stage(comm, D, g * P.get_real("bench_settle_gmul"), grid, peer_walls, bed,
                         P.get_int("bench_settle_steps1"), "stage 1"));
  PetscCall(settle_stage(comm, D, g, grid, peer_walls, bed, P.get_int("bench_settle_steps2"), "stage 2"));
  PetscCall(write_lammps_data(comm, out, bed, cm, grid.box()));
  PetscCall(PetscPrintf(comm, "wrote %s\n", out.c_str()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::string case_file_from_args(int argc, char **argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "-case") == 0 && i + 1 < argc) return argv[i + 1];
  return "";
}

PetscErrorCode run(int argc, char **argv) {
  PetscFunctionBeginUser;
  MPI_Comm comm = PETSC_COMM_WORLD;
  int size;
  PetscCallMPI(MPI_Comm_size(comm, &size));
  fb::Params P;
  declare_all(P);
  const std::string case_file = case_file_from_args(argc, argv);
  if (!case_file.empty()) PetscCall(P.load_case_file(comm, case_file));
  for (const auto &kv : kProtocolDefaults) PetscCall(set_default_option(kv[0], kv[1]));
  PetscBool settle_mode;
  PetscCall(PetscOptionsHasName(nullptr, nullptr, "-bench_write_settled", &settle_mode));
  if (settle_mode)
    for (const auto &kv : kSettleDefaults) PetscCall(set_default_option(kv[0], kv[1]));
  PetscBool help = PETSC_FALSE;
  PetscCall(PetscOptionsHasHelp(nullptr, &help));
  PetscCall(P.read(comm));
  if (help) PetscFunctionReturn(PETSC_SUCCESS);

  fb::DomainParams domain;
  fb::dem::DemParams D;
  PetscCall(fb::DomainParams::parse(comm, P, &domain));
  PetscCall(fb::dem::DemParams::parse(comm, P, &D));
  fb::Grid grid;
  PetscCall(grid.create(comm, domain));
  if (!P.get_text("bench_write_settled").empty()) {
    PetscCall(settle(comm, P, D, domain.gravity, grid));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  const std::string data = P.get_text("bench_data");
  PetscCheck(!data.empty(), comm, PETSC_ERR_USER_INPUT,
             "no bed given: run with -bench_data FILE (a LAMMPS atom_style sphere data file, e.g. from "
             "-bench_write_settled FILE or the peers' LAMMPS settle); -help lists every key");

  fb::dem::DemSystem dem;
  PetscCall(dem.setup(comm, D, grid, domain.gravity, D.floor(false, grid.h[2])));
  if (P.get_flag("bench_peer_walls")) dem.model().pw = dem.model().pp;
  fb::dem::set_pair_kernel(P.get_choice("bench_pair_kernel") == "scalar" ? fb::dem::PairKernel::kScalar
                                                                     : fb::dem::PairKernel::kBatched);
  {
    std::vector<fb::dem::ParticleInit> bed;
    PetscCall(fb::dem::BedInsertion::read_lammps_data(comm, data, dem.model(), grid.box(), bed));
    PetscCall(dem.add_particles(bed));
  }
  PetscCall(dem.initialize());
  const auto &cm = dem.model();
  const int64_t n = dem.n_global();
  PetscCall(PetscPrintf(comm,
                        "fluidbed-bench-dem %s | %lld particles from %s | %d ranks, process grid %d x %d x %d, %d x %d "
                        "x %d ownership blocks\n"
                        "  d = %.4g m, rho = %.4g kg/m^3, k_n = %.6g N/m, eta_n = %.6g N s/m, k_t = %.6g N/m, eta_t "
                        "= %.6g N s/m, mu = %.3g; walls: eta_n = %.6g N s/m, k_t = %.6g N/m, eta_t = %.6g N s/m\n"
                        "  dt = %.6g s, skin %.4g m, rotation %s; warm-up %ld steps, %ld steps per phase, blocks and "
                        "redraws every %ld steps, rms %.3g m/s, seed %ld\n",
                        FLUIDBED_VERSION, (long long)n, data.c_str(), size, grid.procs[0], grid.procs[1],
                        grid.procs[2], dem.map().nb[0], dem.map().nb[1], dem.map().nb[2], cm.d, cm.rho, cm.pp.kn,
                        cm.pp.eta_n, cm.pp.kt, cm.pp.eta_t, cm.mu, cm.pw.eta_n, cm.pw.kt, cm.pw.eta_t, dem.dt(),
                        dem.skin(), cm.rotation ? "on" : "off", P.get_int("bench_warmup"), P.get_int("bench_steps"),
                        P.get_int("bench_kick_interval"), P.get_real("bench_kick_rms"), P.get_int("bench_seed")));

  // warm-up (untimed): the tangential springs of the resting contacts build up, as in the peers' input
  const double tw = MPI_Wtime();
  for (long s = 0; s < P.get_int("bench_warmup"); ++s) PetscCall(dem.step());
  PetscCall(PetscPrintf(comm, "warm-up: %ld steps in %.2f s\n", P.get_int("bench_warmup"), MPI_Wtime() - tw));

  const std::string phases = P.get_choice("bench_phases");
  const long steps = P.get_int("bench_steps"), block = P.get_int("bench_kick_interval");
  const uint64_t seed = (uint64_t)P.get_int("bench_seed");
  const double rms = P.get_real("bench_kick_rms");
  long kick = 0;
  fb::json::Value results = fb::json::Value::object(); // -bench_json: the phases' numbers
  if (phases != "agitated") {
    Phase ph;
    ph.name = "static";
    PetscCall(run_phase(dem, ph, steps, block, false, seed, rms, &kick));
    PetscCall(report(comm, ph, n, size, &results));
  }
  if (phases != "static") {
    Phase ph;
    ph.name = "agitated";
    PetscCall(run_phase(dem, ph, steps, block, true, seed, rms, &kick));
    PetscCall(report(comm, ph, n, size, &results));
  }
  PetscCall(dem.check_ids("at the end of the benchmark"));
  if (!P.get_text("bench_json").empty()) // written last: a file means a complete run
    PetscCall(write_json(comm, P.get_text("bench_json"),
                         fb::json::Value::object()
                             .set("format", "fluidbed-bench-dem-1")
                             .set("fluidbed_version", FLUIDBED_VERSION)
                             .set("code", "fluidbed")
                             .set("ranks", size)
                             .set("particles", (long long)n)
                             .set("data", data)
                             .set("warmup_steps", P.get_int("bench_warmup"))
                             .set("steps", steps)
                             .set("kick_interval", block)
                             .set("kick_rms_m_s", rms)
                             .set("seed", P.get_int("bench_seed"))
                             .set("phases", results)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

int main(int argc, char **argv) {
  PetscCall(PetscInitialize(&argc, &argv, nullptr, kHelp));
  PetscCall(PetscPushErrorHandler(input_error_handler, nullptr));
  PetscErrorCode ierr = run(argc, argv);
  if (ierr == PETSC_ERR_USER_INPUT || ierr == PETSC_ERR_FILE_OPEN || ierr == PETSC_ERR_FILE_UNEXPECTED) {
    PetscFinalize();
    return 1;
  }
  if (ierr) PETSCABORT(PETSC_COMM_WORLD, ierr);
  PetscCall(PetscFinalize());
  return 0;
}
