#include "checkpoint_read.hpp"

#include <fstream>

#include "fluidbed/h5/h5.hpp"

namespace fb::testing {

std::vector<double> read_whole_dataset(const std::string &path, const std::string &name, int width) {
  fb::h5::File f;
  PetscCallAbort(PETSC_COMM_SELF, f.open_read(PETSC_COMM_SELF, path));
  std::vector<hsize_t> dims;
  H5T_class_t cls;
  PetscCallAbort(PETSC_COMM_SELF, fb::h5::dataset_shape(f, name, &dims, &cls));
  size_t n = 1;
  for (auto d : dims) n *= d;
  std::vector<double> v(n);
  if (dims.size() == 3)
    PetscCallAbort(PETSC_COMM_SELF, fb::h5::read_block(f, name, {dims[0], dims[1], dims[2]}, 1, {0, 0, 0},
                                                           {dims[0], dims[1], dims[2]}, v.data()));
  else PetscCallAbort(PETSC_COMM_SELF, fb::h5::read_rows(f, name, width, 0, (int64_t)dims[0], v.data()));
  return v;
}

std::vector<double> read_particle_state(const std::string &path, int *width) {
  struct Column {
    const char *name;
    int width;
  };
  const Column fixed[] = {{"position", 3}, {"velocity", 3},           {"angular_velocity", 3}, {"force", 3},
                          {"torque", 3},   {"reference_position", 3}, {"wall_spring", 9}};
  const Column held[] = {{"held_gas/velocity", 3}, {"held_gas/pressure_gradient_force", 3},
                         {"held_gas/drag_coefficients", 2}};
  std::vector<Column> cols(std::begin(fixed), std::end(fixed));
  {
    fb::h5::File f;
    PetscCallAbort(PETSC_COMM_SELF, f.open_read(PETSC_COMM_SELF, path));
    if (fb::h5::link_exists(f, "/particles/held_gas")) cols.insert(cols.end(), std::begin(held), std::end(held));
  }
  int W = 0;
  for (const auto &c : cols) W += c.width;
  std::vector<double> rows;
  int c0 = 0;
  for (const auto &c : cols) {
    const auto v = read_whole_dataset(path, std::string("/particles/") + c.name, c.width);
    const size_t n = v.size() / c.width;
    rows.resize(n * W);
    for (size_t i = 0; i < n; ++i)
      for (int k = 0; k < c.width; ++k) rows[i * W + c0 + k] = v[i * c.width + k];
    c0 += c.width;
  }
  if (width) *width = W;
  return rows;
}

std::string latest_checkpoint(const std::string &dir) {
  std::ifstream in(dir + "/checkpoint.latest");
  std::string s;
  in >> s;
  return dir + "/" + s;
}

} // namespace fb::testing
