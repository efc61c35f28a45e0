// fluidbed-test: ranks=2,4 timeout=300 labels=metis;mpi
// The METIS particle partition (issue "METIS-balanced particle partition"): the partitioner is deterministic,
// balanced and keeps work on its rank when relabelling; a METIS-mapped and repeatedly rebalanced DEM scene gives
// bitwise the trajectories of one rank and of the DMDA map (the tolerance of the rank-invariance test: zero);
// particle count and ids are conserved across every rebalance; through fb::run_simulation a granular run is
// bitwise and a coupled run agrees with the DMDA-mapped one to the pressure solver's tolerance.
#include <cmath>
#include <cstring>
#include <fstream>

#include "checkpoint_read.hpp"
#include "dem_scene.hpp"
#include "fluidbed/core/rng.hpp"
#include "fluidbed/coupling/coupling.hpp"
#include "fluidbed/gas/gas_solver.hpp"
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/parallel/metis_partition.hpp"
#include "fluidbed/parallel/partition_report.hpp"
#include "fluidbed/parallel/rebalance.hpp"
#include "run_case.hpp"

using namespace fb;
using fb::testing::DemScene;

namespace {
// the rank-invariance test's scene: 1500 particles falling and colliding in a 10 mm box
const std::string kScene = fb::testing::kCollidingBed;
std::string vertical() {
  return "-da_processors_x 1 -da_processors_y 1 -da_processors_z " + std::to_string(fb::testing::comm_size()) + " ";
}

bool identical(const std::vector<fb::testing::ParticleState> &a, const std::vector<fb::testing::ParticleState> &b,
               std::string *where) {
  if (a.size() != b.size()) return *where = "particle counts differ", false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].id != b[i].id) return *where = "ids differ at " + std::to_string(i), false;
    if (std::memcmp(a[i].x, b[i].x, sizeof a[i].x) || std::memcmp(a[i].v, b[i].v, sizeof a[i].v) ||
        std::memcmp(a[i].w, b[i].w, sizeof a[i].w) || std::memcmp(a[i].f, b[i].f, sizeof a[i].f)) {
      char m[200];
      std::snprintf(m, sizeof m, "particle %lld: z %.17g vs %.17g", (long long)a[i].id, a[i].x[2], b[i].x[2]);
      return *where = m, false;
    }
  }
  return true;
}

// A bed-like load: particles in the lower half of an 8 x 8 x 16 block grid, random counts.
parallel::BlockLoads bed_loads(uint64_t seed) {
  Box box;
  box.hi = {0.01, 0.01, 0.02};
  BlockMap g = parallel::block_geometry(box, {8, 8, 16}, 6e-4);
  parallel::BlockLoads L;
  L.reset(g);
  fb::Rng rng(seed);
  for (int n = 0; n < 6000; ++n) {
    const double p[3] = {0.01 * rng.uniform(), 0.01 * rng.uniform(), 0.01 * rng.uniform() * rng.uniform() + 1e-4};
    parallel::add_particle_load(g, 6e-4, p, 1.0, L);
  }
  return L;
}

std::vector<double> read_all(const std::string &path, const std::string &name) {
  fb::h5::File f;
  PetscCallAbort(PETSC_COMM_SELF, f.open_read(PETSC_COMM_SELF, path));
  std::vector<hsize_t> dims;
  H5T_class_t cls;
  PetscCallAbort(PETSC_COMM_SELF, fb::h5::dataset_shape(f, name, &dims, &cls));
  size_t n = 1;
  for (auto d : dims) n *= d;
  std::vector<double> v(n);
  if (dims.size() == 2)
    PetscCallAbort(PETSC_COMM_SELF, fb::h5::read_rows(f, name, (int)dims[1], 0, (int64_t)dims[0], v.data()));
  else
    PetscCallAbort(PETSC_COMM_SELF, fb::h5::read_block(f, name, {dims[0], dims[1], dims[2]}, 1, {0, 0, 0},
                                                           {dims[0], dims[1], dims[2]}, v.data()));
  return v;
}

std::vector<int64_t> read_int64(const std::string &path, const std::string &name) {
  fb::h5::File f;
  PetscCallAbort(PETSC_COMM_SELF, f.open_read(PETSC_COMM_SELF, path));
  std::vector<hsize_t> dims;
  H5T_class_t cls;
  PetscCallAbort(PETSC_COMM_SELF, fb::h5::dataset_shape(f, name, &dims, &cls));
  std::vector<int64_t> v(dims[0]);
  PetscCallAbort(PETSC_COMM_SELF, fb::h5::read_rows(f, name, 0, 0, (int64_t)dims[0], v.data()));
  return v;
}

std::string latest(const std::string &dir) {
  std::ifstream in(dir + "/checkpoint.latest");
  std::string s;
  in >> s;
  return dir + "/" + s;
}
} // namespace

TEST(MetisPartition, GeometryAndDmdaMapAreTheSolvers) {
  // the report tool's maps for rank counts it does not run are the solver's maps where it does run
  for (const char *grid : {"-grid_nx 8 -grid_ny 8 -grid_nz 8 ", "-grid_nx 6 -grid_ny 5 -grid_nz 24 ",
                                 "-grid_nx 20 -grid_ny 20 -grid_nz 80 -domain_lz 0.04 "}) {
    DemScene S(std::string("-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 ") + grid + "-bed_count 10");
    ASSERT_EQ(S.create_from_case(), 0);
    const BlockMap &m = S.dem.map();
    BlockMap g = parallel::block_geometry(S.grid.box(), S.grid.n, S.dem.cutoff());
    EXPECT_EQ(g.nb, m.nb) << grid;
    EXPECT_EQ(g.cells, m.cells) << grid;
    for (int d = 0; d < 3; ++d) EXPECT_DOUBLE_EQ(g.bsize[d], m.bsize[d]);
    EXPECT_EQ(parallel::dmda_block_owners(g, S.grid.n, fb::testing::comm_size()), m.owner) << grid;
  }
}

TEST(MetisPartition, DeterministicBalancedAndRelabelled) {
  const parallel::BlockLoads L = bed_loads(7);
  for (int P : {2, 3, 4, 8, 16, 64}) {
    std::vector<int> a, b;
    parallel::MetisResult ra, rb;
    ASSERT_EQ(parallel::metis_partition_blocks(L, P, a, nullptr, &ra), 0);
    ASSERT_EQ(parallel::metis_partition_blocks(L, P, b, nullptr, &rb), 0);
    EXPECT_EQ(a, b) << "METIS must be reproducible (fixed seed), " << P << " parts";
    EXPECT_EQ(ra.parts_used, P);
    // METIS is allowed 0.5 % or one block's share of a part (METIS_OPTION_UFACTOR); beyond that only the granularity of the blocks (the bottom
    // blocks hold ~1/3 of a part's mean work at 64 parts) may stand in the way
    double heaviest = 0;
    for (double w : L.work) heaviest = std::max(heaviest, w);
    const double bound = 1.01 + heaviest / (L.total_work() / P);
    EXPECT_LT(ra.imbalance, bound) << P << " parts";
    if (P <= 8) {
      EXPECT_LT(ra.imbalance, 1.02) << P << " parts";
    }
    EXPECT_DOUBLE_EQ(parallel::partition_imbalance(L, a, P), ra.imbalance);
    // relabelled against itself the map is unchanged; against a permutation of itself it returns the permutation
    std::vector<int> c, perm(a.size());
    ASSERT_EQ(parallel::metis_partition_blocks(L, P, c, &a), 0);
    EXPECT_EQ(c, a);
    for (size_t i = 0; i < a.size(); ++i) perm[i] = (a[i] + 1) % P;
    ASSERT_EQ(parallel::metis_partition_blocks(L, P, c, &perm), 0);
    EXPECT_EQ(c, perm);
  }
  std::vector<int> one;
  ASSERT_EQ(parallel::metis_partition_blocks(L, 1, one), 0);
  EXPECT_EQ(one, std::vector<int>(L.n_blocks(), 0));
  // more ranks than blocks: an error that says what to change
  std::vector<int> too_many;
  EXPECT_NE(fb::testing::expect_petsc_error([&] { return parallel::metis_partition_blocks(L, L.n_blocks() + 1, too_many); }), 0);
  EXPECT_NE(fb::testing::last_error_message().find("grid_nx"), std::string::npos) << fb::testing::last_error_message();
}

TEST(MetisPartition, SameMapOnEveryRankAndBalancesTheBed) {
  // a settled-bed-like scene on ranks stacked in z: the DMDA map leaves the upper ranks nearly empty
  DemScene S("-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 -bed_count 3000 "
             "-bed_zmax 0.008 -bed_seed 2 " + vertical());
  ASSERT_EQ(S.create_from_case(), 0);
  std::vector<int> owners;
  parallel::MetisResult r;
  ASSERT_EQ(parallel::metis_block_owners(S.comm, S.dem.map(), S.dem.cutoff(), S.dem.particles(), nullptr, owners, &r), 0);
  std::vector<int> root = owners;
  MPI_Bcast(root.data(), (int)root.size(), MPI_INT, 0, S.comm);
  EXPECT_TRUE(fb::testing::all_ranks(root == owners));
  long mx = 0, before = (long)S.dem.particles().n_owned, mxb = 0;
  MPI_Allreduce(&before, &mxb, 1, MPI_LONG, MPI_MAX, S.comm);
  ASSERT_EQ(S.dem.remap(owners), 0);
  long now = (long)S.dem.particles().n_owned;
  MPI_Allreduce(&now, &mx, 1, MPI_LONG, MPI_MAX, S.comm);
  const double mean = 3000.0 / fb::testing::comm_size();
  if (fb::testing::comm_rank() == 0)
    printf("  %d ranks: owned max/mean %.3f on the z-stacked DMDA map, %.3f on the METIS map (predicted %.3f)\n",
           fb::testing::comm_size(), mxb / mean, mx / mean, r.imbalance);
  EXPECT_GT(mxb / mean, 1.5);
  EXPECT_LT(mx / mean, 1.05);
  EXPECT_NEAR(mx / mean, r.imbalance, 1e-12);
  ASSERT_EQ(S.dem.check_ids("after the METIS remap"), 0);
}

TEST(MetisMap, DemTrajectoriesBitwiseSerialAndDmdaThroughRebalances) {
  // serial (each rank its own copy), the DMDA map with ranks stacked in z, and a METIS map rebalanced whenever
  // the imbalance passes 1 % (every 100 steps): every 500 steps all three must be bitwise equal
  DemScene serial(kScene, PETSC_COMM_SELF);
  ASSERT_EQ(serial.create_from_case(), 0);
  DemScene dmda(kScene + vertical(), PETSC_COMM_WORLD);
  ASSERT_EQ(dmda.create_from_case(), 0);
  DemScene metis(kScene + vertical() + "-partition_map metis -partition_rebalance_threshold 1.01 "
                                       "-partition_check_interval 100",
                 PETSC_COMM_WORLD);
  parallel::PartitionParams::declare(metis.P);
  ASSERT_EQ(metis.create_from_case(), 0);
  parallel::PartitionBalancer bal;
  parallel::PartitionParams pp;
  ASSERT_EQ(parallel::PartitionParams::parse(metis.comm, metis.P, &pp), 0);
  ASSERT_EQ(bal.setup(pp, metis.dem), 0);
  ASSERT_EQ(bal.events().size(), 1u); // the first METIS map
  EXPECT_TRUE(bal.events()[0].applied);
  for (long s = 1; s <= 3000; ++s) {
    ASSERT_EQ(serial.dem.step(), 0);
    ASSERT_EQ(dmda.dem.step(), 0);
    ASSERT_EQ(metis.dem.step(), 0);
    const size_t n = bal.events().size();
    ASSERT_EQ(bal.after_macro_step(s), 0);
    if (s % 250 == 0) { // forced as well: the loads of this scene change slowly
      ASSERT_EQ(bal.rebalance(s, true), 0);
    }
    if (bal.events().size() != n) {
      ASSERT_EQ(metis.dem.check_ids("after a rebalance"), 0);
    }
    if (s % 500 == 0) {
      const auto ref = serial.gather();
      std::string where;
      ASSERT_TRUE(fb::testing::all_ranks(identical(ref, dmda.gather(), &where))) << "DMDA map, step " << s << ": " << where;
      ASSERT_TRUE(fb::testing::all_ranks(identical(ref, metis.gather(), &where))) << "METIS map, step " << s << ": " << where;
    }
  }
  long migrated = 0;
  for (const auto &e : bal.events()) migrated += e.applied && e.step > 0 ? e.migrated : 0;
  if (fb::testing::comm_rank() == 0)
    printf("  %d ranks: 3000 steps bitwise on 1 rank, the DMDA map and the METIS map; %ld rebalances after the "
           "first map moved %ld particles\n",
           fb::testing::comm_size(), bal.rebalances(), migrated);
  EXPECT_GE(bal.rebalances(), 12);
  EXPECT_GT(migrated, 0); // the maps differed: particles really moved between ranks mid-run
}

TEST(MetisMap, CountIdsConservedAcrossRebalancingAFallingBed) {
  // 1200 particles fall from the upper 60 % of a 10 mm box under 30 g onto the floor: the load sweeps down through
  // the ranks (stacked in z), so the threshold (1.03, every 50 steps, cost weight) triggers rebalance after
  // rebalance; ids checked after each, and the end state is bitwise the serial one
  const std::string scene = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 -grid_nz 8 "
                            "-domain_gravity 300 -bed_count 1200 -bed_seed 5 -bed_velocity_rms 0.1 -bed_zmin 0.004 ";
  DemScene serial(scene, PETSC_COMM_SELF);
  ASSERT_EQ(serial.create_from_case(), 0);
  DemScene S(scene + vertical() + "-partition_rebalance_threshold 1.03 -partition_check_interval 50 "
                                  "-partition_weight cost");
  parallel::PartitionParams::declare(S.P);
  ASSERT_EQ(S.create_from_case(), 0);
  parallel::PartitionBalancer bal;
  parallel::PartitionParams pp;
  ASSERT_EQ(parallel::PartitionParams::parse(S.comm, S.P, &pp), 0);
  ASSERT_EQ(bal.setup(pp, S.dem), 0);
  EXPECT_TRUE(bal.events().empty()); // partition_map dmda: nothing at set-up
  for (long s = 1; s <= 3000; ++s) {
    ASSERT_EQ(serial.dem.step(), 0);
    ASSERT_EQ(S.dem.step(), 0);
    const size_t n = bal.events().size();
    ASSERT_EQ(bal.after_macro_step(s), 0);
    if (bal.events().size() != n) {
      ASSERT_EQ(S.dem.check_ids("after a rebalance"), 0);
    }
  }
  auto st = S.gather();
  ASSERT_EQ(st.size(), 1200u);
  for (size_t i = 0; i < st.size(); ++i) ASSERT_EQ(st[i].id, (int64_t)i);
  std::string where;
  EXPECT_TRUE(fb::testing::all_ranks(identical(serial.gather(), st, &where))) << where;
  long migrated = 0;
  for (const auto &e : bal.events())
    if (e.applied) {
      migrated += e.migrated;
      EXPECT_LT(e.after, e.before) << "step " << e.step;
      EXPECT_NEAR(e.after, e.predicted, 1e-9) << "the measured imbalance is METIS's on the block loads";
    }
  if (fb::testing::comm_rank() == 0)
    printf("  %d ranks: %ld rebalances of a falling bed moved %ld particles; ids conserved, bitwise serial\n",
           fb::testing::comm_size(), bal.rebalances(), migrated);
  EXPECT_GE(bal.rebalances(), 2);
  // a forced rebalance right after one keeps every particle where it is (relabelling)
  ASSERT_EQ(bal.rebalance(3001, true), 0);
  ASSERT_EQ(bal.rebalance(3002, true), 0);
  EXPECT_EQ(bal.events().back().migrated, 0);
  ASSERT_EQ(S.dem.check_ids("after forced rebalances"), 0);
}

TEST(MetisMap, RunSimulationGranularBitwiseAndCoupledToSolverTolerance) {
  using fb::testing::run_case;
  // granular through the time loop's hooks: DMDA map vs METIS map rebalanced every 100 steps, same end state bits
  const std::string g = kScene + vertical() + "-run_time 0.004 ";
  const std::string gd = fb::testing::scratch_dir("metis_granular_dmda"), gm = fb::testing::scratch_dir("metis_granular_metis");
  ASSERT_EQ(run_case(g + "-output_dir " + gd), 0);
  ASSERT_EQ(run_case(g + "-partition_map metis -partition_rebalance_threshold 1.01 -partition_check_interval 100 "
                         "-output_dir " + gm),
            0);
  // coupled: 30 flow steps of the coupling test's bubbling bed, rebalanced every 10 flow steps
  const std::string c = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 "
                        "-bed_count 3000 -bed_seed 11 -bed_zmax 0.012 -gas_enabled -run_time 0.003 "
                        "-pressure_ksp_rtol 1e-12 " + vertical();
  const std::string cd = fb::testing::scratch_dir("metis_coupled_dmda"), cm = fb::testing::scratch_dir("metis_coupled_metis");
  ASSERT_EQ(run_case(c + "-output_dir " + cd), 0);
  ASSERT_EQ(run_case(c + "-partition_map metis -partition_rebalance_threshold 1.01 -partition_check_interval 10 "
                         "-partition_weight cost -output_dir " + cm),
            0);
  // a threshold below 1 is refused with a message naming the key
  EXPECT_NE(fb::testing::expect_petsc_error([&] {
              return run_case(g + "-partition_rebalance_threshold 0.5 -output_dir " + fb::testing::scratch_dir("metis_bad"));
            }),
            0);
  EXPECT_NE(fb::testing::last_error_message().find("partition_rebalance_threshold"), std::string::npos);
  if (fb::testing::comm_rank() == 0) {
    auto a = fb::testing::read_particle_state(latest(gd)), b = fb::testing::read_particle_state(latest(gm));
    ASSERT_EQ(a.size(), 1500u * 27);
    EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(double))) << "granular: METIS map not bitwise";
    const std::string file = "/checkpoint_000000030.h5";
    auto pa = read_all(cd + file, "/gas/pressure"), pb = read_all(cm + file, "/gas/pressure");
    auto xa = fb::testing::read_particle_state(cd + file), xb = fb::testing::read_particle_state(cm + file);
    ASSERT_EQ(pa.size(), pb.size());
    ASSERT_EQ(xa.size(), xb.size());
    double pmax = 0, dp = 0, dx = 0;
    for (size_t i = 0; i < pa.size(); ++i) pmax = std::max(pmax, std::fabs(pa[i])), dp = std::max(dp, std::fabs(pa[i] - pb[i]));
    for (size_t i = 0; i < xa.size() / 35; ++i)
      for (int k = 0; k < 3; ++k) dx = std::max(dx, std::fabs(xa[35 * i + k] - xb[35 * i + k]));
    printf("  coupled, %d ranks, METIS vs DMDA map: pressure differs by %.2e of its range, positions by %.2e m\n",
           fb::testing::comm_size(), dp / pmax, dx);
    // the tolerances of the coupled rank-invariance test (tests/mpi/test_coupling_exchange.cpp)
    EXPECT_LT(dp / pmax, 1e-9);
    EXPECT_LT(dx, 1e-12);
  }
}

namespace {
// The time loop of fb::run_simulation for a coupled scene, with a forced METIS rebalance every `every` flow steps
// (0: the DMDA map throughout). Returns the particles by id and the gas pressure (natural order, every rank).
struct CoupledRun {
  std::vector<fb::testing::ParticleState> particles;
  std::vector<double> pressure;
  long rebalances = 0;
};
CoupledRun coupled_run(const std::string &options, int steps, int every) {
  CoupledRun out;
  DemScene S(options + (every ? "-partition_map metis -partition_weight cost " : ""));
  gas::GasParams::declare(S.P);
  coupling::CouplingParams::declare(S.P);
  parallel::PartitionParams::declare(S.P);
  PetscCallAbort(S.comm, S.read());
  gas::GasParams gp;
  coupling::CouplingParams cp;
  parallel::PartitionParams pp;
  PetscCallAbort(S.comm, gas::GasParams::parse(S.comm, S.P, &gp));
  PetscCallAbort(S.comm, coupling::CouplingParams::parse(S.comm, S.P, &cp));
  PetscCallAbort(S.comm, parallel::PartitionParams::parse(S.comm, S.P, &pp));
  const double flow_dt = gp.flow_step;
  PetscCallAbort(S.comm, S.setup_dem(flow_dt));
  std::vector<dem::ParticleInit> all;
  PetscCallAbort(S.comm, dem::BedInsertion::create(S.comm, S.dem_params.bed, S.dem.model(), S.dem.box(), all));
  PetscCallAbort(S.comm, S.dem.add_particles(all));
  PetscCallAbort(S.comm, S.dem.initialize());
  gas::GasSolver gas;
  coupling::GasParticleCoupling coupling;
  PetscCallAbort(S.comm, gas.setup(S.grid, gp, S.domain.gravity, S.dem.model().d));
  PetscCallAbort(S.comm, coupling.setup(cp, S.domain.gravity, S.grid, gas, S.dem));
  parallel::PartitionBalancer bal;
  PetscCallAbort(S.comm, bal.setup(pp, S.dem, [&coupling] { return coupling.rebuild_transfers(); }));
  for (int m = 1; m <= steps; ++m) {
    PetscCallAbort(S.comm, coupling.deposit());
    PetscCallAbort(S.comm, gas.step(flow_dt));
    PetscCallAbort(S.comm, coupling.interpolate());
    for (int k = 0; k < S.dem.substeps(); ++k) { // the coupled sub-step, as run/simulation.cpp makes it
      S.dem.kick_drift();
      PetscCallAbort(S.comm, S.dem.update_neighbours());
      coupling.add_particle_forces();
      S.dem.add_contact_forces();
      S.dem.kick();
    }
    if (every && m % every == 0) {
      PetscCallAbort(S.comm, bal.rebalance(m, true));
      PetscCallAbort(S.comm, S.dem.check_ids("after a coupled rebalance"));
    }
  }
  out.particles = S.gather();
  out.rebalances = bal.rebalances();
  Vec nat;
  PetscCallAbort(S.comm, DMDACreateNaturalVector(S.grid.dm(), &nat));
  PetscCallAbort(S.comm, DMDAGlobalToNaturalBegin(S.grid.dm(), gas.pressure(), INSERT_VALUES, nat));
  PetscCallAbort(S.comm, DMDAGlobalToNaturalEnd(S.grid.dm(), gas.pressure(), INSERT_VALUES, nat));
  VecScatter sc;
  Vec all_p;
  PetscCallAbort(S.comm, VecScatterCreateToAll(nat, &sc, &all_p));
  PetscCallAbort(S.comm, VecScatterBegin(sc, nat, all_p, INSERT_VALUES, SCATTER_FORWARD));
  PetscCallAbort(S.comm, VecScatterEnd(sc, nat, all_p, INSERT_VALUES, SCATTER_FORWARD));
  const PetscScalar *a;
  PetscInt n;
  PetscCallAbort(S.comm, VecGetSize(all_p, &n));
  PetscCallAbort(S.comm, VecGetArrayRead(all_p, &a));
  out.pressure.assign(a, a + n);
  PetscCallAbort(S.comm, VecRestoreArrayRead(all_p, &a));
  VecScatterDestroy(&sc);
  VecDestroy(&all_p);
  VecDestroy(&nat);
  return out;
}
} // namespace

TEST(MetisMap, CoupledRebalancedMidRunAgreesToSolverTolerance) {
  // the coupling test's bubbling bed on ranks stacked in z, 30 flow steps: the DMDA map against a METIS map
  // redone every 10 flow steps (migration with the held gas data, transfers rebuilt mid-run)
  const std::string scene = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 "
                            "-bed_count 3000 -bed_seed 11 -bed_zmax 0.012 -bed_velocity_rms 0.05 -gas_enabled "
                            "-pressure_ksp_rtol 1e-12 " + vertical();
  CoupledRun a = coupled_run(scene, 30, 0), b = coupled_run(scene, 30, 10);
  EXPECT_EQ(b.rebalances, 3);
  ASSERT_EQ(a.particles.size(), 3000u);
  ASSERT_EQ(b.particles.size(), 3000u);
  ASSERT_EQ(a.pressure.size(), b.pressure.size());
  double pmax = 0, dp = 0, dx = 0;
  for (size_t i = 0; i < a.pressure.size(); ++i)
    pmax = std::max(pmax, std::fabs(a.pressure[i])), dp = std::max(dp, std::fabs(a.pressure[i] - b.pressure[i]));
  for (size_t i = 0; i < a.particles.size(); ++i) {
    ASSERT_EQ(a.particles[i].id, b.particles[i].id);
    for (int k = 0; k < 3; ++k) dx = std::max(dx, std::fabs(a.particles[i].x[k] - b.particles[i].x[k]));
  }
  if (fb::testing::comm_rank() == 0)
    printf("  coupled, %d ranks, METIS map rebalanced every 10 flow steps vs DMDA map: pressure differs by %.2e of "
           "its range, positions by %.2e m\n",
           fb::testing::comm_size(), dp / pmax, dx);
  EXPECT_LT(dp / pmax, 1e-9);
  EXPECT_LT(dx, 1e-12);
}

TEST(PartitionReport, OwnedGhostsAndNeighboursAreTheSolvers) {
  // the report's per-rank numbers against what the solver holds after a rebuild, on the DMDA map (default and
  // z-stacked layouts) and on a METIS map
  for (const std::string &layout : {std::string(""), vertical()}) {
    DemScene S("-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 -bed_count 3000 "
               "-bed_zmax 0.01 -bed_seed 4 " + layout);
    ASSERT_EQ(S.create_from_case(), 0);
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1) { // the METIS map (a rebuild that keeps x_ref: positions are still those of the rebuild)
        std::vector<int> owners;
        ASSERT_EQ(parallel::metis_block_owners(S.comm, S.dem.map(), S.dem.cutoff(), S.dem.particles(), nullptr, owners), 0);
        ASSERT_EQ(S.dem.remap(owners), 0);
      }
      std::vector<std::array<double, 3>> x;
      for (const auto &p : S.gather()) x.push_back({p.x[0], p.x[1], p.x[2]});
      const int P = fb::testing::comm_size(), r = fb::testing::comm_rank();
      const parallel::PartitionStats st = parallel::partition_stats(S.dem.map(), S.dem.map().owner, P, S.dem.cutoff(), x);
      const auto &ps = S.dem.particles();
      EXPECT_TRUE(fb::testing::all_ranks(st.owned[r] == (long)ps.n_owned)) << layout << " pass " << pass;
      EXPECT_TRUE(fb::testing::all_ranks(st.ghosts[r] == (long)(ps.n_local - ps.n_owned)))
          << layout << " pass " << pass << ": report " << st.ghosts[r] << " ghosts, solver " << ps.n_local - ps.n_owned;
      EXPECT_TRUE(fb::testing::all_ranks(st.neighbours[r] == (int)S.dem.map().neighbours.size())) << layout;
    }
  }
}

TEST(PartitionReport, TiledBedHasTheCountAndTheProfile) {
  // a bed in the lower part of a 7.5 x 7.5 x 30 mm box to 25 x 25 x 100 mm: 11.1x the cross-section, and the
  // particles per area raised by the ratio of the column heights above the floor, as from the scaled to the seed bed
  Box sb, db;
  sb.hi = {0.0075, 0.0075, 0.03};
  db.hi = {0.025, 0.025, 0.1};
  const double floor = 0.00125, R = 2.5e-4;
  fb::Rng rng(3);
  std::vector<std::array<double, 3>> src(5000);
  for (auto &p : src)
    p = {0.0075 * rng.uniform(), 0.0075 * rng.uniform(), floor + R + 0.013 * rng.uniform() * rng.uniform()};
  const double stretch = (db.hi[2] - floor) / (sb.hi[2] - floor);
  const long n = std::lround(src.size() * (625.0 / 56.25) * stretch);
  auto t = parallel::tile_bed(src, sb, floor, db, floor, n, 2 * R);
  ASSERT_EQ((long)t.size(), n);
  double hs = 0, ht = 0;
  for (const auto &p : src) hs += (p[2] - floor) / (sb.hi[2] - floor);
  for (const auto &p : t) {
    for (int d = 0; d < 3; ++d) {
      ASSERT_GE(p[d], db.lo[d]);
      ASSERT_LE(p[d], db.hi[d]);
    }
    ht += (p[2] - floor) / (db.hi[2] - floor);
  }
  hs /= src.size(), ht /= t.size();
  // the mean height relative to the column is kept, up to the copies' spread (about a diameter in 99 mm)
  EXPECT_NEAR(ht, hs, 0.01) << "source " << hs << " tiled " << ht;
  // and the cross-section is filled evenly: each quarter holds a quarter of the particles (+-2 %)
  long q[4] = {0, 0, 0, 0};
  for (const auto &p : t) ++q[(p[0] < 0.0125) + 2 * (p[1] < 0.0125)];
  for (long v : q) EXPECT_NEAR((double)v / n, 0.25, 0.02);
}

TEST(MetisMap, CoupledRestartContinuesBitForBit) {
  // A coupled bed falling under 30 g through the ranks (stacked in z), METIS map rebalanced on a 5-step schedule:
  // 2T straight against T, a restart, T. The map in force at the checkpoint and the decisions' state come back
  // from the checkpoint's /partition group, so particles and gas must agree bit for bit.
  using fb::testing::run_case;
  // A tall narrow column (5 x 5 x 10 mm) so that METIS cuts across it and the falling bed unbalances the cut.
  // The pressure solve uses Jacobi here: with GAMG a coupled restart on 3 or more ranks is not bitwise even on
  // the DMDA map (the gas solver's matter, reported; tests/mpi/test_restart.cpp runs on 1 and 2 ranks).
  const std::string scene = "-domain_lx 0.005 -domain_ly 0.005 -domain_lz 0.01 -grid_nx 4 -grid_ny 4 -grid_nz 8 "
                            "-bed_count 600 -bed_zmin 0.004 -bed_seed 3 -domain_gravity 300 -gas_enabled "
                            "-gas_inflow_velocity 0.3 -pressure_ksp_rtol 1e-12 -pressure_pc_type jacobi "
                            "-partition_map metis -partition_rebalance_threshold 1.02 -partition_check_interval 5 " +
                            vertical();
  const std::string a = fb::testing::scratch_dir("metis_restart_straight"), b = fb::testing::scratch_dir("metis_restart_half");
  ASSERT_EQ(run_case(scene + "-run_time 0.004 -output_dir " + a), 0);
  ASSERT_EQ(run_case(scene + "-run_time 0.002 -output_dir " + b), 0);
  ASSERT_EQ(run_case(scene + "-run_time 0.004 -output_dir " + b + " -restart " + b), 0);
  if (fb::testing::comm_rank() == 0) {
    // the straight run's history (its checkpoint's /partition/history): the first map and rebalances after it
    const std::string hist = latest(a);
    auto steps = read_int64(hist, "/partition/history/step"), applied = read_int64(hist, "/partition/history/applied");
    ASSERT_EQ(steps.size(), applied.size());
    ASSERT_FALSE(steps.empty());
    int applied_after_start = 0, after_restart = 0;
    for (size_t i = 0; i < steps.size(); ++i) {
      applied_after_start += applied[i] && steps[i] > 0;
      after_restart += applied[i] && steps[i] > 20;
    }
    printf("  %d ranks: %d rebalances after the first map, %d of them after the restart's step\n",
           fb::testing::comm_size(), applied_after_start, after_restart);
    // the restarted run carried the decisions before its restart into its own checkpoints: the same history
    EXPECT_EQ(steps, read_int64(latest(b), "/partition/history/step"));
    EXPECT_EQ(applied, read_int64(latest(b), "/partition/history/applied"));
    EXPECT_GE(applied_after_start, 2);
    EXPECT_GE(after_restart, 1);
    const std::vector<double> x[2] = {fb::testing::read_particle_state(latest(a)), read_all(latest(a), "/gas/pressure")};
    const std::vector<double> y[2] = {fb::testing::read_particle_state(latest(b)), read_all(latest(b), "/gas/pressure")};
    for (int k = 0; k < 2; ++k) {
      ASSERT_EQ(x[k].size(), y[k].size()) << k;
      EXPECT_EQ(0, std::memcmp(x[k].data(), y[k].data(), x[k].size() * sizeof(double)))
          << (k ? "the pressure" : "the particle state") << " differs after the restart";
    }
  }
}
