#pragma once
// Structure-of-arrays particle store of one rank: its owned particles and, between rebuilds, the ghosts it
// received from neighbouring ranks, interleaved in one order (see dem/neighbor_list.hpp for why).
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace fb::dem {

using Vec3Array = std::array<std::vector<double>, 3>;

// The gas data a particle holds through a flow step, by name (as MFIX-Exa names its interphase-transfer
// indices): the interstitial gas velocity u at the particle, the pressure-gradient force -V_p grad p, and the
// drag's linearisation in the slip, V_p beta / (1 - eps) = c0 + c1 |u - v| (coupling/drag.hpp, linearise()).
struct HeldGas {
  enum Field : int {
    kGasVelocityX, kGasVelocityY, kGasVelocityZ, // u at the particle [m/s]
    kPressureForceX, kPressureForceY, kPressureForceZ, // -V_p grad p [N]
    kDragC0, kDragC1, // [kg/s] and [kg/m]
    kCount
  };
  static constexpr int kGasVelocity = kGasVelocityX;   // + component
  static constexpr int kPressureForce = kPressureForceX; // + component
  // names for files and messages, in Field order
  static constexpr const char *kNames[kCount] = {"gas_velocity_x",   "gas_velocity_y",   "gas_velocity_z",
                                                 "pressure_force_x", "pressure_force_y", "pressure_force_z",
                                                 "drag_c0",          "drag_c1"};
};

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
  // Gas data held through a flow step (empty for granular scenes: they pay nothing for it), one column per
  // HeldGas field: fluid[HeldGas::kDragC0][i]. The coupling writes and reads them (coupling/coupling.hpp);
  // the DEM only stores, moves and saves them with the particle.
  static constexpr int kFluidFields = HeldGas::kCount;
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
  // Reorders every per-particle array: new slot k gets old particle old_of_new[k] (a permutation of
  // 0..n_local-1), array by array through scratch (grown to 8 bytes per particle of the moved window): no second
  // copy of the store is needed.
  void permute(const std::vector<int32_t> &old_of_new, std::vector<uint8_t> &scratch);
  size_t size() const { return n_local; }
};

} // namespace fb::dem
