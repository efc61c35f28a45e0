#include "fluidbed/parallel/partition_params.hpp"

namespace fb::parallel {

void PartitionParams::declare(Params &P) {
  P.choice("partition_map",
           "Particle ownership map at the start: dmda (the gas DMDA's own ownership: the gas and particle partitions "
           "coincide) or metis (the block graph weighted by the particles, cut by METIS; the gas stays on its DMDA)",
           {"dmda", "metis"}, std::string("dmda"));
  P.real("partition_rebalance_threshold", "-",
         "Re-partition the particles with METIS when the imbalance (max/mean work per rank) exceeds this, checked "
         "every partition_check_interval steps; 0: never",
         0.0, Range::nonnegative());
  P.integer("partition_check_interval", "steps",
            "Macro steps (flow steps, or DEM steps in a granular scene) between imbalance checks", 100,
            Range::at_least(1));
  P.choice("partition_weight",
           "Work of a block: particles (its particle count) or cost (particles + listed contact pairs, a model of "
           "the DEM's work from the neighbour lists)",
           {"particles", "cost"}, std::string("particles"));
}

PetscErrorCode PartitionParams::parse(MPI_Comm comm, const Params &P, PartitionParams *out) {
  PetscFunctionBeginUser;
  PartitionParams p;
  p.map = P.get_choice("partition_map") == "metis" ? PartitionMap::Metis : PartitionMap::Dmda;
  p.weight = P.get_choice("partition_weight") == "cost" ? PartitionWeight::Cost : PartitionWeight::Particles;
  p.rebalance_threshold = P.get_real("partition_rebalance_threshold");
  p.check_interval = P.get_int("partition_check_interval");
  PetscCheck(p.rebalance_threshold == 0.0 || p.rebalance_threshold >= 1.0, comm, PETSC_ERR_USER_INPUT,
             "partition_rebalance_threshold = %g: the imbalance max/mean is at least 1, so give 0 (never rebalance) "
             "or a value >= 1 (e.g. 1.1) (%s); %s",
             p.rebalance_threshold, P.origin("partition_rebalance_threshold").c_str(),
             P.where("partition_rebalance_threshold").c_str());
  *out = p;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::parallel
