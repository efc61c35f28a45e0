#include "fluidbed/io/snapshot_reader.hpp"

#include "fluidbed/core/collective.hpp"
#include "fluidbed/io/snapshot.hpp"

#include <cmath>
#include <cstdio>

namespace fb::io {

bool SnapshotInfo::parameter(const std::string &key, std::string *value) const {
  for (const auto &kv : parameters)
    if (kv.first == key) {
      if (value) *value = kv.second;
      return true;
    }
  if (value) value->clear();
  return false;
}

std::pair<int, int> z_slab(int nz, int rank, int size) {
  IdRange r = id_range(nz, rank, size);
  return {(int)r.begin, (int)r.end};
}

namespace {
const char *kParticleSets[] = {"position", "velocity", "angular_velocity"};
const char *kGasSets[] = {"porosity", "pressure", "velocity"};
} // namespace

PetscErrorCode SnapshotReader::open(MPI_Comm comm, const std::string &path, bool check_ids) {
  PetscFunctionBeginUser;
  info_ = SnapshotInfo();
  info_.path = path;
  PetscCall(file_.open_read(comm, path));
  const char *p = path.c_str();
  h5::File &f = file_;

  PetscCheck(h5::has_attribute(f, "/", "format"), comm, PETSC_ERR_FILE_UNEXPECTED,
             "snapshot '%s' has no 'format' attribute: it is not a fluidbed snapshot (expected format = '%s')", p,
             kSnapshotFormat);
  std::string format;
  PetscCall(h5::read_attribute(f, "/", "format", &format));
  PetscCheck(format == kSnapshotFormat, comm, PETSC_ERR_FILE_UNEXPECTED,
             "snapshot '%s' has format '%s'; this reader understands '%s' only", p, format.c_str(),
             kSnapshotFormat);

  PetscCall(h5::read_attribute(f, "/", "time", &info_.time, 1));
  PetscCheck(std::isfinite(info_.time), comm, PETSC_ERR_FILE_UNEXPECTED, "snapshot '%s': attribute time is %g", p,
             info_.time);
  PetscCall(h5::read_attribute(f, "/", "step", &info_.step, 1));
  PetscCall(h5::read_attribute(f, "/", "n_particles", &info_.n_particles, 1));
  PetscCheck(info_.n_particles >= 0, comm, PETSC_ERR_FILE_UNEXPECTED,
             "snapshot '%s': attribute n_particles is negative (%lld)", p, (long long)info_.n_particles);
  PetscCall(h5::read_attribute(f, "/", "domain_lo", info_.domain_lo.data(), 3));
  PetscCall(h5::read_attribute(f, "/", "domain_hi", info_.domain_hi.data(), 3));
  for (int d = 0; d < 3; ++d)
    PetscCheck(info_.domain_hi[d] > info_.domain_lo[d], comm, PETSC_ERR_FILE_UNEXPECTED,
               "snapshot '%s': domain_hi[%d] = %g is not above domain_lo[%d] = %g", p, d, info_.domain_hi[d], d,
               info_.domain_lo[d]);
  // The particles' walls: both attributes or neither (older files); inside the box, lo below hi.
  const bool has_plo = h5::has_attribute(f, "/", "particles_lo"), has_phi = h5::has_attribute(f, "/", "particles_hi");
  PetscCheck(has_plo == has_phi, comm, PETSC_ERR_FILE_UNEXPECTED,
             "snapshot '%s' has attribute %s but not %s: the particles' walls are written as a pair", p,
             has_plo ? "particles_lo" : "particles_hi", has_plo ? "particles_hi" : "particles_lo");
  info_.has_particle_box = has_plo;
  info_.particles_lo = info_.domain_lo, info_.particles_hi = info_.domain_hi;
  if (has_plo) {
    PetscCall(h5::read_attribute(f, "/", "particles_lo", info_.particles_lo.data(), 3));
    PetscCall(h5::read_attribute(f, "/", "particles_hi", info_.particles_hi.data(), 3));
    for (int d = 0; d < 3; ++d) {
      const double lo = info_.particles_lo[d], hi = info_.particles_hi[d];
      const double slack = 1e-9 * (info_.domain_hi[d] - info_.domain_lo[d]);
      PetscCheck(std::isfinite(lo) && std::isfinite(hi) && hi > lo && lo >= info_.domain_lo[d] - slack &&
                     hi <= info_.domain_hi[d] + slack,
                 comm, PETSC_ERR_FILE_UNEXPECTED,
                 "snapshot '%s': particles_lo[%d] = %g, particles_hi[%d] = %g do not form an interval inside the "
                 "domain [%g, %g]",
                 p, d, lo, d, hi, info_.domain_lo[d], info_.domain_hi[d]);
    }
  }
  PetscCall(h5::read_attribute(f, "/", "grid_cells", info_.grid_cells.data(), 3));
  for (int d = 0; d < 3; ++d)
    PetscCheck(info_.grid_cells[d] >= 0, comm, PETSC_ERR_FILE_UNEXPECTED, "snapshot '%s': grid_cells[%d] = %d", p,
               d, info_.grid_cells[d]);

  PetscCheck(h5::link_exists(f, "/parameters"), comm, PETSC_ERR_FILE_UNEXPECTED,
             "snapshot '%s': group /parameters is missing", p);
  PetscCall(h5::read_string_attributes(f, "/parameters", &info_.parameters));

  // Particle datasets: all present, [N] / [N][3], numbers of the right kind, N = n_particles.
  const std::string N = std::to_string(info_.n_particles);
  for (int k = -1; k < 3; ++k) {
    const std::string name = k < 0 ? "/particles/id" : std::string("/particles/") + kParticleSets[k];
    PetscCheck(h5::link_exists(f, name), comm, PETSC_ERR_FILE_UNEXPECTED, "snapshot '%s': dataset %s is missing", p,
               name.c_str());
    std::vector<hsize_t> dims;
    H5T_class_t cls;
    PetscCall(h5::dataset_shape(f, name, &dims, &cls));
    const bool ok_shape = k < 0 ? dims.size() == 1 : (dims.size() == 2 && dims[1] == 3);
    PetscCheck(ok_shape, comm, PETSC_ERR_FILE_UNEXPECTED, "snapshot '%s': dataset %s has shape %s, expected %s", p,
               name.c_str(), h5::shape_text(dims).c_str(), (k < 0 ? "[" + N + "]" : "[" + N + "][3]").c_str());
    PetscCheck((int64_t)dims[0] == info_.n_particles, comm, PETSC_ERR_FILE_UNEXPECTED,
               "snapshot '%s': dataset %s has %llu rows but the n_particles attribute says %lld", p, name.c_str(),
               (unsigned long long)dims[0], (long long)info_.n_particles);
    PetscCheck(cls == (k < 0 ? H5T_INTEGER : H5T_FLOAT), comm, PETSC_ERR_FILE_UNEXPECTED,
               "snapshot '%s': dataset %s does not hold %s", p, name.c_str(),
               k < 0 ? "integers" : "floating-point numbers");
  }

  // Gas datasets: optional, but when present they must match grid_cells.
  bool *has[3] = {&info_.has_porosity, &info_.has_pressure, &info_.has_velocity};
  const auto &c = info_.grid_cells;
  for (int k = 0; k < 3; ++k) {
    const std::string name = std::string("/gas/") + kGasSets[k];
    *has[k] = h5::link_exists(f, name);
    if (!*has[k]) continue;
    std::vector<hsize_t> dims, expect{(hsize_t)c[2], (hsize_t)c[1], (hsize_t)c[0]};
    if (k == 2) expect.push_back(3);
    H5T_class_t cls;
    PetscCall(h5::dataset_shape(f, name, &dims, &cls));
    PetscCheck(c[0] > 0 && c[1] > 0 && c[2] > 0, comm, PETSC_ERR_FILE_UNEXPECTED,
               "snapshot '%s': dataset %s is present but grid_cells is %d %d %d", p, name.c_str(), c[0], c[1], c[2]);
    PetscCheck(dims == expect, comm, PETSC_ERR_FILE_UNEXPECTED,
               "snapshot '%s': dataset %s has shape %s, expected %s ([nz][ny][nx] from grid_cells = %d %d %d)", p,
               name.c_str(), h5::shape_text(dims).c_str(), h5::shape_text(expect).c_str(), c[0], c[1], c[2]);
    PetscCheck(cls == H5T_FLOAT, comm, PETSC_ERR_FILE_UNEXPECTED,
               "snapshot '%s': dataset %s does not hold floating-point numbers", p, name.c_str());
  }
  if (check_ids) PetscCall(validate_ids());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SnapshotReader::close() {
  PetscFunctionBeginUser;
  PetscCall(file_.close());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SnapshotReader::validate_ids() {
  PetscFunctionBeginUser;
  PetscMPIInt rank, size;
  PetscCallMPI(MPI_Comm_rank(comm(), &rank));
  PetscCallMPI(MPI_Comm_size(comm(), &size));
  IdRange r = id_range(info_.n_particles, rank, size);
  std::vector<int64_t> ids(r.size());
  PetscCall(read_ids(r.begin, r.end, ids.data()));
  int64_t bad_row = INT64_MAX, bad_id = 0;
  for (int64_t i = 0; i < r.size(); ++i)
    if (ids[i] != r.begin + i) {
      bad_row = r.begin + i, bad_id = ids[i];
      break;
    }
  const std::string msg =
      bad_row == INT64_MAX
          ? ""
          : format_message("snapshot '%s': row %lld of /particles/id holds id %lld; the format requires ids 0..%lld in "
                           "order (row i holds id i), so a particle is missing, duplicated or out of order",
                           info_.path.c_str(), (long long)bad_row, (long long)bad_id, (long long)info_.n_particles - 1);
  PetscCall(collective_check(comm(), bad_row == INT64_MAX, bad_row, msg, PETSC_ERR_FILE_UNEXPECTED)); // first row
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SnapshotReader::read_particles(const std::string &name, int64_t begin, int64_t end, double *out) {
  PetscFunctionBeginUser;
  PetscCall(h5::read_rows(file_, "/particles/" + name, 3, begin, end - begin, out));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SnapshotReader::read_ids(int64_t begin, int64_t end, int64_t *ids) {
  PetscFunctionBeginUser;
  PetscCall(h5::read_rows(file_, "/particles/id", 0, begin, end - begin, ids));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode SnapshotReader::read_gas(const std::string &name, int z0, int z1, double *out) {
  PetscFunctionBeginUser;
  bool has = name == "porosity" ? info_.has_porosity
             : name == "pressure" ? info_.has_pressure
             : name == "velocity" ? info_.has_velocity
                                  : false;
  PetscCheck(has, comm(), PETSC_ERR_FILE_UNEXPECTED, "snapshot '%s' has no gas field /gas/%s", info_.path.c_str(),
             name.c_str());
  const auto &c = info_.grid_cells;
  h5::Box3 global{(hsize_t)c[2], (hsize_t)c[1], (hsize_t)c[0]};
  h5::Box3 lo{(hsize_t)z0, 0, 0}, count{(hsize_t)(z1 - z0), (hsize_t)c[1], (hsize_t)c[0]};
  PetscCall(h5::read_block(file_, "/gas/" + name, global, name == "velocity" ? 3 : 1, lo, count, out));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::io
