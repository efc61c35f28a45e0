#pragma once
// What a block -> rank map costs a bed, computed on one process for any rank count (the partition report,
// tools/partition-report, docs/partition.md): per rank the owned particles, the ghosts it receives (particles of
// other ranks within one cut-off of one of its blocks: exactly what ParticleExchange sends at a rebuild) and its
// neighbour ranks (owners of blocks adjacent to its blocks, the 26-neighbourhood, as BlockMap computes them).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "fluidbed/core/block_map.hpp"

namespace fb::parallel {

struct PartitionStats {
  int P = 0;
  std::vector<long> owned, ghosts; // per rank
  std::vector<int> neighbours;     // per rank
  double owned_imbalance() const;  // max/mean
  double owned_mean() const;
  long owned_max() const;
  double ghosts_mean() const;
  long ghosts_max() const;
  double neighbours_mean() const;
  int neighbours_max() const;
};

// x: particle positions (as the ownership sees them, i.e. at a rebuild); owner: block -> rank in [0, P).
PartitionStats partition_stats(const BlockMap &geometry, const std::vector<int> &owner, int P, double cutoff,
                               const std::vector<std::array<double, 3>> &x);

// Builds a bed for a larger box from a snapshot of a smaller one (the report's seed-size beds from a scaled run):
//  1. horizontally the source is tiled with mirror images (x -> 2L - x in every other tile, so walls meet walls
//     and the packing stays continuous) and cut to the target cross-section;
//  2. vertically the heights above the floor (less a radius) are stretched by s = n_target / (particles after step 1), and every
//     particle is repeated floor(s) or floor(s)+1 times (so that the total is exactly n_target), the copies one
//     particle diameter apart upward; the mean solids fraction at each relative height is that of the source.
// Deterministic. Positions are clipped to [floor + d/2, top - d/2] in z.
std::vector<std::array<double, 3>> tile_bed(const std::vector<std::array<double, 3>> &src, const Box &src_box,
                                            double src_floor, const Box &dst_box, double dst_floor, long n_target,
                                            double d);

} // namespace fb::parallel
