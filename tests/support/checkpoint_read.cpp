#include "checkpoint_read.hpp"

#include <fstream>

#include "fluidbed/io/h5.hpp"

namespace fb::testing {

std::vector<double> read_whole_dataset(const std::string &path, const std::string &name, int width) {
  fb::io::h5::File f;
  PetscCallAbort(PETSC_COMM_SELF, f.open_read(PETSC_COMM_SELF, path));
  std::vector<hsize_t> dims;
  H5T_class_t cls;
  PetscCallAbort(PETSC_COMM_SELF, fb::io::h5::dataset_shape(f, name, &dims, &cls));
  size_t n = 1;
  for (auto d : dims) n *= d;
  std::vector<double> v(n);
  if (dims.size() == 3)
    PetscCallAbort(PETSC_COMM_SELF, fb::io::h5::read_block(f, name, {dims[0], dims[1], dims[2]}, 1, {0, 0, 0},
                                                           {dims[0], dims[1], dims[2]}, v.data()));
  else PetscCallAbort(PETSC_COMM_SELF, fb::io::h5::read_rows(f, name, width, 0, (int64_t)dims[0], v.data()));
  return v;
}

std::string latest_checkpoint(const std::string &dir) {
  std::ifstream in(dir + "/checkpoint.latest");
  std::string s;
  in >> s;
  return dir + "/" + s;
}

} // namespace fb::testing
