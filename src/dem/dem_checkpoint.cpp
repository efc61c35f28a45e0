// The DEM's group of a checkpoint (format fluidbed-checkpoint-2): save_state()'s rows as named datasets.
#include <algorithm>
#include <bit>

#include "fluidbed/dem/dem_system.hpp"
#include "fluidbed/h5/h5.hpp"

namespace fb::dem {

namespace {

// The columns of a state row, in save_state()'s order, each a dataset [N][width] of the group.
struct Column {
  const char *name;
  int width;
  const char *unit;
  const char *meaning;
};
constexpr Column kColumns[] = {
    {"position", 3, "m", "centre (x, y, z)"},
    {"velocity", 3, "m/s", "velocity"},
    {"angular_velocity", 3, "rad/s", "angular velocity"},
    {"force", 3, "N", "force of the last evaluation (gravity, contacts, the held gas force)"},
    {"torque", 3, "N m", "torque of the last evaluation"},
    {"reference_position", 3, "m", "centre at the last neighbour-list rebuild (ownership, ordering, skin check)"},
    {"wall_spring", 9, "m", "tangential spring of the contact with the x, y and z walls, 3 components each"},
};
constexpr int kFixedWidth = 27; // the columns above: state_width() without the held gas data
// The held gas data (ParticleStore::fluid, filled by the coupling at every flow step), in its order.
constexpr Column kHeldGas[] = {
    {"velocity", 3, "m/s", "interstitial gas velocity at the particle"},
    {"pressure_gradient_force", 3, "N", "-V grad p on the particle"},
    {"drag_coefficients", 2, "kg/s, kg/m", "c0, c1 of V beta/(1 - eps) = c0 + c1 |u - v|"},
};
constexpr int kHeldGasWidth = 8;
static_assert(ParticleStore::kFluidFields == kHeldGasWidth, "the checkpoint names every held gas field");

constexpr int width_of(const Column *c, int n) { return n == 0 ? 0 : c->width + width_of(c + 1, n - 1); }
static_assert(width_of(kColumns, 7) == kFixedWidth && width_of(kHeldGas, 3) == kHeldGasWidth);

// Columns [c0, c0 + width) of n rows of W values.
void columns(const double *rows, int64_t n, int W, int c0, int width, std::vector<double> &out) {
  out.resize((size_t)n * width);
  for (int64_t i = 0; i < n; ++i) std::copy_n(rows + i * W + c0, width, out.data() + i * width);
}

PetscErrorCode write_columns(const h5::File &f, const std::string &group, const Column *cols, int n_cols,
                             int64_t N, int64_t row0, int64_t n, const double *rows, int W, int c0) {
  PetscFunctionBeginUser;
  std::vector<double> buf;
  for (int k = 0; k < n_cols; ++k) {
    columns(rows, n, W, c0, cols[k].width, buf);
    const std::string path = group + "/" + cols[k].name;
    PetscCall(h5::write_rows(f, path, N, cols[k].width, row0, n, buf.data()));
    PetscCall(h5::write_attribute(f, path, "unit", std::string(cols[k].unit)));
    PetscCall(h5::write_attribute(f, path, "meaning", std::string(cols[k].meaning)));
    c0 += cols[k].width;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode read_columns(const h5::File &f, const std::string &group, const Column *cols, int n_cols,
                            int64_t row0, int64_t n, double *rows, int W, int c0) {
  PetscFunctionBeginUser;
  std::vector<double> buf;
  for (int k = 0; k < n_cols; ++k) {
    buf.resize((size_t)n * cols[k].width);
    PetscCall(h5::read_rows(f, group + "/" + cols[k].name, cols[k].width, row0, n, buf.data()));
    for (int64_t i = 0; i < n; ++i) std::copy_n(buf.data() + i * cols[k].width, cols[k].width, rows + i * W + c0);
    c0 += cols[k].width;
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

PetscErrorCode DemSystem::save(const h5::File &f, const std::string &group, int64_t n_global, int64_t row0,
                               int64_t n, const double *rows, const int64_t *rec_count, const double *recs) const {
  PetscFunctionBeginUser;
  const int W = state_width();
  PetscCall(h5::create_group(f, group));
  PetscCall(h5::write_attribute(f, group, "count", &n_global, 1));
  std::vector<int64_t> ids((size_t)n);
  for (int64_t i = 0; i < n; ++i) ids[i] = row0 + i;
  PetscCall(h5::write_rows(f, group + "/id", n_global, 0, row0, n, ids.data()));
  PetscCall(write_columns(f, group, kColumns, 7, n_global, row0, n, rows, W, 0));
  if (W > kFixedWidth) {
    const std::string held = group + "/held_gas";
    PetscCall(h5::create_group(f, held));
    PetscCall(write_columns(f, held, kHeldGas, 3, n_global, row0, n, rows, W, kFixedWidth));
  }
  // the contacts seen from each particle: ragged records (count, offset) with the partner's id and the spring
  int64_t total = 0;
  for (int64_t i = 0; i < n; ++i) total += rec_count[i];
  std::vector<int64_t> partner((size_t)total);
  std::vector<double> spring((size_t)total * 3);
  for (int64_t r = 0; r < total; ++r) {
    partner[r] = std::bit_cast<int64_t>(recs[r * kRecordWidth]);
    std::copy_n(recs + r * kRecordWidth + 1, 3, spring.data() + 3 * r);
  }
  const std::string c = group + "/contacts";
  int64_t first = 0, all = 0;
  PetscCall(h5::write_ragged(f, c, n_global, row0, n, rec_count, 3, spring.data(), "spring", &first));
  PetscCallMPI(MPI_Allreduce(&total, &all, 1, MPI_INT64_T, MPI_SUM, f.comm()));
  PetscCall(h5::write_rows(f, c + "/partner", all, 0, first, total, partner.data()));
  PetscCall(h5::write_attribute(f, c, "meaning",
                                std::string("the contacts of particle i as seen from it: count[i] records from "
                                            "offset[i], each the partner's id and the tangential spring [m]")));
  PetscCall(h5::write_attribute(f, c + "/spring", "unit", std::string("m")));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemSystem::load(const h5::File &f, const std::string &group, int64_t row0, int64_t n,
                               std::vector<double> *rows, std::vector<int64_t> *rec_count, std::vector<double> *recs,
                               bool *had_held_gas) const {
  PetscFunctionBeginUser;
  const int W = state_width();
  rows->assign((size_t)n * W, 0.0);
  std::vector<int64_t> ids((size_t)n);
  PetscCall(h5::read_rows(f, group + "/id", 0, row0, n, ids.data()));
  int64_t bad = -1;
  for (int64_t i = 0; i < n && bad < 0; ++i)
    if (ids[i] != row0 + i) bad = row0 + i;
  PetscCall(h5::collective_check(f.comm(), bad < 0,
                                 "HDF5 file '" + f.path() + "': " + group + "/id is not 0 ... N-1 in order (row " +
                                     std::to_string(bad) + "): the file is damaged"));
  PetscCall(read_columns(f, group, kColumns, 7, row0, n, rows->data(), W, 0));
  *had_held_gas = h5::link_exists(f, group + "/held_gas");
  if (*had_held_gas && W > kFixedWidth)
    PetscCall(read_columns(f, group + "/held_gas", kHeldGas, 3, row0, n, rows->data(), W, kFixedWidth));
  const std::string c = group + "/contacts";
  std::vector<double> spring;
  PetscCall(h5::read_ragged(f, c, row0, n, 3, rec_count, &spring, "spring"));
  const size_t total = spring.size() / 3;
  int64_t first;
  PetscCall(h5::ragged_first_record(f, c, row0, n, &first));
  std::vector<int64_t> partner(total);
  PetscCall(h5::read_rows(f, c + "/partner", 0, first, (int64_t)total, partner.data()));
  recs->resize(total * kRecordWidth);
  for (size_t r = 0; r < total; ++r) {
    (*recs)[r * kRecordWidth] = std::bit_cast<double>(partner[r]);
    std::copy_n(spring.data() + 3 * r, 3, recs->data() + r * kRecordWidth + 1);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::dem
