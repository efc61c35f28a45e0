// fluidbed-test: ranks=1,2,3 timeout=60 labels=io
// Malformed snapshot files: every one stops the reader with a message that names the file and what is wrong,
// on every rank, and nothing crashes. Each case starts from a valid snapshot and damages it with serial HDF5.
#include "fluidbed/io/snapshot.hpp"
#include "fluidbed/io/snapshot_reader.hpp"
#include "test_mixing_support.hpp"

#include <hdf5.h>
#include <unistd.h>

#include <fstream>
#include <functional>

using namespace fb::io;
using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;
using fb::testing::mixing::Held;
using fb::testing::mixing::TempDir;

namespace {

constexpr int64_t N = 24;

// A valid snapshot with gas porosity on a 6x6x6 grid.
std::string make_snapshot(const std::string &dir, const std::string &name) {
  fb::Grid grid;
  fb::Box box;
  box.hi = {1, 1, 2};
  if (grid.create(PETSC_COMM_WORLD, box, {6, 6, 6})) return "";
  Vec por;
  DMCreateGlobalVector(grid.dm(), &por);
  VecSet(por, 0.5);
  Held h;
  h.deal(N, 3);
  for (size_t i = 0; i < h.id.size(); ++i)
    for (int d = 0; d < 3; ++d) h.x[d][i] = 0.01 * h.id[i] + 0.1 * d;
  GasView gas{&grid, por, nullptr, nullptr};
  const std::string path = dir + "/" + name;
  PetscErrorCode ierr = write_snapshot(PETSC_COMM_WORLD, path, 1.5, 15, h.view(N), &gas, {{"gas_pressure", "1e5"}});
  VecDestroy(&por);
  return ierr ? "" : path;
}

// Damages the file on rank 0 with plain (serial) HDF5, then lets every rank see the result.
void damage(const std::string &path, const std::function<void(hid_t)> &fn) {
  MPI_Barrier(PETSC_COMM_WORLD);
  if (comm_rank() == 0) {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    fn(f);
    H5Fclose(f);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
}

void replace_dataset(hid_t f, const char *name, hid_t type, std::vector<hsize_t> dims, const void *data) {
  H5Ldelete(f, name, H5P_DEFAULT);
  hid_t s = H5Screate_simple((int)dims.size(), dims.data(), nullptr);
  hid_t d = H5Dcreate2(f, name, type, s, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (data) H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(d);
  H5Sclose(s);
}

// Opening must fail on every rank with a message containing the path and `what`.
void expect_open_fails(const std::string &path, const std::string &what, bool check_ids = true) {
  SnapshotReader r;
  PetscErrorCode ierr = expect_petsc_error([&] { return r.open(PETSC_COMM_WORLD, path, check_ids); });
  const std::string &m = last_error_message();
  EXPECT_TRUE(all_ranks(ierr != 0)) << "opening '" << path << "' did not fail";
  EXPECT_NE(m.find(path), std::string::npos) << m;
  EXPECT_NE(m.find(what), std::string::npos) << "expected '" << what << "' in: " << m;
}

class BadSnapshot : public ::testing::Test {
protected:
  TempDir tmp;
  std::string path;
  void SetUp() override {
    path = make_snapshot(tmp.path, "snap_000000.h5");
    ASSERT_FALSE(path.empty());
    SnapshotReader r; // the undamaged file is fine
    ASSERT_EQ(r.open(PETSC_COMM_WORLD, path), 0);
    ASSERT_EQ(r.close(), 0);
  }
};

} // namespace

TEST_F(BadSnapshot, MissingDataset) {
  damage(path, [](hid_t f) { H5Ldelete(f, "/particles/velocity", H5P_DEFAULT); });
  expect_open_fails(path, "dataset /particles/velocity is missing");
}

TEST_F(BadSnapshot, PositionsWithTwoColumns) {
  damage(path, [](hid_t f) { replace_dataset(f, "/particles/position", H5T_NATIVE_DOUBLE, {N, 2}, nullptr); });
  expect_open_fails(path, "dataset /particles/position has shape [24][2], expected [24][3]");
}

TEST_F(BadSnapshot, FewerRowsThanNParticles) {
  damage(path, [](hid_t f) { replace_dataset(f, "/particles/angular_velocity", H5T_NATIVE_DOUBLE, {N - 1, 3}, nullptr); });
  expect_open_fails(path, "dataset /particles/angular_velocity has 23 rows but the n_particles attribute says 24");
}

TEST_F(BadSnapshot, NParticlesAttributeDisagrees) {
  damage(path, [](hid_t f) {
    int64_t n = N + 1;
    hid_t a = H5Aopen(f, "n_particles", H5P_DEFAULT);
    H5Awrite(a, H5T_NATIVE_INT64, &n);
    H5Aclose(a);
  });
  expect_open_fails(path, "has 24 rows but the n_particles attribute says 25");
}

TEST_F(BadSnapshot, IdsOutOfOrderOrDuplicated) {
  std::vector<int64_t> ids(N);
  for (int64_t i = 0; i < N; ++i) ids[i] = i;
  std::swap(ids[17], ids[18]);
  damage(path, [&](hid_t f) { replace_dataset(f, "/particles/id", H5T_NATIVE_INT64, {N}, ids.data()); });
  expect_open_fails(path, "row 17 of /particles/id holds id 18");
  // Without the id check the file opens (the check is what catches it).
  SnapshotReader r;
  EXPECT_EQ(r.open(PETSC_COMM_WORLD, path, false), 0);
  EXPECT_EQ(r.close(), 0);
  // A missing id (5 appears twice, 6 never).
  for (int64_t i = 0; i < N; ++i) ids[i] = i;
  ids[6] = 5;
  damage(path, [&](hid_t f) { replace_dataset(f, "/particles/id", H5T_NATIVE_INT64, {N}, ids.data()); });
  expect_open_fails(path, "row 6 of /particles/id holds id 5");
}

TEST_F(BadSnapshot, IdsStoredAsFloats) {
  damage(path, [](hid_t f) { replace_dataset(f, "/particles/id", H5T_NATIVE_DOUBLE, {N}, nullptr); });
  expect_open_fails(path, "dataset /particles/id does not hold integers");
}

TEST_F(BadSnapshot, GasFieldOfTheWrongShape) {
  damage(path, [](hid_t f) { replace_dataset(f, "/gas/porosity", H5T_NATIVE_DOUBLE, {6, 6, 5}, nullptr); });
  expect_open_fails(path, "dataset /gas/porosity has shape [6][6][5], expected [6][6][6]");
}

TEST_F(BadSnapshot, MissingOrWrongAttributes) {
  damage(path, [](hid_t f) { H5Adelete(f, "time"); });
  expect_open_fails(path, "attribute 'time' on / is missing");
}

TEST_F(BadSnapshot, NotASnapshotFormat) {
  damage(path, [](hid_t f) {
    H5Adelete(f, "format");
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, 8);
    hid_t s = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(f, "format", t, s, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, t, "other-1");
    H5Aclose(a), H5Sclose(s), H5Tclose(t);
  });
  expect_open_fails(path, "has format 'other-1'; this reader understands 'fluidbed-snapshot-1' only");
  damage(path, [](hid_t f) { H5Adelete(f, "format"); });
  expect_open_fails(path, "has no 'format' attribute");
}

TEST_F(BadSnapshot, TruncatedFile) {
  MPI_Barrier(PETSC_COMM_WORLD);
  if (comm_rank() == 0) {
    std::ifstream in(path, std::ios::binary | std::ios::ate);
    const long size = (long)in.tellg();
    EXPECT_EQ(truncate(path.c_str(), size / 2), 0);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  expect_open_fails(path, "truncated");
}

TEST_F(BadSnapshot, NotHdf5AndMissingFile) {
  const std::string text = tmp.path + "/notes.h5";
  if (comm_rank() == 0) std::ofstream(text) << "this is not an HDF5 file\n";
  MPI_Barrier(PETSC_COMM_WORLD);
  expect_open_fails(text, "cannot be opened as an HDF5 file");
  expect_open_fails(tmp.path + "/nothing.h5", "does not exist");
}

TEST_F(BadSnapshot, ReadingOutsideTheRows) {
  SnapshotReader r;
  ASSERT_EQ(r.open(PETSC_COMM_WORLD, path), 0);
  std::vector<double> buf(3 * (N + 5));
  PetscErrorCode ierr = expect_petsc_error([&] { return r.read_positions(0, N + 5, buf.data()); });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find("lie outside its 24 rows"), std::string::npos) << last_error_message();
  ierr = expect_petsc_error([&] { return r.read_gas("pressure", 0, 1, buf.data()); });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find("has no gas field /gas/pressure"), std::string::npos) << last_error_message();
  EXPECT_EQ(r.close(), 0);
}
