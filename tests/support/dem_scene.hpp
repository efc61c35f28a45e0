#pragma once
// A DEM scene for tests: options from a string, the box/grid, the DEM with given particles, and a gather of
// the particle state by id (tests only: it collects everything on every rank).
#include <memory>
#include <string>
#include <vector>

#include "fluidbed/core/domain_params.hpp"
#include "fluidbed/core/grid.hpp"
#include "fluidbed/core/params.hpp"
#include "fluidbed/dem/dem_params.hpp"
#include "fluidbed/dem/dem_system.hpp"
#include "test_util.hpp"

namespace fb::testing {

struct ParticleState {
  int64_t id;
  double x[3], v[3], w[3], f[3];
};

class DemScene {
public:
  // options: e.g. "-domain_lx 0.01 -grid_nx 4 -domain_gravity 0"
  explicit DemScene(const std::string &options, MPI_Comm comm = PETSC_COMM_WORLD);
  // P.read() and the domain and DEM structs from it (create() and create_from_case() call it first). The DEM's
  // shared values, as the run gives them: gravity from domain, the floor from dem_params with the gas on when
  // gas_enabled is declared (CouplingParams::declare) and true.
  PetscErrorCode read();
  PetscErrorCode create(const std::vector<dem::ParticleInit> &particles); // grid, dem, add, initialize
  PetscErrorCode create_from_case();                                  // BedInsertion from the bed_* options
  PetscErrorCode setup_dem(double flow_step = 0.0);                  // read(), grid and dem (no particles)
  PetscErrorCode run(long steps);
  std::vector<ParticleState> gather() const; // sorted by id, on every rank
  MPI_Comm comm;
  Params P;
  DomainParams domain;  // after read()
  dem::DemParams dem_params; // after read()
  bool gas_enabled = false;
  Grid grid;
  dem::DemSystem dem;

private:
  ScopedOptions opts_;
};

} // namespace fb::testing
