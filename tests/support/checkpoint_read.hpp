#pragma once
// Reading a run's checkpoint back in tests (rank-local, PETSC_COMM_SELF): whole datasets, the newest checkpoint.
#include <string>
#include <vector>

namespace fb::testing {

// A whole dataset: rows x width values for a 2-D dataset ([n][width]), or nz*ny*nx for a 3-D cell field.
std::vector<double> read_whole_dataset(const std::string &path, const std::string &name, int width = 1);
// A checkpoint's particle state as rows in id order, the columns of DemSystem::save_state() (position, velocity,
// angular_velocity, force, torque, reference_position, wall_spring, then held_gas/velocity,
// pressure_gradient_force, drag_coefficients when present: 27 or 35 per row), from the named datasets.
std::vector<double> read_particle_state(const std::string &path, int *width = nullptr);
// DIR/<name in DIR/checkpoint.latest>
std::string latest_checkpoint(const std::string &dir);

} // namespace fb::testing
