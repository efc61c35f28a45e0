#include "fluidbed/coupling/coupling.hpp"

#include <algorithm>
#include <cmath>

#include "fluidbed/coupling/particle_kernel.hpp"

namespace fb::coupling {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Sum of w * field over the 8 nodes of a kernel stencil in a box array with `dof` values per point.
inline double gather(const KernelWeights &k, const parallel::GridBox &b, const std::vector<double> &a, int dof, int c) {
  double s = 0;
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x) {
        const double w = k.w(x, y, z);
        if (w != 0.0) s += w * a[dof * b.index(k.i0[0] + x, k.i0[1] + y, k.i0[2] + z) + c];
      }
  return s;
}
inline void scatter(const KernelWeights &k, const parallel::GridBox &b, std::vector<double> &a, int dof, int c, double v) {
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x) {
        const double w = k.w(x, y, z);
        if (w != 0.0) a[dof * b.index(k.i0[0] + x, k.i0[1] + y, k.i0[2] + z) + c] += w * v;
      }
}

// Porosity on a face of component c as the gas solver has it: the mean of the two cells sharing the face, the
// adjacent cell's value on the boundary, the bed cell's on the distributor face kfloor.
inline double face_porosity(const Grid &g, const parallel::GridBox &b, const std::vector<double> &eps, int c, int i, int j,
                            int k, int kfloor) {
  int lo[3] = {i, j, k}, hi[3] = {i, j, k};
  lo[c] = (c == 2 && kfloor > 0 && k == kfloor) ? k : std::max(0, lo[c] - 1);
  hi[c] = std::min(g.n[c] - 1, hi[c]);
  return 0.5 * (eps[b.index(lo[0], lo[1], lo[2])] + eps[b.index(hi[0], hi[1], hi[2])]);
}

// sum over the stencil of w * eps_f * u_f: the superficial gas velocity at the particle. Divided by the
// particle's own porosity it is the interstitial velocity the particle sees, right also where the porosity
// jumps (above the distributor, at a bubble's edge), where the mean of two cells' faces would not be.
inline double gather_superficial(const Grid &g, const KernelWeights &k, const parallel::GridBox &fb_, const parallel::GridBox &cb,
                                 const std::vector<double> &u, const std::vector<double> &eps, int c, int kfloor) {
  double s = 0;
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x) {
        const double w = k.w(x, y, z);
        if (w == 0.0) continue;
        const int i = k.i0[0] + x, j = k.i0[1] + y, kk = k.i0[2] + z;
        s += w * face_porosity(g, cb, eps, c, i, j, kk, kfloor) * u[3 * fb_.index(i, j, kk) + c];
      }
  return s;
}

PetscLogEvent ev_deposit = -1, ev_interp;
} // namespace

PetscErrorCode GasParticleCoupling::setup(const CouplingParams &p, double gravity, const Grid &grid,
                                          gas::GasSolver &gas, dem::DemSystem &dem) {
  PetscFunctionBeginUser;
  if (ev_deposit < 0) {
    PetscClassId cid;
    PetscCall(PetscClassIdRegister("fluidbed coupling", &cid));
    PetscCall(PetscLogEventRegister("CouplingDeposit", cid, &ev_deposit));
    PetscCall(PetscLogEventRegister("CouplingInterp", cid, &ev_interp));
  }
  grid_ = &grid;
  gas_ = &gas;
  dem_ = &dem;
  law_ = p.drag;
  two_way_ = p.mode == CouplingMode::TwoWay;
  gravity_ = gravity;
  eps_min_ = p.min_porosity;
  vcell_ = grid.h[0] * grid.h[1] * grid.h[2];
  vp_ = kPi / 6.0 * std::pow(dem.model().d, 3);
  // cell layers below the particles' floor are the plenum: no particle volume there (particle_kernel.hpp)
  kfloor_ = std::clamp((int)std::floor((dem.box().lo[2] - grid.box().lo[2]) / grid.h[2] + 1e-9), 0, grid.n[2] - 1);
  gas.set_distributor_face(kfloor_);
  if (!dem.particles().has_fluid()) dem.particles().enable_fluid();
  PetscCall(DMCreateGlobalVector(grid.dm(), &solid_vec_));
  PetscCall(rebuild_transfers());
  PetscCall(gas.set_uniform_flow());
  PetscCall(interpolate()); // the particles start with the gas's initial field
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasParticleCoupling::rebuild_transfers() {
  PetscFunctionBeginUser;
  // margin: particles may sit half a skin outside their blocks, the kernel reaches one node further and the
  // pressure gradient on a face needs the cell behind it: 3 cells cover all (blocks are >= 1 cell)
  PetscCall(cells_.build(*grid_, dem_->map(), parallel::FieldTransfer::Kind::Cells, 3));
  PetscCall(faces_.build(*grid_, dem_->map(), parallel::FieldTransfer::Kind::Faces, 3));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasParticleCoupling::deposit() {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(ev_deposit, 0, 0, 0, 0));
  const dem::ParticleStore &S = dem_->particles();
  const parallel::GridBox &cb = cells_.box();
  // 1. solid volume on the cells -> porosity on the gas partition
  solid_.assign(cells_.leaf_size(), 0.0);
  if (two_way_)
    for (size_t i = 0; i < S.n_local; ++i) {
      if (!S.owned[i]) continue;
      const double x[3] = {S.x[0][i], S.x[1][i], S.x[2][i]};
      scatter(cell_kernel(*grid_, x, kfloor_), cb, solid_, 1, 0, vp_);
    }
  PetscCall(VecSet(solid_vec_, 0.0));
  PetscCall(cells_.reduce(solid_, solid_vec_));
  {
    const PetscScalar *s;
    PetscScalar *e;
    PetscInt n;
    PetscCall(VecGetLocalSize(solid_vec_, &n));
    PetscCall(VecGetArrayRead(solid_vec_, &s));
    PetscCall(VecGetArray(gas_->porosity(), &e));
    double loc[3] = {0, 1e300, 0}, mx = 0; // clipped, min, sum
    for (PetscInt c = 0; c < n; ++c) {
      double eps = 1.0 - s[c] / vcell_;
      if (eps < eps_min_) eps = eps_min_, loc[0] += 1;
      e[c] = eps;
      loc[1] = std::min(loc[1], eps);
      loc[2] += eps;
      mx = std::max(mx, eps);
    }
    PetscCall(VecRestoreArray(gas_->porosity(), &e));
    PetscCall(VecRestoreArrayRead(solid_vec_, &s));
    double g[2], gmin[2] = {loc[1], -mx}, gm[2];
    const double sums[2] = {loc[0], loc[2]};
    PetscCallMPI(MPI_Allreduce(sums, g, 2, MPI_DOUBLE, MPI_SUM, grid_->comm()));
    PetscCallMPI(MPI_Allreduce(gmin, gm, 2, MPI_DOUBLE, MPI_MIN, grid_->comm()));
    stats_.clipped = (long)g[0];
    stats_.eps_mean = g[1] / grid_->n_cells();
    stats_.eps_min = gm[0];
    stats_.eps_max = -gm[1];
  }
  // 2. porosity back at the particles, their drag coefficients, and B, Bv on the faces
  PetscCall(cells_.bcast(gas_->porosity(), eps_));
  PetscCall(particle_drag(true));
  PetscCall(PetscLogEventEnd(ev_deposit, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// beta at every owned particle from its porosity and current slip; the DEM sub-steps re-evaluate it as
// c0 + c1 |u - v| (exact for Koch-Hill and Ergun, a tangent for Wen-Yu and Beetstra). With deposit_to_faces,
// also B and Bv for the gas (these use the velocities at the start of the flow step).
PetscErrorCode GasParticleCoupling::particle_drag(bool deposit_to_faces) {
  PetscFunctionBeginUser;
  dem::ParticleStore &S = dem_->particles();
  const parallel::GridBox &cb = cells_.box(), &fb_ = faces_.box();
  const double d = dem_->model().d, rho = gas_->density(), mu = gas_->viscosity();
  const auto law = law_;
  constexpr int U = dem::HeldGas::kGasVelocity;
  const bool dep = deposit_to_faces && two_way_;
  if (dep) B_.assign(faces_.leaf_size(), 0.0), Bv_.assign(faces_.leaf_size(), 0.0);
  double drag[3] = {0, 0, 0};
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    const double x[3] = {S.x[0][i], S.x[1][i], S.x[2][i]};
    double eps = gather(cell_kernel(*grid_, x, kfloor_), cb, eps_, 1, 0);
    eps = std::min(eps, 1.0 - 1e-9); // beta / (1 - eps) stays finite for a lone particle
    const double sx = S.fluid[U][i] - S.v[0][i], sy = S.fluid[U + 1][i] - S.v[1][i],
                 sz = S.fluid[U + 2][i] - S.v[2][i];
    const double slip = std::sqrt(sx * sx + sy * sy + sz * sz);
    const drag::Linear lin = drag::linearise(drag::prepare(law, eps, d, rho, mu), slip);
    const double k = vp_ / (1.0 - eps);
    S.fluid[dem::HeldGas::kDragC0][i] = k * lin.c0;
    S.fluid[dem::HeldGas::kDragC1][i] = k * lin.c1;
    const double c = k * (lin.c0 + lin.c1 * slip); // V beta / (1 - eps) [kg/s]
    drag[0] += c * sx, drag[1] += c * sy, drag[2] += c * sz;
    // The particle sees u_p = sum w eps_f u_f / eps_p (gather_superficial), so the gas's implicit coefficient
    // on face f is the same weight times eps_f / eps_p: the momentum the gas loses, sum V_cell (B u - Bv),
    // stays exactly what the particles gain.
    if (dep)
      for (int comp = 0; comp < 3; ++comp) {
        const KernelWeights kw = face_kernel(*grid_, x, comp, kfloor_);
        for (int z = 0; z < 2; ++z)
          for (int y = 0; y < 2; ++y)
            for (int xx = 0; xx < 2; ++xx) {
              const double w = kw.w(xx, y, z);
              if (w == 0.0) continue;
              const int fi = kw.i0[0] + xx, fj = kw.i0[1] + y, fk = kw.i0[2] + z;
              const long q = 3 * fb_.index(fi, fj, fk) + comp;
              B_[q] += w * c * face_porosity(*grid_, cb, eps_, comp, fi, fj, fk, kfloor_) / (eps * vcell_);
              Bv_[q] += w * c * S.v[comp][i] / vcell_;
            }
      }
  }
  PetscCallMPI(MPI_Allreduce(drag, stats_.drag_on_particles, 3, MPI_DOUBLE, MPI_SUM, grid_->comm()));
  if (deposit_to_faces) {
    PetscCall(VecSet(gas_->drag_coefficient(), 0.0));
    PetscCall(VecSet(gas_->drag_source(), 0.0));
    if (two_way_) {
      PetscCall(faces_.reduce(B_, gas_->drag_coefficient()));
      PetscCall(faces_.reduce(Bv_, gas_->drag_source()));
    }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasParticleCoupling::interpolate() {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(ev_interp, 0, 0, 0, 0));
  PetscCall(faces_.bcast(gas_->velocity(), u_));
  PetscCall(cells_.bcast(gas_->pressure(), p_));
  PetscCall(cells_.bcast(gas_->porosity(), eps_));
  dem::ParticleStore &S = dem_->particles();
  const parallel::GridBox &cb = cells_.box(), &fb_ = faces_.box();
  const auto &n = grid_->n;
  const auto &h = grid_->h;
  // pressure gradient on the faces around a particle, from the cell pressures of the box. Side walls carry no
  // normal gradient (no flux); the inflow face takes the first interior gradient; the top face has p = 0.
  auto grad_p = [&](int comp, int i, int j, int k) {
    const int idx[3] = {i, j, k};
    const int m = idx[comp];
    auto p_at = [&](int shift) {
      int q[3] = {i, j, k};
      q[comp] += shift;
      return p_[cb.index(q[0], q[1], q[2])];
    };
    if (m > 0 && m < n[comp]) return (p_at(0) - p_at(-1)) / h[comp];
    if (comp < 2) return 0.0;
    if (m == 0) return n[2] > 1 ? (p_at(1) - p_at(0)) / h[2] : 0.0;
    return (0.0 - p_at(-1)) / (0.5 * h[2]);
  };
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    const double x[3] = {S.x[0][i], S.x[1][i], S.x[2][i]};
    const double eps_p = std::min(gather(cell_kernel(*grid_, x, kfloor_), cb, eps_, 1, 0), 1.0 - 1e-9);
    for (int comp = 0; comp < 3; ++comp) {
      const KernelWeights kw = face_kernel(*grid_, x, comp, kfloor_);
      S.fluid[dem::HeldGas::kGasVelocity + comp][i] = gather_superficial(*grid_, kw, fb_, cb, u_, eps_, comp, kfloor_) / eps_p;
      double g = 0;
      for (int z = 0; z < 2; ++z)
        for (int y = 0; y < 2; ++y)
          for (int xx = 0; xx < 2; ++xx) {
            const double w = kw.w(xx, y, z);
            if (w != 0.0) g += w * grad_p(comp, kw.i0[0] + xx, kw.i0[1] + y, kw.i0[2] + z);
          }
      S.fluid[dem::HeldGas::kPressureForce + comp][i] = -vp_ * g;
    }
  }
  double pf[3] = {0, 0, 0};
  for (size_t i = 0; i < S.n_local; ++i)
    if (S.owned[i])
      for (int c = 0; c < 3; ++c) pf[c] += S.fluid[dem::HeldGas::kPressureForce + c][i];
  PetscCallMPI(MPI_Allreduce(pf, stats_.pressure_on_particles, 3, MPI_DOUBLE, MPI_SUM, grid_->comm()));
  PetscCall(particle_drag(false));
  PetscCall(PetscLogEventEnd(ev_interp, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

void GasParticleCoupling::add_particle_forces() {
  dem::ParticleStore &P = dem_->particles();
  const size_t n = P.n_local;
  // F = -V grad p + (c0 + c1 |u - v|)(u - v) with the particle's current v: the held data of this flow step.
  // Every local particle, owned and ghost alike, as the integration passes of the DEM do.
  const double *ux = P.fluid[dem::HeldGas::kGasVelocityX].data(), *uy = P.fluid[dem::HeldGas::kGasVelocityY].data(),
               *uz = P.fluid[dem::HeldGas::kGasVelocityZ].data();
  const double *gx = P.fluid[dem::HeldGas::kPressureForceX].data(), *gy = P.fluid[dem::HeldGas::kPressureForceY].data(),
               *gz = P.fluid[dem::HeldGas::kPressureForceZ].data();
  const double *c0 = P.fluid[dem::HeldGas::kDragC0].data(), *c1 = P.fluid[dem::HeldGas::kDragC1].data();
  const double *vx = P.v[0].data(), *vy = P.v[1].data(), *vz = P.v[2].data();
  double *fx = P.f[0].data(), *fy = P.f[1].data(), *fz = P.f[2].data();
  for (size_t i = 0; i < n; ++i) {
    const double sx = ux[i] - vx[i], sy = uy[i] - vy[i], sz = uz[i] - vz[i];
    const double k = c0[i] + c1[i] * std::sqrt(sx * sx + sy * sy + sz * sz);
    fx[i] += gx[i] + k * sx;
    fy[i] += gy[i] + k * sy;
    fz[i] += gz[i] + k * sz;
  }
}

PetscErrorCode GasParticleCoupling::momentum_balance(double particles[3], double gas[3]) {
  PetscFunctionBeginUser;
  // drag on the particles with the held coefficients and the current u at the particles
  PetscCall(faces_.bcast(gas_->velocity(), u_));
  PetscCall(cells_.bcast(gas_->porosity(), eps_));
  const dem::ParticleStore &S = dem_->particles();
  double loc[3] = {0, 0, 0};
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    const double x[3] = {S.x[0][i], S.x[1][i], S.x[2][i]};
    const double eps_p = std::min(gather(cell_kernel(*grid_, x, kfloor_), cells_.box(), eps_, 1, 0), 1.0 - 1e-9);
    double s[3];
    for (int c = 0; c < 3; ++c)
      s[c] = gather_superficial(*grid_, face_kernel(*grid_, x, c, kfloor_), faces_.box(), cells_.box(), u_, eps_, c, kfloor_) /
                 eps_p -
             S.v[c][i];
    const double slip = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
    const double k = S.fluid[dem::HeldGas::kDragC0][i] + S.fluid[dem::HeldGas::kDragC1][i] * slip;
    for (int c = 0; c < 3; ++c) loc[c] += k * s[c];
  }
  PetscCallMPI(MPI_Allreduce(loc, particles, 3, MPI_DOUBLE, MPI_SUM, grid_->comm()));
  // sink on the gas: V_cell (B u - Bv) summed over every face of the face DMDA
  const PetscScalar *B, *Bv, *u;
  PetscInt nl;
  PetscCall(VecGetLocalSize(gas_->velocity(), &nl));
  PetscCall(VecGetArrayRead(gas_->drag_coefficient(), &B));
  PetscCall(VecGetArrayRead(gas_->drag_source(), &Bv));
  PetscCall(VecGetArrayRead(gas_->velocity(), &u));
  double g[3] = {0, 0, 0};
  for (PetscInt q = 0; q < nl; ++q) g[q % 3] += vcell_ * (B[q] * u[q] - Bv[q]);
  PetscCall(VecRestoreArrayRead(gas_->velocity(), &u));
  PetscCall(VecRestoreArrayRead(gas_->drag_source(), &Bv));
  PetscCall(VecRestoreArrayRead(gas_->drag_coefficient(), &B));
  PetscCallMPI(MPI_Allreduce(g, gas, 3, MPI_DOUBLE, MPI_SUM, grid_->comm()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

double GasParticleCoupling::bed_pressure_drop() const {
  // The lowest pressure node is the centre of the bottom cell layer. The drag of the particles below it is
  // deposited on the first solved z-face (face_kernel: the inflow face is prescribed), so the pressure there
  // already carries the whole bed: no extrapolation to z = 0 (that would count the bottom half cell twice).
  const Grid &g = *grid_;
  double loc[2] = {0, 0}, glob[2];
  if (g.lo[2] == 0) {
    const PetscScalar *p;
    VecGetArrayRead(gas_->pressure(), &p);
    const int mx = g.hi[0] - g.lo[0], my = g.hi[1] - g.lo[1];
    for (int j = 0; j < my; ++j)
      for (int i = 0; i < mx; ++i) loc[0] += p[i + mx * j], loc[1] += 1;
    VecRestoreArrayRead(gas_->pressure(), &p);
  }
  MPI_Allreduce(loc, glob, 2, MPI_DOUBLE, MPI_SUM, g.comm());
  // less the gas's own hydrostatic head from there to the top, so that a bed at rest reads (W - buoyancy) / A
  const double head = gas_->density() * gravity_ * (g.box().length(2) - 0.5 * g.h[2]);
  return glob[1] > 0 ? glob[0] / glob[1] - head : 0.0;
}

} // namespace fb::coupling
