#pragma once
// The seed paper's pictures rendered from the snapshots (docs/bubbles.md): Fig. 1, the particles in a slice two
// gas cells deep through the middle of the bed (in y) at chosen times, the runs side by side; Fig. 3, the vertical
// mixing number M(t) of one analysis window with slice images at chosen times beside it, the particles coloured
// as the analysis colours them (white: below the median height at the window start, by (z, id) as
// mixing::median_threshold orders them; black: the rest). The C++ side extracts the slices into CSV (each rank
// reads its id range, the particles in the slice go to rank 0 in id order); tools/plot_pictures.py draws them
// as discs of the particles' true diameter.
#include <petscsys.h>

#include "fluidbed/core/petsc_compat.hpp"
#include "fluidbed/io/snapshot_reader.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace fb::analysis::pictures {

using io::SnapshotInfo; // the snapshot reader (io)

struct Options {
  bool enabled = true;              // -mixing_pictures
  std::vector<double> times;        // -mixing_picture_times t1,t2,.. [s] (Fig. 1); empty: the period's middle
  int window = 0;                   // -mixing_picture_window K: the analysis window of Fig. 3 (0-based)
  std::vector<double> window_times; // -mixing_picture_window_times [s from the window start]; empty: 0, L/8, L/4, L/2, L
  double diameter = 0;              // -mixing_picture_diameter [m]; <= 0: the case's dem_diameter
};

// The particles of one picture (held on rank 0): in id order, with their colour (-1 none, 0 white, 1 black).
struct Picture {
  std::string figure;        // "fig1" or "fig3"
  double t_requested = 0, t = 0;
  int snapshot = -1;         // index in the run's time-sorted snapshots
  std::vector<int64_t> id;
  std::vector<double> x, y, z;
  std::vector<int8_t> colour;
};

// The particles of this rank's id range [begin, begin + n) (positions xyz[3 i + d]) whose centre y lies in
// [y_lo, y_hi), gathered on rank 0 in id order (collective). white (may be null: no colours) holds this rank's
// colours, 1 = white.
PetscErrorCode extract(MPI_Comm comm, int64_t begin, int64_t n, const double *xyz, double y_lo, double y_hi,
                       const uint8_t *white, Picture *out);

struct RunPictures {
  std::string dir, label, gas_pressure, note;
  double diameter = NAN;                                   // [m]
  std::array<double, 3> particles_lo{0, 0, 0}, particles_hi{0, 0, 0};
  double y_lo = 0, y_hi = 0;                               // the slice
  int window = -1;                                         // Fig. 3's window, -1: none
  double window_start = NAN, window_length = NAN;
  std::vector<Picture> pictures;                           // on rank 0
};
// Fig. 1 slices at opt.times (default: the middle of [t0, t1]) and, when window_start >= 0, Fig. 3 slices of the
// window [window_start, window_start + window_length] at opt.window_times, coloured at the window's first
// snapshot (the one at window_start: the colouring snapshot of the mixing analysis). Each picture is the snapshot
// nearest to its time (Fig. 3: within the window).
// snapshots: the run's listing (mixing::list_run) when the caller has it, else null (listed here).
PetscErrorCode analyse_run(MPI_Comm comm, const std::string &dir, const Options &opt, double t0, double t1,
                           double window_start, double window_length, RunPictures *out,
                           const std::vector<SnapshotInfo> *snapshots = nullptr);
// out_dir/<label>/slice_particles.csv (figure,t_requested,t,id,x,y,z,colour) and slice_info.csv (rank 0).
PetscErrorCode write_run_csv(MPI_Comm comm, const RunPictures &r, const std::string &out_dir);

} // namespace fb::analysis::pictures
