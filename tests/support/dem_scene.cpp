#include "dem_scene.hpp"

#include <algorithm>

namespace fb::testing {

DemScene::DemScene(const std::string &options, MPI_Comm c) : comm(c), opts_(options) {
  DomainParams::declare(P);
  dem::DemParams::declare(P);
}

PetscErrorCode DemScene::read() {
  PetscFunctionBeginUser;
  PetscCall(P.read(comm));
  PetscCall(DomainParams::parse(comm, P, &domain));
  PetscCall(dem::DemParams::parse(comm, P, &dem_params));
  gas_enabled = P.is_declared("gas_enabled") && P.get_flag("gas_enabled");
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemScene::setup_dem(double flow_step) {
  PetscFunctionBeginUser;
  PetscCall(read());
  PetscCall(grid.create(comm, domain));
  PetscCall(dem.setup(comm, dem_params, grid, domain.gravity, dem_params.floor(gas_enabled, grid.h[2]), flow_step));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemScene::create(const std::vector<dem::ParticleInit> &particles) {
  PetscFunctionBeginUser;
  PetscCall(setup_dem());
  PetscCall(dem.add_particles(particles));
  PetscCall(dem.initialize());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemScene::create_from_case() {
  PetscFunctionBeginUser;
  PetscCall(setup_dem());
  std::vector<dem::ParticleInit> all;
  PetscCall(dem::BedInsertion::create(comm, dem_params.bed, dem.model(), dem.box(), all));
  PetscCall(dem.add_particles(all));
  PetscCall(dem.initialize());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemScene::run(long steps) {
  PetscFunctionBeginUser;
  for (long s = 0; s < steps; ++s) PetscCall(dem.step());
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::vector<ParticleState> DemScene::gather() const {
  const dem::ParticleStore &S = dem.particles();
  std::vector<double> mine;
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    mine.push_back((double)S.id[i]);
    for (const auto *a : {&S.x, &S.v, &S.w, &S.f})
      for (int c = 0; c < 3; ++c) mine.push_back((*a)[c][i]);
  }
  int n = (int)mine.size(), size = comm_size(comm);
  std::vector<int> counts(size), displ(size);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  int tot = 0;
  for (int r = 0; r < size; ++r) displ[r] = tot, tot += counts[r];
  std::vector<double> all(tot);
  MPI_Allgatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), displ.data(), MPI_DOUBLE, comm);
  std::vector<ParticleState> out(tot / 13);
  for (size_t k = 0; k < out.size(); ++k) {
    const double *b = &all[13 * k];
    out[k].id = (int64_t)b[0];
    for (int c = 0; c < 3; ++c)
      out[k].x[c] = b[1 + c], out[k].v[c] = b[4 + c], out[k].w[c] = b[7 + c], out[k].f[c] = b[10 + c];
  }
  std::sort(out.begin(), out.end(), [](auto &a, auto &b) { return a.id < b.id; });
  return out;
}

} // namespace fb::testing
