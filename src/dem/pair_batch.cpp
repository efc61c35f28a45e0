#include "fluidbed/dem/pair_batch.hpp"

#include <algorithm>
#include <cmath>

namespace fb::dem {

// The arithmetic is the scalar path's (contact_forces.cpp, pairs()), expression for expression, with
// contact_window() and the sliding branch as selects, so that GCC contracts it into the same FMAs and the
// results are the same bits. Without AVX-512's masked operations GCC if-converts the loop only if
// floating-point operations may be speculated: this file is compiled with -fno-trapping-math
// (src/CMakeLists.txt; it changes no value, and every lane's operands are finite, see the divisors below).
template <bool Tangential, bool Rotation>
void evaluate_pair_batch(PairBatch &B, int m, double d, double R, const ContactCoefficients &c, double dt) {
  const double half = 0.5 * dt, kn = c.kn, eta_n = c.eta_n, kt = c.kt, eta_t = c.eta_t, mu = c.mu, ik = -1.0 / c.kt;
  double *__restrict DX = B.dx, *__restrict DY = B.dy, *__restrict DZ = B.dz, *__restrict R2 = B.r2;
  double *__restrict VX = B.vx, *__restrict VY = B.vy, *__restrict VZ = B.vz;
  double *__restrict WX = B.wx, *__restrict WY = B.wy, *__restrict WZ = B.wz;
  double *__restrict SX = B.sx, *__restrict SY = B.sy, *__restrict SZ = B.sz;
  double *__restrict NX = B.nx, *__restrict NY = B.ny, *__restrict NZ = B.nz;
  double *__restrict DL = B.delta, *__restrict PH = B.phi, *__restrict FN = B.fn;
  double *__restrict TX = B.tx, *__restrict TY = B.ty, *__restrict TZ = B.tz;
  double *__restrict FNX = B.fnx, *__restrict FNY = B.fny, *__restrict FNZ = B.fnz;
#pragma omp simd
  for (int i = 0; i < m; ++i) {
    const double r = std::sqrt(R2[i]), inv = 1.0 / r;
    const double nx = DX[i] * inv, ny = DY[i] * inv, nz = DZ[i] * inv;
    const double delta = d - r;
    double vrx = VX[i], vry = VY[i], vrz = VZ[i];
    if (Rotation) {
      const double wsx = WX[i], wsy = WY[i], wsz = WZ[i];
      vrx += R * (wsy * nz - wsz * ny);
      vry += R * (wsz * nx - wsx * nz);
      vrz += R * (wsx * ny - wsy * nx);
    }
    const double vn = vrx * nx + vry * ny + vrz * nz;
    // contact_window(delta, vn, dt)
    const double avn = std::fabs(vn);
    // (the lanes a select drops divide by 1, so that no lane makes an inf or a NaN: -fp_trap stays usable)
    const bool full = delta >= avn * half;
    double p = 0.5 + delta / (full ? 1.0 : avn * dt);
    p = p < 0.0 ? 0.0 : (p > 1.0 ? 1.0 : p);
    const double early = std::min(p, 0.5) * dt, late = std::max(0.0, p - 0.5) * dt;
    const double phi = full ? 1.0 : p;
    const double before = full ? half : (vn > 0.0 ? late : early), after = full ? half : (vn > 0.0 ? early : late);
    const double Fn = -kn * (delta > 0.0 ? delta : 0.0) - eta_n * phi * vn;
    NX[i] = nx, NY[i] = ny, NZ[i] = nz, DL[i] = delta, PH[i] = phi, FN[i] = Fn;
    if (Tangential) {
      const double vtx = vrx - vn * nx, vty = vry - vn * ny, vtz = vrz - vn * nz;
      double sx = SX[i], sy = SY[i], sz = SZ[i];
      const double sn = sx * nx + sy * ny + sz * nz, hb = before, ha = after, et = eta_t * phi;
      sx = sx - sn * nx + vtx * hb;
      sy = sy - sn * ny + vty * hb;
      sz = sz - sn * nz + vtz * hb;
      double ftx = -kt * sx - et * vtx, fty = -kt * sy - et * vty, ftz = -kt * sz - et * vtz;
      const double ft2 = ftx * ftx + fty * fty + ftz * ftz, fmax = mu * std::fabs(Fn);
      const bool slide = ft2 > fmax * fmax;
      const double s = fmax / (slide ? std::sqrt(ft2) : 1.0);
      ftx = slide ? ftx * s : ftx, fty = slide ? fty * s : fty, ftz = slide ? ftz * s : ftz;
      sx = slide ? (ftx + et * vtx) * ik : sx;
      sy = slide ? (fty + et * vty) * ik : sy;
      sz = slide ? (ftz + et * vtz) * ik : sz;
      SX[i] = sx + vtx * ha, SY[i] = sy + vty * ha, SZ[i] = sz + vtz * ha;
      TX[i] = ftx, TY[i] = fty, TZ[i] = ftz;
      // The scalar path computes Fn n before the sliding branch and adds ft after it, in another basic block,
      // where GCC does not contract: the product is rounded there, so it is rounded here (stored), not fused
      // with the addition in stage (3).
      FNX[i] = Fn * nx, FNY[i] = Fn * ny, FNZ[i] = Fn * nz;
    }
  }
}


void scaled_speeds(const double *__restrict vx, const double *__restrict vy, const double *__restrict vz, size_t n,
                   double c, double *__restrict hs) {
#pragma omp simd
  for (size_t i = 0; i < n; ++i) hs[i] = c * std::sqrt(vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i]);
}

template void evaluate_pair_batch<true, true>(PairBatch &, int, double, double, const ContactCoefficients &, double);
template void evaluate_pair_batch<true, false>(PairBatch &, int, double, double, const ContactCoefficients &, double);
template void evaluate_pair_batch<false, false>(PairBatch &, int, double, double, const ContactCoefficients &, double);

} // namespace fb::dem
