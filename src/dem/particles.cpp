#include "fluidbed/dem/particles.hpp"

namespace fb {

void ParticleStore::reserve(size_t n) {
  id.reserve(n);
  owned.reserve(n);
  rec_begin.reserve(n);
  rec_count.reserve(n);
  wall_xi.reserve(9 * n);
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
  wall_xi.resize(9 * n, 0.0);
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
  for (int k = 0; k < 9; ++k) wall_xi[9 * d + k] = wall_xi[9 * s + k];
  for (auto *a : {&x, &v, &w, &f, &t, &f_prev, &t_prev, &x_ref})
    for (auto &c : *a) c[d] = c[s];
  for (auto &c : fluid) c[d] = c[s];
}

} // namespace fb
