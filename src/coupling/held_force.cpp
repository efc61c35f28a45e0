// The held gas force of every DEM sub-step (GasParticleCoupling::add_particle_forces), in a file of its own
// because it is compiled with -fno-math-errno (src/CMakeLists.txt): with errno, GCC guards each square root with a
// branch to the library call, and that branch keeps the loop from being vectorised. The argument is a sum of
// squares, never negative, so errno is never set either way, and a square root is correctly rounded in either
// form: the same bits. The rest of the coupling stays compiled as before (other flags could contract its
// multiply-adds differently).
#include "fluidbed/coupling/coupling.hpp"

#include <cmath>

namespace fb::coupling {

namespace {
// The arrays are parameters so that GCC honours __restrict and vectorises the loop without run-time alias checks
// (14 arrays, three of them written: more checks than it versions a loop for), as the DEM's integration passes
// do (dem_system.cpp).
void held_force_pass(size_t n, const double *__restrict ux, const double *__restrict uy, const double *__restrict uz,
                     const double *__restrict gx, const double *__restrict gy, const double *__restrict gz,
                     const double *__restrict c0, const double *__restrict c1, const double *__restrict vx,
                     const double *__restrict vy, const double *__restrict vz, double mgx, double mgy, double mgz,
                     double *__restrict fx, double *__restrict fy, double *__restrict fz) {
  for (size_t i = 0; i < n; ++i) {
    const double sx = ux[i] - vx[i], sy = uy[i] - vy[i], sz = uz[i] - vz[i];
    const double k = c0[i] + c1[i] * std::sqrt(sx * sx + sy * sy + sz * sz);
    fx[i] = mgx + (gx[i] + k * sx);
    fy[i] = mgy + (gy[i] + k * sy);
    fz[i] = mgz + (gz[i] + k * sz);
  }
}
} // namespace

void GasParticleCoupling::add_particle_forces() {
  dem::ParticleStore &P = dem_->particles();
  // F = -V grad p + (c0 + c1 |u - v|)(u - v) with the particle's current v: the held data of this flow step.
  // It starts the force of the sub-step, f = m g + F, written without reading f (the DEM's kick_drift() leaves f
  // to this pass, DemSystem::set_weight_written_by_gas; called where it did not, f held m g: the same value). The
  // contacts add to it after, as they did to m g; m g + F is the sum the former f += F formed, the same bits.
  // Every local particle, owned and ghost alike, as the integration passes of the DEM do. A ghost's held data
  // are zeros (its slot is value-initialised when the ghosts are received at a rebuild, and interpolate() writes
  // owned particles only), so its term is +0 and its force m g; skipping the ghosts would not save their bytes,
  // which are interleaved with the owned particles' in the same stream.
  using H = dem::HeldGas;
  const double m = dem_->model().mass, *g = dem_->gravity();
  const double mg[3] = {m * g[0], m * g[1], m * g[2]}; // as DemSystem::first_half forms them
  held_force_pass(P.n_local, P.fluid[H::kGasVelocityX].data(), P.fluid[H::kGasVelocityY].data(),
                  P.fluid[H::kGasVelocityZ].data(), P.fluid[H::kPressureForceX].data(),
                  P.fluid[H::kPressureForceY].data(), P.fluid[H::kPressureForceZ].data(), P.fluid[H::kDragC0].data(),
                  P.fluid[H::kDragC1].data(), P.v[0].data(), P.v[1].data(), P.v[2].data(), mg[0], mg[1], mg[2],
                  P.f[0].data(), P.f[1].data(), P.f[2].data());
}

} // namespace fb::coupling
