// fluidbed-test: ranks=1,2,3 timeout=120 labels=io
// Snapshot writer round trip: random particles scattered over the ranks in random order are written and read
// back in id order, bitwise; gas fields on a DMDA come back in C order [nz][ny][nx]; the id check names a
// duplicated and a missing id; the generic row, ragged and redistribution helpers keep their promises.
#include "fluidbed/core/grid.hpp"
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/core/redistribute.hpp"
#include "fluidbed/io/snapshot.hpp"
#include "fluidbed/io/snapshot_reader.hpp"
#include "test_util.hpp"

#include <hdf5.h>
#include <petscdmda.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <numeric>
#include <random>
#include <sstream>

using namespace fb::io;
using namespace fb; // IdRange, check_particle_ids (core/redistribute.hpp)
using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::comm_size;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;

namespace {

uint64_t mix(uint64_t z) { // splitmix64: deterministic "random" values from an id
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
double value(int64_t id, int k) { // a full-mantissa double in (-1, 1) for component k of particle id
  uint64_t h = mix((uint64_t)id * 16 + k);
  return ((double)(h >> 11) / 9007199254740992.0) * 2.0 - 1.0;
}

// A directory that every rank names the same way, removed at the end.
struct TempDir {
  std::string path;
  TempDir() {
    char buf[64] = "/tmp/fluidbed_io_XXXXXX";
    if (comm_rank() == 0 && !mkdtemp(buf)) buf[0] = 0;
    MPI_Bcast(buf, sizeof buf, MPI_CHAR, 0, PETSC_COMM_WORLD);
    path = buf;
  }
  ~TempDir() {
    MPI_Barrier(PETSC_COMM_WORLD);
    if (comm_rank() == 0 && !path.empty()) {
      int rc = std::system(("rm -rf " + path).c_str());
      (void)rc;
    }
  }
};

// The particles of this rank: ids assigned to ranks by a hash, then shuffled.
struct Scatter {
  std::vector<int64_t> id;
  std::vector<double> x[3], v[3], w[3];
  ParticleView view(int64_t n) const {
    ParticleView p;
    p.n_global = n;
    p.n_local = (int64_t)id.size();
    p.id = id.data();
    for (int d = 0; d < 3; ++d) p.x[d] = x[d].data(), p.v[d] = v[d].data(), p.w[d] = w[d].data();
    return p;
  }
};
Scatter scatter(int64_t n, unsigned seed) {
  Scatter s;
  const int P = comm_size(), r = comm_rank();
  for (int64_t i = 0; i < n; ++i)
    if ((int)(mix((uint64_t)i ^ seed) % P) == r) s.id.push_back(i);
  std::mt19937 rng(seed + 101 * r);
  std::shuffle(s.id.begin(), s.id.end(), rng);
  for (int d = 0; d < 3; ++d) {
    s.x[d].resize(s.id.size()), s.v[d].resize(s.id.size()), s.w[d].resize(s.id.size());
    for (size_t k = 0; k < s.id.size(); ++k)
      s.x[d][k] = value(s.id[k], d), s.v[d][k] = value(s.id[k], 3 + d), s.w[d][k] = value(s.id[k], 6 + d);
  }
  return s;
}

double gas_value(int field, int i, int j, int k, int c) { return field * 1000.0 + c * 100.0 + k + 0.01 * j + 1e-4 * i; }

PetscErrorCode fill_field(DM da, Vec v, int field) {
  PetscFunctionBeginUser;
  PetscInt xs, ys, zs, xm, ym, zm, dof;
  PetscCall(DMDAGetCorners(da, &xs, &ys, &zs, &xm, &ym, &zm));
  PetscCall(DMDAGetInfo(da, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, &dof, nullptr, nullptr,
                        nullptr, nullptr, nullptr));
  PetscScalar *a;
  PetscCall(VecGetArray(v, &a));
  size_t at = 0;
  for (PetscInt k = zs; k < zs + zm; ++k)
    for (PetscInt j = ys; j < ys + ym; ++j)
      for (PetscInt i = xs; i < xs + xm; ++i)
        for (PetscInt c = 0; c < dof; ++c) a[at++] = gas_value(field, i, j, k, c);
  PetscCall(VecRestoreArray(v, &a));
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::string slurp(const std::string &path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

} // namespace

class SnapshotRoundTrip : public ::testing::TestWithParam<int64_t> {};

TEST_P(SnapshotRoundTrip, ParticlesAndGasBitwise) {
  const int64_t N = GetParam();
  TempDir tmp;
  ASSERT_FALSE(tmp.path.empty());
  fb::Grid grid;
  fb::Box box;
  box.lo = {-0.01, 0.0, 0.0};
  box.hi = {0.015, 0.02, 0.04};
  ASSERT_EQ(grid.create(PETSC_COMM_WORLD, box, {6, 5, 4}), 0);
  DM da3;
  ASSERT_EQ(DMDACreateCompatibleDMDA(grid.dm(), 3, &da3), 0);
  Vec por, pres, vel;
  ASSERT_EQ(DMCreateGlobalVector(grid.dm(), &por), 0);
  ASSERT_EQ(DMCreateGlobalVector(grid.dm(), &pres), 0);
  ASSERT_EQ(DMCreateGlobalVector(da3, &vel), 0);
  ASSERT_EQ(fill_field(grid.dm(), por, 1), 0);
  ASSERT_EQ(fill_field(grid.dm(), pres, 2), 0);
  ASSERT_EQ(fill_field(da3, vel, 3), 0);

  SnapshotSeries series;
  ASSERT_EQ(series.open(PETSC_COMM_WORLD, tmp.path + "/out"), 0);
  Scatter s = scatter(N, 7);
  GasView gas{&grid, por, pres, vel};
  ParamList params{{"gas_pressure", "1e5"}, {"dem_diameter", "0.0005"}, {"case", "round trip"}};
  std::string path;
  ASSERT_EQ(series.write(0.125, 1250, s.view(N), &gas, params, &path), 0);
  // A second snapshot with a different scatter and only the porosity: the XDMF lists both.
  Scatter s2 = scatter(N, 99);
  GasView gas2{&grid, por, nullptr, nullptr};
  ASSERT_EQ(series.write(0.25, 2500, s2.view(N), &gas2, params), 0);
  EXPECT_EQ(path, tmp.path + "/out/snap_000000.h5");

  SnapshotReader rd;
  ASSERT_EQ(rd.open(PETSC_COMM_WORLD, path), 0); // includes the id-order check
  const SnapshotInfo &info = rd.info();
  EXPECT_EQ(info.time, 0.125);
  EXPECT_EQ(info.step, 1250);
  EXPECT_EQ(info.n_particles, N);
  EXPECT_EQ(info.domain_lo, box.lo);
  EXPECT_EQ(info.domain_hi, box.hi);
  EXPECT_EQ(info.grid_cells, (std::array<int, 3>{6, 5, 4}));
  EXPECT_TRUE(info.has_porosity && info.has_pressure && info.has_velocity);
  std::string pv;
  EXPECT_TRUE(info.parameter("gas_pressure", &pv));
  EXPECT_EQ(pv, "1e5");
  EXPECT_TRUE(info.parameter("case", &pv));
  EXPECT_EQ(pv, "round trip");

  // Every rank reads a range that differs from the writer's partition: the rank's id range shifted by one third.
  const int P = comm_size(), r = comm_rank();
  IdRange mine = id_range(N, r, P);
  int64_t b = std::min<int64_t>(N, mine.begin + mine.size() / 3), e = std::min<int64_t>(N, b + mine.size());
  std::vector<double> got((size_t)(e - b) * 3);
  bool ok = true;
  const char *sets[3] = {"position", "velocity", "angular_velocity"};
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(rd.read_particles(sets[k], b, e, got.data()), 0);
    for (int64_t i = b; i < e; ++i)
      for (int d = 0; d < 3; ++d) {
        double want = value(i, 3 * k + d);
        ok = ok && std::memcmp(&want, &got[(size_t)(i - b) * 3 + d], sizeof(double)) == 0;
      }
  }
  EXPECT_TRUE(all_ranks(ok)) << "particle data did not come back bitwise in id order";

  // Gas: each rank a slab of z-planes, compared with the analytic fill in C order [z][y][x](c).
  auto [z0, z1] = z_slab(4, r, P);
  std::vector<double> slab((size_t)(z1 - z0) * 5 * 6 * 3);
  ok = true;
  for (int field = 1; field <= 3; ++field) {
    const char *name = field == 1 ? "porosity" : field == 2 ? "pressure" : "velocity";
    const int dof = field == 3 ? 3 : 1;
    ASSERT_EQ(rd.read_gas(name, z0, z1, slab.data()), 0);
    size_t at = 0;
    for (int k = z0; k < z1; ++k)
      for (int j = 0; j < 5; ++j)
        for (int i = 0; i < 6; ++i)
          for (int c = 0; c < dof; ++c) ok = ok && slab[at++] == gas_value(field, i, j, k, c);
  }
  EXPECT_TRUE(all_ranks(ok)) << "gas fields did not come back in [nz][ny][nx] order";
  ASSERT_EQ(rd.close(), 0);

  SnapshotReader rd2;
  ASSERT_EQ(rd2.open(PETSC_COMM_WORLD, tmp.path + "/out/snap_000001.h5"), 0);
  EXPECT_TRUE(rd2.info().has_porosity);
  EXPECT_FALSE(rd2.info().has_pressure || rd2.info().has_velocity);
  ASSERT_EQ(rd2.close(), 0);

  // XDMF: both snapshots in the particle file, the gas file a 3DCoRectMesh with node dimensions z y x.
  if (r == 0) {
    std::string px = slurp(tmp.path + "/out/particles.xmf"), gx = slurp(tmp.path + "/out/gas.xmf");
    EXPECT_NE(px.find("snap_000000.h5:/particles/position"), std::string::npos);
    EXPECT_NE(px.find("snap_000001.h5:/particles/velocity"), std::string::npos);
    EXPECT_NE(px.find("NumberOfElements=\"" + std::to_string(N) + "\""), std::string::npos);
    EXPECT_NE(px.find("<Time Value=\"0.25\"/>"), std::string::npos);
    EXPECT_NE(gx.find("TopologyType=\"3DCoRectMesh\" Dimensions=\"5 6 7\""), std::string::npos);
    EXPECT_NE(gx.find("snap_000000.h5:/gas/velocity"), std::string::npos);
    EXPECT_NE(gx.find("Dimensions=\"4 5 6 3\""), std::string::npos);
    EXPECT_EQ(gx.find("snap_000001.h5:/gas/pressure"), std::string::npos);
    EXPECT_EQ(access((tmp.path + "/out/snap_000000.h5.part").c_str(), F_OK), -1);
  }

  // Restart: a series reopened at index 2 lists the two existing snapshots again.
  SnapshotSeries again;
  ASSERT_EQ(again.open(PETSC_COMM_WORLD, tmp.path + "/out", 2), 0);
  EXPECT_EQ(again.entries().size(), 2u);
  EXPECT_EQ(again.next_index(), 2);

  VecDestroy(&por);
  VecDestroy(&pres);
  VecDestroy(&vel);
  DMDestroy(&da3);
}

// 1000 particles; 2 particles (fewer than ranks at np3: a rank owns no id); 0 particles.
INSTANTIATE_TEST_SUITE_P(Sizes, SnapshotRoundTrip, ::testing::Values<int64_t>(1000, 2, 0));

TEST(ParticleIds, DuplicatedAndMissingIdsAreNamed) {
  const int64_t N = 60;
  Scatter s = scatter(N, 3);
  ASSERT_EQ(check_particle_ids(PETSC_COMM_WORLD, N, (int64_t)s.id.size(), s.id.data()), 0);

  // Particle 17 copied onto the rank that holds 41, replacing 41: 17 twice, 41 missing.
  std::vector<int64_t> bad = s.id;
  for (auto &id : bad)
    if (id == 41) id = 17;
  PetscErrorCode ierr = expect_petsc_error([&] {
    return check_particle_ids(PETSC_COMM_WORLD, N, (int64_t)bad.size(), bad.data(), "output at step 7");
  });
  EXPECT_NE(ierr, 0);
  const std::string &m = last_error_message();
  EXPECT_NE(m.find("output at step 7"), std::string::npos) << m;
  EXPECT_NE(m.find("first missing id 41"), std::string::npos) << m;
  EXPECT_NE(m.find("first duplicated id 17 (held 2 times)"), std::string::npos) << m;

  // One particle dropped: the totals and the missing id are named.
  std::vector<int64_t> fewer;
  for (auto id : s.id)
    if (id != 5) fewer.push_back(id);
  ierr = expect_petsc_error(
      [&] { return check_particle_ids(PETSC_COMM_WORLD, N, (int64_t)fewer.size(), fewer.data()); });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find("the ranks hold 59 particles"), std::string::npos) << last_error_message();
  EXPECT_NE(last_error_message().find("first missing id 5"), std::string::npos) << last_error_message();

  // An id beyond N.
  std::vector<int64_t> out = s.id;
  for (auto &id : out)
    if (id == 0) id = 1000;
  ierr = expect_petsc_error([&] { return check_particle_ids(PETSC_COMM_WORLD, N, (int64_t)out.size(), out.data()); });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find("outside 0..59, e.g. 1000"), std::string::npos) << last_error_message();
}

TEST(ParticleIds, WriterStopsOnDuplicateNamingTheFile) {
  TempDir tmp;
  const int64_t N = 30;
  Scatter s = scatter(N, 5);
  for (auto &id : s.id)
    if (id == 29) id = 3;
  fb::Box box;
  box.hi = {1, 1, 1};
  const std::string path = tmp.path + "/snap_000000.h5";
  PetscErrorCode ierr = expect_petsc_error([&] {
    return write_snapshot(PETSC_COMM_WORLD, path, 0.0, 0, s.view(N), nullptr, {}, &box);
  });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find(path), std::string::npos) << last_error_message();
  EXPECT_NE(last_error_message().find("first missing id 29"), std::string::npos) << last_error_message();
  EXPECT_NE(last_error_message().find("first duplicated id 3"), std::string::npos) << last_error_message();
}

TEST(Redistribute, RowsAndVariableLengthRecordsArriveInIdOrder) {
  const int64_t N = 257;
  Scatter s = scatter(N, 11);
  const int W = 2, RW = 4;
  std::vector<double> rows, recs;
  std::vector<int64_t> counts;
  for (int64_t id : s.id) {
    rows.push_back((double)id), rows.push_back(-(double)id);
    int64_t c = id % 5; // 0..4 records: contact partners, say
    counts.push_back(c);
    for (int64_t q = 0; q < c; ++q)
      for (int k = 0; k < RW; ++k) recs.push_back(id * 100.0 + q * 10 + k);
  }
  PayloadIn in;
  in.n_local = (int64_t)s.id.size();
  in.id = s.id.data();
  in.width = W;
  in.rows = rows.data();
  in.record_width = RW;
  in.record_count = counts.data();
  in.records = recs.data();
  PayloadOut out;
  ASSERT_EQ(redistribute_by_id(PETSC_COMM_WORLD, N, in, &out), 0);
  IdRange mine = id_range(N, comm_rank(), comm_size());
  bool ok = out.range.begin == mine.begin && out.range.end == mine.end;
  for (int64_t k = 0; ok && k < mine.size(); ++k) {
    const int64_t id = mine.begin + k;
    ok = out.rows[2 * k] == (double)id && out.rows[2 * k + 1] == -(double)id && out.record_count[k] == id % 5;
    for (int64_t q = 0; ok && q < id % 5; ++q)
      for (int c = 0; c < RW; ++c)
        ok = ok && out.records[(size_t)(out.record_offset[k] + q) * RW + c] == id * 100.0 + q * 10 + c;
  }
  EXPECT_TRUE(all_ranks(ok));

  // The same records written as ragged data and read back on a different row split.
  TempDir tmp;
  {
    h5::File f;
    ASSERT_EQ(f.create(PETSC_COMM_WORLD, tmp.path + "/ragged.h5"), 0);
    ASSERT_EQ(h5::write_ragged(f, "/contacts", N, out.range.begin, out.range.size(), out.record_count.data(), RW,
                               out.records.data()),
              0);
    ASSERT_EQ(f.close(), 0);
  }
  h5::File f;
  ASSERT_EQ(f.open_read(PETSC_COMM_WORLD, tmp.path + "/ragged.h5"), 0);
  // Reverse split: rank r reads the range of rank P-1-r.
  IdRange other = id_range(N, comm_size() - 1 - comm_rank(), comm_size());
  std::vector<int64_t> c2;
  std::vector<double> v2;
  ASSERT_EQ(h5::read_ragged(f, "/contacts", other.begin, other.size(), RW, &c2, &v2), 0);
  ok = (int64_t)c2.size() == other.size();
  size_t at = 0;
  for (int64_t k = 0; ok && k < other.size(); ++k) {
    const int64_t id = other.begin + k;
    ok = c2[k] == id % 5;
    for (int64_t q = 0; ok && q < c2[k]; ++q)
      for (int c = 0; c < RW; ++c) ok = ok && v2[at++] == id * 100.0 + q * 10 + c;
  }
  EXPECT_TRUE(all_ranks(ok));
  ASSERT_EQ(f.close(), 0);
}

TEST(DiskSpace, EstimateAndStatvfs) {
  const uint64_t b = estimate_snapshot_bytes(286000, {20, 20, 80}, true, true, true, 40);
  EXPECT_GT(b, 286000u * 80u);
  EXPECT_LT(b, 286000u * 80u + 32000u * 40u + 100000u);
  DiskSpace ds;
  ASSERT_EQ(check_disk_space(PETSC_COMM_WORLD, "/tmp", b, 10, &ds), 0);
  EXPECT_GT(ds.bytes_free, 0u);
  EXPECT_NE(ds.message.find("per snapshot"), std::string::npos);
  ASSERT_EQ(check_disk_space(PETSC_COMM_WORLD, "/tmp", b, (int64_t)1e12, &ds), 0);
  EXPECT_FALSE(ds.enough);
  EXPECT_NE(ds.message.find("WARNING"), std::string::npos);
}

TEST(GasFields, AVecWithTheWrongLayoutIsNamed) {
  TempDir tmp;
  fb::Grid grid;
  fb::Box box;
  box.hi = {1, 1, 1};
  ASSERT_EQ(grid.create(PETSC_COMM_WORLD, box, {6, 5, 4}), 0);
  Vec scalar; // a dof-1 Vec passed as the velocity
  ASSERT_EQ(DMCreateGlobalVector(grid.dm(), &scalar), 0);
  Scatter s = scatter(10, 1);
  GasView gas{&grid, nullptr, nullptr, scalar};
  const std::string path = tmp.path + "/snap_000000.h5";
  PetscErrorCode ierr =
      expect_petsc_error([&] { return write_snapshot(PETSC_COMM_WORLD, path, 0.0, 0, s.view(10), &gas, {}); });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find("gas field velocity cannot be written"), std::string::npos)
      << last_error_message();
  EXPECT_NE(last_error_message().find("with dof 1, expected the grid's 6x5x4 cells with dof 3"), std::string::npos)
      << last_error_message();
  MPI_Barrier(PETSC_COMM_WORLD);
  EXPECT_EQ(access((path + ".part").c_str(), F_OK), -1) << "a half-written file was left behind";
  EXPECT_EQ(access(path.c_str(), F_OK), -1);
  VecDestroy(&scalar);
  // No geometry at all.
  ierr = expect_petsc_error([&] { return write_snapshot(PETSC_COMM_WORLD, path, 0.0, 0, s.view(10), nullptr, {}); });
  EXPECT_NE(ierr, 0);
  EXPECT_NE(last_error_message().find("no geometry"), std::string::npos) << last_error_message();
}

TEST(Parameters, VariableLengthStringsAsWrittenByH5pyAreRead) {
  TempDir tmp;
  fb::Box box;
  box.hi = {1, 1, 1};
  Scatter s = scatter(8, 2);
  const std::string path = tmp.path + "/snap_000000.h5";
  ASSERT_EQ(write_snapshot(PETSC_COMM_WORLD, path, 0.5, 5, s.view(8), nullptr, {{"a", "fixed"}}, &box), 0);
  MPI_Barrier(PETSC_COMM_WORLD);
  if (comm_rank() == 0) { // what h5py does for a str attribute: a variable-length UTF-8 string
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    hid_t g = H5Gopen2(f, "/parameters", H5P_DEFAULT);
    hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, H5T_VARIABLE);
    H5Tset_cset(t, H5T_CSET_UTF8);
    hid_t sp = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(g, "gas_pressure", t, sp, H5P_DEFAULT, H5P_DEFAULT);
    const char *v = "1.6e6";
    H5Awrite(a, t, &v);
    H5Aclose(a), H5Sclose(sp), H5Tclose(t), H5Gclose(g), H5Fclose(f);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  SnapshotReader r;
  ASSERT_EQ(r.open(PETSC_COMM_WORLD, path), 0);
  std::string v;
  EXPECT_TRUE(r.info().parameter("gas_pressure", &v));
  EXPECT_EQ(v, "1.6e6");
  EXPECT_TRUE(r.info().parameter("a", &v));
  EXPECT_EQ(v, "fixed");
  EXPECT_FALSE(r.info().parameter("nope", &v));
  EXPECT_EQ(r.info().grid_cells, (std::array<int, 3>{0, 0, 0}));
  EXPECT_FALSE(r.info().has_porosity);
  EXPECT_EQ(r.close(), 0);
}
