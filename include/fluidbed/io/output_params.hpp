#pragma once
// What a run writes and where it starts from (output_*, checkpoint_*, restart, restart_accept): io's case keys,
// declared and read once here and handed to RunOutput::setup and PressureLog::open as structs.
#include <string>

#include "fluidbed/core/params.hpp"

namespace fb::io {

struct OutputParams {
  std::string dir;                 // output_dir ("": out/<case_name>, resolved by RunOutput::setup)
  double interval = 0.0;           // output_interval [s], 0: no snapshots
  bool gas_fields = true;          // output_gas
  double checkpoint_interval = 0.0; // checkpoint_interval [s]
  int checkpoint_keep = 2;         // checkpoint_keep
  bool checkpoint_at_end = true;   // checkpoint_at_end
  std::string restart;             // restart: a checkpoint file or a directory ("": a new run)
  std::string restart_accept;      // restart_accept: model keys a restart may change (comma list, or "all")

  static void declare(Params &P); // output_dir .. restart_accept
  static PetscErrorCode parse(MPI_Comm comm, const Params &P, OutputParams *out);
};

struct PressureLogParams {
  bool enabled = true; // output_pressure_series
  int probes = 4;      // output_pressure_probes
  static constexpr int kMaxProbes = 64; // its range's top (a restart's error searches 0..kMaxProbes)

  static void declare(Params &P); // output_pressure_series, output_pressure_probes
  static PetscErrorCode parse(MPI_Comm comm, const Params &P, PressureLogParams *out);
};

} // namespace fb::io
