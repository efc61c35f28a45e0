#pragma once
// Structure-of-arrays particle store of one rank: its owned particles and, between rebuilds, the ghosts it
// received from neighbouring ranks, interleaved in one order (see dem/neighbor_list.hpp for why).
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace fb {

using Vec3Array = std::array<std::vector<double>, 3>;

struct ParticleStore {
  // stable global id 0..N-1
  std::vector<int64_t> id;
  Vec3Array x, v, w;   // position [m], velocity [m/s], angular velocity [1/s]
  Vec3Array f, t;      // force [N] and torque [N m] of the last evaluation
  Vec3Array f_prev, t_prev; // the evaluation before (the second kick needs both, see DemSystem::kick)
  Vec3Array x_ref;     // position at the last neighbour rebuild (ordering, ownership and the skin check use it)
  std::vector<uint8_t> owned; // 1 owned by this rank, 0 ghost
  // (The wall springs are not here: DemSystem keeps them for the particles near a wall only, and they cross a
  // rebuild as contact records.)
  // This particle's contact-history records in ContactRecords' pool (valid during a rebuild only).
  std::vector<int32_t> rec_begin, rec_count;
  // Fluid data held through a flow step (empty for granular scenes: they pay nothing for it).
  // fluid[k][i]: k = 0..2 gas velocity at the particle, 3..5 pressure-gradient force -V grad p,
  //              6..7 drag coefficients c0, c1 with V beta/(1-eps) = c0 + c1 |u - v|.
  static constexpr int kFluidFields = 8;
  std::vector<std::vector<double>> fluid;

  size_t n_local = 0; // owned + ghosts
  size_t n_owned = 0;

  void enable_fluid() { fluid.assign(kFluidFields, std::vector<double>(id.capacity())); resize(n_local); }
  bool has_fluid() const { return !fluid.empty(); }
  // Grow-only storage: capacity is kept between steps, so the step loop does not allocate once warm.
  void resize(size_t n);
  void reserve(size_t n);
  // Copies particle s into slot d of this store (both indices local).
  void copy(size_t d, size_t s);
  // Reorders every per-particle array in place: new slot k gets old particle old_of_new[k] (a permutation of
  // 0..n_local-1). done is scratch (one byte per particle): no second copy of the store is needed.
  void permute(const std::vector<int32_t> &old_of_new, std::vector<uint8_t> &done);
  size_t size() const { return n_local; }
};

} // namespace fb
