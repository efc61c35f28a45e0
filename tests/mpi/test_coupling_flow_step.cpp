// fluidbed-test: ranks=1,2 timeout=300 labels=coupling;mpi
// The drag momentum exchange over a whole flow step (docs/coupling.md "Exchange over a flow step").
//
// At the instant deposit() builds B and Bv, the momentum the gas loses equals what the particles gain to
// round-off (test_coupling_exchange.cpp). Over a flow step it does not, to first order in the flow step dt_f:
//   the gas loses   G = dt_f sum_f V_cell (B u^{n+1} - Bv), B built with each particle's slip s_old = u^n - v^n;
//   the particles gain I = dt_DEM sum_k sum_p (c0 + c1 |s_p,k|) s_p,k over the sub-steps k, with the new gas
//   velocity u^{n+1} and each sub-step's velocity (velocity Verlet: every force sample counts dt_DEM).
// Two first-order terms: the coefficients' slip magnitude |s| is rebuilt with u^{n+1} (the lag term,
// D0 dt_f - G with D0 the particles' drag at the start of the sub-steps) and the particles' velocities change
// over the sub-steps (I - D0 dt_f). Bounds for both from the measured changes (triangle inequality on the
// linearisation; c' = c0 + 2 c1 |s| is the largest eigenvalue of d[(c0 + c1|s|) s]/ds):
//   |I - D0 dt_f| <= (dt_f / 2) (1 + 1/n) sum_p c'_p |dv_p|      (dv_p: the velocity change over the flow step)
//   |D0 dt_f - G| <= dt_f sum_p c1_p | |s_new| - |s_old| | |s_new|
// and the order: halving dt_f halves the relative error (first order; ratio in [1.5, 2.7]). Each dt_f is measured
// after the same warm-up time run with that dt_f: the gas's continuity equation takes d eps/dt from the last flow
// step, so a step of another length than the one before it would add a transient of its own.
// Measured (1 and 2 ranks alike): relative error along z 1.48e-3 at dt_f = 0.93e-4 s (lag 4e-5, sub-steps
// 1.44e-3; bounds 2e-4 and 9.6e-3), 7.5e-4 at dt_f/2, 3.7e-4 at dt_f/4 -- the particles gain more than the gas
// loses. Of the order dt_f / tau_p with tau_p = m_p / c ~ 0.05 s the drag relaxation time of a particle in the bed.
#include <cmath>

#include "dem_scene.hpp"
#include "fluidbed/coupling/coupling.hpp"
#include "fluidbed/gas/gas_solver.hpp"

using namespace fb;

namespace {
const char *kScene = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.02 -grid_nx 8 -grid_ny 8 -grid_nz 16 "
                     "-bed_count 3000 -bed_seed 11 -bed_zmax 0.012 -bed_velocity_rms 0.1 -gas_enabled "
                     "-gas_inflow_velocity 0.2 -pressure_ksp_rtol 1e-12";

struct Exchange {
  double dt_f = 0;
  double G[3] = {0, 0, 0}, I[3] = {0, 0, 0}, D0dt[3] = {0, 0, 0};
  double bound_sub = 0, bound_lag = 0; // along z
  double rel() const { return std::fabs(I[2] - G[2]) / std::fabs(G[2]); }
};

double sum_all(double v) {
  double s = 0;
  MPI_Allreduce(&v, &s, 1, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  return s;
}

// Warm-up flow steps of `warm` sub-steps each (the run's loop), then one measured flow step of n sub-steps.
PetscErrorCode measure(int warm_steps, int warm, int n, Exchange *e) {
  PetscFunctionBeginUser;
  fb::testing::DemScene S(kScene);
  gas::GasParams::declare(S.P);
  coupling::CouplingParams::declare(S.P);
  PetscCall(S.create_from_case());
  gas::GasSolver gas;
  coupling::GasParticleCoupling coupling;
  gas::GasParams gp;
  coupling::CouplingParams cp;
  PetscCall(gas::GasParams::parse(S.comm, S.P, &gp));
  PetscCall(coupling::CouplingParams::parse(S.comm, S.P, &cp));
  PetscCall(gas.setup(S.grid, gp, S.domain.gravity, S.dem.model().d));
  PetscCall(coupling.setup(cp, S.domain.gravity, S.grid, gas, S.dem));
  const double dt = S.dem.dt();
  auto flow_step = [&](int sub) -> PetscErrorCode {
    PetscFunctionBeginUser;
    PetscCall(coupling.deposit());
    PetscCall(gas.step(sub * dt));
    PetscCall(coupling.interpolate());
    for (int k = 0; k < sub; ++k) {
      S.dem.kick_drift();
      PetscCall(S.dem.update_neighbours());
      coupling.add_particle_forces();
      S.dem.add_contact_forces();
      S.dem.kick();
    }
    PetscFunctionReturn(PETSC_SUCCESS);
  };
  for (int s = 0; s < warm_steps; ++s) PetscCall(flow_step(warm));

  // The measured step, by hand. Per particle at the start: |s_old| (the slip deposit() uses), v^n.
  dem::ParticleStore &P = S.dem.particles();
  e->dt_f = n * dt;
  PetscCall(coupling.deposit());
  PetscCall(gas.step(e->dt_f));
  std::vector<int64_t> ids;
  std::vector<double> s_old, v0; // by owned particle, in the order below (no migration before the sub-steps)
  for (size_t i = 0; i < P.n_local; ++i) {
    if (!P.owned[i]) continue;
    double s2 = 0;
    for (int c = 0; c < 3; ++c) s2 += (P.fluid[dem::HeldGas::kGasVelocity + c][i] - P.v[c][i]) * (P.fluid[dem::HeldGas::kGasVelocity + c][i] - P.v[c][i]);
    ids.push_back(P.id[i]), s_old.push_back(std::sqrt(s2));
    for (int c = 0; c < 3; ++c) v0.push_back(P.v[c][i]);
  }
  PetscCall(coupling.interpolate());
  double part[3], gasr[3];
  PetscCall(coupling.momentum_balance(part, gasr));
  for (int c = 0; c < 3; ++c) e->G[c] = e->dt_f * gasr[c], e->D0dt[c] = e->dt_f * part[c];
  // Lag bound and the start-of-step coefficients c'_p by id (all ranks: particles migrate in the sub-steps).
  std::vector<double> cprime_mine;
  double lag = 0;
  {
    size_t q = 0;
    for (size_t i = 0; i < P.n_local; ++i) {
      if (!P.owned[i]) continue;
      double s2 = 0;
      for (int c = 0; c < 3; ++c) s2 += (P.fluid[dem::HeldGas::kGasVelocity + c][i] - P.v[c][i]) * (P.fluid[dem::HeldGas::kGasVelocity + c][i] - P.v[c][i]);
      const double s = std::sqrt(s2);
      lag += P.fluid[dem::HeldGas::kDragC1][i] * std::fabs(s - s_old[q]) * s;
      cprime_mine.push_back(P.fluid[dem::HeldGas::kDragC0][i] + 2.0 * P.fluid[dem::HeldGas::kDragC1][i] * s);
      ++q;
    }
  }
  e->bound_lag = e->dt_f * sum_all(lag);
  const int64_t N = S.dem.n_global();
  std::vector<double> cprime(N, 0.0), vstart(3 * N, 0.0), tmp(N), tmp3(3 * N);
  for (size_t q = 0; q < ids.size(); ++q) {
    cprime[ids[q]] = cprime_mine[q];
    for (int c = 0; c < 3; ++c) vstart[3 * ids[q] + c] = v0[3 * q + c];
  }
  MPI_Allreduce(cprime.data(), tmp.data(), (int)N, MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  MPI_Allreduce(vstart.data(), tmp3.data(), (int)(3 * N), MPI_DOUBLE, MPI_SUM, PETSC_COMM_WORLD);
  cprime.swap(tmp), vstart.swap(tmp3);

  // The sub-steps: every force sample (at the predicted velocity the forces see) counts dt.
  double imp[3] = {0, 0, 0};
  for (int k = 0; k < n; ++k) {
    S.dem.kick_drift();
    PetscCall(S.dem.update_neighbours());
    coupling.add_particle_forces();
    S.dem.add_contact_forces();
    for (size_t i = 0; i < P.n_local; ++i) {
      if (!P.owned[i]) continue;
      double s[3], s2 = 0;
      for (int c = 0; c < 3; ++c) s[c] = P.fluid[dem::HeldGas::kGasVelocity + c][i] - P.v[c][i], s2 += s[c] * s[c];
      const double kk = P.fluid[dem::HeldGas::kDragC0][i] + P.fluid[dem::HeldGas::kDragC1][i] * std::sqrt(s2);
      for (int c = 0; c < 3; ++c) imp[c] += dt * kk * s[c];
    }
    S.dem.kick();
  }
  for (int c = 0; c < 3; ++c) e->I[c] = sum_all(imp[c]);
  double sub = 0;
  for (size_t i = 0; i < P.n_local; ++i) {
    if (!P.owned[i]) continue;
    const int64_t id = P.id[i];
    double dv2 = 0;
    for (int c = 0; c < 3; ++c) dv2 += (P.v[c][i] - vstart[3 * id + c]) * (P.v[c][i] - vstart[3 * id + c]);
    sub += cprime[id] * std::sqrt(dv2);
  }
  e->bound_sub = 0.5 * e->dt_f * (1.0 + 1.0 / n) * sum_all(sub);
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

TEST(Coupling, DragExchangeOverAFlowStepIsFirstOrder) {
  // 960 DEM steps of warm-up (1.8 ms: the gas and the bed leave the initial state) in flow steps of 48, 24 or
  // 12 sub-steps, then one measured flow step of the same length.
  Exchange e[3];
  const int n[3] = {48, 24, 12};
  for (int k = 0; k < 3; ++k) ASSERT_EQ(measure(960 / n[k], n[k], n[k], &e[k]), 0);
  for (int k = 0; k < 3; ++k) {
    const Exchange &x = e[k];
    if (fb::testing::comm_rank() == 0)
      printf("  dt_f %.3e s: gas loses %.6e N s, particles gain %.6e N s (z): relative error %.3e (lag %.2e, "
             "sub-steps %.2e); bounds lag %.2e, sub-steps %.2e\n",
             x.dt_f, x.G[2], x.I[2], x.rel(), (x.D0dt[2] - x.G[2]) / std::fabs(x.G[2]),
             (x.I[2] - x.D0dt[2]) / std::fabs(x.G[2]), x.bound_lag / std::fabs(x.G[2]),
             x.bound_sub / std::fabs(x.G[2]));
    EXPECT_GT(std::fabs(x.G[2]), 0.0);
    // each term within its first-order bound (10 % margin for the second-order remainder)
    EXPECT_LE(std::fabs(x.I[2] - x.D0dt[2]), 1.1 * x.bound_sub);
    EXPECT_LE(std::fabs(x.D0dt[2] - x.G[2]), 1.1 * x.bound_lag + 1e-12 * std::fabs(x.G[2]));
  }
  // first order: halving dt_f halves the relative error
  for (int k = 0; k < 2; ++k) {
    const double ratio = e[k].rel() / e[k + 1].rel();
    EXPECT_GT(ratio, 1.5) << "dt_f " << e[k].dt_f;
    EXPECT_LT(ratio, 2.7) << "dt_f " << e[k].dt_f;
  }
}
