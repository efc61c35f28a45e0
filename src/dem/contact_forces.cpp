#include "fluidbed/dem/contact_forces.hpp"
#include "fluidbed/dem/pair_batch.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

namespace fb::dem {

namespace {

// A contact inside a step. The force sample at t_n stands for the impulse over [t_n - dt/2, t_n + dt/2] (half
// of it in each kick). Near the start and the end of a contact only part of that window is in contact, and the
// dashpot, unlike the spring, jumps there: counting it for the whole window is a first-order error in dt that
// depends on where in a step the contact begins (1 % in e_n at N_c = 20). With the overlap delta (negative: a
// gap) and the approach speed vn, the crossing is at t_n - delta / vn; phi is the fraction of the window in
// contact, before/after the in-contact time on either side of t_n (for the tangential spring).
struct ContactWindow {
  double phi, before, after;
};
inline ContactWindow contact_window(double delta, double vn, double dt) {
  const double half = 0.5 * dt, avn = std::fabs(vn);
  if (delta >= avn * half) return {1.0, half, half}; // the whole window is in contact: the common case
  double phi = 0.5 + delta / (avn * dt);
  phi = phi < 0.0 ? 0.0 : (phi > 1.0 ? 1.0 : phi);
  const double early = std::min(phi, 0.5) * dt, late = std::max(0.0, phi - 0.5) * dt;
  return vn > 0.0 ? ContactWindow{phi, late, early} : ContactWindow{phi, early, late};
}
// Which gaps can have phi > 0: delta > -|vn| dt / 2, and |vn| <= |v_a - v_b| <= 2 v_max between particles
// (the rotational part of the contact-point velocity is normal to n), |vn| <= v_max against a wall. So pairs
// closer than d + v_max dt and walls closer than R + v_max dt / 2 are evaluated, the rest skipped before the
// square root. v_max bounds the speeds of every particle the rank holds (DemSystem), 1e-4 relative margin.
inline double pair_reach(double d, double vmax, double dt) { return d + 1.0001 * vmax * dt + 1e-15 * d; }
inline double wall_reach(double vmax, double dt) { return 0.5 * 1.0001 * vmax * dt; }

// One contact of a sphere with a plane whose outward normal from the particle is n (= +-e_axis).
// xi is the tangential spring (3), f/t accumulate force and torque on the particle. Returns the normal force
// the particle exerts on the wall (positive when pushing).
template <bool Tangential, bool Rotation>
inline double wall_contact(int axis, double sign, double delta, const double v[3], const double w[3], double *xi,
                           const ContactCoefficients &c, double R, double dt, double f[3], double t[3]) {
  double n[3] = {0, 0, 0};
  n[axis] = sign;
  double vr[3] = {v[0], v[1], v[2]};
  if (Rotation) { // velocity of the contact point: v + w x (R n)
    vr[0] += R * (w[1] * n[2] - w[2] * n[1]);
    vr[1] += R * (w[2] * n[0] - w[0] * n[2]);
    vr[2] += R * (w[0] * n[1] - w[1] * n[0]);
  }
  const double vn = vr[axis] * sign;
  const ContactWindow W = contact_window(delta, vn, dt);
  if (W.phi <= 0.0) {
    xi[0] = xi[1] = xi[2] = 0.0;
    return 0.0;
  }
  const double Fn = -c.kn * (delta > 0.0 ? delta : 0.0) - c.eta_n * W.phi * vn; // along n
  f[axis] += Fn * sign;
  if (Tangential) {
    double vt[3] = {vr[0], vr[1], vr[2]};
    vt[axis] = 0.0;
    xi[axis] = 0.0; // keep the spring in the tangent plane
    // xi holds s = spring + (in-contact time after the last sample) v_t, so that spring(n+1) = s + (in-contact
    // time before this sample) v_t(n+1): the trapezoidal (second-order) integral of the tangential velocity
    double sp[3], ft[3], ft2 = 0;
    for (int k = 0; k < 3; ++k) {
      sp[k] = xi[k] + W.before * vt[k];
      ft[k] = -c.kt * sp[k] - c.eta_t * W.phi * vt[k];
      ft2 += ft[k] * ft[k];
    }
    const double fmax = c.mu * std::fabs(Fn);
    if (ft2 > fmax * fmax) { // sliding: Coulomb limit, spring set to what the limited force implies
      const double s = fmax / std::sqrt(ft2);
      for (int k = 0; k < 3; ++k) ft[k] *= s, sp[k] = -(ft[k] + c.eta_t * W.phi * vt[k]) / c.kt;
    }
    for (int k = 0; k < 3; ++k) f[k] += ft[k], xi[k] = sp[k] + W.after * vt[k];
    if (Rotation) { // t += (R n) x ft
      t[0] += R * (n[1] * ft[2] - n[2] * ft[1]);
      t[1] += R * (n[2] * ft[0] - n[0] * ft[2]);
      t[2] += R * (n[0] * ft[1] - n[1] * ft[0]);
    }
  }
  return -Fn;
}

template <bool Tangential, bool Rotation>
void walls(ParticleStore &P, const std::vector<int32_t> &near, double *wall_xi, const Box &box,
           const ContactModel &cm, double dt, double vmax, ForceTally &tally) {
  const double R = cm.R, band = -wall_reach(vmax, dt) - 1e-15 * cm.d;
  for (size_t k = 0; k < near.size(); ++k) {
    const int32_t i = near[k];
    double *xi_all = wall_xi + 9 * k;
    for (int axis = 0; axis < 3; ++axis) {
      const double p = P.x[axis][i];
      const double dlo = R - (p - box.lo[axis]), dhi = R - (box.hi[axis] - p);
      double *xi = xi_all + 3 * axis;
      if (dlo <= band && dhi <= band) {
        xi[0] = xi[1] = xi[2] = 0.0;
        continue;
      }
      const bool low = dlo > dhi;
      const double v[3] = {P.v[0][i], P.v[1][i], P.v[2][i]}, w[3] = {P.w[0][i], P.w[1][i], P.w[2][i]};
      double f[3] = {0, 0, 0}, t[3] = {0, 0, 0};
      double push = wall_contact<Tangential, Rotation>(axis, low ? -1.0 : 1.0, low ? dlo : dhi, v, w, xi, cm.pw, R,
                                                       dt, f, t);
      for (int k = 0; k < 3; ++k) P.f[k][i] += f[k], P.t[k][i] += t[k];
      tally.wall_normal[2 * axis + (low ? 0 : 1)] += push;
      if (axis < 2) tally.side_wall_z += f[2];
      const double ov = (low ? dlo : dhi) / cm.d;
      if (ov > 0.0) ++tally.wall_contacts;
      if (ov > tally.max_overlap) tally.max_overlap = ov;
    }
  }
}

// A pair's squared distance, formed the same way in the filter and in both kernels' evaluations (their results
// must be the same bits): with FMA as fma(dz, dz, fma(dx, dx, dy dy)), written out so that the compiler's
// contraction of dx dx + dy dy + dz dz, which may differ from one loop to another, does not decide it.
inline double distance2(double dx, double dy, double dz) {
#if defined(__FMA__)
  return std::fma(dz, dz, std::fma(dx, dx, dy * dy));
#else
  return dx * dx + dy * dy + dz * dz;
#endif
}

// The distance filter of one chunk of a half list (m <= 64 entries from nb): the mask of the entries within reach
// (r2 < dc2, bit k for entry k), and in *zap the mask of those out of reach whose spring is flagged as held. The
// kernels recompute a candidate's dx, dy, dz and r2 from the same expressions (the same bits) rather than store
// every entry's. Branch-free: in the agitated bed 70 % of the entries are gaps, and a branch on the filter
// mispredicted 40 % of the time. Scalar: on this Zen 4 host it is 2-4 % faster than four entries at a time with
// AVX2 gathers, and equal to eight with AVX-512 (docs/benchmark.md, round 8).
inline uint64_t filter_mask(const double *__restrict X, const double *__restrict Y, const double *__restrict Z,
                            const uint32_t *__restrict nb, int m, double xa, double ya, double za, double dc2,
                            uint64_t *zap) {
  uint64_t hits = 0, held = 0;
  for (int k = 0; k < m; ++k) {
    const uint32_t raw = nb[k];
    const int32_t b = (int32_t)(raw & NeighborList::kIndex);
    const double dx = X[b] - xa, dy = Y[b] - ya, dz = Z[b] - za;
    const double r2 = distance2(dx, dy, dz);
    hits |= (uint64_t)(r2 < dc2) << k;
    held |= (uint64_t)(raw >> 31) << k;
  }
  const uint64_t valid = m >= 64 ? ~0ull : (1ull << m) - 1;
  *zap = held & ~hits & valid;
  return hits & valid;
}

// The filter over a chunk of m consecutive entries of any owners, for the batched kernel: the same dx, dy, dz and
// r2 as filter_mask's, the owner's position read per entry. On entry own[k] is the last particle whose list starts
// at entry k (-1: none does), base the owner of the entry before the chunk; the owner of entry k is the largest of
// them up to k (the offsets are sorted), left in own[k] for the copy.
inline uint64_t filter_mask_flat(const double *__restrict X, const double *__restrict Y, const double *__restrict Z,
                                 const double *__restrict HS, const uint32_t *__restrict nb, int32_t base, int m,
                                 double d1, int32_t *__restrict own, uint64_t *zap) {
  uint64_t hits = 0, held = 0;
  int32_t a = base;
  for (int k = 0; k < m; ++k) {
    a = std::max(a, own[k]);
    own[k] = a;
    const uint32_t raw = nb[k];
    const int32_t b = (int32_t)(raw & NeighborList::kIndex);
    const double dx = X[b] - X[a], dy = Y[b] - Y[a], dz = Z[b] - Z[a];
    const double r2 = distance2(dx, dy, dz), reach = d1 + HS[a] + HS[b];
    hits |= (uint64_t)(r2 < reach * reach) << k;
    held |= (uint64_t)(raw >> 31) << k;
  }
  const uint64_t valid = m >= 64 ? ~0ull : (1ull << m) - 1;
  *zap = held & ~hits & valid;
  return hits & valid;
}

// The entries of a chunk (from entry c_begin) out of reach whose spring is flagged as held (zap, from the filter):
// the spring zeroed and the flag cleared. Only a pair that just separated holds one (rare); the flag says so
// without reading the spring.
inline void clear_history(uint64_t zap, int32_t c_begin, uint32_t *__restrict nb, double *__restrict SP) {
  for (uint64_t z = zap; z; z &= z - 1) {
    const int32_t e = c_begin + std::countr_zero(z);
    double *xi = SP + 3 * (size_t)e;
    xi[0] = xi[1] = xi[2] = 0.0;
    nb[e] &= NeighborList::kIndex;
  }
}

// The pair kernel, scalar path. Forces on a from its own list are summed in registers in list order, the
// reaction on each partner b is added when a is visited; both orders are the global (bin, id) order (see
// neighbor_list.hpp). GCC's basic-block vectoriser is kept out of it, as out of the batched kernel's stage (3):
// it would pack a pair's x, y, z into vectors and contract the arithmetic otherwise than the batch's evaluation.
template <bool Tangential, bool Rotation>
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("no-tree-slp-vectorize")))
#endif
void pairs(ParticleStore &P, NeighborList &nl, const ContactModel &cm, double dt, double vmax, ForceTally &tally) {
  const size_t n = P.n_local;
  const double d = cm.d, R = cm.R, dc = pair_reach(d, vmax, dt), dc2 = dc * dc;
  const ContactCoefficients c = cm.pp;
  const double *__restrict X = P.x[0].data(), *__restrict Y = P.x[1].data(), *__restrict Z = P.x[2].data();
  const double *__restrict VX = P.v[0].data(), *__restrict VY = P.v[1].data(), *__restrict VZ = P.v[2].data();
  const double *__restrict WX = P.w[0].data(), *__restrict WY = P.w[1].data(), *__restrict WZ = P.w[2].data();
  double *__restrict FX = P.f[0].data(), *__restrict FY = P.f[1].data(), *__restrict FZ = P.f[2].data();
  double *__restrict TX = P.t[0].data(), *__restrict TY = P.t[1].data(), *__restrict TZ = P.t[2].data();
  const int32_t *off = nl.offset.data();
  uint32_t *__restrict nb = nl.nbr.data();
  double *__restrict SP = nl.spring.data();
  constexpr uint32_t kHeld = NeighborList::kHeld, kIndex = NeighborList::kIndex;
  long contacts = 0;
  double max_delta = 0;
  constexpr int kChunk = 64;
  for (size_t a = 0; a < n; ++a) {
    const int32_t e0 = off[a], e1 = off[a + 1];
    if (e0 == e1) continue;
    const double xa = X[a], ya = Y[a], za = Z[a];
    const double vxa = VX[a], vya = VY[a], vza = VZ[a];
    const double wxa = WX[a], wya = WY[a], wza = WZ[a];
    double fxa = 0, fya = 0, fza = 0, txa = 0, tya = 0, tza = 0;
    // Two passes over each chunk of a's list: the filter (filter_mask) computes every distance and marks the
    // candidates, then they are evaluated in list order, so the sums are the same as one pass's, bit for bit.
    for (int32_t c_begin = e0; c_begin < e1; c_begin += kChunk) {
      uint64_t zap;
      const uint64_t hits = filter_mask(X, Y, Z, nb + c_begin, std::min(e1 - c_begin, kChunk), xa, ya, za, dc2, &zap);
      if (Tangential) clear_history(zap, c_begin, nb, SP); // out of reach: no history
      for (uint64_t h = hits; h; h &= h - 1) {
      const int k = std::countr_zero(h);
      const int32_t e = c_begin + k;
      const int32_t b = (int32_t)(nb[e] & kIndex);
      double *__restrict xi = SP + 3 * (size_t)e;
      const double dx = X[b] - xa, dy = Y[b] - ya, dz = Z[b] - za;
      const double r2 = distance2(dx, dy, dz);
      const double r = std::sqrt(r2), inv = 1.0 / r;
      const double nx = dx * inv, ny = dy * inv, nz = dz * inv; // from a to b
      const double delta = d - r;
      // velocity of a relative to b at the contact point
      double vrx = vxa - VX[b], vry = vya - VY[b], vrz = vza - VZ[b];
      double wsx = 0, wsy = 0, wsz = 0;
      if (Rotation) {
        wsx = wxa + WX[b], wsy = wya + WY[b], wsz = wza + WZ[b];
        vrx += R * (wsy * nz - wsz * ny);
        vry += R * (wsz * nx - wsx * nz);
        vrz += R * (wsx * ny - wsy * nx);
      }
      const double vn = vrx * nx + vry * ny + vrz * nz;
      const ContactWindow W = contact_window(delta, vn, dt);
      if (W.phi <= 0.0) {
        if (Tangential) xi[0] = xi[1] = xi[2] = 0.0, nb[e] = (uint32_t)b;
        continue;
      }
      if (delta > 0.0) ++contacts, max_delta = delta > max_delta ? delta : max_delta;
      const double Fn = -c.kn * (delta > 0.0 ? delta : 0.0) - c.eta_n * W.phi * vn; // force on a along n
      double fx = Fn * nx, fy = Fn * ny, fz = Fn * nz;
      if (Tangential) {
        const double vtx = vrx - vn * nx, vty = vry - vn * ny, vtz = vrz - vn * nz;
        // xi holds s = spring + (in-contact time after the last sample) v_t: adding the in-contact time before
        // this sample times v_t(n+1) integrates the tangential velocity by the trapezoidal rule (second order);
        // s is kept in the current tangent plane
        double sx = xi[0], sy = xi[1], sz = xi[2];
        const double sn = sx * nx + sy * ny + sz * nz, hb = W.before, ha = W.after, et = c.eta_t * W.phi;
        sx = sx - sn * nx + vtx * hb;
        sy = sy - sn * ny + vty * hb;
        sz = sz - sn * nz + vtz * hb;
        double ftx = -c.kt * sx - et * vtx, fty = -c.kt * sy - et * vty, ftz = -c.kt * sz - et * vtz;
        const double ft2 = ftx * ftx + fty * fty + ftz * ftz, fmax = c.mu * std::fabs(Fn);
        if (ft2 > fmax * fmax) { // sliding
          const double s = fmax / std::sqrt(ft2);
          ftx *= s, fty *= s, ftz *= s;
          const double ik = -1.0 / c.kt;
          sx = (ftx + et * vtx) * ik, sy = (fty + et * vty) * ik, sz = (ftz + et * vtz) * ik;
        }
        xi[0] = sx + vtx * ha, xi[1] = sy + vty * ha, xi[2] = sz + vtz * ha;
        nb[e] = (uint32_t)b | kHeld;
        fx += ftx, fy += fty, fz += ftz;
        if (Rotation) { // both spheres get (R n) x ft
          const double tx = R * (ny * ftz - nz * fty), ty = R * (nz * ftx - nx * ftz), tz = R * (nx * fty - ny * ftx);
          txa += tx, tya += ty, tza += tz;
          TX[b] += tx, TY[b] += ty, TZ[b] += tz;
        }
      }
      fxa += fx, fya += fy, fza += fz;
      FX[b] -= fx, FY[b] -= fy, FZ[b] -= fz;
      }
    }
    FX[a] += fxa, FY[a] += fya, FZ[a] += fza;
    if (Tangential && Rotation) TX[a] += txa, TY[a] += tya, TZ[a] += tza;
  }
  tally.pair_contacts += contacts;
  if (max_delta / d > tally.max_overlap) tally.max_overlap = max_delta / d;
}

// The pair kernel, batched path: the same contacts in three stages over a batch of the candidate pairs of
// consecutive particles. (1) The filter (filter_mask_flat) over chunks of the list; each candidate's dx, dy, dz,
// r2, relative velocity v_a - v_b, w_a + w_b and spring are copied into the batch's arrays (structure of
// arrays). (2) One loop over the batch
// evaluates every candidate's contact (the square roots and divisions, the contact window, the normal and
// tangential forces, the Coulomb cap) without branches: the branches become selects, so the compiler
// vectorises it (`omp simd`: 4 candidates per AVX2 instruction). The batch is padded to a multiple of kLanes
// so that every candidate is evaluated by the vector code, never by a scalar remainder loop: a candidate's
// result then does not depend on its position in the batch, which differs between rank counts. (3) The forces
// are added in list order, as in the scalar path, so every particle's sum runs over the same terms in the same
// order on any number of ranks.
// Stage (3): the forces of the batch's particles, in list order. Its arithmetic must be contracted as the
// scalar path's is (that path evaluates each torque once and GCC fuses R (n x ft) into both sums), so GCC's
// basic-block vectoriser is kept out of it: it packs the x, y, z sums into vectors and contracts differently.
// Returns whether the sums of the batch's last particle were carried (split: its candidates continue).
struct ForceArrays {
  double *__restrict fx, *__restrict fy, *__restrict fz, *__restrict tx, *__restrict ty, *__restrict tz;
};
template <bool Tangential, bool Rotation>
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("no-tree-slp-vectorize")))
#endif
bool accumulate(PairBatch &B, int na, bool split, double carry[6], double R, ForceArrays Fo,
                uint32_t *__restrict nb, double *__restrict SP, long *contacts_out, double *max_delta_out) {
  constexpr uint32_t kHeld = NeighborList::kHeld;
  double *__restrict FX = Fo.fx, *__restrict FY = Fo.fy, *__restrict FZ = Fo.fz;
  double *__restrict TX = Fo.tx, *__restrict TY = Fo.ty, *__restrict TZ = Fo.tz;
  long contacts = *contacts_out;
  double max_delta = *max_delta_out;
  bool carried = false;
  // Each particle's sums in an array by its segment k (B.seg) rather than in registers over a loop per particle:
  // one flat loop over the candidates, without the per-particle loop exit that mispredicts like the filter's
  // (1-3 candidates a particle). The order of every sum is unchanged: a's terms in list order onto zero (or the
  // carry), then added to FX[a] after the batch's reactions, of which none is on a from a later particle.
  double *__restrict SX = B.sum[0], *__restrict SY = B.sum[1], *__restrict SZ = B.sum[2];
  double *__restrict SU = B.sum[3], *__restrict SV = B.sum[4], *__restrict SW = B.sum[5];
  for (int k = 0; k < na; ++k) SX[k] = SY[k] = SZ[k] = SU[k] = SV[k] = SW[k] = 0.0;
  // the carry is used once: zeroed here, set again below if this batch splits its last particle
  if (na) SX[0] = carry[0], SY[0] = carry[1], SZ[0] = carry[2], SU[0] = carry[3], SV[0] = carry[4], SW[0] = carry[5];
  carry[0] = carry[1] = carry[2] = carry[3] = carry[4] = carry[5] = 0.0;
  const int m = na ? B.a_end[na - 1] : 0;
  for (int i = 0; i < m; ++i) {
    const int32_t e = B.e[i], b = B.b[i], k = B.seg[i];
    double *__restrict xi = SP + 3 * (size_t)e;
    if (B.phi[i] <= 0.0) {
      if (Tangential) xi[0] = xi[1] = xi[2] = 0.0, nb[e] = (uint32_t)b;
      continue;
    }
    const double delta = B.delta[i], nx = B.nx[i], ny = B.ny[i], nz = B.nz[i], Fn = B.fn[i];
    if (delta > 0.0) ++contacts, max_delta = delta > max_delta ? delta : max_delta;
    double fx = 0, fy = 0, fz = 0;
    if (!Tangential) fx = Fn * nx, fy = Fn * ny, fz = Fn * nz; // contracted into the sums, as in the scalar path
    if (Tangential) {
      const double ftx = B.tx[i], fty = B.ty[i], ftz = B.tz[i];
      xi[0] = B.sx[i], xi[1] = B.sy[i], xi[2] = B.sz[i];
      nb[e] = (uint32_t)b | kHeld;
      fx = B.fnx[i] + ftx, fy = B.fny[i] + fty, fz = B.fnz[i] + ftz;
      if (Rotation) { // both spheres get (R n) x ft
        const double tx = R * (ny * ftz - nz * fty), ty = R * (nz * ftx - nx * ftz), tz = R * (nx * fty - ny * ftx);
        SU[k] += tx, SV[k] += ty, SW[k] += tz;
        TX[b] += tx, TY[b] += ty, TZ[b] += tz;
      }
    }
    SX[k] += fx, SY[k] += fy, SZ[k] += fz;
    FX[b] -= fx, FY[b] -= fy, FZ[b] -= fz;
  }
  for (int k = 0; k < na; ++k) {
    if (split && k == na - 1) {
      carry[0] = SX[k], carry[1] = SY[k], carry[2] = SZ[k], carry[3] = SU[k], carry[4] = SV[k], carry[5] = SW[k];
      carried = true;
      break;
    }
    const int32_t a = B.a[k];
    FX[a] += SX[k], FY[a] += SY[k], FZ[a] += SZ[k];
    if (Tangential && Rotation) TX[a] += SU[k], TY[a] += SV[k], TZ[a] += SW[k];
  }
  *contacts_out = contacts, *max_delta_out = max_delta;
  return carried;
}

template <bool Tangential, bool Rotation>
void pairs_batched(ParticleStore &P, NeighborList &nl, const ContactModel &cm, double dt, ForceTally &tally) {
  const size_t n = P.n_local;
  const double d = cm.d, R = cm.R;
  const ContactCoefficients c = cm.pp;
  const double *__restrict X = P.x[0].data(), *__restrict Y = P.x[1].data(), *__restrict Z = P.x[2].data();
  const double *__restrict VX = P.v[0].data(), *__restrict VY = P.v[1].data(), *__restrict VZ = P.v[2].data();
  const double *__restrict WX = P.w[0].data(), *__restrict WY = P.w[1].data(), *__restrict WZ = P.w[2].data();
  double *__restrict FX = P.f[0].data(), *__restrict FY = P.f[1].data(), *__restrict FZ = P.f[2].data();
  double *__restrict TX = P.t[0].data(), *__restrict TY = P.t[1].data(), *__restrict TZ = P.t[2].data();
  const int32_t *off = nl.offset.data();
  uint32_t *__restrict nb = nl.nbr.data();
  double *__restrict SP = nl.spring.data();
  constexpr uint32_t kIndex = NeighborList::kIndex;
  long contacts = 0;
  double max_delta = 0;
  constexpr int kChunk = 64;
  static thread_local PairBatch B; // 68 KB: not on the stack
  const ForceArrays Fo{FX, FY, FZ, TX, TY, TZ};
  int fill = 0, na = 0;
  // a particle whose candidates do not fit in the batch (a list of more than one chunk) is split over two
  // batches: its sum so far is carried, and added to it once, as in the scalar path
  bool split = false, carried = false;
  double carry[6] = {0, 0, 0, 0, 0, 0};
  int32_t prev = -1; // the owner of the batch's last segment (-1: none open)
  // stage (3) of the batch so far: its particles' forces in list order
  auto flush = [&]() {
    const int m = (fill + kLanes - 1) / kLanes * kLanes;
    for (int i = fill; i < m; ++i) // padding: a touching pair far from the walls, evaluated and not used
      B.dx[i] = d, B.dy[i] = B.dz[i] = 0.0, B.r2[i] = d * d, B.vx[i] = B.vy[i] = B.vz[i] = 0.0,
      B.wx[i] = B.wy[i] = B.wz[i] = 0.0, B.sx[i] = B.sy[i] = B.sz[i] = 0.0;
    evaluate_pair_batch<Tangential, Rotation>(B, m, d, R, c, dt);
    carried = accumulate<Tangential, Rotation>(B, na, split, carry, R, Fo, nb, SP, &contacts, &max_delta);
    fill = 0, na = 0, split = false;
    // a carried particle keeps segment 0 of the next batch (also if no further candidate of it comes: its sum is
    // then added there); otherwise every owner to come is new
    if (carried) B.a[0] = prev, B.a_end[0] = 0, na = 1;
    else prev = -1;
  };
  // The list is walked in chunks of kChunk consecutive entries whatever their owners: no loop per particle, whose
  // exits (a few entries, a few candidates each) mispredict about once per particle in the filter and again in the
  // copy. The owners of a chunk's entries come from the list offsets (a loop per chunk over the lists that start
  // in it, one store each), so nothing is stored per entry. A new segment of the batch starts where the owner
  // changes, without a branch. The candidates and their order are those of a walk per particle, and the sums do
  // not depend on where a batch ends (see accumulate), so the results are the same bits.
  const int32_t total = (int32_t)nl.n_pairs();
  // Each pair's own reach: its window can open only if the gap is below |v_n| dt / 2 <= (|v_a| + |v_b|) dt / 2
  // (see pair_reach; the rotational part of the contact-point velocity is normal to n), so the filter passes
  // r < d + (|v_a| + |v_b|) dt / 2, with pair_reach's margins, instead of every pair within the rank's fastest
  // speed. In a bed at rest most candidates within v_max dt of touching had an empty window (docs/benchmark.md,
  // round 8). A pair this leaves out has no contact in this step: it is treated as one out of reach (its
  // spring, if held, zeroed), as the evaluation of its empty window would, so the results are the same bits.
  static thread_local std::vector<double> half_reach; // grow-only: no allocation per step
  if (half_reach.size() < n) half_reach.resize(n + n / 8);
  double *__restrict HS = half_reach.data();
  scaled_speeds(VX, VY, VZ, n, 0.5 * 1.0001 * dt, HS);
  const double d1 = d + 1e-15 * d;
  int32_t next = 0;  // the first particle whose list start is not yet counted
  int32_t base = -1; // the owner of the entry before the chunk: the last particle whose list starts before it
  alignas(64) int32_t own[kChunk];
  for (int32_t c_begin = 0; c_begin < total; c_begin += kChunk) {
    const int m = std::min(total - c_begin, kChunk);
    // the lists that start in the chunk, each at its first entry (a later, larger one overwrites an empty list's
    // mark); off[n] = total >= c_begin + m ends the scan
    std::fill(own, own + kChunk, -1);
    for (const int32_t c_end = c_begin + m; off[next] < c_end; ++next) own[off[next] - c_begin] = next;
    uint64_t zap;
    const uint64_t hits = filter_mask_flat(X, Y, Z, HS, nb + c_begin, base, m, d1, own, &zap);
    base = next - 1;
    if (Tangential) clear_history(zap, c_begin, nb, SP);
    for (uint64_t h = hits; h; h &= h - 1) {
      const int32_t e = c_begin + std::countr_zero(h);
      const int32_t b = (int32_t)(nb[e] & kIndex), a = own[e - c_begin];
      na += a != prev, prev = a;
      const int k = na - 1;
      B.a[k] = a, B.a_end[k] = fill + 1;
      const double *xi = SP + 3 * (size_t)e;
      B.e[fill] = e, B.b[fill] = b, B.seg[fill] = k;
      const double dx = X[b] - X[a], dy = Y[b] - Y[a], dz = Z[b] - Z[a];
      B.dx[fill] = dx, B.dy[fill] = dy, B.dz[fill] = dz, B.r2[fill] = distance2(dx, dy, dz);
      B.vx[fill] = VX[a] - VX[b], B.vy[fill] = VY[a] - VY[b], B.vz[fill] = VZ[a] - VZ[b];
      if (Rotation) B.wx[fill] = WX[a] + WX[b], B.wy[fill] = WY[a] + WY[b], B.wz[fill] = WZ[a] + WZ[b];
      if (Tangential) B.sx[fill] = xi[0], B.sy[fill] = xi[1], B.sz[fill] = xi[2];
      ++fill;
    }
    // room for the next chunk's candidates (at most kChunk) and as many segments; the last segment's particle is
    // split when its list goes on past this chunk
    if (fill + kChunk >= kBatch) {
      split = prev >= 0 && off[prev + 1] > c_begin + m;
      flush();
    }
  }
  if (fill || na) split = false, flush();
  tally.pair_contacts += contacts;
  if (max_delta / d > tally.max_overlap) tally.max_overlap = max_delta / d;
}

} // namespace

void add_wall_forces(ParticleStore &P, const std::vector<int32_t> &near, double *wall_xi, const Box &box,
                     const ContactModel &cm, double dt, double vmax, ForceTally &tally) {
  if (cm.tangential) {
    if (cm.rotation) walls<true, true>(P, near, wall_xi, box, cm, dt, vmax, tally);
    else walls<true, false>(P, near, wall_xi, box, cm, dt, vmax, tally);
  } else walls<false, false>(P, near, wall_xi, box, cm, dt, vmax, tally);
}

namespace {
PairKernel pair_kernel_ = PairKernel::kBatched;
}

void set_pair_kernel(PairKernel k) { pair_kernel_ = k; }
PairKernel pair_kernel() { return pair_kernel_; }

void add_pair_forces(ParticleStore &P, NeighborList &nl, const ContactModel &cm, double dt, double vmax,
                     ForceTally &tally) {
  if (pair_kernel_ == PairKernel::kScalar) {
    if (cm.tangential) {
      if (cm.rotation) pairs<true, true>(P, nl, cm, dt, vmax, tally);
      else pairs<true, false>(P, nl, cm, dt, vmax, tally);
    } else pairs<false, false>(P, nl, cm, dt, vmax, tally);
    return;
  }
  if (cm.tangential) {
    if (cm.rotation) pairs_batched<true, true>(P, nl, cm, dt, tally);
    else pairs_batched<true, false>(P, nl, cm, dt, tally);
  } else pairs_batched<false, false>(P, nl, cm, dt, tally);
}

} // namespace fb::dem
