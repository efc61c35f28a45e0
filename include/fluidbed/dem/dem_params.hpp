#pragma once
// The DEM's case keys (dem_*, bed_*), declared and read once here and handed to the DEM as a struct: the contact
// law (ContactModel::setup), the time step (DemTimeStep::choose), the initial bed (BedInsertion::create) and the
// rest of DemSystem::setup. The values the DEM shares with other modules (gravity, the flow step, whether the gas
// is on and so where the floor is by default) are not here: the run passes them (src/run/simulation.cpp).
#include <cstdint>
#include <string>

#include "fluidbed/core/params.hpp"

namespace fb::dem {

// dem_tangential_model: restitution (k_t and eta_t from e_t, docs/dem.md) or ratio (k_t = kt_ratio k_n,
// eta_t = etat_ratio eta_n, the LIGGGHTS/LAMMPS peers' form).
enum class TangentialModel { Restitution, Ratio };

struct ContactParams {
  double diameter = 0.5e-3, density = 925.0; // dem_diameter [m], dem_density [kg/m^3]
  double kn = 200.0;                         // dem_kn [N/m]
  double e_n = 0.8, e_t = 0.6, friction = 0.1;
  TangentialModel tangential = TangentialModel::Restitution;
  double kt_ratio = 2.0 / 7.0, etat_ratio = 0.5; // with TangentialModel::Ratio
  bool rotation = true;
};

struct TimeStepParams {
  double steps_per_collision = 20.0; // dem_steps_per_collision
  double dt = 0.0;                   // dem_dt [s], 0: from steps_per_collision
  bool allow_unstable = false;       // dem_allow_unstable_step
};

enum class BedSource { Random, File };       // bed_source
enum class BedPlacement { Random, Lattice }; // bed_insertion

struct BedParams {
  BedSource source = BedSource::Random;
  BedPlacement placement = BedPlacement::Random;
  long count = 0;                  // bed_count (required with BedSource::Random, checked when a bed is made)
  std::string file;                // bed_file
  std::string file_origin;         // where bed_file was given (Params::origin), for the reader's messages
  double overlap_tolerance = 0.02; // bed_overlap_tolerance [d]
  double zmin = 0.0, zmax = 0.0;   // bed_zmin, bed_zmax [m] (zmax 0: the top of the box)
  double gap = 1.0e-5;             // bed_gap [m]
  uint64_t seed = 1;               // bed_seed
  double velocity_rms = 0.0;       // bed_velocity_rms [m/s]
};

struct DemParams {
  ContactParams contact;
  TimeStepParams time_step;
  BedParams bed;
  double skin = 1.0e-4;       // dem_skin [m]
  int sort_plane_bins = 512;  // dem_sort_plane_bins (NeighborList::set_axis_order)
  bool walls = true;          // dem_walls
  double floor_height = -1.0; // dem_floor_height [m]; -1: floor(gas_enabled, ...) decides
  bool frozen = false;        // dem_frozen

  static void declare(Params &P); // dem_* and bed_*
  // Reads and checks them (a bed_source file needs a bed_file).
  static PetscErrorCode parse(MPI_Comm comm, const Params &P, DemParams *out);
  // The particles' floor above the bottom of the box [m]: dem_floor_height, or with its default (-1) one gas
  // cell (the plenum below the distributor) when the gas is enabled, else 0.
  double floor(bool gas_enabled, double gas_cell_height) const {
    return floor_height >= 0 ? floor_height : (gas_enabled ? gas_cell_height : 0.0);
  }
};

} // namespace fb::dem
