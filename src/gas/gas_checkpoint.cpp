// The gas solver's group of a checkpoint: its fields by the DMDA boxes of the ranks, and the GAMG matrix.
//
// Written with the h5 layer's block I/O rather than PETSc's HDF5 viewer (VecView/VecLoad): the viewer opens and
// closes a file of its own (PetscViewerHDF5Open; PETSc 3.18 cannot be handed an open file), so the gas fields
// would bypass the checkpoint's space claim, its agreed write errors and its abandon-on-error (docs/output.md,
// "When the disk fills"), and the layout would be the same: one collective hyperslab per rank's box.
#include <cmath>
#include <vector>

#include "fluidbed/gas/gas_solver.hpp"
#include "fluidbed/h5/h5.hpp"

namespace fb::gas {

namespace {

// The owned box of a DMDA in (z, y, x) order, and its global size.
PetscErrorCode dmda_box(DM dm, h5::Box3 *global, h5::Box3 *lo, h5::Box3 *count) {
  PetscFunctionBeginUser;
  PetscInt M, N, P, xs, ys, zs, xm, ym, zm;
  PetscCall(DMDAGetInfo(dm, nullptr, &M, &N, &P, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr, nullptr,
                        nullptr, nullptr));
  PetscCall(DMDAGetCorners(dm, &xs, &ys, &zs, &xm, &ym, &zm));
  *global = {(hsize_t)P, (hsize_t)N, (hsize_t)M};
  *lo = {(hsize_t)zs, (hsize_t)ys, (hsize_t)xs};
  *count = {(hsize_t)zm, (hsize_t)ym, (hsize_t)xm};
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_field(const h5::File &f, const std::string &name, DM dm, int dof, Vec v, const char *unit) {
  PetscFunctionBeginUser;
  h5::Box3 g, lo, cnt;
  PetscCall(dmda_box(dm, &g, &lo, &cnt));
  const PetscScalar *a;
  PetscCall(VecGetArrayRead(v, &a));
  const PetscErrorCode ierr = h5::write_block(f, name, g, dof, lo, cnt, a);
  PetscCall(VecRestoreArrayRead(v, &a)); // also after a failed write: the Vec stays usable
  PetscCall(ierr);
  PetscCall(h5::write_attribute(f, name, "unit", std::string(unit)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode read_field(const h5::File &f, const std::string &name, DM dm, int dof, Vec v) {
  PetscFunctionBeginUser;
  h5::Box3 g, lo, cnt;
  PetscCall(dmda_box(dm, &g, &lo, &cnt));
  PetscScalar *a;
  PetscCall(VecGetArray(v, &a));
  const PetscErrorCode ierr = h5::read_block(f, name, g, dof, lo, cnt, a);
  PetscCall(VecRestoreArray(v, &a));
  PetscCall(ierr);
  PetscFunctionReturn(PETSC_SUCCESS);
}
} // namespace

PetscErrorCode GasSolver::save(const fb::h5::File &f, const std::string &group) {
  PetscFunctionBeginUser;
  PetscCall(h5::create_group(f, group));
  const int64_t gsteps = nsteps_;
  PetscCall(h5::write_attribute(f, group, "steps_done", &gsteps, 1));
  // the gas clock (elapsed_time()): its origin and the step it runs at, for a ramp resumed at another step
  const int64_t n0 = ramp_n0_;
  PetscCall(h5::write_attribute(f, group, "clock_origin_steps", &n0, 1));
  PetscCall(h5::write_attribute(f, group, "clock_origin_time", &ramp_t0_, 1));
  PetscCall(h5::write_attribute(f, group, "clock_flow_step", &last_dt_, 1));
  PetscCall(write_field(f, group + "/porosity", cell_, 1, eps_, "-"));
  PetscCall(write_field(f, group + "/porosity_old", cell_, 1, eps_old_, "-"));
  PetscCall(write_field(f, group + "/pressure", cell_, 1, p_, "Pa"));
  PetscCall(write_field(f, group + "/face_velocity", face_, 3, u_, "m/s"));
  // the matrix the current GAMG aggregates were built from: a restart rebuilds them from it (bit for bit)
  int64_t amg_step = amg_rebuild_step(), any_step;
  PetscCallMPI(MPI_Allreduce(&amg_step, &any_step, 1, MPI_INT64_T, MPI_MIN, comm_));
  if (any_step >= 0) {
    PetscCall(h5::write_attribute(f, group, "amg_rebuild_step", &amg_step, 1));
    h5::Box3 g, lo, cnt;
    PetscCall(dmda_box(cell_, &g, &lo, &cnt));
    PetscCall(h5::write_block(f, group + "/amg_matrix", g, 7, lo, cnt, amg_rows_.data()));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode GasSolver::load(const fb::h5::File &f, const std::string &group, Resumed *r) {
  PetscFunctionBeginUser;
  int64_t gsteps;
  PetscCall(h5::read_attribute(f, group, "steps_done", &gsteps, 1));
  PetscCall(read_field(f, group + "/porosity", cell_, 1, eps_));
  PetscCall(read_field(f, group + "/porosity_old", cell_, 1, eps_old_));
  PetscCall(read_field(f, group + "/pressure", cell_, 1, p_));
  PetscCall(read_field(f, group + "/face_velocity", face_, 3, u_));
  resume(gsteps);
  // Checkpoints from before the gas clock: origin (0, 0), the flow step learnt at the first step (a changed step
  // then restarts the ramp's count from the checkpoint's steps at the new step, as before).
  ramp_t0_ = 0, ramp_n0_ = 0, last_dt_ = 0;
  if (h5::has_attribute(f, group, "clock_flow_step")) {
    int64_t n0;
    PetscCall(h5::read_attribute(f, group, "clock_origin_steps", &n0, 1));
    PetscCall(h5::read_attribute(f, group, "clock_origin_time", &ramp_t0_, 1));
    PetscCall(h5::read_attribute(f, group, "clock_flow_step", &last_dt_, 1));
    ramp_n0_ = (long)n0;
    PetscCheck(std::isfinite(ramp_t0_) && ramp_t0_ >= 0 && n0 >= 0 && n0 <= gsteps && std::isfinite(last_dt_) &&
                   last_dt_ >= 0,
               comm_, PETSC_ERR_FILE_UNEXPECTED,
               "checkpoint group %s: the gas clock (clock_origin_steps %lld, clock_origin_time %g, clock_flow_step "
               "%g) is damaged; restart from another checkpoint",
               group.c_str(), (long long)n0, ramp_t0_, last_dt_);
  }
  *r = Resumed{};
  r->steps_done = gsteps;
  // checkpoints from before amg_matrix: the aggregates are rebuilt at the first step (exact on the schedule)
  if (h5::link_exists(f, group + "/amg_matrix")) {
    int64_t amg_step;
    PetscCall(h5::read_attribute(f, group, "amg_rebuild_step", &amg_step, 1));
    h5::Box3 g, lo, cnt;
    PetscCall(dmda_box(cell_, &g, &lo, &cnt));
    std::vector<double> m(7 * cnt[0] * cnt[1] * cnt[2]);
    PetscCall(h5::read_block(f, group + "/amg_matrix", g, 7, lo, cnt, m.data()));
    PetscCall(resume_amg(amg_step, m));
    r->amg_restored = amg_rebuild_step() >= 0;
  }
  r->on_schedule = gsteps % amg_rebuild_ == 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::gas
