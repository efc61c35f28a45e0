#pragma once
// The pressure time series of a coupled run: OUT/pressure_series.csv, one row per flow step with the simulated
// time, the bed pressure drop and the plane-averaged gauge pressure at a few heights. Pressure fluctuations are
// the standard diagnostic of (pressurized) bubbling beds; their spectrum needs every flow step, which the
// snapshots (every output_interval) cannot give. The analysis (fluidbed-mixing) reads this file beside the
// snapshots. Rank 0 writes; every row is flushed, and a restart first drops the rows after the checkpoint's time,
// so a stopped and restarted run leaves the same file as an uninterrupted one. A restart whose probes differ from
// the file's columns (another output_pressure_probes, a moved particles' floor) is refused: its rows would be
// appended under the old header, mislabelled.
#include <cstdio>
#include <string>
#include <vector>

#include "fluidbed/core/grid.hpp"
#include "fluidbed/io/output_params.hpp"

#include <petscvec.h>

namespace fb::io {

inline constexpr const char *kPressureSeriesFile = "pressure_series.csv";

class PressureLog {
public:
  PressureLog() = default;
  ~PressureLog();
  PressureLog(const PressureLog &) = delete;
  PressureLog &operator=(const PressureLog &) = delete;

  // Opens DIR/pressure_series.csv (collective). floor_z is the particles' floor: the probes are the cell layers
  // spread evenly from the first layer above it to the top layer. t_start > 0 continues a restarted run: the
  // rows after t_start are dropped first, those within half a flow_step (the rows' spacing) of it kept, and a
  // file whose column header is not this run's is an error (PETSC_ERR_USER_INPUT), left as it is.
  // p: output_pressure_series, output_pressure_probes (PressureLogParams::parse).
  PetscErrorCode open(MPI_Comm comm, const PressureLogParams &p, const Grid &grid, double floor_z,
                      const std::string &dir, double t_start, double flow_step);
  // One row (collective): the pressure Vec is the gas solver's cell-centred gauge pressure.
  PetscErrorCode record(double t, double bed_pressure_drop, Vec pressure);
  bool enabled() const { return enabled_; }
  const std::vector<double> &probe_heights() const { return probe_z_; }

private:
  MPI_Comm comm_ = MPI_COMM_NULL;
  const Grid *grid_ = nullptr;
  bool enabled_ = false;
  std::vector<int> probe_k_;    // cell layers
  std::vector<double> probe_z_; // their centre heights [m]
  std::vector<double> local_, global_; // per probe: sum, count (no allocation per step)
  std::FILE *file_ = nullptr;   // rank 0 only
  std::string path_;
  long complete_bytes_ = 0;     // the file's length up to its last complete row (a failed write is cut back to it)
};

} // namespace fb::io
