#pragma once
// The coupling's case keys (gas_enabled, coupling_*), declared and read once here. gas_enabled is the switch of
// the whole coupled run: the run reads it from here and decides whether a gas solver and a coupling exist at all.
// The drag law is the coupling's (all of drag is in coupling/): its key keeps the name gas_drag.
#include "fluidbed/core/params.hpp"
#include "fluidbed/coupling/drag.hpp"

namespace fb::coupling {

enum class CouplingMode { TwoWay, OneWay }; // coupling_mode

struct CouplingParams {
  bool gas_enabled = false;          // gas_enabled
  CouplingMode mode = CouplingMode::TwoWay;
  double min_porosity = 0.2;         // coupling_min_porosity
  drag::Law drag = drag::Law::KochHill; // gas_drag

  static void declare(Params &P); // gas_enabled, gas_drag, coupling_*
  static PetscErrorCode parse(MPI_Comm comm, const Params &P, CouplingParams *out);
};

} // namespace fb::coupling
