#pragma once
// The converter of fluidbed-checkpoint-1 files (fluidbed up to 0.x of December 2026), io's private header: a
// restart reads them into what the modules load from a fluidbed-checkpoint-2 file, so a study's checkpoints of
// the previous version continue (bit for bit, as before). Their /gas group and /parameters are those of the new
// format already; the particles and the partition differ:
//  * /particles/state double[N][W], W = 27 + n: a row by position, x, v, w, f, t, x_ref (3 each), the wall
//    springs (9) and the held gas data (n = 8 in a coupled run, none in a granular one), which is exactly
//    DemSystem::save_state()'s row; /particles/contacts ragged (count, offset, values[.][4]: the partner's id
//    bit-cast to a double, the spring[3]), exactly save_state()'s records;
//  * the partition history beside the checkpoint, DIR/partition_history.bin: raw records (magic "FBPM", applied,
//    step, kept_at, n_blocks, then the owners when applied) appended by rank 0 at every decision.
#include <string>
#include <vector>

#include "fluidbed/h5/h5.hpp"
#include "fluidbed/parallel/rebalance.hpp"

namespace fb::io::detail {

// Rows [row0, row0 + n) as rows of run_width doubles (save_state()'s layout; columns the file lacks, the held
// gas data of a granular run's checkpoint, are zero; columns the run lacks are dropped) and their contacts.
PetscErrorCode read_v1_particles(const h5::File &f, int64_t row0, int64_t n, int run_width, std::vector<double> *rows,
                                 std::vector<int64_t> *rec_count, std::vector<double> *recs);
// The partition a fluidbed-checkpoint-1 run kept in DIR/partition_history.bin, as of macro step `step`: the
// decisions up to it, the map last applied and the decisions' state (rank 0 reads, all get it). No file, or none
// of this block count: *s stays empty (not present), and the balancer makes a new map as it did then.
PetscErrorCode read_v1_partition(MPI_Comm comm, const std::string &dir, long step, int n_ranks, int n_blocks,
                                 parallel::PartitionBalancer::Saved *s);

} // namespace fb::io::detail
