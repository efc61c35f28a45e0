#include "fluidbed/coupling/coupling.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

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

// Offsets of a kernel's 8 nodes from its lower node in a box array (node order x + 2 y + 4 z, as weights8).
inline void node_offsets(const parallel::GridBox &b, long off[8]) {
  const long nx = b.hi[0] - b.lo[0], nxy = nx * (b.hi[1] - b.lo[1]);
  for (int n = 0; n < 8; ++n) off[n] = (n & 1) + nx * ((n >> 1) & 1) + nxy * (n >> 2);
}

PetscLogEvent ev_deposit = -1, ev_interp;
} // namespace

// Once per flow step on the face box instead of at each of a particle's 24 face nodes: the face porosity
// (face_porosity) and, for interpolate(), the pressure gradient, with the same formulas (the same numbers).
// Face points whose cells lie outside the cell box get NaN: no kernel reaches them (the transfers' margin).
void GasParticleCoupling::face_fields(bool with_eps, bool with_gradp) {
  const Grid &g = *grid_;
  const parallel::GridBox &cb = cells_.box(), &fb_ = faces_.box();
  const auto &n = g.n;
  const auto &h = g.h;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (with_eps) epsf_.resize(faces_.leaf_size());
  if (with_gradp) gradp_.resize(faces_.leaf_size());
  auto in_cells = [&](int d, int c) { return c >= cb.lo[d] && c < cb.hi[d]; };
  long q = 0;
  for (int k = fb_.lo[2]; k < fb_.hi[2]; ++k)
    for (int j = fb_.lo[1]; j < fb_.hi[1]; ++j)
      for (int i = fb_.lo[0]; i < fb_.hi[0]; ++i)
        for (int comp = 0; comp < 3; ++comp, ++q) {
          const int idx[3] = {i, j, k};
          bool side = true; // the two directions along the face: the cell of the same index must be in the box
          for (int d = 0; d < 3; ++d)
            if (d != comp) side = side && in_cells(d, idx[d]);
          // face_porosity: cells lo and hi along comp
          const int m = idx[comp];
          const int lo = (comp == 2 && kfloor_ > 0 && m == kfloor_) ? m : std::max(0, m - 1);
          const int hi = std::min(n[comp] - 1, m);
          if (!with_eps) {
          } else if (side && in_cells(comp, lo) && in_cells(comp, hi)) {
            int a[3] = {i, j, k}, b[3] = {i, j, k};
            a[comp] = lo, b[comp] = hi;
            epsf_[q] = 0.5 * (eps_[cb.index(a[0], a[1], a[2])] + eps_[cb.index(b[0], b[1], b[2])]);
          } else epsf_[q] = nan;
          if (!with_gradp) continue;
          // the interpolation's grad_p: side walls carry no normal gradient (no flux); the inflow face takes the
          // first interior gradient; the top face has p = 0
          auto p_at = [&](int shift) {
            int c[3] = {i, j, k};
            c[comp] += shift;
            return p_[cb.index(c[0], c[1], c[2])];
          };
          double gp = nan;
          if (m > 0 && m < n[comp]) {
            if (side && in_cells(comp, m) && in_cells(comp, m - 1)) gp = (p_at(0) - p_at(-1)) / h[comp];
          } else if (comp < 2) gp = 0.0;
          else if (m == 0) {
            if (n[2] <= 1) gp = 0.0;
            else if (side && in_cells(2, 0) && in_cells(2, 1)) gp = (p_at(1) - p_at(0)) / h[2];
          } else if (side && in_cells(2, m - 1)) gp = (0.0 - p_at(-1)) / (0.5 * h[2]);
          gradp_[q] = gp;
        }
}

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
  held_.valid = false; // new boxes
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
  if (two_way_) {
    long off[8];
    node_offsets(cb, off);
    for (size_t i = 0; i < S.n_local; ++i) {
      if (!S.owned[i]) continue;
      const double x[3] = {S.x[0][i], S.x[1][i], S.x[2][i]};
      const KernelWeights k = cell_kernel(*grid_, x, kfloor_);
      double w[8];
      weights8(k, w);
      double *a = solid_.data() + cb.index(k.i0[0], k.i0[1], k.i0[2]);
      for (int q = 0; q < 8; ++q)
        if (w[q] != 0.0) a[off[q]] += w[q] * vp_;
    }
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
  face_fields(true, false);
  PetscCall(particle_drag(true));
  held_.valid = true; // interpolate() after the gas step finds the same porosity here
  PetscCall(PetscLogEventEnd(ev_deposit, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// beta at every owned particle from its porosity and current slip; the DEM sub-steps re-evaluate it as
// c0 + c1 |u - v| (exact for Koch-Hill and Ergun, a tangent for Wen-Yu and Beetstra). With deposit_to_faces,
// also B and Bv for the gas (these use the velocities at the start of the flow step). One pass over the
// particles: the kernels are found once per particle (point_kernels), the face porosity once per face
// (face_fields). The particle's porosity and the law's slip-independent coefficients are kept (held_) for
// interpolate(), which sees the same porosity after the gas step.
PetscErrorCode GasParticleCoupling::particle_drag(bool deposit_to_faces) {
  PetscFunctionBeginUser;
  dem::ParticleStore &S = dem_->particles();
  const parallel::GridBox &cb = cells_.box(), &fb_ = faces_.box();
  const double d = dem_->model().d, rho = gas_->density(), mu = gas_->viscosity();
  const auto law = law_;
  constexpr int U = dem::HeldGas::kGasVelocity;
  const bool dep = deposit_to_faces && two_way_;
  if (dep) B_.assign(faces_.leaf_size(), 0.0), Bv_.assign(faces_.leaf_size(), 0.0);
  held_.eps.resize(S.n_local);
  held_.c0.resize(S.n_local), held_.c1.resize(S.n_local);
  long coff[8], foff[8];
  node_offsets(cb, coff);
  node_offsets(fb_, foff);
  // the box arrays by pointer: GCC would otherwise load each vector's data pointer again at every node
  const double *ef = epsf_.data();
  double *Bp = B_.data(), *Bvp = Bv_.data();
  double drag[3] = {0, 0, 0};
  double *c0s = S.fluid[dem::HeldGas::kDragC0].data(), *c1s = S.fluid[dem::HeldGas::kDragC1].data();
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    const double x[3] = {S.x[0][i], S.x[1][i], S.x[2][i]};
    PointKernels pk;
    point_kernels(*grid_, x, kfloor_, &pk);
    double w[8];
    weights8(pk.cell, w);
    const double *e = eps_.data() + cb.index(pk.cell.i0[0], pk.cell.i0[1], pk.cell.i0[2]);
    double eps = 0;
    for (int q = 0; q < 8; ++q)
      if (w[q] != 0.0) eps += w[q] * e[coff[q]];
    eps = std::min(eps, 1.0 - 1e-9); // beta / (1 - eps) stays finite for a lone particle
    const double sx = S.fluid[U][i] - S.v[0][i], sy = S.fluid[U + 1][i] - S.v[1][i],
                 sz = S.fluid[U + 2][i] - S.v[2][i];
    const double slip = std::sqrt(sx * sx + sy * sy + sz * sz);
    const drag::Linear lin = drag::linearise(drag::prepare(law, eps, d, rho, mu), slip);
    held_.eps[i] = eps, held_.c0[i] = lin.c0, held_.c1[i] = lin.c1;
    const double k = vp_ / (1.0 - eps);
    c0s[i] = k * lin.c0;
    c1s[i] = k * lin.c1;
    const double c = k * (lin.c0 + lin.c1 * slip); // V beta / (1 - eps) [kg/s]
    // (interpolate() gives the drag_on_particles that is shown; this sum stays because without it GCC contracts
    // c into different multiply-adds, and B, Bv, hence the run, would change in the last bit)
    drag[0] += c * sx, drag[1] += c * sy, drag[2] += c * sz;
    if (!dep) continue;
    // The particle sees u_p = sum w eps_f u_f / eps_p (gather_superficial), so the gas's implicit coefficient
    // on face f is the same weight times eps_f / eps_p: the momentum the gas loses, sum V_cell (B u - Bv),
    // stays exactly what the particles gain.
    // per node: B += w c eps_f / (eps_p V_cell), Bv += w c v / V_cell, with the particle's factors found once
    const double cb = c / (eps * vcell_);
    for (int comp = 0; comp < 3; ++comp) {
      const KernelWeights &kw = pk.face[comp];
      weights8(kw, w);
      const long base = 3 * fb_.index(kw.i0[0], kw.i0[1], kw.i0[2]) + comp;
      const double cv = c * S.v[comp][i] / vcell_;
      for (int n = 0; n < 8; ++n) {
        if (w[n] == 0.0) continue;
        const long q = base + 3 * foff[n];
        Bp[q] += w[n] * ef[q] * cb;
        Bvp[q] += w[n] * cv;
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
  // after deposit() the porosity on the box, the face porosity and each particle's porosity are those the gas
  // step had (it does not change the porosity, nor the particles move): kept, not transferred and found again
  const bool held = held_.valid;
  if (!held) PetscCall(cells_.bcast(gas_->porosity(), eps_));
  face_fields(!held, true);
  dem::ParticleStore &S = dem_->particles();
  const parallel::GridBox &cb = cells_.box(), &fb_ = faces_.box();
  const double d = dem_->model().d, rho = gas_->density(), mu = gas_->viscosity();
  const auto law = law_;
  constexpr int U = dem::HeldGas::kGasVelocity;
  long coff[8], foff[8];
  node_offsets(cb, coff);
  node_offsets(fb_, foff);
  const double *ef = epsf_.data(), *uf = u_.data(), *gp = gradp_.data(); // (as in particle_drag)
  // Koch-Hill's coefficients do not depend on the slip (linearise): deposit()'s, at the same porosity, serve
  const bool reuse = held && law == drag::Law::KochHill;
  double sums[6] = {0, 0, 0, 0, 0, 0}; // pressure force, drag
  double *c0s = S.fluid[dem::HeldGas::kDragC0].data(), *c1s = S.fluid[dem::HeldGas::kDragC1].data();
  for (size_t i = 0; i < S.n_local; ++i) {
    if (!S.owned[i]) continue;
    const double x[3] = {S.x[0][i], S.x[1][i], S.x[2][i]};
    PointKernels pk;
    point_kernels(*grid_, x, kfloor_, &pk);
    double w[8];
    double eps_p;
    if (held) eps_p = held_.eps[i];
    else {
      weights8(pk.cell, w);
      const double *e = eps_.data() + cb.index(pk.cell.i0[0], pk.cell.i0[1], pk.cell.i0[2]);
      double s = 0;
      for (int q = 0; q < 8; ++q)
        if (w[q] != 0.0) s += w[q] * e[coff[q]];
      eps_p = std::min(s, 1.0 - 1e-9);
    }
    double uv[3];
    for (int comp = 0; comp < 3; ++comp) {
      const KernelWeights &kw = pk.face[comp];
      weights8(kw, w);
      const long base = 3 * fb_.index(kw.i0[0], kw.i0[1], kw.i0[2]) + comp;
      double su = 0, g = 0; // sum w eps_f u_f (gather_superficial), sum w grad p: each in node order
      for (int n = 0; n < 8; ++n) {
        if (w[n] == 0.0) continue;
        const long q = base + 3 * foff[n];
        su += w[n] * ef[q] * uf[q];
        g += w[n] * gp[q];
      }
      uv[comp] = su / eps_p;
      S.fluid[U + comp][i] = uv[comp];
      const double pfc = -vp_ * g;
      S.fluid[dem::HeldGas::kPressureForce + comp][i] = pfc;
      sums[comp] += pfc;
    }
    // the drag coefficients at the new gas velocity (particle_drag(false) before)
    const double sx = uv[0] - S.v[0][i], sy = uv[1] - S.v[1][i], sz = uv[2] - S.v[2][i];
    const double slip = std::sqrt(sx * sx + sy * sy + sz * sz);
    const double eps = eps_p;
    const drag::Linear lin =
        reuse ? drag::Linear{held_.c0[i], held_.c1[i]} : drag::linearise(drag::prepare(law, eps, d, rho, mu), slip);
    const double k = vp_ / (1.0 - eps);
    c0s[i] = k * lin.c0;
    c1s[i] = k * lin.c1;
    const double c = k * (lin.c0 + lin.c1 * slip);
    sums[3] += c * sx, sums[4] += c * sy, sums[5] += c * sz;
  }
  double all[6]; // diagnostics (the progress line): one reduction for both
  PetscCallMPI(MPI_Allreduce(sums, all, 6, MPI_DOUBLE, MPI_SUM, grid_->comm()));
  for (int c = 0; c < 3; ++c) stats_.pressure_on_particles[c] = all[c], stats_.drag_on_particles[c] = all[3 + c];
  held_.valid = false;
  PetscCall(PetscLogEventEnd(ev_interp, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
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
