#pragma once
// The candidate pairs of the batched pair kernel (contact_forces.cpp, PairKernel::kBatched) as a structure of
// arrays, and the loop that evaluates their contacts, vectorised. The loop is a file of its own
// (src/dem/pair_batch.cpp) because it is compiled with flags the scalar path must not get: with
// -fno-trapping-math GCC also if-converts branches of the scalar kernel and contracts them differently, which
// would change its last bits.
#include <cstddef>
#include <cstdint>

#include "fluidbed/dem/contact_model.hpp"

namespace fb::dem {

constexpr int kBatch = 256; // candidates per batch (a PairBatch: 68 KB; 128 was 2-4 % slower, 512 much slower)
constexpr int kLanes = 8;   // padding unit: a multiple of every vector width the loop is compiled for
static_assert(kBatch % kLanes == 0 && kBatch >= 64 + kLanes, "a chunk's candidates fit in a batch");

struct PairBatch {
  // in: from a to b, the relative velocity v_a - v_b, w_a + w_b, the spring as held
  alignas(64) double dx[kBatch], dy[kBatch], dz[kBatch], r2[kBatch];
  alignas(64) double vx[kBatch], vy[kBatch], vz[kBatch];
  alignas(64) double wx[kBatch], wy[kBatch], wz[kBatch];
  alignas(64) double sx[kBatch], sy[kBatch], sz[kBatch]; // in: the spring; out: the spring after the step
  // out: the normal, the overlap, the window fraction (<= 0: no contact), the normal force, the tangential one
  alignas(64) double nx[kBatch], ny[kBatch], nz[kBatch], delta[kBatch], phi[kBatch], fn[kBatch];
  alignas(64) double tx[kBatch], ty[kBatch], tz[kBatch];
  alignas(64) double fnx[kBatch], fny[kBatch], fnz[kBatch]; // with friction: the normal force Fn n, rounded
  int32_t e[kBatch], b[kBatch], seg[kBatch]; // list entry, partner, and the particle's place k below
  // particles of the batch: a, the end of its candidates in the batch, and its sums (stage 3's scratch)
  int32_t a[kBatch], a_end[kBatch];
  alignas(64) double sum[6][kBatch];
};

// Stage (2) of the batched kernel over candidates [0, m), m a multiple of kLanes: every candidate's normal n,
// overlap, window fraction phi (<= 0: no contact), normal force, and with friction the tangential force and
// the spring after the step. Instantiated for (true, true), (true, false) and (false, false).
template <bool Tangential, bool Rotation>
void evaluate_pair_batch(PairBatch &B, int m, double d, double R, const ContactCoefficients &c, double dt);

// hs[i] = c |v_i| for i < n (the batched kernel's per-particle reach), vectorised: this file's flags let the
// square root be a vector instruction.
void scaled_speeds(const double *vx, const double *vy, const double *vz, size_t n, double c, double *hs);

} // namespace fb::dem
