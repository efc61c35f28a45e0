#pragma once
// Reading a run's checkpoint back in tests (rank-local, PETSC_COMM_SELF): whole datasets, the newest checkpoint.
#include <string>
#include <vector>

namespace fb::testing {

// A whole dataset: rows x width values for a 2-D dataset ([n][width]), or nz*ny*nx for a 3-D cell field.
std::vector<double> read_whole_dataset(const std::string &path, const std::string &name, int width = 1);
// DIR/<name in DIR/checkpoint.latest>
std::string latest_checkpoint(const std::string &dir);

} // namespace fb::testing
