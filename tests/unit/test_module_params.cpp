// fluidbed-test: ranks=1 timeout=60 labels=input
// The modules' parameter structs (docs/architecture.md, "Typed parameters per module"): each declares its keys on
// a Params and parses them into its struct, with the enums for the choices and the cross-key checks that belong to
// the module, whose messages name the key and how to set it. (tests/unit/test_params.cpp tests Params itself.)
#include <string>

#include "fluidbed/core/domain_params.hpp"
#include "fluidbed/coupling/coupling_params.hpp"
#include "fluidbed/dem/dem_params.hpp"
#include "fluidbed/gas/gas_params.hpp"
#include "fluidbed/io/output_params.hpp"
#include "fluidbed/parallel/partition_params.hpp"
#include "run_case.hpp"
#include "test_util.hpp"

using namespace fb;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;
using fb::testing::ScopedOptions;

namespace {

// Declares T's keys, reads them with the options and parses them into *out; returns "" or the error message.
template <class T> std::string parse_with(const std::string &options, T *out) {
  ScopedOptions opts(options);
  Params P;
  T::declare(P);
  const PetscErrorCode ierr = expect_petsc_error([&]() -> PetscErrorCode {
    PetscFunctionBeginUser;
    PetscCall(P.read(PETSC_COMM_WORLD));
    PetscCall(T::parse(PETSC_COMM_WORLD, P, out));
    PetscFunctionReturn(PETSC_SUCCESS);
  });
  return ierr ? last_error_message() : std::string();
}

#define EXPECT_MENTIONS(msg, text) EXPECT_NE((msg).find(text), std::string::npos) << "message: " << (msg)

} // namespace

TEST(ModuleParams, DemDefaultsAndValues) {
  dem::DemParams d;
  ASSERT_EQ(parse_with("", &d), "");
  EXPECT_EQ(d.contact.diameter, 0.5e-3);
  EXPECT_EQ(d.contact.density, 925.0);
  EXPECT_EQ(d.contact.tangential, dem::TangentialModel::Restitution);
  EXPECT_TRUE(d.contact.rotation);
  EXPECT_EQ(d.time_step.steps_per_collision, 20.0);
  EXPECT_EQ(d.bed.source, dem::BedSource::Random);
  EXPECT_EQ(d.bed.placement, dem::BedPlacement::Random);
  EXPECT_EQ(d.bed.seed, 1u);
  EXPECT_EQ(d.floor_height, -1.0);
  // the floor's default: one gas cell with the gas on, else the bottom of the box
  EXPECT_EQ(d.floor(true, 1.25e-3), 1.25e-3);
  EXPECT_EQ(d.floor(false, 1.25e-3), 0.0);

  dem::DemParams e;
  ASSERT_EQ(parse_with("-dem_diameter 1e-3 -dem_tangential_model ratio -dem_kt_ratio 0.5 -dem_rotation false "
                       "-dem_dt 2e-6 -bed_source file -bed_file bed.data -bed_insertion lattice -bed_seed 7 "
                       "-dem_floor_height 0.002 -dem_frozen",
                       &e),
            "");
  EXPECT_EQ(e.contact.diameter, 1e-3);
  EXPECT_EQ(e.contact.tangential, dem::TangentialModel::Ratio);
  EXPECT_EQ(e.contact.kt_ratio, 0.5);
  EXPECT_FALSE(e.contact.rotation);
  EXPECT_EQ(e.time_step.dt, 2e-6);
  EXPECT_EQ(e.bed.source, dem::BedSource::File);
  EXPECT_EQ(e.bed.file, "bed.data");
  EXPECT_EQ(e.bed.placement, dem::BedPlacement::Lattice);
  EXPECT_EQ(e.bed.seed, 7u);
  EXPECT_EQ(e.floor(true, 1.25e-3), 0.002); // given: the gas does not move it
  EXPECT_TRUE(e.frozen);
}

// A seed beyond 32 bits was stored wrapped (99999999999 as 1215752191): its type holds 64 bits, so it is kept.
TEST(ModuleParams, DemSeedHoldsSixtyFourBits) {
  dem::DemParams d;
  ASSERT_EQ(parse_with("-bed_seed 99999999999", &d), "");
  EXPECT_EQ(d.bed.seed, 99999999999ull);
  ASSERT_EQ(parse_with("-bed_seed 9223372036854775807 -bed_count 4294968296", &d), "");
  EXPECT_EQ(d.bed.seed, 9223372036854775807ull);
  EXPECT_EQ(d.bed.count, 4294968296L);
}

TEST(ModuleParams, DemRefusesAFileBedWithoutItsFile) {
  dem::DemParams d;
  const std::string m = parse_with("-bed_source file", &d);
  EXPECT_MENTIONS(m, "bed_source is 'file' but bed_file is empty");
  EXPECT_MENTIONS(m, "-bed_file PATH");
}

TEST(ModuleParams, GasChoicesAreEnums) {
  gas::GasParams g;
  ASSERT_EQ(parse_with("", &g), "");
  EXPECT_TRUE(g.implicit_drag);
  EXPECT_EQ(g.wall_bc, gas::WallBc::NoSlip);
  EXPECT_EQ(g.convection, gas::Convection::Upwind);
  EXPECT_EQ(g.flow_step, 1e-4);
  EXPECT_EQ(g.amg_rebuild_interval, 20);
  EXPECT_EQ(g.amg_reuse, gas::AmgReuse::Preconditioner);
  ASSERT_EQ(parse_with("-gas_drag_scheme explicit -gas_wall_bc free_slip -gas_convection none "
                       "-gas_pressure 16e5 -gas_amg_rebuild_interval 5 -gas_amg_reuse interpolation",
                       &g),
            "");
  EXPECT_FALSE(g.implicit_drag);
  EXPECT_EQ(g.wall_bc, gas::WallBc::FreeSlip);
  EXPECT_EQ(g.convection, gas::Convection::None);
  EXPECT_EQ(g.pressure, 16e5);
  EXPECT_EQ(g.amg_rebuild_interval, 5);
  EXPECT_EQ(g.amg_reuse, gas::AmgReuse::Interpolation);
}

TEST(ModuleParams, DomainCouplingOutput) {
  DomainParams D;
  ASSERT_EQ(parse_with("-domain_lx 0.01 -grid_nz 40 -domain_gravity 0", &D), "");
  EXPECT_EQ(D.length[0], 0.01);
  EXPECT_EQ(D.length[2], 0.1);
  EXPECT_EQ(D.cells[2], 40);
  EXPECT_EQ(D.gravity, 0.0);
  coupling::CouplingParams c;
  ASSERT_EQ(parse_with("-gas_enabled -coupling_mode one_way", &c), "");
  EXPECT_TRUE(c.gas_enabled);
  EXPECT_EQ(c.mode, coupling::CouplingMode::OneWay);
  EXPECT_EQ(c.drag, coupling::drag::Law::KochHill); // the drag law is the coupling's (coupling/drag.hpp), key gas_drag
  ASSERT_EQ(parse_with("-gas_drag beetstra", &c), "");
  EXPECT_EQ(c.drag, coupling::drag::Law::Beetstra);
  io::OutputParams o;
  ASSERT_EQ(parse_with("-restart out/a -checkpoint_keep 3 -restart_accept gas_inflow_velocity", &o), "");
  EXPECT_EQ(o.restart, "out/a");
  EXPECT_EQ(o.checkpoint_keep, 3);
  EXPECT_EQ(o.restart_accept, "gas_inflow_velocity");
  EXPECT_TRUE(o.dir.empty()); // out/<case_name>, which the run gives RunOutput::setup
}

TEST(ModuleParams, PartitionThresholdBelowOneIsRefusedNamingTheKey) {
  parallel::PartitionParams p;
  ASSERT_EQ(parse_with("-partition_map metis -partition_weight cost -partition_rebalance_threshold 1.1", &p), "");
  EXPECT_EQ(p.map, parallel::PartitionMap::Metis);
  EXPECT_EQ(p.weight, parallel::PartitionWeight::Cost);
  EXPECT_EQ(p.rebalance_threshold, 1.1);
  const std::string m = parse_with("-partition_rebalance_threshold 0.5", &p);
  EXPECT_MENTIONS(m, "partition_rebalance_threshold = 0.5: the imbalance max/mean is at least 1");
  EXPECT_MENTIONS(m, "on the command line");
  EXPECT_MENTIONS(m, "set it with -partition_rebalance_threshold on the command line or as 'partition: "
                     "rebalance_threshold:' in the case file");
}
