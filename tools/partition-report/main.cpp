// fluidbed-partition-report: what the DMDA map and the METIS map cost a bed on 8 ... 1024 ranks, computed on one
// process without running those ranks (docs/partition.md):
//   fluidbed-partition-report -snapshot out/settled/snap_000005.h5,out/fluid/snap_000008.h5 -label settled,fluidized
//                             -case cases/seed_01bar.yaml -ranks 8,16,32,64,128,256,512,1024 -csv docs/partition.csv
// Per bed and rank count: particles per rank (mean, max, max/mean), ghost particles per rank (mean, max, and per
// owned particle), neighbour ranks (mean, max) and METIS's edge cut. With -case the snapshot's bed is tiled and
// stretched to the case's box and bed_count (fb::tile_bed; how, in docs/partition.md), so a scaled run's snapshot
// stands in for the full seed bed.
#include <petscsys.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "fluidbed/core/cli.hpp"
#include "fluidbed/core/params.hpp"
#include "fluidbed/core/petsc_compat.hpp"
#include "fluidbed/io/snapshot_reader.hpp"
#include "fluidbed/parallel/metis_partition.hpp"
#include "fluidbed/parallel/partition_report.hpp"

static const char help[] =
    "fluidbed-partition-report: particles, ghosts and neighbour ranks per rank for the DMDA and the METIS map\n"
    "of the particle ownership blocks, for rank counts that are not run. One process.\n"
    "  -snapshot A.h5[,B.h5]   fluidbed snapshots (format fluidbed-snapshot-1)\n"
    "  -label a[,b]            names of the beds in the table (default: the file names)\n"
    "  -case CASE.yaml         target box, grid and bed_count: the snapshot is tiled to it (default: as is)\n"
    "  -ranks 8,16,...         rank counts (default 8,16,32,64,128,256,512,1024)\n"
    "  -csv PATH               also write the table as CSV\n\n";

namespace {

struct Target {
  fb::Box box;
  std::array<int, 3> n{20, 20, 80};
  long count = 0;
  double d = 5e-4, skin = 1e-4, floor = 0;
};

double floor_of(double floor_key, bool gas, double hz) { return floor_key >= 0 ? floor_key : (gas ? hz : 0.0); }

PetscErrorCode snapshot_target(const fb::io::SnapshotInfo &info, Target *t) {
  PetscFunctionBeginUser;
  std::string v;
  const char *grid_keys[3] = {"grid_nx", "grid_ny", "grid_nz"};
  for (int d = 0; d < 3; ++d) {
    t->box.lo[d] = info.domain_lo[d], t->box.hi[d] = info.domain_hi[d], t->n[d] = info.grid_cells[d];
    if (t->n[d] <= 0 && info.parameter(grid_keys[d], &v)) t->n[d] = std::stoi(v); // a granular run's blocks
  }
  PetscCheck(t->n[0] > 0 && t->n[1] > 0 && t->n[2] > 0, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
             "%s holds neither a gas grid nor grid_n* parameters: give the target grid with -case", info.path.c_str());
  t->count = info.n_particles;
  if (info.parameter("dem_diameter", &v)) t->d = std::stod(v);
  if (info.parameter("dem_skin", &v)) t->skin = std::stod(v);
  bool gas = info.parameter("gas_enabled", &v) && (v == "true" || v == "1");
  double fk = -1;
  if (info.parameter("dem_floor_height", &v)) fk = std::stod(v);
  t->floor = floor_of(fk, gas, t->box.length(2) / t->n[2]);
  PetscFunctionReturn(PETSC_SUCCESS);
}

// The case's keys with the solver's defaults for what it does not set (a private options database: the case file
// is only read, not checked against every module's keys; fluidbed -case does that). The keys this tool reads are
// checked here, as typed and parsed as the solver parses them (parse_real, parse_int): PetscOptionsGetInt would
// wrap a grid of 4294967304 cells to 8 and report on that.
PetscErrorCode case_target(const char *path, const Target &from, Target *t) {
  PetscFunctionBeginUser;
  PetscOptions db;
  PetscCall(PetscOptionsCreate(&db));
  PetscCall(PetscOptionsInsertFileYAML(PETSC_COMM_SELF, db, path, PETSC_TRUE));
  std::string bad; // the first key that does not hold what it must
  auto text = [&](const char *k, std::string *v) {
    char b[256];
    PetscBool set = PETSC_FALSE;
    PetscOptionsGetString(db, nullptr, k, b, sizeof b, &set);
    if (set) *v = b;
    return (bool)set;
  };
  // a number > 0 (or, with floor_key, exactly -1 or >= 0: dem_floor_height)
  auto real = [&](const char *k, double def, bool floor_key = false) {
    std::string v;
    if (!text(k, &v)) return def;
    double x = 0;
    const bool ok = fb::parse_real(v, &x) && (floor_key ? (x == -1 || x >= 0) : x > 0);
    if (!ok && bad.empty())
      bad = std::string(k + 1) + " = '" + v + "' (it must be " +
            (floor_key ? "-1 or a height >= 0 [m]" : "a number > 0") + ")";
    return ok ? x : def;
  };
  auto integer = [&](const char *k, long long def, long long hi) {
    std::string v;
    if (!text(k, &v)) return def;
    long long x = 0;
    const bool ok = fb::parse_int(v, &x) == fb::IntRead::Ok && x >= 1 && x <= hi;
    if (!ok && bad.empty())
      bad = std::string(k + 1) + " = '" + v + "' (it must be a whole number from 1 to " + std::to_string(hi) + ")";
    return ok ? x : def;
  };
  PetscBool gas = PETSC_FALSE, set;
  PetscCall(PetscOptionsGetBool(db, nullptr, "-gas_enabled", &gas, &set));
  *t = from;
  t->box.lo = {0, 0, 0};
  t->box.hi = {real("-domain_lx", 0.025), real("-domain_ly", 0.025), real("-domain_lz", 0.1)};
  const long long int_max = 2147483647;
  t->n = {(int)integer("-grid_nx", 20, int_max), (int)integer("-grid_ny", 20, int_max),
          (int)integer("-grid_nz", 80, int_max)};
  t->count = (long)integer("-bed_count", from.count, 1LL << 53);
  t->d = real("-dem_diameter", from.d);
  t->skin = real("-dem_skin", 1e-4);
  t->floor = floor_of(real("-dem_floor_height", -1.0, true), gas, t->box.length(2) / t->n[2]);
  PetscCall(PetscOptionsDestroy(&db));
  PetscCheck(bad.empty(), PETSC_COMM_SELF, PETSC_ERR_USER_INPUT, "case file %s: %s; correct it in the case file",
             path, bad.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::string procs_text(int P, std::array<int, 3> n) {
  const auto pg = fb::horizontal_first_procs(P, n);
  return std::to_string(pg[0]) + "x" + std::to_string(pg[1]) + "x" + std::to_string(pg[2]);
}

// The report, on one process (run_main gives its errors as one line, "fluidbed-partition-report: error: ...").
PetscErrorCode report() {
  PetscFunctionBeginUser;
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(PETSC_COMM_WORLD, &size));
  PetscBool help_only = PETSC_FALSE;
  PetscCall(PetscOptionsHasHelp(nullptr, &help_only));
  if (help_only) PetscFunctionReturn(PETSC_SUCCESS);
  PetscCheck(size == 1, PETSC_COMM_WORLD, PETSC_ERR_USER_INPUT,
             "fluidbed-partition-report runs on one process (it models the rank counts it reports): run it without "
             "mpiexec or with -n 1");
  char *snaps[8], *labels[8];
  PetscInt nsnap = 8, nlab = 8;
  PetscBool set;
  PetscCall(PetscOptionsGetStringArray(nullptr, nullptr, "-snapshot", snaps, &nsnap, &set));
  PetscCheck(set && nsnap > 0, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
             "give the bed(s) with -snapshot FILE[,FILE2] (fluidbed snapshots, e.g. out/run/snap_000010.h5)");
  PetscCall(PetscOptionsGetStringArray(nullptr, nullptr, "-label", labels, &nlab, &set));
  if (!set) nlab = 0;
  char case_file[PETSC_MAX_PATH_LEN] = "", csv[PETSC_MAX_PATH_LEN] = "";
  PetscCall(PetscOptionsGetString(nullptr, nullptr, "-case", case_file, sizeof case_file, &set));
  PetscCall(PetscOptionsGetString(nullptr, nullptr, "-csv", csv, sizeof csv, &set));
  PetscInt ranks[32] = {8, 16, 32, 64, 128, 256, 512, 1024}, nranks = 32;
  PetscCall(PetscOptionsGetIntArray(nullptr, nullptr, "-ranks", ranks, &nranks, &set));
  if (!set) nranks = 8;
  for (PetscInt k = 0; k < nranks; ++k)
    PetscCheck(ranks[k] >= 1, PETSC_COMM_SELF, PETSC_ERR_USER_INPUT,
               "-ranks: %d is not a rank count (give whole numbers >= 1, e.g. -ranks 8,16,32)", (int)ranks[k]);

  FILE *out = nullptr;
  if (csv[0]) {
    out = std::fopen(csv, "w");
    PetscCheck(out, PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "cannot write %s", csv);
    std::fprintf(out, "bed,n_particles,ranks,map,process_grid,owned_mean,owned_max,imbalance,ghosts_mean,ghosts_max,"
                      "ghosts_per_owned,neighbours_mean,neighbours_max,edgecut\n");
  }
  for (PetscInt s = 0; s < nsnap; ++s) {
    fb::io::SnapshotReader r;
    PetscCall(r.open(PETSC_COMM_SELF, snaps[s], false));
    const auto info = r.info();
    std::vector<double> xyz(3 * (size_t)info.n_particles);
    PetscCall(r.read_positions(0, info.n_particles, xyz.data()));
    PetscCall(r.close());
    std::vector<std::array<double, 3>> x(info.n_particles);
    for (size_t i = 0; i < x.size(); ++i) x[i] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
    Target src, dst;
    PetscCall(snapshot_target(info, &src));
    dst = src;
    if (case_file[0]) {
      PetscCall(case_target(case_file, src, &dst));
      x = fb::parallel::tile_bed(x, src.box, src.floor, dst.box, dst.floor, dst.count, dst.d);
    }
    const std::string label = s < nlab ? labels[s] : snaps[s];
    const double cutoff = dst.d + dst.skin;
    fb::BlockMap g = fb::parallel::block_geometry(dst.box, dst.n, cutoff);
    // where the bed is: mean height and the height below which 99 % of the particles sit
    std::vector<double> z(x.size());
    for (size_t i = 0; i < x.size(); ++i) z[i] = x[i][2];
    std::sort(z.begin(), z.end());
    double zmean = 0;
    for (double v : z) zmean += v;
    zmean /= std::max<size_t>(1, z.size());
    PetscCall(PetscPrintf(PETSC_COMM_SELF,
                          "\n## %s: %zu particles in %.4g x %.4g x %.4g m, %d x %d x %d cells, %d x %d x %d blocks "
                          "(cut-off %.3g m)\n"
                          "from %s (t = %.4g s, %lld particles%s); mean height %.4g m, 99 %% below %.4g m\n\n",
                          label.c_str(), x.size(), dst.box.length(0), dst.box.length(1), dst.box.length(2), dst.n[0],
                          dst.n[1], dst.n[2], g.nb[0], g.nb[1], g.nb[2], cutoff, snaps[s], info.time,
                          (long long)info.n_particles, case_file[0] ? ", tiled to the case" : "", zmean,
                          z.empty() ? 0.0 : z[(size_t)(0.99 * (z.size() - 1))]));
    PetscCall(PetscPrintf(PETSC_COMM_SELF,
                          "| ranks | map | process grid | particles/rank mean | max | max/mean | ghosts/rank mean | max | "
                          "ghosts/owned | neighbours mean | max | edge cut |\n"
                          "|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"));
    fb::parallel::BlockLoads L;
    L.reset(g);
    for (const auto &p : x) fb::parallel::add_particle_load(g, cutoff, p.data(), 1.0, L);
    for (PetscInt k = 0; k < nranks; ++k) {
      const int P = (int)ranks[k];
      if (P > g.n_blocks()) continue;
      for (int m = 0; m < 2; ++m) {
        std::vector<int> owner;
        long cut = -1;
        std::string grid = "-";
        if (m == 0) {
          owner = fb::parallel::dmda_block_owners(g, dst.n, P);
          if (owner.empty()) {
            PetscCall(PetscPrintf(PETSC_COMM_SELF, "| %d | DMDA | (no layout on %d x %d x %d cells) | | | | | | | | | |\n", P,
                                  dst.n[0], dst.n[1], dst.n[2]));
            continue;
          }
          grid = procs_text(P, dst.n);
        } else {
          fb::parallel::MetisResult res;
          PetscCall(fb::parallel::metis_partition_blocks(L, P, owner, nullptr, &res));
          cut = res.edgecut;
        }
        const fb::parallel::PartitionStats st = fb::parallel::partition_stats(g, owner, P, cutoff, x);
        const char *name = m == 0 ? "DMDA" : "METIS";
        const double gpo = st.ghosts_mean() / std::max(1e-300, st.owned_mean());
        PetscCall(PetscPrintf(PETSC_COMM_SELF, "| %d | %s | %s | %.0f | %ld | %.3f | %.0f | %ld | %.3f | %.2f | %d | %s |\n",
                              P, name, grid.c_str(), st.owned_mean(), st.owned_max(), st.owned_imbalance(),
                              st.ghosts_mean(), st.ghosts_max(), gpo, st.neighbours_mean(), st.neighbours_max(),
                              cut >= 0 ? std::to_string(cut).c_str() : "-"));
        if (out)
          std::fprintf(out, "%s,%zu,%d,%s,%s,%.2f,%ld,%.4f,%.2f,%ld,%.4f,%.3f,%d,%ld\n", label.c_str(), x.size(), P,
                       name, grid.c_str(), st.owned_mean(), st.owned_max(), st.owned_imbalance(), st.ghosts_mean(),
                       st.ghosts_max(), gpo, st.neighbours_mean(), st.neighbours_max(), cut);
      }
    }
  }
  if (out) {
    std::fclose(out);
    PetscCall(PetscPrintf(PETSC_COMM_SELF, "\nwrote %s (chart: tools/partition-report/plot_partition.py %s PNG)\n", csv, csv));
  }
  for (PetscInt s = 0; s < nsnap; ++s) PetscCall(PetscFree(snaps[s]));
  for (PetscInt s = 0; s < nlab; ++s) PetscCall(PetscFree(labels[s]));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

int main(int argc, char **argv) {
  return fb::run_main(argc, argv, "fluidbed-partition-report", help, [](MPI_Comm) { return report(); });
}
