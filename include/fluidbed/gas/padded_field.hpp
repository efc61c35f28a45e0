#pragma once
// A rank-local copy of a grid field over this rank's points plus a ghost frame, including points outside
// the physical domain, which the gas solver fills from its boundary conditions. The stencils then run over the
// owned points without any boundary branches. Allocated once at setup; indices are global grid indices.
#include <array>
#include <cstddef>
#include <vector>

namespace fb::gas {

struct PaddedField {
  std::array<int, 3> o{0, 0, 0}, s{0, 0, 0}; // first index and extent per direction
  std::vector<double> a;

  void resize(std::array<int, 3> first, std::array<int, 3> end_exclusive) {
    for (int d = 0; d < 3; ++d) o[d] = first[d], s[d] = end_exclusive[d] - first[d];
    a.assign((size_t)s[0] * s[1] * s[2], 0.0);
  }
  int begin(int d) const { return o[d]; }
  int end(int d) const { return o[d] + s[d]; }
  // Linear index of point (i, j, k) in a: the same in every field of this shape, so the hot loops step one index
  // by the strides 1, s[0], s[0] s[1] through several fields at once.
  std::ptrdiff_t index(int i, int j, int k) const {
    return ((std::ptrdiff_t)(k - o[2]) * s[1] + (j - o[1])) * s[0] + (i - o[0]);
  }
  double &operator()(int i, int j, int k) { return a[index(i, j, k)]; }
  double operator()(int i, int j, int k) const { return a[index(i, j, k)]; }
  double &operator()(const std::array<int, 3> &x) { return (*this)(x[0], x[1], x[2]); }
  double operator()(const std::array<int, 3> &x) const { return (*this)(x[0], x[1], x[2]); }
};

} // namespace fb::gas
