// fluidbed-test: ranks=1,2,3 timeout=120 labels=input;mpi
// The gas grid's process layout and size as the user sets them: -da_processors_x/y/z keep the directions given
// and fill the others (PETSc's DMSetFromOptions alone overrode one direction of the code's layout and DMSetUp
// stopped with "m 2 * n 2 * p 1 != size 2"), the default layout is the one runs have always had, the DMDA options
// that would resize the grid are refused, and a grid too large for PetscInt stops before any PETSc object with the
// keys to lower.
#include <gtest/gtest.h>

#include <string>

#include "fluidbed/core/grid.hpp"
#include "test_util.hpp"

using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;

namespace {
#define EXPECT_MENTIONS(msg, text) EXPECT_NE((msg).find(text), std::string::npos) << "message: " << (msg)

fb::Box box() {
  fb::Box b;
  b.hi = {0.01, 0.01, 0.01};
  return b;
}

// The grid's process layout under `options`, or {-1, -1, -1} and the message in *err when it stops.
std::array<int, 3> layout(const std::string &options, std::array<int, 3> cells, std::string *err = nullptr) {
  fb::testing::ScopedOptions o(options);
  fb::Grid g;
  const PetscErrorCode ierr = expect_petsc_error([&] { return g.create(PETSC_COMM_WORLD, box(), cells); });
  EXPECT_TRUE(fb::testing::all_ranks(ierr == 0) || fb::testing::all_ranks(ierr != 0)) << "an error on some ranks only";
  if (err) *err = ierr ? last_error_message() : "";
  if (ierr) return {-1, -1, -1};
  // the DMDA has the layout the grid reports, and its ownership ranges tile every direction
  PetscInt m, n, p;
  DMDAGetInfo(g.dm(), nullptr, nullptr, nullptr, nullptr, &m, &n, &p, nullptr, nullptr, nullptr, nullptr, nullptr,
              nullptr);
  EXPECT_EQ((std::array<int, 3>{(int)m, (int)n, (int)p}), g.procs);
  for (int d = 0; d < 3; ++d) EXPECT_EQ(g.ranges[d].back(), cells[d]);
  return g.procs;
}

std::string error_of(const std::string &options, std::array<int, 3> cells = {8, 8, 8}) {
  std::string m;
  layout(options, cells, &m);
  return m;
}
} // namespace

// Without -da_processors_* the layout is the one fluidbed has always chosen (horizontal_first_procs): a changed
// default would move every existing run's partition.
TEST(GridOptions, DefaultLayoutUnchanged) {
  const int P = fb::testing::comm_size();
  const std::array<int, 3> cube[] = {{1, 1, 1}, {1, 2, 1}, {1, 3, 1}}, slab[] = {{1, 1, 1}, {2, 1, 1}, {3, 1, 1}};
  EXPECT_EQ(layout("", {8, 8, 8}), cube[P - 1]);
  EXPECT_EQ(layout("", {8, 6, 16}), slab[P - 1]);
  EXPECT_EQ(layout("", {8, 6, 16}), fb::horizontal_first_procs(P, {8, 6, 16}));
  // too few cells to split horizontally: z takes the ranks
  EXPECT_EQ(layout("", {1, 1, 8}), (std::array<int, 3>{1, 1, P}));
}

// The directions given are kept; the others take the rest of the ranks, as the default would place them.
TEST(GridOptions, GivenDirectionsKeptOthersFilled) {
  const int P = fb::testing::comm_size();
  const std::string sP = std::to_string(P);
  EXPECT_EQ(layout("-da_processors_x " + sP, {8, 8, 8}), (std::array<int, 3>{P, 1, 1}));
  EXPECT_EQ(layout("-da_processors_z " + sP, {8, 8, 8}), (std::array<int, 3>{1, 1, P}));
  EXPECT_EQ(layout("-da_processors_y 1", {8, 8, 8}), (std::array<int, 3>{P, 1, 1})); // (the default splits y)
  EXPECT_EQ(layout("-da_processors_x 1 -da_processors_y 1", {8, 8, 8}), (std::array<int, 3>{1, 1, P}));
  EXPECT_EQ(layout("-da_processors_x 1 -da_processors_y " + sP + " -da_processors_z 1", {8, 8, 8}),
            (std::array<int, 3>{1, P, 1}));
}

// What cannot be laid out stops before the DMDA, naming the options, the values and what they must satisfy.
TEST(GridOptions, ImpossibleLayoutsStopNamingTheOptions) {
  const int P = fb::testing::comm_size();
  const std::string sP = std::to_string(P);
  const std::string ranks = "the product must equal the " + sP + " ranks (mpiexec -n " + sP + ")";
  std::string m = error_of("-da_processors_x " + std::to_string(P + 1));
  EXPECT_MENTIONS(m, "-da_processors_x " + std::to_string(P + 1) + " x -da_processors_y (not given) x "
                     "-da_processors_z (not given): " + ranks);
  m = error_of("-da_processors_x 2 -da_processors_y 2 -da_processors_z 2");
  EXPECT_MENTIONS(m, "-da_processors_x 2 x -da_processors_y 2 x -da_processors_z 2 = 8: " + ranks);
  if (P > 1) {
    m = error_of("-da_processors_x 1 -da_processors_y 1 -da_processors_z 1");
    EXPECT_MENTIONS(m, "-da_processors_x 1 x -da_processors_y 1 x -da_processors_z 1 = 1: " + ranks);
  }
  m = error_of("-da_processors_y 0");
  EXPECT_MENTIONS(m, "-da_processors_y 0: a process count is a whole number of at least 1");
  // more ranks along a direction than it has pairs of cells
  m = error_of("-da_processors_z 5");
  EXPECT_MENTIONS(m, "-da_processors_z 5 splits the 8 cells of grid_nz into columns of fewer than two cells");
  EXPECT_MENTIONS(m, "at most 4 here");
  // the given ones fit, the rest does not: 3 ranks cannot take x on a grid one cell wide
  if (P == 3) {
    m = error_of("-da_processors_y 1 -da_processors_z 1", {1, 8, 8});
    EXPECT_MENTIONS(m, "the directions not given cannot take the remaining 3 ranks on the 1 x 8 x 8 gas grid");
  }
}

// The DMDA's other options (DMSetFromOptions reads them too) would resize the grid behind the solver's back:
// refused, pointing at grid_nx/ny/nz.
TEST(GridOptions, OtherDmdaOptionsThatChangeTheGridRefused) {
  for (const char *o : {"-da_grid_x 20", "-da_refine 1", "-da_overlap 1"}) {
    const std::string m = error_of(o);
    EXPECT_MENTIONS(m, "PETSc's -da_* options changed the gas grid's DMDA");
    EXPECT_MENTIONS(m, "grid_nx, grid_ny, grid_nz give 8 x 8 x 8");
  }
  EXPECT_MENTIONS(error_of("-da_grid_x 20"), "(to 20 x 8 x 8 cells;");
  EXPECT_MENTIONS(error_of("-da_refine 1"), "(to 15 x 15 x 15 cells;");
  EXPECT_MENTIONS(error_of("-da_overlap 1"), "(to 8 x 8 x 8 cells, with an overlap;");
}

// PETSc here counts in 32-bit PetscInt: a grid whose faces (3 components each) or pressure-matrix entries do not
// fit stops up front with the keys and the product, not with PETSc's integer-overflow traceback in DMDACreate3d.
TEST(GridOptions, GridTooLargeForPetscIndicesStopsUpFront) {
  if (sizeof(PetscInt) == 8) GTEST_SKIP() << "PETSc with 64-bit indices";
  std::string m = error_of("", {100000000, 20, 80});
  EXPECT_MENTIONS(m, "grid_nx 100000000 x grid_ny 20 x grid_nz 80 = 1.6e+11 cells");
  EXPECT_MENTIONS(m, "PETSc's 32-bit indices");
  // the cells alone fit, the faces' three components do not: 3 x 1001 x 1001 x 801 = 2.4e9
  m = error_of("", {1000, 1000, 800});
  EXPECT_MENTIONS(m, "grid_nx 1000 x grid_ny 1000 x grid_nz 800 = 8e+08 cells (3 x (nx+1)(ny+1)(nz+1) = 2.408e+09 "
                     "face unknowns; at most 2147483647)");
  // large grids that fit pass the check (which builds nothing)
  EXPECT_EQ(expect_petsc_error([] { return fb::check_grid_indices(PETSC_COMM_WORLD, {800, 800, 800}); }), 0);
  EXPECT_EQ(expect_petsc_error([] { return fb::check_grid_indices(PETSC_COMM_WORLD, {1, 1, 170000000}); }), 0);
}
