#pragma once
// The box, the gas grid and gravity (domain_*, grid_*): declared and read once here, handed to Grid::create as a
// struct. Gravity is one value for the particles and the gas; the run passes it to both (and to the coupling).
#include <array>

#include "fluidbed/core/params.hpp"

namespace fb {

struct DomainParams {
  std::array<double, 3> length{0.025, 0.025, 0.1}; // domain_lx, domain_ly, domain_lz [m]; the box is [0, L]
  double gravity = 9.81;                           // domain_gravity [m/s^2], along -z
  std::array<int, 3> cells{20, 20, 80};            // grid_nx, grid_ny, grid_nz

  static void declare(Params &P);
  static PetscErrorCode parse(MPI_Comm comm, const Params &P, DomainParams *out);
};

} // namespace fb
