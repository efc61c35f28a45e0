#include "fluidbed/dem/dem_system.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>

#include "fluidbed/core/collective.hpp"
#include "fluidbed/core/redistribute.hpp"

namespace fb::dem {

namespace {
// Events for -log_view: where a DEM step spends its time. DemSkinTest is the step's reduction of the largest
// displacement: on several ranks its time is mostly waiting for the slowest rank, the load imbalance's measure.
// Inside DemRebuild: DemMigrate (particles to their new owners), DemGhostSetup (the ghost layer sent anew),
// DemSort (the bins' order and the permutation of the store) and DemListBuild (the half list).
PetscLogEvent ev_integrate = -1, ev_skin, ev_rebuild, ev_forward, ev_walls, ev_pairs;
PetscLogEvent ev_migrate, ev_ghost_setup, ev_sort, ev_list;
PetscErrorCode register_events() {
  PetscFunctionBeginUser;
  if (ev_integrate >= 0) PetscFunctionReturn(PETSC_SUCCESS);
  PetscClassId cid;
  PetscCall(PetscClassIdRegister("fluidbed DEM", &cid));
  PetscCall(PetscLogEventRegister("DemIntegrate", cid, &ev_integrate));
  PetscCall(PetscLogEventRegister("DemSkinTest", cid, &ev_skin));
  PetscCall(PetscLogEventRegister("DemRebuild", cid, &ev_rebuild));
  PetscCall(PetscLogEventRegister("DemGhostForward", cid, &ev_forward));
  PetscCall(PetscLogEventRegister("DemWalls", cid, &ev_walls));
  PetscCall(PetscLogEventRegister("DemPairs", cid, &ev_pairs));
  PetscCall(PetscLogEventRegister("DemMigrate", cid, &ev_migrate));
  PetscCall(PetscLogEventRegister("DemGhostSetup", cid, &ev_ghost_setup));
  PetscCall(PetscLogEventRegister("DemSort", cid, &ev_sort));
  PetscCall(PetscLogEventRegister("DemListBuild", cid, &ev_list));
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

PetscErrorCode DemSystem::setup(MPI_Comm comm, const DemParams &p, const Grid &grid, double gravity, double floor,
                                double flow_step) {
  PetscFunctionBeginUser;
  PetscCall(register_events());
  comm_ = comm;
  PetscCallMPI(MPI_Comm_rank(comm, &rank_));
  PetscCall(cm_.setup(comm, p.contact));
  PetscCall(DemTimeStep::choose(comm, p.time_step, cm_, flow_step, &dt_, &n_sub_));
  box_ = grid.box();
  PetscCheck(floor + cm_.d < box_.length(2), comm, PETSC_ERR_USER_INPUT,
             "dem_floor_height = %g m leaves no room for particles in a %g m tall box", floor, box_.length(2));
  box_.lo[2] += floor; // the particles' walls; the gas grid and the ownership blocks keep the whole box
  for (int d = 0; d < 3; ++d)
    PetscCheck(box_.length(d) > cm_.d, comm, PETSC_ERR_USER_INPUT,
               "the box (%g x %g x %g m) must be wider than a particle (dem_diameter %g m) in every direction",
               box_.length(0), box_.length(1), box_.length(2), cm_.d);
  skin_ = p.skin;
  cutoff_ = cm_.d + skin_;
  gravity_[2] = -gravity;
  walls_ = p.walls;
  frozen_ = p.frozen;
  PetscCall(map_.create_from_grid(grid, cutoff_));
  PetscCall(exchange_.setup(comm, &map_, cutoff_));
  nl_.configure(box_, cutoff_);
  nl_.set_plane_bins(p.sort_plane_bins);
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemSystem::add_particles(const std::vector<ParticleInit> &all) {
  PetscFunctionBeginUser;
  n_global_ = (int64_t)all.size();
  P_.resize(0);
  long mine = 0;
  for (const auto &p : all)
    if (map_.owner_of(p.x[0], p.x[1], p.x[2]) == rank_) ++mine;
  P_.reserve(mine + mine / 4 + 64);
  P_.resize(mine);
  size_t k = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    const auto &p = all[i];
    if (map_.owner_of(p.x[0], p.x[1], p.x[2]) != rank_) continue;
    P_.id[k] = (int64_t)i;
    for (int c = 0; c < 3; ++c) {
      P_.x[c][k] = P_.x_ref[c][k] = p.x[c];
      P_.v[c][k] = p.v[c];
      P_.w[c][k] = p.w[c];
      P_.f[c][k] = P_.t[c][k] = P_.f_prev[c][k] = P_.t_prev[c][k] = 0.0;
    }
    P_.owned[k] = 1;
    P_.rec_begin[k] = P_.rec_count[k] = 0;
    ++k;
  }
  P_.n_owned = k;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemSystem::initialize() {
  PetscFunctionBeginUser;
  PetscCall(rebuild(true));
  vmax_ = 1e300; // no bound yet: the first evaluation looks at every listed pair up to its window
  reset_forces(); // (in the time loop kick_drift() does this)
  add_contact_forces();
  PetscCall(check_ids("after set-up"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

namespace {
// The fused first half of a step (see DemSystem::kick_drift): one pass over the local particles. The arrays
// are parameters so that GCC honours __restrict (it does not with local pointers here). GCC leaves the loop
// scalar (the owned-only max and the sum of the check are reductions it does not vectorise); a variant it did
// vectorise, same bits, was up to 5 % faster at 28,600 particles and 8-10 % slower at 286,000, where the pass
// streams its 39 arrays from memory (docs/benchmark.md, round 9).
// Kick = true: first kick() of the previous step, v += hm (f - f_prev) and w += hi (t - t_prev), on the values the
// pass then drifts (DemSystem::kick_and_kick_drift): the expressions of kick_pass and then of the drift, so the
// results are those of the two passes, bit for bit, with the arrays read once. GX..QZ hold f_prev, t_prev on entry
// (read by the kick) and m g, 0 on exit; Weight = false leaves GX..GZ as they are (the gas pass writes them,
// DemSystem::set_weight_written_by_gas).
template <bool Rotation, bool Kick, bool Weight>
void kick_drift_pass(size_t n, double im, double dt, double dti, double hm, double hi, double mgx, double mgy,
                     double mgz, double *__restrict X, double *__restrict Y, double *__restrict Z,
                     double *__restrict VX, double *__restrict VY, double *__restrict VZ, double *__restrict WX,
                     double *__restrict WY, double *__restrict WZ, const double *__restrict FX,
                     const double *__restrict FY, const double *__restrict FZ, const double *__restrict TX,
                     const double *__restrict TY, const double *__restrict TZ, const double *__restrict XR,
                     const double *__restrict YR, const double *__restrict ZR, double *__restrict GX,
                     double *__restrict GY, double *__restrict GZ, double *__restrict QX, double *__restrict QY,
                     double *__restrict QZ, const uint8_t *__restrict OWN, double out[3]) {
  const double h = 0.5 * dt;
  // The maxima of non-negative doubles as the max of their bit patterns (the same order; an integer max
  // vectorises, a floating-point one does not without -ffinite-math-only); d2sum is not finite when a
  // position is not (a check, not a result).
  uint64_t v2max = 0, d2max = 0;
  double d2sum = 0;
  for (size_t i = 0; i < n; ++i) {
    double vx = VX[i], vy = VY[i], vz = VZ[i];
    double wx = WX[i], wy = WY[i], wz = WZ[i];
    if (Kick) {
      vx += hm * (FX[i] - GX[i]), vy += hm * (FY[i] - GY[i]), vz += hm * (FZ[i] - GZ[i]);
      if (Rotation) wx += hi * (TX[i] - QX[i]), wy += hi * (TY[i] - QY[i]), wz += hi * (TZ[i] - QZ[i]);
    }
    const double ax = FX[i] * im, ay = FY[i] * im, az = FZ[i] * im;
    const double x = X[i] + dt * (vx + h * ax), y = Y[i] + dt * (vy + h * ay), z = Z[i] + dt * (vz + h * az);
    X[i] = x, Y[i] = y, Z[i] = z;
    const double ux = vx + dt * ax, uy = vy + dt * ay, uz = vz + dt * az;
    VX[i] = ux, VY[i] = uy, VZ[i] = uz;
    const double v2 = ux * ux + uy * uy + uz * uz;
    const uint64_t v2b = std::bit_cast<uint64_t>(v2);
    v2max = v2b > v2max ? v2b : v2max;
    const double ex = x - XR[i], ey = y - YR[i], ez = z - ZR[i];
    const double d2 = ex * ex + ey * ey + ez * ez;
    const uint64_t d2b = OWN[i] ? std::bit_cast<uint64_t>(d2) : 0; // owned only: see kick_drift()
    d2max = d2b > d2max ? d2b : d2max;
    d2sum += d2;
    if (Rotation) WX[i] = wx + dti * TX[i], WY[i] = wy + dti * TY[i], WZ[i] = wz + dti * TZ[i];
    if (Weight) GX[i] = mgx, GY[i] = mgy, GZ[i] = mgz;
    QX[i] = 0.0, QY[i] = 0.0, QZ[i] = 0.0;
  }
  out[0] = std::bit_cast<double>(v2max), out[1] = std::bit_cast<double>(d2max), out[2] = d2sum;
}

// v += h (f - f_prev), one component
void kick_pass(size_t n, double h, double *__restrict v, const double *__restrict f,
               const double *__restrict fp) {
  for (size_t i = 0; i < n; ++i) v[i] += h * (f[i] - fp[i]);
}
} // namespace

void DemSystem::kick_drift() {
  // Velocity Verlet, with the velocity the forces see predicted to the end of the step: x(n+1) = x + dt v +
  // dt^2/2 a(n) and v* = v + dt a(n). For position-only forces this is exactly velocity Verlet (kick() turns v*
  // into v + dt/2 (a(n) + a(n+1))); for the dashpots and the gas drag it removes the half-step lag of the
  // classic scheme, whose restitution error is first order in dt (docs/dem.md has the convergence study).
  // One pass over the particles also bounds the local speeds for the contact filter (ghosts are bounded again
  // when refreshed), finds the largest displacement of the owned particles since the last rebuild for
  // update_neighbours(), and starts the coming force evaluation: f = m g, t = 0, written into the arrays of the
  // evaluation before last, which then become f and t. Ghosts are integrated too (they are interleaved with the
  // owned particles, and the forward exchange overwrites their x, v, w), but their displacement is left out of
  // the rebuild test: a ghost moves here under a partial force (no ghost-ghost pairs, no held gas force), so
  // its value is not its owner's, and the rebuild steps would depend on the rank layout. The owned particles'
  // displacements are the same bits on any layout, so is their max.
  first_half(false);
}

void DemSystem::kick_and_kick_drift() { first_half(true); }

void DemSystem::first_half(bool with_kick) {
  PetscCallVoid(PetscLogEventBegin(ev_integrate, 0, 0, 0, 0));
  const double im = 1.0 / cm_.mass, ii = 1.0 / cm_.inertia, dti = dt_ * ii;
  const double hm = 0.5 * dt_ / cm_.mass, hi = 0.5 * dt_ / cm_.inertia;
  const double mgx = cm_.mass * gravity_[0], mgy = cm_.mass * gravity_[1], mgz = cm_.mass * gravity_[2];
  auto &P = P_;
  using Pass = decltype(&kick_drift_pass<true, true, true>);
  // [rotation][kick][weight]
  static constexpr Pass passes[2][2][2] = {
      {{kick_drift_pass<false, false, false>, kick_drift_pass<false, false, true>},
       {kick_drift_pass<false, true, false>, kick_drift_pass<false, true, true>}},
      {{kick_drift_pass<true, false, false>, kick_drift_pass<true, false, true>},
       {kick_drift_pass<true, true, false>, kick_drift_pass<true, true, true>}}};
  const Pass pass = passes[cm_.rotation][with_kick][!weight_by_gas_];
  double out[3];
  pass(P.n_local, im, dt_, dti, hm, hi, mgx, mgy, mgz, P.x[0].data(), P.x[1].data(), P.x[2].data(), P.v[0].data(),
       P.v[1].data(), P.v[2].data(), P.w[0].data(), P.w[1].data(), P.w[2].data(), P.f[0].data(), P.f[1].data(),
       P.f[2].data(), P.t[0].data(), P.t[1].data(), P.t[2].data(), P.x_ref[0].data(), P.x_ref[1].data(),
       P.x_ref[2].data(), P.f_prev[0].data(), P.f_prev[1].data(), P.f_prev[2].data(), P.t_prev[0].data(),
       P.t_prev[1].data(), P.t_prev[2].data(), P.owned.data(), out);
  disp2_max_ = out[1];
  disp_bad_ = !(out[2] < 1e30);
  vmax_ = std::sqrt(out[0]);
  for (int c = 0; c < 3; ++c) {
    std::swap(P_.f[c], P_.f_prev[c]); // a(n) is kept for kick(); the new f holds m g
    std::swap(P_.t[c], P_.t_prev[c]);
  }
  PetscCallVoid(PetscLogEventEnd(ev_integrate, 0, 0, 0, 0));
}

PetscErrorCode DemSystem::steps(long n, long *pair_contacts) {
  PetscFunctionBeginUser;
  long contacts = 0;
  if (n > 0) kick_drift();
  for (long s = 0; s < n; ++s) {
    PetscCall(update_neighbours());
    add_contact_forces();
    contacts += tally_.pair_contacts;
    if (s + 1 < n) kick_and_kick_drift();
    else kick();
  }
  if (pair_contacts) *pair_contacts = contacts;
  PetscFunctionReturn(PETSC_SUCCESS);
}

void DemSystem::kick() {
  PetscCallVoid(PetscLogEventBegin(ev_integrate, 0, 0, 0, 0));
  const size_t n = P_.n_local;
  const double hm = 0.5 * dt_ / cm_.mass, hi = 0.5 * dt_ / cm_.inertia;
  for (int c = 0; c < 3; ++c) {
    kick_pass(n, hm, P_.v[c].data(), P_.f[c].data(), P_.f_prev[c].data());
    if (cm_.rotation) kick_pass(n, hi, P_.w[c].data(), P_.t[c].data(), P_.t_prev[c].data());
  }
  PetscCallVoid(PetscLogEventEnd(ev_integrate, 0, 0, 0, 0));
}

PetscErrorCode DemSystem::update_neighbours() {
  PetscFunctionBeginUser;
  // The largest displacement since the last rebuild came from kick_drift()'s pass; a non-finite position fails
  // its "< 1e30" test and stops the run.
  double local[2] = {disp2_max_, (double)disp_bad_}, global[2];
  PetscCall(PetscLogEventBegin(ev_skin, 0, 0, 0, 0));
  PetscCallMPI(MPI_Allreduce(local, global, 2, MPI_DOUBLE, MPI_MAX, comm_));
  PetscCall(PetscLogEventEnd(ev_skin, 0, 0, 0, 0));
  PetscCheck(global[1] == 0.0, comm_, PETSC_ERR_NOT_CONVERGED,
             "a particle position is not finite: the DEM is unstable. Lower the DEM step (raise "
             "dem_steps_per_collision, now %.3g steps per collision) or check the initial state and forces",
             cm_.pp.t_contact / dt_);
  if (global[0] > 0.25 * skin_ * skin_) PetscCall(rebuild(true));
  else {
    PetscCall(PetscLogEventBegin(ev_forward, 0, 0, 0, 0));
    PetscCall(exchange_.forward(P_));
    PetscCall(PetscLogEventEnd(ev_forward, 0, 0, 0, 0));
  }
  vmax_ = std::max(vmax_, exchange_.ghost_vmax()); // the ghosts' speeds as their owners have them
  PetscFunctionReturn(PETSC_SUCCESS);
}

void DemSystem::reset_forces() {
  const size_t n = P_.n_local;
  for (int c = 0; c < 3; ++c) {
    const double mg = cm_.mass * gravity_[c];
    std::fill(P_.f[c].begin(), P_.f[c].begin() + n, mg);
    std::fill(P_.t[c].begin(), P_.t[c].begin() + n, 0.0);
  }
}

void DemSystem::add_contact_forces() {
  tally_.clear();
  PetscCallVoid(PetscLogEventBegin(ev_walls, 0, 0, 0, 0));
  if (walls_) add_wall_forces(P_, near_wall_, near_xi_.data(), box_, cm_, dt_, vmax_, tally_);
  PetscCallVoid(PetscLogEventEnd(ev_walls, 0, 0, 0, 0));
  PetscCallVoid(PetscLogEventBegin(ev_pairs, 0, 0, 0, 0));
  add_pair_forces(P_, nl_, cm_, dt_, vmax_, tally_);
  PetscCallVoid(PetscLogEventEnd(ev_pairs, 0, 0, 0, 0));
}

PetscErrorCode DemSystem::step() {
  PetscFunctionBeginUser;
  kick_drift();
  PetscCall(update_neighbours());
  add_contact_forces();
  kick();
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemSystem::rebuild(bool reset_reference) {
  PetscFunctionBeginUser;
  PetscCall(PetscLogEventBegin(ev_rebuild, 0, 0, 0, 0));
  nl_.save_history(P_, records_, &near_wall_, near_xi_.data());
  // drop the ghosts (owned particles keep their order and records)
  size_t k = 0;
  for (size_t i = 0; i < P_.n_local; ++i)
    if (P_.owned[i]) {
      if (k != i) P_.copy(k, i);
      ++k;
    }
  P_.resize(k);
  P_.n_owned = k;
  if (reset_reference)
    for (int c = 0; c < 3; ++c) std::copy(P_.x[c].begin(), P_.x[c].begin() + k, P_.x_ref[c].begin());
  PetscCall(relist());
  ++rebuilds_;
#if !defined(NDEBUG)
  PetscCall(check_ids("after a rebuild (Debug build checks every rebuild)"));
#endif
  PetscCall(PetscLogEventEnd(ev_rebuild, 0, 0, 0, 0));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// From owned particles with their records: guard, migrate, ghost, sort, list, springs, wall list.
PetscErrorCode DemSystem::relist() {
  PetscFunctionBeginUser;
  // A particle outside the box (by more than a radius: the walls keep it in otherwise) means the step is
  // unstable; checked here, at every rebuild, because between rebuilds a particle moves less than half a skin.
  int64_t out_id = INT64_MAX;
  size_t out_i = 0;
  for (size_t i = 0; i < P_.n_owned; ++i) {
    bool inside = true;
    for (int c = 0; c < 3; ++c) inside &= P_.x_ref[c][i] > box_.lo[c] - cm_.R && P_.x_ref[c][i] < box_.hi[c] + cm_.R;
    if (!inside && P_.id[i] < out_id) out_id = P_.id[i], out_i = i;
  }
  const std::string msg =
      out_id == INT64_MAX
          ? ""
          : format_message("particle %lld left the box (at (%g, %g, %g) m): the DEM is unstable. Lower the DEM step "
                           "(raise dem_steps_per_collision, now %.3g steps per collision) or check the initial state "
                           "and forces",
                           (long long)out_id, P_.x_ref[0][out_i], P_.x_ref[1][out_i], P_.x_ref[2][out_i],
                           cm_.pp.t_contact / dt_);
  // the lowest id that left, named the same on every rank
  PetscCall(collective_check(comm_, out_id == INT64_MAX, out_id, msg, PETSC_ERR_NOT_CONVERGED));
  PetscCall(PetscLogEventBegin(ev_migrate, 0, 0, 0, 0));
  PetscCall(exchange_.migrate(P_, records_));
  PetscCall(PetscLogEventEnd(ev_migrate, 0, 0, 0, 0));
  PetscCall(PetscLogEventBegin(ev_ghost_setup, 0, 0, 0, 0));
  PetscCall(exchange_.exchange_ghosts(P_));
  PetscCall(PetscLogEventEnd(ev_ghost_setup, 0, 0, 0, 0));
  { // the bins' order follows the bed's shape over all ranks (NeighborList::set_axis_order)
    std::array<int, 3> lo, hi;
    nl_.bin_extents(P_, lo, hi);
    int m[6] = {-lo[0], -lo[1], -lo[2], hi[0], hi[1], hi[2]}, g[6];
    PetscCallMPI(MPI_Allreduce(m, g, 6, MPI_INT, MPI_MAX, comm_));
    nl_.set_axis_order({g[3] + g[0] + 1, g[4] + g[1] + 1, g[5] + g[2] + 1});
  }
  PetscCall(PetscLogEventBegin(ev_sort, 0, 0, 0, 0));
  nl_.sort(P_, new_of_old_);
  exchange_.renumber(new_of_old_);
  PetscCall(PetscLogEventEnd(ev_sort, 0, 0, 0, 0));
  PetscCall(PetscLogEventBegin(ev_list, 0, 0, 0, 0));
  nl_.build(P_);
  PetscCall(PetscLogEventEnd(ev_list, 0, 0, 0, 0));
  nl_.restore_history(P_, records_);
  // the wall contacts possible before the next rebuild: owned particles within a radius, half a skin and the
  // contact-window margin of a wall (the others move less than half a skin, and their wall springs are dropped:
  // zero); the listed ones take their wall springs back from their records
  near_wall_.clear();
  near_xi_.clear();
  const double reach = cm_.R + 0.5 * skin_ + 0.05 * cm_.d;
  for (size_t i = 0; i < P_.n_local; ++i) {
    if (!P_.owned[i]) continue;
    bool near = false;
    for (int c = 0; c < 3; ++c) near |= P_.x_ref[c][i] - box_.lo[c] < reach || box_.hi[c] - P_.x_ref[c][i] < reach;
    if (!near) continue;
    near_wall_.push_back((int32_t)i);
    const size_t k = near_xi_.size();
    near_xi_.resize(k + 9, 0.0);
    for (int32_t r = P_.rec_begin[i]; r < P_.rec_begin[i] + P_.rec_count[i]; ++r)
      if (records_.partner[r] < 0) {
        const int axis = (int)(wall_record_id(0) - records_.partner[r]);
        for (int c = 0; c < 3; ++c) near_xi_[k + 3 * axis + c] = records_.xi[3 * (size_t)r + c];
      }
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemSystem::remap(const std::vector<int> &owners) {
  PetscFunctionBeginUser;
  PetscCall(map_.set_owners(comm_, owners));
  PetscCall(exchange_.setup(comm_, &map_, cutoff_));
  PetscCall(rebuild(false));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemSystem::check_ids(const char *when) const {
  PetscFunctionBeginUser;
  // owned ids are not contiguous in the store (ghosts interleave): gather them first
  std::vector<int64_t> ids;
  ids.reserve(P_.n_owned);
  for (size_t i = 0; i < P_.n_local; ++i)
    if (P_.owned[i]) ids.push_back(P_.id[i]);
  PetscCall(check_particle_ids(comm_, n_global_, (int64_t)ids.size(), ids.data(), std::string("particle bookkeeping ") + when));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemSystem::stats(DemStats *s) const {
  PetscFunctionBeginUser;
  // what is summed over the ranks, by name; reduced as one array of doubles (the counts are exact in a double)
  struct Sums {
    double ke_translational = 0, ke_rotational = 0, wall_force[6] = {0, 0, 0, 0, 0, 0};
    double pair_contacts = 0, wall_contacts = 0, momentum_per_mass[3] = {0, 0, 0}, z = 0;
  } sum, gs;
  struct Maxima {
    double max_overlap = 0, max_speed = 0, z_max = -1e300, owned = 0;
  } mx, gm;
  static_assert(sizeof(Sums) == 14 * sizeof(double) && sizeof(Maxima) == 4 * sizeof(double));
  const double m = cm_.mass, I = cm_.inertia;
  for (size_t i = 0; i < P_.n_local; ++i) {
    if (!P_.owned[i]) continue;
    double v2 = 0, w2 = 0;
    for (int c = 0; c < 3; ++c) v2 += P_.v[c][i] * P_.v[c][i], w2 += P_.w[c][i] * P_.w[c][i];
    sum.ke_translational += 0.5 * m * v2;
    sum.ke_rotational += 0.5 * I * w2;
    mx.max_speed = std::max(mx.max_speed, std::sqrt(v2));
    mx.z_max = std::max(mx.z_max, P_.x[2][i]);
    for (int c = 0; c < 3; ++c) sum.momentum_per_mass[c] += P_.v[c][i];
    sum.z += P_.x[2][i];
  }
  for (int k = 0; k < 6; ++k) sum.wall_force[k] = tally_.wall_normal[k];
  sum.pair_contacts = (double)tally_.pair_contacts;
  sum.wall_contacts = (double)tally_.wall_contacts;
  mx.max_overlap = tally_.max_overlap;
  mx.owned = (double)P_.n_owned;
  PetscCallMPI(MPI_Allreduce(&sum, &gs, 14, MPI_DOUBLE, MPI_SUM, comm_));
  PetscCallMPI(MPI_Allreduce(&mx, &gm, 4, MPI_DOUBLE, MPI_MAX, comm_));
  long counts[2] = {(long)exchange_.n_ghosts(), -(long)P_.n_owned}, gc[2];
  PetscCallMPI(MPI_Allreduce(&counts[0], &gc[0], 1, MPI_LONG, MPI_SUM, comm_));
  PetscCallMPI(MPI_Allreduce(&counts[1], &gc[1], 1, MPI_LONG, MPI_MAX, comm_));
  s->n_global = n_global_;
  s->ke_translational = gs.ke_translational;
  s->ke_rotational = gs.ke_rotational;
  for (int k = 0; k < 6; ++k) s->wall_force[k] = gs.wall_force[k];
  s->floor_force = gs.wall_force[ForceTally::kFloor];
  s->pair_contacts = (long)gs.pair_contacts;
  s->wall_contacts = (long)gs.wall_contacts;
  s->max_overlap = gm.max_overlap;
  s->max_speed = gm.max_speed;
  s->z_max = gm.z_max;
  for (int c = 0; c < 3; ++c) s->mean_velocity[c] = n_global_ ? gs.momentum_per_mass[c] / n_global_ : 0.0;
  s->mean_z = n_global_ ? gs.z / n_global_ : 0.0;
  s->owned_max = (long)gm.owned;
  s->owned_min = -gc[1];
  s->ghosts = gc[0];
  s->rebuilds = rebuilds_;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemSystem::save_state(std::vector<int64_t> &ids, std::vector<double> &rows,
                                     std::vector<int64_t> &rec_count, std::vector<double> &recs) {
  PetscFunctionBeginUser;
  nl_.save_history(P_, records_); // the springs of the current lists as per-particle records
  const int W = state_width(), nf = (int)P_.fluid.size();
  ids.clear(), rows.clear(), rec_count.clear(), recs.clear();
  size_t k = 0; // walks near_wall_ (increasing) alongside i
  for (size_t i = 0; i < P_.n_local; ++i) {
    if (!P_.owned[i]) continue;
    ids.push_back(P_.id[i]);
    for (const auto *a : {&P_.x, &P_.v, &P_.w, &P_.f, &P_.t, &P_.x_ref})
      for (int c = 0; c < 3; ++c) rows.push_back((*a)[c][i]);
    while (k < near_wall_.size() && near_wall_[k] < (int32_t)i) ++k;
    const bool near = k < near_wall_.size() && near_wall_[k] == (int32_t)i;
    for (int c = 0; c < 9; ++c) rows.push_back(near ? near_xi_[9 * k + c] : 0.0);
    for (int c = 0; c < nf; ++c) rows.push_back(P_.fluid[c][i]);
    rec_count.push_back(P_.rec_count[i]);
    for (int32_t r = P_.rec_begin[i]; r < P_.rec_begin[i] + P_.rec_count[i]; ++r) {
      recs.push_back(std::bit_cast<double>(records_.partner[r]));
      for (int c = 0; c < 3; ++c) recs.push_back(records_.xi[3 * (size_t)r + c]);
    }
  }
  (void)W;
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode DemSystem::load_state(int64_t n_global, int64_t n, const int64_t *ids, const double *rows,
                                     const int64_t *rec_count, const double *recs) {
  PetscFunctionBeginUser;
  const int W = state_width(), nf = (int)P_.fluid.size();
  n_global_ = n_global;
  P_.resize(0);
  P_.reserve(n + n / 4 + 64);
  P_.resize(n);
  records_.clear();
  size_t q = 0;
  for (int64_t i = 0; i < n; ++i) {
    const double *r = rows + (size_t)i * W;
    P_.id[i] = ids[i];
    int k = 0;
    for (auto *a : {&P_.x, &P_.v, &P_.w, &P_.f, &P_.t, &P_.x_ref})
      for (int c = 0; c < 3; ++c) (*a)[c][i] = r[k++];
    const double *wall = r + k; // the wall springs go to records, as at a rebuild (relist() takes them back)
    k += 9;
    for (int c = 0; c < nf; ++c) P_.fluid[c][i] = r[k++];
    for (int c = 0; c < 3; ++c) P_.f_prev[c][i] = P_.t_prev[c][i] = 0.0;
    P_.owned[i] = 1;
    P_.rec_begin[i] = (int32_t)records_.size();
    for (int64_t m = 0; m < rec_count[i]; ++m, q += kRecordWidth)
      records_.push(std::bit_cast<int64_t>(recs[q]), recs + q + 1);
    for (int axis = 0; axis < 3; ++axis) {
      const double *s = wall + 3 * axis;
      if ((std::bit_cast<uint64_t>(s[0]) | std::bit_cast<uint64_t>(s[1]) | std::bit_cast<uint64_t>(s[2])) != 0)
        records_.push(wall_record_id(axis), s);
    }
    P_.rec_count[i] = (int32_t)(records_.size() - P_.rec_begin[i]);
  }
  P_.n_owned = (size_t)n;
  // migrate to the owners of x_ref, ghost, sort and list as at the rebuild the state was taken after; the
  // lists take the springs from the records (no save_history from the empty old lists)
  nl_.offset.clear();
  PetscCall(relist());
  PetscCall(check_ids("after loading a checkpoint"));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::dem
