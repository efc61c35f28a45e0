#include "fluidbed/dem/dem_params.hpp"

namespace fb::dem {

void DemParams::declare(Params &P) {
  // the contact law
  P.real("dem_diameter", "m", "Particle diameter", 0.5e-3, Range::positive());
  P.real("dem_density", "kg/m^3", "Particle density", 925.0, Range::positive());
  P.real("dem_kn", "N/m", "Normal spring stiffness k_n", 200.0, Range::positive());
  P.real("dem_e_n", "-", "Coefficient of normal restitution e_n", 0.8, Range::open_closed(0.0, 1.0));
  P.real("dem_e_t", "-", "Coefficient of tangential restitution e_t (sticking collisions)", 0.6,
         Range::open_closed(0.0, 1.0));
  P.real("dem_friction", "-", "Coulomb friction coefficient mu (0: frictionless, no tangential work)", 0.1,
         Range::nonnegative());
  P.choice("dem_tangential_model",
           "Tangential spring/dashpot: 'restitution' from e_t (docs/dem.md), 'ratio' k_t = kt_ratio k_n, "
           "eta_t = etat_ratio eta_n (the LIGGGHTS/LAMMPS peers' form)",
           {"restitution", "ratio"}, std::string("restitution"));
  P.real("dem_kt_ratio", "-", "k_t / k_n with dem_tangential_model ratio", 2.0 / 7.0, Range::nonnegative());
  P.real("dem_etat_ratio", "-", "eta_t / eta_n with dem_tangential_model ratio", 0.5, Range::nonnegative());
  P.flag("dem_rotation", "Integrate particle rotation (false: torques are not computed)", true);
  // the time step
  P.real("dem_steps_per_collision", "-",
         "DEM steps per particle-particle contact time N_c (dt = t_c/N_c; 20 keeps e_n within 0.5 %)", 20.0,
         Range::positive());
  P.real("dem_dt", "s", "Explicit DEM time step (0: from dem_steps_per_collision)", 0.0, Range::nonnegative());
  P.flag("dem_allow_unstable_step",
         "Run even when the DEM step is above the velocity-Verlet stability limit t_c/5.45 (for stability studies)",
         false);
  // the initial bed
  P.choice("bed_source", "Initial particles: 'random' insertion in a region (then settling), or a LAMMPS 'sphere' data 'file'",
           {"random", "file"}, std::string("random"));
  P.choice("bed_insertion",
           "How random particles are placed: 'random' sequential addition (up to a packing fraction of 0.30 in the "
           "region), or 'lattice', random sites of a jittered cubic lattice (up to 0.45: dense beds, the seed's box)",
           {"random", "lattice"}, std::string("random"));
  // a count and a seed are kept in 64 bits (BedParams): a seed beyond 32 bits is a seed like any other
  P.integer("bed_count", "-", "Number of particles for random insertion (required with bed_source random)", 0,
            Range::nonnegative(), Params::IntType::Int64);
  P.text("bed_file", "path", "LAMMPS/LIGGGHTS data file (atom_style sphere) with bed_source file", std::string(""));
  P.real("bed_overlap_tolerance", "-",
         "Largest overlap of two particles, or of a particle and a wall, accepted in a bed_file, as a fraction of "
         "the diameter (a settled bed's soft contacts overlap by ~1e-3)",
         0.02, Range::closed(0.0, 0.5));
  P.real("bed_zmin", "m", "Bottom of the insertion region", 0.0, Range::nonnegative());
  P.real("bed_zmax", "m", "Top of the insertion region (0: the top of the box)", 0.0, Range::nonnegative());
  P.real("bed_gap", "m", "Smallest surface gap between inserted particles", 1.0e-5, Range::nonnegative());
  P.integer("bed_seed", "-", "Seed of the insertion and initial-velocity random numbers", 1, Range::at_least(0),
            Params::IntType::Int64);
  P.real("bed_velocity_rms", "m/s", "RMS speed of random initial velocities (0: at rest)", 0.0, Range::nonnegative());
  // the rest of the DEM
  P.real("dem_skin", "m", "Verlet-list skin: lists are rebuilt when a particle has moved half of it", 1.0e-4,
         Range::positive());
  P.integer("dem_sort_plane_bins", "bins",
            "Memory order of the particles (a tuning knob; results change at round-off): when a plane of the two "
            "fastest-varying axes of the bin order holds more bins than this, the middle axis is cut into strips "
            "that keep every particle's neighbours within about this many bins of it in memory (tall beds)",
            512, Range::at_least(1));
  P.flag("dem_walls", "Contacts with the six walls of the box (false: particles must stay away from them)", true);
  P.real("dem_floor_height", "m",
         "Height of the particles' floor (the distributor) above the bottom of the box; -1: one gas cell when the "
         "gas is enabled (the lowest cell layer is the plenum below the distributor, so every particle's drag acts "
         "on solved gas faces and the bed's weight shows in full in the pressure drop), else 0",
         -1.0, Range::nonnegative().or_exactly(-1.0));
  // -1 is a code, not a height: a value between it and 0 (-0.5) was taken as -1 without a word
  P.range_hint("dem_floor_height", [](double) {
    return std::string("-1 is the automatic floor (one gas cell with the gas enabled, else 0), any other value a "
                       "height >= 0 above the bottom of the box");
  });
  P.flag("dem_frozen", "Hold the particles fixed where they are inserted (packed-bed studies: no DEM work)", false);
}

PetscErrorCode DemParams::parse(MPI_Comm comm, const Params &P, DemParams *out) {
  PetscFunctionBeginUser;
  DemParams p;
  ContactParams &c = p.contact;
  c.diameter = P.get_real("dem_diameter");
  c.density = P.get_real("dem_density");
  c.kn = P.get_real("dem_kn");
  c.e_n = P.get_real("dem_e_n");
  c.e_t = P.get_real("dem_e_t");
  c.friction = P.get_real("dem_friction");
  c.tangential =
      P.get_choice("dem_tangential_model") == "ratio" ? TangentialModel::Ratio : TangentialModel::Restitution;
  c.kt_ratio = P.get_real("dem_kt_ratio");
  c.etat_ratio = P.get_real("dem_etat_ratio");
  c.rotation = P.get_flag("dem_rotation");

  TimeStepParams &t = p.time_step;
  t.steps_per_collision = P.get_real("dem_steps_per_collision");
  t.dt = P.get_real("dem_dt");
  t.allow_unstable = P.get_flag("dem_allow_unstable_step");

  BedParams &b = p.bed;
  b.source = P.get_choice("bed_source") == "file" ? BedSource::File : BedSource::Random;
  b.placement = P.get_choice("bed_insertion") == "lattice" ? BedPlacement::Lattice : BedPlacement::Random;
  b.count = P.get_int("bed_count");
  b.file = P.get_text("bed_file");
  b.file_origin = P.origin("bed_file");
  b.overlap_tolerance = P.get_real("bed_overlap_tolerance");
  b.zmin = P.get_real("bed_zmin");
  b.zmax = P.get_real("bed_zmax");
  b.gap = P.get_real("bed_gap");
  b.seed = (uint64_t)P.get_int("bed_seed");
  b.velocity_rms = P.get_real("bed_velocity_rms");
  PetscCheck(b.source != BedSource::File || !b.file.empty(), comm, PETSC_ERR_USER_INPUT,
             "bed_source is 'file' but bed_file is empty: give the data file with -bed_file PATH");

  p.skin = P.get_real("dem_skin");
  p.sort_plane_bins = (int)P.get_int("dem_sort_plane_bins");
  p.walls = P.get_flag("dem_walls");
  p.floor_height = P.get_real("dem_floor_height");
  p.frozen = P.get_flag("dem_frozen");
  *out = p;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::dem
