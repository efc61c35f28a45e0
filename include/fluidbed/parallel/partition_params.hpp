#pragma once
// The particle partition's case keys (partition_*), declared, read and checked once here and handed to
// PartitionBalancer::setup as a struct. Whether the run is a restart (restart, io's key) is passed by the run.
#include "fluidbed/core/params.hpp"

namespace fb::parallel {

enum class PartitionMap { Dmda, Metis };        // partition_map
enum class PartitionWeight { Particles, Cost }; // partition_weight

struct PartitionParams {
  PartitionMap map = PartitionMap::Dmda;
  double rebalance_threshold = 0.0; // partition_rebalance_threshold: 0 (never) or >= 1
  long check_interval = 100;        // partition_check_interval [macro steps]
  PartitionWeight weight = PartitionWeight::Particles;

  static void declare(Params &P); // partition_*
  // Reads them and refuses a threshold in (0, 1) (the imbalance max/mean is at least 1).
  static PetscErrorCode parse(MPI_Comm comm, const Params &P, PartitionParams *out);
};

} // namespace fb::parallel
