#include "fluidbed/io/snapshot.hpp"

#include "fluidbed/h5/h5.hpp"
#include "fluidbed/core/redistribute.hpp"
#include "fluidbed/io/snapshot_reader.hpp"
#include "internal.hpp"

#include <petscdmda.h>
#include <sys/stat.h>
#include <sys/statvfs.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <type_traits>

namespace fb::io {

static_assert(std::is_same_v<PetscScalar, double>, "snapshot output assumes a real, double-precision PETSc");

namespace {

constexpr int kRow = 9; // x y z | vx vy vz | wx wy wz per particle while redistributing

// Checks that a gas Vec has the grid's cell layout with `dof` components and writes its local box.
PetscErrorCode write_gas_field(const h5::File &f, const Grid &g, Vec v, int dof, const std::string &name) {
  PetscFunctionBeginUser;
  MPI_Comm comm = f.comm();
  const int xm = g.hi[0] - g.lo[0], ym = g.hi[1] - g.lo[1], zm = g.hi[2] - g.lo[2];
  DM dm = nullptr;
  PetscCall(VecGetDM(v, &dm));
  std::string why;
  if (dm) {
    PetscInt dim, M, N, P, vdof, xs, ys, zs, xw, yw, zw;
    PetscCall(DMDAGetInfo(dm, &dim, &M, &N, &P, nullptr, nullptr, nullptr, &vdof, nullptr, nullptr, nullptr,
                          nullptr, nullptr));
    PetscCall(DMDAGetCorners(dm, &xs, &ys, &zs, &xw, &yw, &zw));
    if (dim != 3 || M != g.n[0] || N != g.n[1] || P != g.n[2] || vdof != dof)
      why = "its DMDA is " + std::to_string(M) + "x" + std::to_string(N) + "x" + std::to_string(P) + " with dof " +
            std::to_string(vdof) + ", expected the grid's " + std::to_string(g.n[0]) + "x" + std::to_string(g.n[1]) +
            "x" + std::to_string(g.n[2]) + " cells with dof " + std::to_string(dof);
    else if (xs != g.lo[0] || ys != g.lo[1] || zs != g.lo[2] || xw != xm || yw != ym || zw != zm)
      why = "its DMDA is distributed differently from the grid's cell DM (create it with "
            "DMDACreateCompatibleDMDA(grid.dm(), " +
            std::to_string(dof) + ", &da))";
  } else {
    PetscInt nloc;
    PetscCall(VecGetLocalSize(v, &nloc));
    if (nloc != (PetscInt)xm * ym * zm * dof)
      why = "it has no DMDA and its local size " + std::to_string(nloc) + " is not this rank's " +
            std::to_string((long)xm * ym * zm) + " cells x " + std::to_string(dof);
  }
  PetscCall(h5::collective_check(comm, why.empty(),
                                 "snapshot '" + f.path() + "': gas field " + name + " cannot be written: " + why,
                                 PETSC_ERR_ARG_WRONG));
  const PetscScalar *a;
  PetscCall(VecGetArrayRead(v, &a));
  // A DMDA global Vec stores the owned box with x fastest (then the dof): a C-order [z][y][x](dof) sub-array.
  PetscErrorCode ierr = h5::write_block(f, "/gas/" + name, {(hsize_t)g.n[2], (hsize_t)g.n[1], (hsize_t)g.n[0]}, dof,
                                        {(hsize_t)g.lo[2], (hsize_t)g.lo[1], (hsize_t)g.lo[0]},
                                        {(hsize_t)zm, (hsize_t)ym, (hsize_t)xm}, a);
  PetscCall(VecRestoreArrayRead(v, &a));
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}

// The file itself: attributes, /parameters, the particles of this rank's id range, the gas fields.
PetscErrorCode write_file(MPI_Comm comm, const std::string &tmp, double time, int64_t step, int64_t n_global,
                          const Box &b, std::array<int, 3> cells, const ParamList &params, IdRange range,
                          const std::vector<int64_t> &ids, const std::vector<double> &pos,
                          const std::vector<double> &vel, const std::vector<double> &ang, const GasView *gas,
                          const Box *particle_box, const std::string &note) {
  PetscFunctionBeginUser;
  const int64_t n_own = range.size();
  const Grid *grid = gas ? gas->grid : nullptr;
  // the space first: ids and three vectors a particle, the gas fields; 3 groups and 7 datasets, 9 attributes and
  // the parameters
  const uint64_t n_cells = grid ? (uint64_t)grid->n[0] * grid->n[1] * grid->n[2] : 0;
  const uint64_t raw = (uint64_t)n_global * (8 + 9 * 8) +
                       (grid ? n_cells * 8 * ((gas->porosity ? 1 : 0) + (gas->pressure ? 1 : 0) +
                                            (gas->velocity_cc ? 3 : 0))
                             : 0);
  h5::File f;
  PetscCall(f.create(comm, tmp, h5::file_bytes_bound(raw, 10, 9 + params.size()), note));
  PetscCall(h5::write_attribute(f, "/", "format", std::string(kSnapshotFormat)));
  PetscCall(h5::write_attribute(f, "/", "time", &time, 1));
  PetscCall(h5::write_attribute(f, "/", "step", &step, 1));
  PetscCall(h5::write_attribute(f, "/", "n_particles", &n_global, 1));
  PetscCall(h5::write_attribute(f, "/", "domain_lo", b.lo.data(), 3));
  PetscCall(h5::write_attribute(f, "/", "domain_hi", b.hi.data(), 3));
  PetscCall(h5::write_attribute(f, "/", "grid_cells", cells.data(), 3));
  if (particle_box) {
    PetscCall(h5::write_attribute(f, "/", "particles_lo", particle_box->lo.data(), 3));
    PetscCall(h5::write_attribute(f, "/", "particles_hi", particle_box->hi.data(), 3));
  }
  PetscCall(h5::create_group(f, "/parameters"));
  for (const auto &kv : params) PetscCall(h5::write_attribute(f, "/parameters", kv.first, kv.second));

  PetscCall(h5::create_group(f, "/particles"));
  PetscCall(h5::write_rows(f, "/particles/id", n_global, 0, range.begin, n_own, ids.data()));
  PetscCall(h5::write_rows(f, "/particles/position", n_global, 3, range.begin, n_own, pos.data()));
  PetscCall(h5::write_rows(f, "/particles/velocity", n_global, 3, range.begin, n_own, vel.data()));
  PetscCall(h5::write_rows(f, "/particles/angular_velocity", n_global, 3, range.begin, n_own, ang.data()));

  if (grid && (gas->porosity || gas->pressure || gas->velocity_cc)) {
    PetscCall(h5::create_group(f, "/gas"));
    if (gas->porosity) PetscCall(write_gas_field(f, *grid, gas->porosity, 1, "porosity"));
    if (gas->pressure) PetscCall(write_gas_field(f, *grid, gas->pressure, 1, "pressure"));
    if (gas->velocity_cc) PetscCall(write_gas_field(f, *grid, gas->velocity_cc, 3, "velocity"));
  }
  PetscCall(f.close());
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

PetscErrorCode write_snapshot(MPI_Comm comm, const std::string &path, double time, int64_t step,
                              const ParticleView &p, const GasView *gas, const ParamList &params,
                              const fb::Box *box, const std::string &note) {
  PetscFunctionBeginUser;
  const Grid *grid = gas ? gas->grid : nullptr;
  PetscCheck(grid || box, comm, PETSC_ERR_ARG_NULL,
             "write_snapshot('%s'): no geometry: pass a GasView with its grid set (its Vecs may be null) or a Box",
             path.c_str());
  Box b = grid ? grid->box() : *box;
  std::array<int, 3> cells = grid ? grid->n : std::array<int, 3>{0, 0, 0};

  bool ptr_ok = p.n_local == 0 || p.id != nullptr;
  for (int d = 0; d < 3; ++d) ptr_ok = ptr_ok && (p.n_local == 0 || (p.x[d] && p.v[d] && p.w[d]));
  PetscCall(h5::collective_check(comm, ptr_ok,
                                 "write_snapshot('" + path + "'): ParticleView has a null id/x/v/w pointer",
                                 PETSC_ERR_ARG_NULL));

  // Pack SoA -> rows, move rows to the id-range owners (this also checks the id set), unpack per dataset.
  std::vector<double> rows((size_t)p.n_local * kRow);
  for (int64_t i = 0; i < p.n_local; ++i) {
    double *r = &rows[(size_t)i * kRow];
    for (int d = 0; d < 3; ++d) r[d] = p.x[d][i], r[3 + d] = p.v[d][i], r[6 + d] = p.w[d][i];
  }
  PayloadIn in;
  in.n_local = p.n_local;
  in.id = p.id;
  in.width = kRow;
  in.rows = rows.data();
  PayloadOut out;
  PetscCall(redistribute_by_id(comm, p.n_global, in, &out, "snapshot '" + path + "'"));
  rows.clear();
  rows.shrink_to_fit();
  const int64_t n_own = out.range.size();
  std::vector<double> pos((size_t)n_own * 3), vel((size_t)n_own * 3), ang((size_t)n_own * 3);
  std::vector<int64_t> ids(n_own);
  for (int64_t k = 0; k < n_own; ++k) {
    const double *r = &out.rows[(size_t)k * kRow];
    for (int d = 0; d < 3; ++d) pos[3 * k + d] = r[d], vel[3 * k + d] = r[3 + d], ang[3 * k + d] = r[6 + d];
    ids[k] = out.range.begin + k;
  }

  const std::string tmp = path + ".part";
  PetscErrorCode ierr = write_file(comm, tmp, time, step, p.n_global, b, cells, params, out.range, ids, pos, vel, ang,
                                   grid ? gas : nullptr, p.box, note);
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (ierr) { // leave no half-written file behind; the error itself is already collective
    if (rank == 0) std::remove(tmp.c_str());
    PetscCall(ierr);
  }
  std::string err;
  if (rank == 0 && std::rename(tmp.c_str(), path.c_str()) != 0)
    err = "cannot rename '" + tmp + "' to '" + path + "': " + std::strerror(errno);
  PetscCall(h5::collective_check(comm, err.empty(), "snapshot output: " + err, PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// -----------------------------------------------------------------------------------------------------------
std::string make_dirs(const std::string &dir) {
  if (dir.empty()) return "empty directory name";
  std::string partial;
  size_t pos = 0;
  while (pos != std::string::npos) {
    pos = dir.find('/', pos + 1);
    partial = dir.substr(0, pos);
    if (partial.empty()) continue;
    if (::mkdir(partial.c_str(), 0755) != 0 && errno != EEXIST)
      return "cannot create directory '" + partial + "': " + std::strerror(errno);
  }
  struct stat st;
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) return "'" + dir + "' is not a directory";
  return "";
}

PetscErrorCode make_directories(const std::string &dir) {
  PetscFunctionBeginUser;
  std::string err = detail::make_dirs(dir);
  PetscCheck(err.empty(), PETSC_COMM_SELF, PETSC_ERR_FILE_OPEN, "%s", err.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::string SnapshotSeries::file_name(int64_t index) {
  char b[64];
  std::snprintf(b, sizeof b, "snap_%06lld.h5", (long long)index);
  return b;
}

PetscErrorCode SnapshotSeries::open(MPI_Comm comm, const std::string &dir, int64_t first_index) {
  PetscFunctionBeginUser;
  comm_ = comm;
  dir_ = dir;
  next_ = first_index;
  entries_.clear();
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string err = rank == 0 ? detail::make_dirs(dir) : "";
  PetscCall(h5::collective_check(comm, err.empty(), "snapshot output: " + err, PETSC_ERR_FILE_OPEN));
  // Restart: list the snapshots that precede first_index again (those still on disk).
  for (int64_t i = 0; i < first_index; ++i) {
    const std::string path = dir + "/" + file_name(i);
    int exists = 0;
    if (rank == 0) {
      struct stat st;
      exists = ::stat(path.c_str(), &st) == 0;
    }
    PetscCallMPI(MPI_Bcast(&exists, 1, MPI_INT, 0, comm));
    if (!exists) continue;
    SnapshotReader r;
    PetscCall(r.open(comm, path, false));
    const SnapshotInfo &s = r.info();
    XdmfEntry e;
    e.file = file_name(i), e.time = s.time, e.n_particles = s.n_particles, e.cells = s.grid_cells;
    e.lo = s.domain_lo, e.hi = s.domain_hi;
    e.porosity = s.has_porosity, e.pressure = s.has_pressure, e.velocity = s.has_velocity;
    entries_.push_back(e);
    PetscCall(r.close());
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SnapshotSeries::resume(MPI_Comm comm, const std::string &dir, double t_keep,
                                      std::vector<std::string> *removed) {
  PetscFunctionBeginUser;
  comm_ = comm;
  dir_ = dir;
  next_ = 0;
  entries_.clear();
  planned_removal_.clear();
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string err = rank == 0 ? detail::make_dirs(dir) : "";
  PetscCall(h5::collective_check(comm, err.empty(), "snapshot output: " + err, PETSC_ERR_FILE_OPEN));
  // rank 0 lists the snapshots and reads their times: the series is kept up to the last readable one at or
  // before t_keep (t_keep < 0: none, a new run), everything after it goes
  std::vector<int64_t> index;
  std::vector<int> kept;
  if (rank == 0) {
    std::error_code ec;
    for (const auto &e : std::filesystem::directory_iterator(dir, ec)) {
      const std::string n = e.path().filename().string();
      if (n.size() < 9 || n.size() > 30 || n.rfind("snap_", 0) != 0 || n.substr(n.size() - 3) != ".h5") continue;
      const std::string digits = n.substr(5, n.size() - 8);
      if (digits.empty() || !std::all_of(digits.begin(), digits.end(), ::isdigit)) continue;
      index.push_back(std::strtoll(digits.c_str(), nullptr, 10));
    }
    std::sort(index.begin(), index.end());
    const double tol = 1e-12 * std::max(1.0, std::fabs(t_keep));
    std::vector<double> t(index.size());
    size_t n_keep = 0; // files up to and including the last readable one at or before t_keep
    for (size_t k = 0; k < index.size(); ++k) {
      // NaN: not a readable snapshot (h5::peek_double)
      t[k] = t_keep < 0 ? NAN : h5::peek_double(dir + "/" + file_name(index[k]), {"/"}, "time");
      if (t[k] <= t_keep + tol) n_keep = k + 1;
    }
    for (size_t k = 0; k < index.size(); ++k) kept.push_back(k < n_keep ? (std::isnan(t[k]) ? 2 : 1) : 0);
  }
  int64_t n = (int64_t)index.size();
  PetscCallMPI(MPI_Bcast(&n, 1, MPI_INT64_T, 0, comm));
  index.resize((size_t)n), kept.resize((size_t)n);
  PetscCallMPI(MPI_Bcast(index.data(), (int)n, MPI_INT64_T, 0, comm));
  PetscCallMPI(MPI_Bcast(kept.data(), (int)n, MPI_INT, 0, comm));
  for (int64_t k = 0; k < n; ++k) {
    const std::string name = file_name(index[k]);
    if (kept[k] == 0) { // removed by remove_planned(), once the run has passed its checks
      planned_removal_.push_back(name);
      continue;
    }
    next_ = index[k] + 1;
    if (kept[k] == 2) continue; // unreadable but before the kept series' end: left alone, not listed
    SnapshotReader r;
    PetscCall(r.open(comm, dir + "/" + name, false));
    const SnapshotInfo &s = r.info();
    XdmfEntry e;
    e.file = name, e.time = s.time, e.n_particles = s.n_particles, e.cells = s.grid_cells;
    e.lo = s.domain_lo, e.hi = s.domain_hi;
    e.porosity = s.has_porosity, e.pressure = s.has_pressure, e.velocity = s.has_velocity;
    entries_.push_back(e);
    PetscCall(r.close());
  }
  *removed = planned_removal_;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SnapshotSeries::remove_planned() {
  PetscFunctionBeginUser;
  if (planned_removal_.empty()) PetscFunctionReturn(PETSC_SUCCESS);
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm_, &rank));
  if (rank == 0)
    for (const auto &name : planned_removal_) std::remove((dir_ + "/" + name).c_str());
  planned_removal_.clear();
  // the XDMF files list what is kept now (a run that writes no snapshot after this still leaves them right)
  std::string err = rank == 0 ? detail::write_xdmf(dir_, entries_) : "";
  PetscCall(h5::collective_check(comm_, err.empty(), "XDMF output: " + err, PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SnapshotSeries::write(double time, int64_t step, const ParticleView &particles, const GasView *gas,
                                     const ParamList &params, std::string *path_out, const fb::Box *box) {
  PetscFunctionBeginUser;
  PetscCheck(comm_ != MPI_COMM_NULL, PETSC_COMM_SELF, PETSC_ERR_ORDER,
             "SnapshotSeries::write() before open(): call open(comm, dir) first");
  const std::string name = file_name(next_), path = dir_ + "/" + name;
  PetscCall(write_snapshot(comm_, path, time, step, particles, gas, params, box, note_));
  XdmfEntry e;
  e.file = name, e.time = time, e.n_particles = particles.n_global;
  const Grid *g = gas ? gas->grid : nullptr;
  const Box b = g ? g->box() : *box;
  e.lo = b.lo, e.hi = b.hi;
  if (g) {
    e.cells = g->n;
    e.porosity = gas->porosity != nullptr, e.pressure = gas->pressure != nullptr;
    e.velocity = gas->velocity_cc != nullptr;
  }
  entries_.push_back(e);
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm_, &rank));
  std::string err = rank == 0 ? detail::write_xdmf(dir_, entries_) : "";
  PetscCall(h5::collective_check(comm_, err.empty(), "XDMF output: " + err + (note_.empty() ? "" : ". " + note_),
                                 PETSC_ERR_FILE_WRITE));
  ++next_;
  if (path_out) *path_out = path;
  PetscFunctionReturn(PETSC_SUCCESS);
}

// -----------------------------------------------------------------------------------------------------------
uint64_t estimate_snapshot_bytes(int64_t n_particles, std::array<int, 3> cells, bool porosity, bool pressure,
                                 bool velocity, size_t n_params) {
  const uint64_t n = (uint64_t)std::max<int64_t>(n_particles, 0);
  const uint64_t nc = (uint64_t)cells[0] * cells[1] * cells[2];
  uint64_t bytes = n * (8 + 3 * 3 * 8); // id + position, velocity, angular velocity
  bytes += nc * 8 * ((porosity ? 1 : 0) + (pressure ? 1 : 0) + (velocity ? 3 : 0));
  bytes += 16384 + 256 * n_params; // superblock, object headers, attributes
  return bytes;
}

using h5::human_bytes;

PetscErrorCode check_disk_space(MPI_Comm comm, const std::string &dir, uint64_t bytes_per_snapshot,
                                int64_t snapshots_planned, DiskSpace *out) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  uint64_t free_bytes = 0;
  int ok = 1;
  if (rank == 0) {
    struct statvfs sv;
    if (::statvfs(dir.c_str(), &sv) == 0) free_bytes = (uint64_t)sv.f_bavail * sv.f_frsize;
    else ok = 0;
  }
  PetscCallMPI(MPI_Bcast(&ok, 1, MPI_INT, 0, comm));
  PetscCallMPI(MPI_Bcast(&free_bytes, 1, MPI_UINT64_T, 0, comm));
  PetscCheck(ok, comm, PETSC_ERR_FILE_OPEN,
             "output directory '%s' cannot be inspected (statvfs failed): create it first or choose another one",
             dir.c_str());
  out->bytes_per_snapshot = bytes_per_snapshot;
  out->bytes_planned = bytes_per_snapshot * (uint64_t)std::max<int64_t>(snapshots_planned, 0);
  out->bytes_free = free_bytes;
  out->snapshots_that_fit = bytes_per_snapshot ? (int64_t)(free_bytes / bytes_per_snapshot) : 0;
  out->enough = out->bytes_planned <= free_bytes;
  out->message = "snapshot output in '" + dir + "': about " + human_bytes((double)bytes_per_snapshot) +
                 " per snapshot, " + std::to_string(snapshots_planned) + " planned = " +
                 human_bytes((double)out->bytes_planned) + "; " + human_bytes((double)free_bytes) + " free";
  if (!out->enough)
    out->message += ". WARNING: the disk fills after about " + std::to_string(out->snapshots_that_fit) +
                    " snapshots: write less often, to another directory, or free space";
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::io
