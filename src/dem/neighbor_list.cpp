#include "fluidbed/dem/neighbor_list.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace fb::dem {


void NeighborList::configure(const Box &box, double cut) {
  box_ = box;
  cutoff = cut;
  for (int d = 0; d < 3; ++d) {
    nbin_[d] = std::max(1, (int)std::floor(box.length(d) / cut));
    inv_bin_[d] = nbin_[d] / box.length(d);
  }
}

void NeighborList::bin_extents(const ParticleStore &P, std::array<int, 3> &lo, std::array<int, 3> &hi) const {
  lo = {1 << 30, 1 << 30, 1 << 30}, hi = {-1, -1, -1};
  for (size_t i = 0; i < P.n_local; ++i) {
    if (!P.owned[i]) continue;
    for (int d = 0; d < 3; ++d) {
      const int b = std::clamp((int)std::floor((P.x_ref[d][i] - box_.lo[d]) * inv_bin_[d]), 0, nbin_[d] - 1);
      lo[d] = std::min(lo[d], b), hi[d] = std::max(hi[d], b);
    }
  }
}

void NeighborList::set_axis_order(const std::array<int, 3> &extent) {
  // fastest-varying axis first: the smallest extent, ties in x, y, z order (a stable sort of the axes)
  axis_ = {0, 1, 2};
  std::stable_sort(axis_.begin(), axis_.end(), [&](int a, int b) { return extent[a] < extent[b]; });
  const int fast = std::max(1, extent[axis_[0]]), mid = std::max(1, extent[axis_[1]]);
  strip_ = (long)fast * mid > plane_bins_ ? std::max(1, plane_bins_ / fast) : 1 << 30;
}

// For each local row q1 of the middle axis, its strip: where the strip starts (local) and how many rows it holds,
// clipped to the local bins, and the position in the order of the strip's first bin (the strips before it hold
// (start - blo) rows of bn_[0] x bn_[2] bins each). A table per sort, so that seq() needs no division: it runs
// 27 times per bin in the list build and 3 times per particle in the sort.
void NeighborList::strip_tables() {
  strip_s0_.resize(bn_[1]), strip_w_.resize(bn_[1]), strip_base_.resize(bn_[1]);
  for (int r = 0; r < bn_[1]; ++r) {
    const int g1 = r + blo_[1], s0 = std::max(g1 / strip_ * strip_, blo_[1]);
    const int s1 = (int)std::min<long>((long)(g1 / strip_) * strip_ + strip_, blo_[1] + bn_[1]);
    strip_s0_[r] = s0 - blo_[1], strip_w_[r] = s1 - s0;
    strip_base_[r] = (size_t)(s0 - blo_[1]) * bn_[0] * bn_[2];
  }
}

int32_t NeighborList::seq(const std::array<int, 3> &q) const {
  // q in the sort's axes, local (from blo_)
  const int r = q[1];
  return (int32_t)(strip_base_[r] + ((size_t)q[2] * strip_w_[r] + (r - strip_s0_[r])) * bn_[0] + q[0]);
}

void NeighborList::sort(ParticleStore &P, std::vector<int32_t> &new_of_old) {
  const size_t n = P.n_local;
  gbin_.resize(n);
  // gbin_ holds the bin in the sort's axes: [0] the fastest-varying one (axis_[0]), [2] the slowest
  std::array<int, 3> lo{1 << 30, 1 << 30, 1 << 30}, hi{-1, -1, -1};
  for (size_t i = 0; i < n; ++i)
    for (int q = 0; q < 3; ++q) {
      const int d = axis_[q];
      int b = (int)std::floor((P.x_ref[d][i] - box_.lo[d]) * inv_bin_[d]);
      b = std::clamp(b, 0, nbin_[d] - 1);
      gbin_[i][q] = b;
      lo[q] = std::min(lo[q], b);
      hi[q] = std::max(hi[q], b);
    }
  if (n == 0) lo = hi = {0, 0, 0};
  blo_ = lo;
  for (int d = 0; d < 3; ++d) bn_[d] = hi[d] - lo[d] + 1;
  strip_tables();
  const size_t nb = (size_t)bn_[0] * bn_[1] * bn_[2];
  bin_q_.resize(nb);
  auto local_bin = [&](size_t i) {
    return seq({gbin_[i][0] - blo_[0], gbin_[i][1] - blo_[1], gbin_[i][2] - blo_[2]});
  };
  // counting sort by bin, then by id inside each bin (bins hold a few particles)
  count_.assign(nb + 1, 0);
  for (size_t i = 0; i < n; ++i) {
    const int32_t lb = local_bin(i);
    ++count_[lb + 1];
    bin_q_[lb] = {gbin_[i][0] - blo_[0], gbin_[i][1] - blo_[1], gbin_[i][2] - blo_[2]};
  }
  for (size_t b = 0; b < nb; ++b) count_[b + 1] += count_[b];
  bin_start_.assign(count_.begin(), count_.end());
  order_.resize(n);
  for (size_t i = 0; i < n; ++i) order_[count_[local_bin(i)]++] = (int32_t)i;
  for (size_t b = 0; b < nb; ++b) {
    int32_t s = bin_start_[b], e = bin_start_[b + 1];
    for (int32_t k = s + 1; k < e; ++k) {
      int32_t v = order_[k];
      int32_t m = k - 1;
      while (m >= s && P.id[order_[m]] > P.id[v]) order_[m + 1] = order_[m], --m;
      order_[m + 1] = v;
    }
  }
  new_of_old.resize(n);
  bin_of_.resize(n);
  for (size_t k = 0; k < n; ++k) {
    new_of_old[order_[k]] = (int32_t)k;
    bin_of_[k] = local_bin(order_[k]);
  }
  // apply the permutation array by array (no second store: one array of scratch)
  P.permute(order_, permute_scratch_);
}

void NeighborList::build(const ParticleStore &P) {
  const size_t n = P.n_local;
  const double c2 = cutoff * cutoff;
  const double *X = P.x_ref[0].data(), *Y = P.x_ref[1].data(), *Z = P.x_ref[2].data();
  const uint8_t *own = P.owned.data();
  offset.resize(n + 1);
  size_t fill = 0; // entries so far; nbr is kept at least as long as what is written (no push_back)
  // The candidates b of a run [s, e) of consecutive particles, kept when closer than the cut-off and one of a and
  // b is owned. Written without a branch on the outcome (the entry is stored, and counted only if kept): the
  // outcome is close to random, and a branch on it mispredicted about every other candidate.
  auto scan = [&](size_t a, int32_t s, int32_t e) {
    // grown to what may be written only: reserved capacity is not resident memory, resized (zeroed) entries are
    const size_t need = fill + (size_t)(e - s) + 8; // (+8: the vector path below stores whole groups)
    if (need > nbr.size()) {
      if (need > nbr.capacity()) nbr.reserve(std::max(2 * nbr.capacity(), need + 1024));
      nbr.resize(need);
    }
    uint32_t *__restrict out = nbr.data();
    const double xa = X[a], ya = Y[a], za = Z[a];
    size_t m = fill;
    const uint32_t mine = own[a];
    int32_t b = s;
#if defined(__AVX512F__) && defined(__AVX512VL__) && defined(__AVX512BW__)
    // Eight candidates at a time, the run's last ones under a mask (a run is a few bins of consecutive particles,
    // mostly shorter than eight): the positions are plain loads, and the kept indices are compressed in a
    // register and stored whole (the lanes past the kept ones land in the room the resize above made, and are
    // overwritten or cut off). r2 as GCC contracts the scalar expression below, fma(dz, dz, fma(dx, dx, dy dy)):
    // the same comparisons, the same list.
    {
      const __m512d vxa = _mm512_set1_pd(xa), vya = _mm512_set1_pd(ya), vza = _mm512_set1_pd(za);
      const __m512d vc2 = _mm512_set1_pd(c2);
      const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
      for (; b < e; b += 8) {
        const __mmask8 in = e - b >= 8 ? (__mmask8)0xff : (__mmask8)((1u << (e - b)) - 1);
        const __m512d dx = _mm512_sub_pd(_mm512_maskz_loadu_pd(in, X + b), vxa);
        const __m512d dy = _mm512_sub_pd(_mm512_maskz_loadu_pd(in, Y + b), vya);
        const __m512d dz = _mm512_sub_pd(_mm512_maskz_loadu_pd(in, Z + b), vza);
        const __m512d r2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy)));
        __mmask8 keep = _mm512_mask_cmp_pd_mask(in, r2, vc2, _CMP_LT_OQ);
        if (!mine) {
          const __m128i o = _mm_maskz_loadu_epi8((__mmask16)in, own + b);
          keep &= _mm_test_epi8_mask(o, o);
        }
        const __m256i idx = _mm256_add_epi32(iota, _mm256_set1_epi32(b));
        _mm256_storeu_si256((__m256i *)(out + m), _mm256_maskz_compress_epi32(keep, idx));
        m += (size_t)std::popcount((unsigned)keep);
      }
    }
#endif
    for (; b < e; ++b) {
      const double dx = X[b] - xa, dy = Y[b] - ya, dz = Z[b] - za;
      out[m] = (uint32_t)b;
      m += (dx * dx + dy * dy + dz * dz < c2) & (mine | own[b]);
    }
    fill = m;
  };
  // The half stencil of a bin: its neighbour bins later in the order, visited in the order so that each half
  // list comes out sorted. Without strips these are the 13 bins after it lexicographically; at a strip's edge
  // the neighbours in the next strip are all later and those in the previous one all earlier. Bins next to each
  // other in the order are one run of particles (the three of a row along the fastest axis).
  int32_t fwd[26], run_s[27], run_e[27];
  int nr = 0;
  int32_t cur = -1;
  for (size_t a = 0; a < n; ++a) {
    offset[a] = (int32_t)fill;
    const int32_t lb = bin_of_[a];
    if (lb != cur) {
      cur = lb;
      int nf = 0;
      const std::array<int, 3> q = bin_q_[lb];
      for (int o2 = -1; o2 <= 1; ++o2)
        for (int o1 = -1; o1 <= 1; ++o1)
          for (int o0 = -1; o0 <= 1; ++o0) {
            const std::array<int, 3> j{q[0] + o0, q[1] + o1, q[2] + o2};
            if (j[0] < 0 || j[1] < 0 || j[2] < 0 || j[0] >= bn_[0] || j[1] >= bn_[1] || j[2] >= bn_[2]) continue;
            const int32_t sj = seq(j);
            if (sj > lb) fwd[nf++] = sj;
          }
      std::sort(fwd, fwd + nf);
      // runs of particle indices: the own bin's rest first (its start set per particle below)
      nr = 1, run_e[0] = bin_start_[lb + 1];
      for (int k = 0; k < nf; ++k) {
        const int32_t s = bin_start_[fwd[k]], e = bin_start_[fwd[k] + 1];
        if (s == run_e[nr - 1]) run_e[nr - 1] = e;
        else run_s[nr] = s, run_e[nr] = e, ++nr;
      }
    }
    run_s[0] = (int32_t)a + 1;
    for (int k = 0; k < nr; ++k) scan(a, run_s[k], run_e[k]);
  }
  offset[n] = (int32_t)fill;
  nbr.resize(fill);
  // the springs once the count is known (restore_history() fills them); grown without copying the old ones,
  // with room for a later list somewhat longer (capacity never written is not resident memory)
  const size_t ns = 3 * (size_t)offset[n];
  if (ns > spring.capacity()) spring.clear(), spring.reserve(ns + ns / 8);
  spring.resize(ns);
}

void NeighborList::save_history(ParticleStore &P, ContactRecords &rec, const std::vector<int32_t> *near_wall,
                                const double *wall_xi) {
  const size_t n = P.n_local;
  rec.clear();
  std::fill(P.rec_count.begin(), P.rec_count.begin() + n, 0);
  auto touching = [&](int32_t e) {
    const double *s = &spring[3 * (size_t)e];
    return (nbr[e] & kHeld) && (s[0] != 0.0 || s[1] != 0.0 || s[2] != 0.0);
  };
  if (offset.size() != n + 1) { // no list yet (first build)
    std::fill(P.rec_begin.begin(), P.rec_begin.begin() + n, 0);
    return;
  }
  // a wall spring is kept when any of its bits is set (as the store kept every value before)
  auto wall_held = [&](size_t k, int axis) {
    const double *s = wall_xi + 9 * k + 3 * axis;
    return (std::bit_cast<uint64_t>(s[0]) | std::bit_cast<uint64_t>(s[1]) | std::bit_cast<uint64_t>(s[2])) != 0;
  };
  const size_t nw = near_wall ? near_wall->size() : 0;
  for (size_t k = 0; k < nw; ++k)
    for (int axis = 0; axis < 3; ++axis) P.rec_count[(*near_wall)[k]] += wall_held(k, axis);
  for (size_t a = 0; a < n; ++a)
    for (int32_t e = offset[a]; e < offset[a + 1]; ++e)
      if (touching(e)) {
        if (P.owned[a]) ++P.rec_count[a];
        if (P.owned[partner(e)]) ++P.rec_count[partner(e)];
      }
  int32_t total = 0;
  for (size_t i = 0; i < n; ++i) P.rec_begin[i] = total, total += P.rec_count[i];
  rec.partner.assign(total, -1);
  rec.xi.assign(3 * (size_t)total, 0.0);
  std::vector<int32_t> &fill = fill_;
  fill.assign(n, 0);
  auto put = [&](size_t p, int64_t partner, const double s[3], double sign) {
    size_t r = P.rec_begin[p] + fill[p]++;
    rec.partner[r] = partner;
    for (int c = 0; c < 3; ++c) rec.xi[3 * r + c] = sign * s[c];
  };
  for (size_t a = 0; a < n; ++a)
    for (int32_t e = offset[a]; e < offset[a + 1]; ++e) {
      if (!touching(e)) continue;
      const int32_t b = partner(e);
      const double *xi = &spring[3 * (size_t)e];
      if (P.owned[a]) put(a, P.id[b], xi, 1.0);
      if (P.owned[b]) put(b, P.id[a], xi, -1.0);
    }
  for (size_t k = 0; k < nw; ++k)
    for (int axis = 0; axis < 3; ++axis)
      if (wall_held(k, axis)) put((*near_wall)[k], wall_record_id(axis), wall_xi + 9 * k + 3 * axis, 1.0);
}

void NeighborList::restore_history(const ParticleStore &P, const ContactRecords &rec) {
  const size_t n = P.n_local;
  auto find = [&](size_t p, int64_t other, double out[3], double sign) {
    for (int32_t r = P.rec_begin[p]; r < P.rec_begin[p] + P.rec_count[p]; ++r)
      if (rec.partner[r] == other) {
        for (int c = 0; c < 3; ++c) out[c] = sign * rec.xi[3 * (size_t)r + c];
        return true;
      }
    return false;
  };
  for (size_t a = 0; a < n; ++a)
    for (int32_t e = offset[a]; e < offset[a + 1]; ++e) {
      const int32_t b = partner(e);
      double *xi = &spring[3 * (size_t)e];
      xi[0] = xi[1] = xi[2] = 0.0;
      bool held = false;
      if (P.owned[a] && P.rec_count[a]) held = find(a, P.id[b], xi, 1.0);
      else if (P.owned[b] && P.rec_count[b]) held = find(b, P.id[a], xi, -1.0);
      nbr[e] = (uint32_t)b | (held ? kHeld : 0u);
    }
}

} // namespace fb::dem
