#include "fluidbed/dem/particles.hpp"

namespace fb::dem {

namespace {
// a[W k .. W k + W) = old a[W o[k] ..), in place, by following the permutation's cycles.
template <int W, class T>
void permute_in_place(T *a, const int32_t *o, size_t n, std::vector<uint8_t> &done) {
  done.assign(n, 0);
  for (size_t k0 = 0; k0 < n; ++k0) {
    if (done[k0]) continue;
    done[k0] = 1;
    if ((size_t)o[k0] == k0) continue;
    T tmp[W];
    for (int c = 0; c < W; ++c) tmp[c] = a[W * k0 + c];
    size_t k = k0;
    for (;;) {
      const size_t s = (size_t)o[k];
      if (s == k0) {
        for (int c = 0; c < W; ++c) a[W * k + c] = tmp[c];
        break;
      }
      for (int c = 0; c < W; ++c) a[W * k + c] = a[W * s + c];
      done[s] = 1;
      k = s;
    }
  }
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

void ParticleStore::permute(const std::vector<int32_t> &o, std::vector<uint8_t> &done) {
  const size_t n = n_local;
  const int32_t *op = o.data();
  permute_in_place<1>(id.data(), op, n, done);
  permute_in_place<1>(owned.data(), op, n, done);
  permute_in_place<1>(rec_begin.data(), op, n, done);
  permute_in_place<1>(rec_count.data(), op, n, done);
  for (auto *a : {&x, &v, &w, &f, &t, &f_prev, &t_prev, &x_ref})
    for (auto &c : *a) permute_in_place<1>(c.data(), op, n, done);
  for (auto &c : fluid) permute_in_place<1>(c.data(), op, n, done);
}
} // namespace fb::dem
