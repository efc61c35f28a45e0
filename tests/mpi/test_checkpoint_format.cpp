// fluidbed-test: ranks=1,2 timeout=300 labels=io;mpi;restart
// The checkpoint format (issue 12, "modules save themselves"): a fluidbed-checkpoint-2 file names every dataset
// (each module's group, units attached); a fluidbed-checkpoint-1 file (rows of 27 + n doubles by position, the
// previous version's) still restarts, bit for bit the same run as from the new format; a file of a format this
// version does not know, or no checkpoint at all, is refused with a message that names it.
#include <hdf5.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "checkpoint_read.hpp"
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/io/run_output.hpp"
#include "run_case.hpp"

using namespace fb;
using fb::testing::run_case;
namespace h5 = fb::h5;
namespace fs = std::filesystem;

namespace {
// 600 particles fluidized in an 8 mm box (checkpoints at 20 flow steps, on the GAMG schedule)
const std::string kCoupled = "-domain_lx 0.008 -domain_ly 0.008 -domain_lz 0.012 -grid_nx 6 -grid_ny 6 -grid_nz 9 "
                             "-bed_count 600 -bed_zmax 0.006 -bed_seed 5 -bed_velocity_rms 0.2 -gas_enabled "
                             "-gas_inflow_velocity 0.3 -pressure_ksp_rtol 1e-12 ";
// the scene of tests/data/checkpoint_v1_coupled.h5, written by fluidbed at commit 78a2cfa (format 1) on 1 rank at
// t = 8 ms (80 flow steps): 150 particles settling under 100 g through gas at 0.05 m/s. That version kept only the
// GAMG aggregates between rebuilds (gas_amg_reuse: interpolation): the run that never stopped must solve as it did.
// (Any other pressure solve, within its tolerance, moves this collisional bed by up to 2e-5 m in 100 flow steps.)
const std::string kFixtureScene = "-domain_lx 0.004 -domain_ly 0.004 -domain_lz 0.008 -grid_nx 3 -grid_ny 3 "
                                  "-grid_nz 6 -bed_count 150 -bed_zmax 0.004 -bed_seed 5 -bed_velocity_rms 0.2 "
                                  "-gas_enabled -gas_inflow_velocity 0.05 -pressure_ksp_rtol 1e-12 "
                                  "-domain_gravity 100 -gas_amg_reuse interpolation ";

#define EXPECT_MENTIONS(msg, text) EXPECT_NE((msg).find(text), std::string::npos) << "message: " << (msg)

bool rank0() { return fb::testing::comm_rank() == 0; }

std::vector<hsize_t> shape(const h5::File &f, const std::string &name) {
  std::vector<hsize_t> dims;
  H5T_class_t cls;
  EXPECT_EQ(h5::dataset_shape(f, name, &dims, &cls), 0) << name;
  return dims;
}

std::vector<int64_t> read_int64(const h5::File &f, const std::string &name) {
  const auto dims = shape(f, name);
  std::vector<int64_t> v(dims.empty() ? 0 : dims[0]);
  PetscCallAbort(PETSC_COMM_SELF, h5::read_rows(f, name, 0, 0, (int64_t)v.size(), v.data()));
  return v;
}

// A fluidbed-checkpoint-1 file with the state of the fluidbed-checkpoint-2 file `v2`, as the previous version
// wrote it (run_output.cpp at commit 78a2cfa): the root attributes, /particles/state rows, the contacts as ragged
// records of 4 (the partner's id bit-cast to a double, the spring), the same /gas and /parameters. Rank 0.
void write_v1(const std::string &v2, const std::string &v1) {
  h5::File in, out;
  PetscCallAbort(PETSC_COMM_SELF, in.open_read(PETSC_COMM_SELF, v2));
  PetscCallAbort(PETSC_COMM_SELF, out.create(PETSC_COMM_SELF, v1));
  int W = 0;
  const std::vector<double> rows = fb::testing::read_particle_state(v2, &W);
  double t;
  int64_t steps, macro, N, ranks;
  PetscCallAbort(PETSC_COMM_SELF, h5::read_attribute(in, "/clock", "time", &t, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::read_attribute(in, "/clock", "dem_steps", &steps, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::read_attribute(in, "/clock", "macro_steps", &macro, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::read_attribute(in, "/particles", "count", &N, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::read_attribute(in, "/", "n_ranks", &ranks, 1));
  const int64_t w = W;
  PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/", "format", std::string(fb::io::kCheckpointFormatV1)));
  PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/", "time", &t, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/", "dem_steps", &steps, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/", "macro_steps", &macro, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/", "n_particles", &N, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/", "n_ranks", &ranks, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/", "state_width", &w, 1));
  std::vector<std::pair<std::string, std::string>> params;
  PetscCallAbort(PETSC_COMM_SELF, h5::read_string_attributes(in, "/parameters", &params));
  PetscCallAbort(PETSC_COMM_SELF, h5::create_group(out, "/parameters"));
  for (const auto &[k, v] : params) PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/parameters", k, v));
  PetscCallAbort(PETSC_COMM_SELF, h5::create_group(out, "/particles"));
  PetscCallAbort(PETSC_COMM_SELF, h5::write_rows(out, "/particles/state", N, W, 0, N, rows.data()));
  std::vector<int64_t> counts;
  std::vector<double> spring;
  PetscCallAbort(PETSC_COMM_SELF, h5::read_ragged(in, "/particles/contacts", 0, N, 3, &counts, &spring, "spring"));
  const std::vector<int64_t> partner = read_int64(in, "/particles/contacts/partner");
  std::vector<double> recs;
  for (size_t r = 0; r < partner.size(); ++r)
    recs.insert(recs.end(), {std::bit_cast<double>(partner[r]), spring[3 * r], spring[3 * r + 1], spring[3 * r + 2]});
  PetscCallAbort(PETSC_COMM_SELF, h5::write_ragged(out, "/particles/contacts", N, 0, N, counts.data(), 4, recs.data()));
  PetscCallAbort(PETSC_COMM_SELF, h5::create_group(out, "/gas"));
  int64_t gsteps, amg_step;
  PetscCallAbort(PETSC_COMM_SELF, h5::read_attribute(in, "/gas", "steps_done", &gsteps, 1));
  PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/gas", "steps_done", &gsteps, 1));
  if (h5::has_attribute(in, "/gas", "amg_rebuild_step")) {
    PetscCallAbort(PETSC_COMM_SELF, h5::read_attribute(in, "/gas", "amg_rebuild_step", &amg_step, 1));
    PetscCallAbort(PETSC_COMM_SELF, h5::write_attribute(out, "/gas", "amg_rebuild_step", &amg_step, 1));
  }
  for (const char *name : {"porosity", "porosity_old", "pressure", "face_velocity", "amg_matrix"}) {
    const std::string p = std::string("/gas/") + name;
    if (!h5::link_exists(in, p)) continue;
    const auto d = shape(in, p);
    const int dof = d.size() == 4 ? (int)d[3] : 1;
    std::vector<double> v(d[0] * d[1] * d[2] * dof);
    PetscCallAbort(PETSC_COMM_SELF, h5::read_block(in, p, {d[0], d[1], d[2]}, dof, {0, 0, 0}, {d[0], d[1], d[2]}, v.data()));
    PetscCallAbort(PETSC_COMM_SELF, h5::write_block(out, p, {d[0], d[1], d[2]}, dof, {0, 0, 0}, {d[0], d[1], d[2]}, v.data()));
  }
  PetscCallAbort(PETSC_COMM_SELF, out.close());
}

// The partition_history.bin a fluidbed-checkpoint-1 run kept beside its checkpoints, for the state of `v2`: its
// decisions (records of step, applied, kept_at; the owners after every applied one, the map in force being the
// last). Rank 0.
void write_v1_history(const std::string &v2, const std::string &path) {
  h5::File in;
  PetscCallAbort(PETSC_COMM_SELF, in.open_read(PETSC_COMM_SELF, v2));
  const auto owner = read_int64(in, "/partition/owner"), step = read_int64(in, "/partition/history/step"),
             applied = read_int64(in, "/partition/history/applied");
  std::vector<double> kept(step.size());
  PetscCallAbort(PETSC_COMM_SELF, h5::read_rows(in, "/partition/history/kept_at", 0, 0, (int64_t)kept.size(), kept.data()));
  std::ofstream out(path, std::ios::binary);
  const std::vector<int32_t> o(owner.begin(), owner.end());
  for (size_t i = 0; i < step.size(); ++i) {
    char head[32] = {'F', 'B', 'P', 'M'};
    const int32_t a = (int32_t)applied[i], nb = (int32_t)o.size();
    const int64_t st = step[i];
    std::memcpy(head + 4, &a, 4), std::memcpy(head + 8, &st, 8), std::memcpy(head + 16, &kept[i], 8);
    std::memcpy(head + 24, &nb, 4);
    out.write(head, 32);
    if (a) out.write(reinterpret_cast<const char *>(o.data()), 4 * o.size());
  }
}

// The particle state and the pressure of DIR's newest checkpoint (rank 0).
std::vector<double> end_state(const std::string &dir) {
  auto x = fb::testing::read_particle_state(fb::testing::latest_checkpoint(dir));
  const auto p = fb::testing::read_whole_dataset(fb::testing::latest_checkpoint(dir), "/gas/pressure");
  x.insert(x.end(), p.begin(), p.end());
  return x;
}

std::string error_of(const std::string &options) {
  const std::string dir = fb::testing::scratch_dir("format_errors");
  PetscErrorCode ierr = fb::testing::expect_petsc_error([&] { return run_case(options + " -output_dir " + dir); });
  EXPECT_NE(ierr, 0) << "the restart was not refused: " << options;
  return ierr ? fb::testing::last_error_message() : std::string();
}
} // namespace

TEST(CheckpointFormat, EveryDatasetIsNamed) {
  const std::string dir = fb::testing::scratch_dir("named");
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.002 -output_dir " + dir), 0);
  if (!rank0()) return;
  h5::File f;
  ASSERT_EQ(f.open_read(PETSC_COMM_SELF, fb::testing::latest_checkpoint(dir)), 0);
  std::string format;
  ASSERT_EQ(h5::read_attribute(f, "/", "format", &format), 0);
  EXPECT_EQ(format, "fluidbed-checkpoint-2");
  double t;
  int64_t macro, n;
  ASSERT_EQ(h5::read_attribute(f, "/clock", "time", &t, 1), 0);
  ASSERT_EQ(h5::read_attribute(f, "/clock", "macro_steps", &macro, 1), 0);
  ASSERT_EQ(h5::read_attribute(f, "/particles", "count", &n, 1), 0);
  EXPECT_EQ(macro, 20);
  EXPECT_NEAR(t, 0.002, 1e-15);
  EXPECT_EQ(n, 600);
  const std::pair<const char *, hsize_t> vectors[] = {
      {"position", 3},       {"velocity", 3}, {"angular_velocity", 3}, {"force", 3},
      {"torque", 3},         {"reference_position", 3}, {"wall_spring", 9}, {"held_gas/velocity", 3},
      {"held_gas/pressure_gradient_force", 3}, {"held_gas/drag_coefficients", 2}};
  for (const auto &[name, width] : vectors) {
    const std::string p = std::string("/particles/") + name;
    EXPECT_EQ(shape(f, p), (std::vector<hsize_t>{600, width})) << p;
    EXPECT_TRUE(h5::has_attribute(f, p, "unit")) << p;
  }
  EXPECT_EQ(read_int64(f, "/particles/id"), [] {
    std::vector<int64_t> v(600);
    for (int i = 0; i < 600; ++i) v[i] = i;
    return v;
  }());
  // the contacts: as many partners as springs, every partner a particle id, the counts summing to both
  const auto count = read_int64(f, "/particles/contacts/count"), partner = read_int64(f, "/particles/contacts/partner");
  int64_t total = 0;
  for (auto c : count) total += c;
  EXPECT_GT(total, 0);
  EXPECT_EQ((int64_t)partner.size(), total);
  EXPECT_EQ(shape(f, "/particles/contacts/spring"), (std::vector<hsize_t>{(hsize_t)total, 3}));
  for (auto p : partner) EXPECT_TRUE(p >= 0 && p < 600) << p;
  EXPECT_EQ(shape(f, "/gas/porosity"), (std::vector<hsize_t>{9, 6, 6}));
  EXPECT_EQ(shape(f, "/gas/porosity_old"), (std::vector<hsize_t>{9, 6, 6}));
  EXPECT_EQ(shape(f, "/gas/pressure"), (std::vector<hsize_t>{9, 6, 6}));
  EXPECT_EQ(shape(f, "/gas/face_velocity"), (std::vector<hsize_t>{10, 7, 7, 3}));
  EXPECT_EQ(shape(f, "/gas/amg_matrix"), (std::vector<hsize_t>{9, 6, 6, 7}));
  const auto owner = read_int64(f, "/partition/owner");
  EXPECT_FALSE(owner.empty());
  for (auto o : owner) EXPECT_TRUE(o >= 0 && o < fb::testing::comm_size()) << o;
  int64_t ranks;
  ASSERT_EQ(h5::read_attribute(f, "/partition", "n_ranks", &ranks, 1), 0);
  EXPECT_EQ(ranks, fb::testing::comm_size());
  EXPECT_TRUE(h5::link_exists(f, "/partition/history/step"));
  ASSERT_EQ(f.close(), 0);
}

// The previous version's file of a state restarts to the same end, bit for bit, as the new format's of it and as
// the run that was never stopped.
TEST(CheckpointFormat, TheFormerFormatRestartsBitForBit) {
  const std::string straight = fb::testing::scratch_dir("v1_straight"), v2 = fb::testing::scratch_dir("v1_from_v2"),
                    v1 = fb::testing::scratch_dir("v1_from_v1");
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.004 -output_dir " + straight), 0);
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.002 -output_dir " + v2), 0);
  const std::string v1_file = v1 + "/checkpoint_v1.h5";
  if (rank0()) write_v1(fb::testing::latest_checkpoint(v2), v1_file);
  MPI_Barrier(PETSC_COMM_WORLD);
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.004 -output_dir " + v2 + " -restart " + v2), 0);
  {
    fb::testing::Capture c;
    ASSERT_EQ(run_case(kCoupled + "-run_time 0.004 -output_dir " + v1 + " -restart " + v1_file), 0);
    if (rank0()) {
      EXPECT_MENTIONS(fb::testing::Capture::text(), "is a fluidbed-checkpoint-1 checkpoint");
      EXPECT_MENTIONS(fb::testing::Capture::text(), "continues bit for bit");
    }
  }
  if (!rank0()) return;
  // the restarted run writes the new format
  {
    h5::File f;
    ASSERT_EQ(f.open_read(PETSC_COMM_SELF, fb::testing::latest_checkpoint(v1)), 0);
    std::string format;
    ASSERT_EQ(h5::read_attribute(f, "/", "format", &format), 0);
    EXPECT_EQ(format, fb::io::kCheckpointFormat);
  }
  const auto a = end_state(straight), b = end_state(v2), c = end_state(v1);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), c.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double))) << "the new format's restart";
  EXPECT_EQ(0, std::memcmp(b.data(), c.data(), b.size() * sizeof(double))) << "the former format's restart";
}

// A METIS-mapped coupled run, rebalanced on a 5-step schedule: its map comes back from the v1 run's
// partition_history.bin as from the v2 checkpoint's /partition, and the run continues bit for bit either way.
TEST(CheckpointFormat, TheFormerFormatsPartitionHistoryRestartsBitForBit) {
  if (fb::testing::comm_size() == 1) GTEST_SKIP() << "one rank has no partition";
  // tests/mpi/test_metis_partition.cpp's restart scene (Jacobi: GAMG is not bitwise on every rank count)
  const std::string scene = "-domain_lx 0.005 -domain_ly 0.005 -domain_lz 0.01 -grid_nx 4 -grid_ny 4 -grid_nz 8 "
                            "-bed_count 600 -bed_zmin 0.004 -bed_seed 3 -domain_gravity 300 -gas_enabled "
                            "-gas_inflow_velocity 0.3 -pressure_ksp_rtol 1e-12 -pressure_pc_type jacobi "
                            "-partition_map metis -partition_rebalance_threshold 1.02 -partition_check_interval 5 "
                            "-da_processors_x 1 -da_processors_y 1 -da_processors_z " +
                            std::to_string(fb::testing::comm_size()) + " ";
  const std::string v2 = fb::testing::scratch_dir("metis_v2"), v1 = fb::testing::scratch_dir("metis_v1");
  ASSERT_EQ(run_case(scene + "-run_time 0.002 -output_dir " + v2), 0);
  const std::string v1_file = v1 + "/checkpoint_v1.h5";
  if (rank0()) {
    write_v1(fb::testing::latest_checkpoint(v2), v1_file);
    write_v1_history(fb::testing::latest_checkpoint(v2), v1 + "/partition_history.bin");
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  ASSERT_EQ(run_case(scene + "-run_time 0.004 -output_dir " + v2 + " -restart " + v2), 0);
  {
    fb::testing::Capture c;
    ASSERT_EQ(run_case(scene + "-run_time 0.004 -output_dir " + v1 + " -restart " + v1_file), 0);
    if (rank0()) {
      EXPECT_MENTIONS(fb::testing::Capture::text(), "(from " + v1 + "/partition_history.bin)");
    }
  }
  if (!rank0()) return;
  const auto b = end_state(v2), c = end_state(v1);
  ASSERT_EQ(b.size(), c.size());
  EXPECT_EQ(0, std::memcmp(b.data(), c.data(), b.size() * sizeof(double))) << "the former format's restart";
}

// A file the previous version wrote (tests/data/checkpoint_v1_coupled.h5, 1 rank) continues its run: on 1 rank the
// run that never stopped, on 2 the 1-rank restart to the coupled rank-invariance tolerance.
TEST(CheckpointFormat, AFileOfThePreviousVersionContinuesItsRun) {
  const std::string fixture = std::string(FLUIDBED_SOURCE_DIR) + "/tests/data/checkpoint_v1_coupled.h5";
  const std::string dir = fb::testing::scratch_dir("fixture");
  const std::string serial = fb::testing::scratch_dir("fixture_serial_" + std::to_string(fb::testing::comm_rank()));
  {
    fb::testing::Capture c;
    ASSERT_EQ(run_case(kFixtureScene + "-run_time 0.01 -output_dir " + dir + " -restart " + fixture), 0);
    if (rank0()) {
      EXPECT_MENTIONS(fb::testing::Capture::text(), "is a fluidbed-checkpoint-1 checkpoint");
    }
  }
  // the reference: the run that never stopped on 1 rank, the 1-rank restart on more (each rank on its own)
  const bool one = fb::testing::comm_size() == 1;
  ASSERT_EQ(run_case(kFixtureScene + "-run_time 0.01 -output_dir " + serial + (one ? "" : " -restart " + fixture),
                     nullptr, nullptr, PETSC_COMM_SELF),
            0);
  if (!rank0()) return;
  // On 1 rank the reference is the run that never stopped, with today's physics, and the file holds the state of
  // the version that wrote it: a later round-off change (a new summation order) separates the two trajectories
  // of this settling bed, and 20 flow steps amplify it (the 20 Dec order of the bins: 1.1e-6 m). So on 1 rank
  // the run must continue physically, within 1e-5 m (2 % of a diameter; a restart that loses the contact
  // history moves it by 1.6e-5 m, tried); that the former format restarts bit for bit is
  // TheFormerFormatRestartsBitForBit's. On 2 ranks the reference is the 1-rank restart of the same file and the
  // gas solve converges to rtol 1e-12 in another order: 1e-11 m, as tests/mpi/test_restart.cpp allows.
  const auto a = fb::testing::read_particle_state(fb::testing::latest_checkpoint(serial)),
             b = fb::testing::read_particle_state(fb::testing::latest_checkpoint(dir));
  ASSERT_EQ(a.size(), 150u * 35);
  ASSERT_EQ(a.size(), b.size());
  double dx = 0;
  for (size_t i = 0; i < 150; ++i)
    for (int c = 0; c < 3; ++c) dx = std::max(dx, std::fabs(a[35 * i + c] - b[35 * i + c]));
  printf("  restart of the previous version's checkpoint on %d rank(s): largest position difference %.3e m%s\n",
         fb::testing::comm_size(), dx, dx == 0 ? " (bit for bit)" : "");
  EXPECT_LT(dx, one ? 1e-5 : 1e-11);
}

TEST(CheckpointFormat, AnUnknownFormatIsRefusedNamingIt) {
  const std::string dir = fb::testing::scratch_dir("unknown");
  ASSERT_EQ(run_case(kCoupled + "-run_time 0.001 -output_interval 0.001 -output_dir " + dir), 0);
  const std::string newer = dir + "/checkpoint_newer.h5";
  if (rank0()) {
    fs::copy_file(fb::testing::latest_checkpoint(dir), newer, fs::copy_options::overwrite_existing);
    // a later version's file, as far as this one can tell: another format attribute
    hid_t f = H5Fopen(newer.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    H5Adelete(f, "format");
    hid_t type = H5Tcopy(H5T_C_S1);
    const char *v = "fluidbed-checkpoint-3";
    H5Tset_size(type, std::strlen(v) + 1);
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate2(f, "format", type, space, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, type, v);
    H5Aclose(a), H5Sclose(space), H5Tclose(type), H5Fclose(f);
  }
  MPI_Barrier(PETSC_COMM_WORLD);
  std::string m = error_of(kCoupled + "-run_time 0.002 -restart " + newer);
  EXPECT_MENTIONS(m, "format 'fluidbed-checkpoint-3'");
  EXPECT_MENTIONS(m, "reads 'fluidbed-checkpoint-2' and converts 'fluidbed-checkpoint-1'");
  EXPECT_MENTIONS(m, "a newer fluidbed wrote it");
  // a snapshot is no checkpoint
  m = error_of(kCoupled + "-run_time 0.002 -restart " + dir + "/snap_000000.h5");
  EXPECT_MENTIONS(m, "is not a fluidbed checkpoint (format 'fluidbed-snapshot-1'");
}
