#pragma once
// Bubbles in the porosity fields of a run's snapshots (docs/bubbles.md): the quantitative form of the seed paper's
// Fig. 1 statement that at 1 bar bubbles are large and hold few particles, while at elevated pressure more and
// smaller bubbles form that hold more particles (Godlieb, Deen & Kuipers 2007).
//
// A bubble is a 6-connected region of cells with porosity above a threshold (default 0.8) that lies inside the
// particles' box (the gas plenum below their floor is excluded) and wholly below the bed surface (the highest cell
// layer whose mean porosity is below the threshold; a region reaching above it is the freeboard). Each rank
// labels its z-slab of the field; the labels are merged across slab boundaries with a union-find over global
// labels. All sums are integers (cell counts, cell indices, fixed-point porosities), so every rank count gives
// bitwise the same bubbles. Bubbles are tracked between consecutive snapshots (the nearest centroid that is not
// lower, within a search radius), which gives their rise velocity.
#include <petscsys.h>

#include "fluidbed/core/petsc_compat.hpp"
#include "fluidbed/io/snapshot_reader.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace fb::analysis::bubbles {

using io::SnapshotInfo; // the snapshot reader (io)
using io::SnapshotReader;
using io::z_slab;

struct Options {
  bool enabled = true;       // -mixing_bubbles
  double threshold = 0.8;    // -mixing_bubble_threshold: a cell belongs to a bubble when eps > threshold
  int64_t min_cells = 1;     // -mixing_bubble_min_cells: smaller regions are not counted
  double search_radius = 0;  // -mixing_bubble_search_radius [m]; <= 0: the previous bubble's equivalent diameter
};

// The porosity field's geometry and the cells where bubbles may be: [cell_lo, cell_hi) per direction are the
// cells whose centres lie inside the particles' box (particles_lo/hi; domain_lo/hi when a snapshot has none).
struct Field {
  std::array<int, 3> n{0, 0, 0};                 // cells (nx, ny, nz); data are [nz][ny][nx]
  std::array<double, 3> lo{0, 0, 0}, h{0, 0, 0}; // domain_lo, cell size
  std::array<int, 3> cell_lo{0, 0, 0}, cell_hi{0, 0, 0};
  std::array<double, 3> particles_lo{0, 0, 0}, particles_hi{0, 0, 0};
};
// The particles' own box of an open snapshot: the attributes particles_lo/hi, or domain_lo/hi when the file
// has none (written before they existed). *recorded says which (may be null).
PetscErrorCode read_particle_box(const SnapshotReader &rd, std::array<double, 3> *lo, std::array<double, 3> *hi,
                                 bool *recorded = nullptr);
// The field of a snapshot with the given particle box.
Field make_field(std::array<int, 3> cells, std::array<double, 3> domain_lo, std::array<double, 3> domain_hi,
                 std::array<double, 3> particles_lo, std::array<double, 3> particles_hi);

struct Bubble {
  int64_t cells = 0;
  double volume = 0, d_eq = 0;            // cells * cell volume [m^3]; (6 V / pi)^(1/3) [m]
  std::array<double, 3> centroid{0, 0, 0}; // mean of the cell centres [m]
  double solids = 0;                       // mean solids fraction 1 - eps over the cells
  std::array<double, 3> extent{0, 0, 0};   // bounding box of the cells [m]
  int64_t first_cell = 0;                  // smallest C-order cell index: the canonical order of bubbles
  bool spans_width = false;                // touches both side walls in x and in y (fills the cross-section)
  // Tracking (track_frames): the bubble of the previous snapshot it continues (-1: none, a new bubble), its
  // track number, and its velocity from the centroid displacement since that snapshot (NaN without one).
  int prev = -1, track = -1;
  std::array<double, 3> velocity{NAN, NAN, NAN};
};

struct Frame {
  double time = 0;
  int snapshot = 0;          // index in the run's time-sorted snapshots
  int surface_layer = -1;    // highest layer of the bed (-1: no layer with mean eps below the threshold)
  double bed_surface = NAN;  // its top [m]
  double bed_volume = 0;     // particles' box below the bed surface [m^3]
  int64_t active_cells = 0;  // cells above the threshold inside the particles' box
  int64_t freeboard_cells = 0, small_cells = 0; // of those: in regions reaching above the surface, below min_cells
  std::vector<Bubble> bubbles; // ordered by first_cell
};

// Detects the bubbles of one porosity field (collective). This rank holds the z-planes [z0, z1) in eps
// ([z1-z0][ny][nx], C order); ranks hold consecutive slabs in rank order (z_slab), empty slabs allowed. Every
// rank returns the same frame. A non-finite porosity is an error naming the cell (`what` names the field).
PetscErrorCode detect(MPI_Comm comm, const Field &f, int z0, int z1, const double *eps, const Options &opt,
                      const std::string &what, Frame *out);

// Links the bubbles of `cur` to those of `prev` (the previous snapshot): candidate pairs are a previous bubble
// and a current one whose centroid is not lower and lies within the search radius (opt.search_radius, else the
// previous bubble's equivalent diameter); pairs are taken one-to-one by increasing distance (ties by index).
// A linked bubble gets the velocity (c_cur - c_prev) / (t_cur - t_prev) and the previous bubble's track; the
// others start new tracks numbered from *next_track.
void track_frames(const Frame &prev, Frame *cur, const Options &opt, int *next_track);

// Per-run statistics over the frames of the analysed period.
struct Summary {
  int n_frames = 0;
  int64_t n_bubbles = 0;               // bubble observations (a bubble in k snapshots counts k times)
  double bubbles_per_snapshot = NAN;
  double d_mean = NAN, d_median = NAN, d_p10 = NAN, d_p90 = NAN, d_max = NAN; // equivalent diameter [m]
  double column_width = NAN;           // smaller horizontal width of the particles' box [m]
  double d_max_over_width = NAN;       // the largest bubble in the period over the column width
  double d_largest_over_width_mean = NAN; // per snapshot the largest bubble over the width, averaged over frames
  double spanning_fraction = NAN;      // share of bubbles that fill the cross-section (slugs)
  int64_t n_tracked = 0;               // bubbles with a velocity
  double rise_velocity_mean = NAN, rise_velocity_median = NAN; // vertical centroid velocity [m/s]
  double solids_mean = NAN;            // mean over bubbles of the mean solids fraction inside
  double solids_volume_weighted = NAN; // solids volume in bubbles over bubble volume
  double bubble_fraction = NAN;        // bubble volume over the bed volume below the surface, frame average
  double bed_surface_mean = NAN;       // [m]
};
Summary summarise(const std::vector<Frame> &frames, double t0, double t1, double column_width);

struct RunBubbles {
  std::string dir, label, gas_pressure;
  double t0 = 0, t1 = 0;          // analysed period (the summary's frames)
  std::vector<Frame> frames;      // every snapshot with /gas/porosity in the period
  Summary summary;
  std::string note;               // why there is nothing (no porosity fields), or ""
};
// Detects and tracks the bubbles of every snapshot of a run with t0 <= t <= t1 (each rank its z-slab of every
// field) and summarises them.
// snapshots: the run's listing (mixing::list_run) when the caller has it, else null (listed here).
PetscErrorCode analyse_run(MPI_Comm comm, const std::string &dir, const Options &opt, double t0, double t1,
                           RunBubbles *out, const std::vector<SnapshotInfo> *snapshots = nullptr);
// out_dir/bubbles_<label>.csv (one row per bubble and snapshot) and out_dir/<label>/bubble_frames.csv (one row
// per snapshot); rank 0 writes.
PetscErrorCode write_run_csv(MPI_Comm comm, const RunBubbles &r, const std::string &out_dir);
// out_dir/bubbles_summary.csv, one row per run.
PetscErrorCode write_summary_csv(MPI_Comm comm, const std::vector<RunBubbles> &runs, const Options &opt,
                                 const std::string &out_dir);

} // namespace fb::analysis::bubbles
