// fluidbed-test: ranks=1 timeout=60 labels=dem
// ParticleStore::permute (the rebuild's reordering: new slot k gets old particle old_of_new[k]) moves every
// per-particle array, the held gas columns included, and leaves the slots outside the moved window untouched:
// a shuffled store, an identity, a permutation of a middle window only (the window the method cuts out), and a
// single swap at the ends. Each value encodes (particle, array), so a slot read from the wrong particle or an
// array left unmoved shows as a wrong number.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "fluidbed/dem/particles.hpp"

namespace {
using fb::dem::ParticleStore;

// value of array a for particle p (exact in a double)
double val(size_t p, int a) { return 1000.0 * (double)p + a; }

ParticleStore store(size_t n) {
  ParticleStore S;
  S.resize(n);
  S.enable_fluid();
  S.n_local = n, S.n_owned = n;
  for (size_t p = 0; p < n; ++p) {
    S.id[p] = (int64_t)(7 * p + 3), S.owned[p] = (uint8_t)(p % 2), S.rec_begin[p] = (int32_t)(2 * p);
    S.rec_count[p] = (int32_t)(p % 5);
    int a = 0;
    for (auto *v : {&S.x, &S.v, &S.w, &S.f, &S.t, &S.f_prev, &S.t_prev, &S.x_ref})
      for (auto &c : *v) c[p] = val(p, a++);
    for (auto &c : S.fluid) c[p] = val(p, a++);
  }
  return S;
}

void expect_permuted(const ParticleStore &S, const std::vector<int32_t> &old_of_new, const char *what) {
  for (size_t k = 0; k < old_of_new.size(); ++k) {
    const size_t p = (size_t)old_of_new[k];
    EXPECT_EQ(S.id[k], (int64_t)(7 * p + 3)) << what << " slot " << k;
    EXPECT_EQ(S.owned[k], (uint8_t)(p % 2)) << what << " slot " << k;
    EXPECT_EQ(S.rec_begin[k], (int32_t)(2 * p)) << what << " slot " << k;
    EXPECT_EQ(S.rec_count[k], (int32_t)(p % 5)) << what << " slot " << k;
    int a = 0;
    for (const auto *v : {&S.x, &S.v, &S.w, &S.f, &S.t, &S.f_prev, &S.t_prev, &S.x_ref})
      for (const auto &c : *v) EXPECT_EQ(c[k], val(p, a++)) << what << " slot " << k << " array " << a - 1;
    for (const auto &c : S.fluid) EXPECT_EQ(c[k], val(p, a++)) << what << " slot " << k << " fluid " << a - 1;
  }
}

void check(size_t n, std::vector<int32_t> o, const char *what) {
  ParticleStore S = store(n);
  std::vector<uint8_t> scratch;
  S.permute(o, scratch);
  expect_permuted(S, o, what);
}
} // namespace

TEST(ParticlePermute, MovesEveryArray) {
  const size_t n = 257;
  std::vector<int32_t> o(n);
  std::iota(o.begin(), o.end(), 0);
  check(n, o, "identity");
  std::mt19937 rng(42);
  std::shuffle(o.begin(), o.end(), rng);
  check(n, o, "shuffled");
  std::iota(o.begin(), o.end(), 0);
  std::shuffle(o.begin() + 40, o.begin() + 200, rng); // a window in the middle; both ends stay
  check(n, o, "middle window");
  std::iota(o.begin(), o.end(), 0);
  std::swap(o.front(), o.back()); // the window is the whole store
  check(n, o, "ends swapped");
}
