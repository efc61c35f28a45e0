#include "fluidbed/dem/particles.hpp"

#include <cstring>

namespace fb::dem {

namespace {
// a[k] = old a[o[k]] for k in [lo, hi), through the scratch buffer tmp: a gather (independent loads, which the
// core overlaps) and a streaming copy back. Following the permutation's cycles in place instead makes every load
// wait for the one before (the next slot is the value just read); with the ghosts dropped, the migrants appended
// and the new ghosts sorted in among the owned particles, a 2-rank rebuild's cycles are long and that walk cost
// as much as the whole 1-rank sort.
template <class T> void permute_window(T *__restrict a, const int32_t *__restrict o, size_t lo, size_t hi, void *tmp_raw) {
  T *__restrict tmp = static_cast<T *>(tmp_raw);
  for (size_t k = lo; k < hi; ++k) tmp[k - lo] = a[o[k]];
  std::memcpy(a + lo, tmp, (hi - lo) * sizeof(T));
}
} // namespace

void ParticleStore::reserve(size_t n) {
  id.reserve(n);
  owned.reserve(n);
  rec_begin.reserve(n);
  rec_count.reserve(n);
  for (auto *a : {&x, &v, &w, &f, &t, &f_prev, &t_prev, &x_ref})
    for (auto &c : *a) c.reserve(n);
  for (auto &c : fluid) c.reserve(n);
}

void ParticleStore::resize(size_t n) {
  if (n > id.capacity()) reserve(n + n / 2 + 16);
  id.resize(n);
  owned.resize(n);
  rec_begin.resize(n);
  rec_count.resize(n);
  for (auto *a : {&x, &v, &w, &f, &t, &f_prev, &t_prev, &x_ref})
    for (auto &c : *a) c.resize(n);
  for (auto &c : fluid) c.resize(n);
  n_local = n;
}

void ParticleStore::copy(size_t d, size_t s) {
  id[d] = id[s];
  owned[d] = owned[s];
  rec_begin[d] = rec_begin[s];
  rec_count[d] = rec_count[s];
  for (auto *a : {&x, &v, &w, &f, &t, &f_prev, &t_prev, &x_ref})
    for (auto &c : *a) c[d] = c[s];
  for (auto &c : fluid) c[d] = c[s];
}

void ParticleStore::permute(const std::vector<int32_t> &o, std::vector<uint8_t> &scratch) {
  const size_t n = n_local;
  const int32_t *op = o.data();
  // only the window between the first and the last moved slot is touched: a rebuild between which the particles
  // kept their bins (most of them, on one rank) leaves long stretches in place
  size_t lo = 0, hi = n;
  while (lo < n && (size_t)op[lo] == lo) ++lo;
  while (hi > lo && (size_t)op[hi - 1] == hi - 1) --hi;
  if (lo == hi) return;
  scratch.resize((hi - lo) * sizeof(double));
  void *tmp = scratch.data(); // operator new's alignment serves every element type here
  permute_window(id.data(), op, lo, hi, tmp);
  permute_window(owned.data(), op, lo, hi, tmp);
  permute_window(rec_begin.data(), op, lo, hi, tmp);
  permute_window(rec_count.data(), op, lo, hi, tmp);
  for (auto *a : {&x, &v, &w, &f, &t, &f_prev, &t_prev, &x_ref})
    for (auto &c : *a) permute_window(c.data(), op, lo, hi, tmp);
  for (auto &c : fluid) permute_window(c.data(), op, lo, hi, tmp);
}
} // namespace fb::dem
