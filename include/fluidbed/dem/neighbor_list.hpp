#pragma once
// Linked cells plus a Verlet half list with a skin, built on the reference positions x_ref.
//
// Order: at each rebuild the local particles (owned and ghosts together) are sorted by (global bin, id), a key
// that depends only on the particles, not on how they are spread over ranks. The half list of particle a holds
// its partners b > a in that order. Summing pair forces in list order then adds the contributions to every
// particle in increasing partner order on any number of ranks, so DEM trajectories are bitwise identical on
// 1, 2 or 4 ranks, and the sort keeps neighbours close in memory (the cache lever of spatial sorting).
#include <array>
#include <cstdint>
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/dem/particles.hpp"

namespace fb::dem {

// Contact history detached from the lists during a rebuild: per particle (rec_begin/rec_count in the store) a
// run of (partner id, spring as seen from that particle). It travels with a migrating particle. A particle's
// wall springs travel the same way, as records with the partner id wall_record_id(axis) (particle ids are >= 0).
constexpr int64_t wall_record_id(int axis) { return -1 - axis; }
struct ContactRecords {
  std::vector<int64_t> partner;
  std::vector<double> xi; // 3 per record
  void clear() { partner.clear(), xi.clear(); }
  size_t size() const { return partner.size(); }
  void push(int64_t p, const double s[3]) {
    partner.push_back(p);
    xi.insert(xi.end(), s, s + 3);
  }
};

class NeighborList {
public:
  // Global bins of at least `cutoff` in each direction over the box.
  void configure(const Box &box, double cutoff);
  // The bins [lo, hi] per axis that the owned particles' x_ref occupy (empty: lo > hi).
  void bin_extents(const ParticleStore &P, std::array<int, 3> &lo, std::array<int, 3> &hi) const;
  // The order of the bins: lexicographic with the axis of the smallest extent (in bins, over all ranks: the
  // order must be the same on every rank) varying fastest and the largest slowest. A pair of neighbour bins is
  // then at most one row of the two shorter axes apart in memory: in a shallow, wide bed (the benchmark's, 42 x
  // 42 x 9 bins) a partner across the slowest axis is 9 x 42 bins away instead of 42 x 42.
  // When the plane of the two faster axes holds more than set_plane_bins() bins (dem_sort_plane_bins; a tall bed
  // of the seed's size: 42 x 42 x 87 bins), neighbours across the slowest axis would be a whole plane apart, more
  // than the L2 cache holds of a sweep. The middle axis is then cut into strips of plane_bins / (fastest extent)
  // bins (at multiples of the width in global bins: the same on every rank), visited one after the other: the
  // order is lexicographic in (strip, slowest, middle, fastest). Only particles at a strip's edge then have
  // partners far away in memory.
  void set_axis_order(const std::array<int, 3> &extent);
  void set_plane_bins(int bins) { plane_bins_ = bins > 0 ? bins : 1; }
  // Sorts the store by (bin of x_ref in that order, id); new_of_old[i] is the new index of old particle i.
  void sort(ParticleStore &P, std::vector<int32_t> &new_of_old);
  // Builds the half list (after sort()): pairs closer than the cut-off with at least one owned particle.
  void build(const ParticleStore &P);
  // Moves the springs of touching pairs into per-particle records of owned particles (before migration), and
  // with near_wall the non-zero wall springs of those owned particles (wall_xi: 9 per listed particle).
  void save_history(ParticleStore &P, ContactRecords &rec, const std::vector<int32_t> *near_wall = nullptr,
                    const double *wall_xi = nullptr);
  // Gives every new pair the spring it had (from the records of its owned particle), zero otherwise.
  void restore_history(const ParticleStore &P, const ContactRecords &rec);

  double cutoff = 0;
  std::vector<int32_t> offset; // n_local + 1
  // The half list as two arrays: entry e's partner index, with kHeld set while the entry's tangential spring may
  // be non-zero, and the spring itself (3 per entry), oriented as seen from the list's owner a (the spring seen
  // from b is -xi). The kernel's distance filter then streams 4 bytes per entry and reads a spring only for a
  // pair in reach or flagged; an entry is 28 bytes (a 32-byte entry held index, padding and spring together).
  static constexpr uint32_t kHeld = 1u << 31, kIndex = kHeld - 1;
  std::vector<uint32_t> nbr;
  std::vector<double> spring;
  int32_t partner(size_t e) const { return (int32_t)(nbr[e] & kIndex); }
  size_t n_pairs() const { return offset.empty() ? 0 : (size_t)offset.back(); }

private:
  Box box_;
  std::array<int, 3> nbin_{1, 1, 1};
  std::array<double, 3> inv_bin_{1, 1, 1};
  std::array<int, 3> axis_{0, 1, 2}; // the sort's axes, fastest-varying first (set_axis_order)
  int plane_bins_ = 512; // set_plane_bins
  int strip_ = 1 << 30; // width of the middle axis' strips, in global bins (set_axis_order)
  // the position of local bin q (in the sort's axes) in the order
  int32_t seq(const std::array<int, 3> &q) const;
  void strip_tables();                           // seq()'s tables, per sort
  std::vector<int32_t> strip_s0_, strip_w_;      // by local middle row: its strip's first row (local), its rows
  std::vector<size_t> strip_base_;               // and the position of the strip's first bin in the order
  std::vector<std::array<int, 3>> bin_q_; // local bin coordinates by position in the order
  // local bin box of the current sort, in the sort's axes
  std::array<int, 3> blo_{0, 0, 0}, bn_{1, 1, 1};
  std::vector<int32_t> bin_start_; // local bins + 1
  std::vector<int32_t> bin_of_;    // local bin of each (sorted) particle
  // scratch, grow-only
  std::vector<std::array<int, 3>> gbin_;
  std::vector<int32_t> order_, count_, fill_;
  std::vector<uint8_t> permute_scratch_; // ParticleStore::permute's scratch
};

} // namespace fb::dem
