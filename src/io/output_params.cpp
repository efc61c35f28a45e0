#include "fluidbed/io/output_params.hpp"

namespace fb::io {

void OutputParams::declare(Params &P) {
  P.text("output_dir", "path", "Directory for snapshots and checkpoints (not given: out/<case_name>)", std::string(""));
  P.real("output_interval", "s", "Simulated time between snapshots (0: no snapshots)", 0.0, Range::nonnegative());
  P.flag("output_gas", "Write the gas fields (porosity, pressure, velocity) into the snapshots", true);
  P.real("checkpoint_interval", "s", "Simulated time between checkpoints (0: only at the end and on a signal)", 0.0,
         Range::nonnegative());
  P.integer("checkpoint_keep", "-", "Checkpoints kept on disk (older ones are removed)", 2, Range::at_least(1));
  P.flag("checkpoint_at_end", "Write a checkpoint when the run ends", true);
  P.text("restart", "path", "Continue from a checkpoint file, or from the newest one in a directory", std::string(""));
  P.text("restart_accept", "keys",
         "Model keys a restart may change from the checkpoint's values (comma list, or 'all'); any other change of "
         "the physics is refused",
         std::string(""));
}

PetscErrorCode OutputParams::parse(MPI_Comm, const Params &P, OutputParams *out) {
  PetscFunctionBeginUser;
  OutputParams o;
  o.dir = P.get_text("output_dir");
  o.interval = P.get_real("output_interval");
  o.gas_fields = P.get_flag("output_gas");
  o.checkpoint_interval = P.get_real("checkpoint_interval");
  o.checkpoint_keep = (int)P.get_int("checkpoint_keep");
  o.checkpoint_at_end = P.get_flag("checkpoint_at_end");
  o.restart = P.get_text("restart");
  o.restart_accept = P.get_text("restart_accept");
  *out = o;
  PetscFunctionReturn(PETSC_SUCCESS);
}

void PressureLogParams::declare(Params &P) {
  P.flag("output_pressure_series",
         "Write OUT/pressure_series.csv: t, bed pressure drop and plane-mean pressures at every flow step", true);
  P.integer("output_pressure_probes", "-",
            "Heights of the plane-mean pressures in pressure_series.csv (cell layers from the particles' floor to the "
            "top)",
            4, Range::closed(0, PressureLogParams::kMaxProbes));
}

PetscErrorCode PressureLogParams::parse(MPI_Comm, const Params &P, PressureLogParams *out) {
  PetscFunctionBeginUser;
  PressureLogParams l;
  l.enabled = P.get_flag("output_pressure_series");
  l.probes = (int)P.get_int("output_pressure_probes");
  *out = l;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::io
