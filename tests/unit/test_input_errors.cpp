// fluidbed-test: ranks=1,2,3 timeout=240 labels=input
// Issue 13: every bad input is one clear error (or a start-up warning where a person would go on). In process:
// the message names the key, the file and line, what the key accepts. As a user runs it (the executables under
// mpiexec, on 1 and 2 ranks): exit status 1, one "PROGRAM: error:" line, no PETSc traceback, no MPI_ABORT.
#include <hdf5.h>

#include <filesystem>
#include <fstream>

#include "checkpoint_read.hpp"
#include "run_case.hpp"

using namespace fb;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;
using fb::testing::run_case;

namespace {
const std::string kBox = "-domain_lx 0.01 -domain_ly 0.01 -domain_lz 0.01 -grid_nx 8 -grid_ny 8 -grid_nz 8 ";
const std::string kOk = kBox + "-bed_count 200 -run_time 1e-5 -checkpoint_at_end false ";

std::string error_of(const std::string &options, const std::string &case_file = "") {
  const std::string dir = fb::testing::scratch_dir("input_errors");
  PetscErrorCode ierr = expect_petsc_error(
      [&] { return run_case(options + " -output_dir " + dir, nullptr, nullptr, PETSC_COMM_WORLD, case_file); });
  EXPECT_TRUE(fb::testing::all_ranks(ierr == 0) || fb::testing::all_ranks(ierr != 0)) << "an error on some ranks only";
  return ierr ? last_error_message() : std::string();
}

std::string write_file(const std::string &name, const std::string &text) {
  const std::string path = fb::testing::scratch_dir("input_files") + "/" + name;
  if (fb::testing::comm_rank() == 0) std::ofstream(path, std::ios::binary) << text;
  MPI_Barrier(PETSC_COMM_WORLD);
  return path;
}

using Capture = fb::testing::Capture; // what the runs print (the start-up warnings)

#define EXPECT_MENTIONS(msg, text) EXPECT_NE((msg).find(text), std::string::npos) << "message: " << (msg)

// A one-particle-per-line LAMMPS data file in the 10 mm box; `title` is its first line.
std::string lammps(const std::string &title, const std::vector<std::string> &atoms, const std::string &box =
                                                                                       "0 0.01 xlo xhi\n0 0.01 ylo yhi\n0 0.01 zlo zhi\n") {
  std::string s = title + "\n\n" + std::to_string(atoms.size()) + " atoms\n1 atom types\n\n" + box + "\nAtoms # sphere\n\n";
  for (size_t i = 0; i < atoms.size(); ++i) s += std::to_string(i + 1) + " 1 " + atoms[i] + "\n";
  return s;
}
const std::string kFile = kBox + "-bed_source file -run_time 1e-5 -checkpoint_at_end false -bed_file ";
} // namespace

TEST(InputErrors, WrongTypesInTheCaseFileNameKeyFileAndLine) {
  const std::string path = write_file("types.yaml", "domain: {lx: 0.01, ly: 0.01, lz: 0.01}\n"
                                                    "grid:\n  nx: 2.5\n  ny: eight\n  nz: [8, 8]\n"
                                                    "dem:\n  diameter: .inf\n"
                                                    "gas:\n  enabled: maybe\n"
                                                    "bed: {count: 200}\nrun: {time: 1e-5}\n");
  const std::string m = error_of("", path);
  EXPECT_MENTIONS(m, "'grid_nx' = '2.5' is not a whole number (in case file " + path + " line 3)");
  EXPECT_MENTIONS(m, "'grid_ny' = 'eight' is not a whole number (in case file " + path + " line 4)");
  EXPECT_MENTIONS(m, "'grid_nz' is a list [8,8] (in case file " + path + " line 5): it takes one value");
  EXPECT_MENTIONS(m, "'dem_diameter' = '.inf' is not a finite number (in case file " + path + " line 7)");
  EXPECT_MENTIONS(m, "'gas_enabled' = 'maybe' is not true or false (in case file " + path + " line 9)");
  EXPECT_MENTIONS(m, "'gas: enabled:' in the case file"); // where to set it
  // and the same on the command line
  EXPECT_MENTIONS(error_of(kOk + "-dem_density heavy"), "'dem_density' = 'heavy' is not a number (-dem_density heavy on the command line)");
  EXPECT_MENTIONS(error_of(kOk + "-output_gas perhaps"), "'output_gas' = 'perhaps' is not true or false");
  // a whole number written as a real is a whole number
  EXPECT_EQ(error_of(kOk + "-run_id_check_interval 1e4"), "");
}

// A whole number beyond 32 bits in the case file wrapped (nx: 4294967304 ran with 8 cells, seed: 99999999999 was
// stored as 1215752191): the value is refused as written, with the file and line, or kept where the key holds it.
TEST(InputErrors, WholeNumbersInTheCaseFileDoNotWrap) {
  const std::string path = write_file("wide.yaml", "domain: {lx: 0.01, ly: 0.01, lz: 0.01}\n"
                                                   "grid:\n  nx: 4294967304\n  ny: 8\n  nz: 8\n"
                                                   "bed: {count: 200, seed: 99999999999}\nrun: {time: 1e-5}\n");
  const std::string m = error_of("-checkpoint_at_end false", path);
  EXPECT_MENTIONS(m, "'grid_nx' = 4294967304 is out of range: at most 2147483647");
  EXPECT_MENTIONS(m, "(in case file " + path + " line 3)");
  EXPECT_EQ(m.find("bed_seed"), std::string::npos) << m; // a 64-bit seed is a seed
  EXPECT_EQ(error_of("-checkpoint_at_end false -grid_nx 8", path), "");
}

TEST(InputErrors, MalformedYamlNamesFileAndLine) {
  std::string m = error_of(kOk, write_file("tab.yaml", "dem:\n\te_n: 0.8\n"));
  EXPECT_MENTIONS(m, "line 2");
  EXPECT_MENTIONS(m, "tab");
  m = error_of(kOk, write_file("binary.yaml", std::string("dem: {e_n: 0.8}\n\x01\x02\xff\xfe\x00\x7f", 23)));
  EXPECT_MENTIONS(m, "not text");
  EXPECT_MENTIONS(m, "binary.yaml' line 2");
  m = error_of(kOk, write_file("line.yaml", "run the demo please\n"));
  EXPECT_MENTIONS(m, "not a mapping of keys");
  EXPECT_MENTIONS(m, "line 1");
  m = error_of(kOk, write_file("unclosed.yaml", "dem: {e_n: 0.8\nbed: {count: 3}\n"));
  EXPECT_MENTIONS(m, "unclosed.yaml' line");
  EXPECT_MENTIONS(m, "not valid YAML");
  m = error_of(kOk, write_file("twodocs.yaml", "dem: {e_n: 0.8}\n---\ndem: {e_n: 0.7}\n"));
  EXPECT_MENTIONS(m, "second YAML document");
  // an empty section (its keys commented out) is fine
  EXPECT_EQ(error_of(kOk, write_file("empty_section.yaml", "output:\n#  interval: 0.01\n")), "");
}

// A directory opens as a file and reads as nothing: the run went on the built-in defaults, recording the directory
// as its case file.
TEST(InputErrors, CaseFileThatIsADirectoryIsRefused) {
  const std::string dir = fb::testing::scratch_dir("case_dir");
  EXPECT_MENTIONS(error_of(kOk, dir), "case file '" + dir + "' is a directory: give a YAML case file (-case PATH");
  EXPECT_MENTIONS(error_of(kOk, dir + "/no_such.yaml"), "case file '" + dir + "/no_such.yaml' cannot be opened");
}

// -da_processors_x/y/z through a whole run (README: PETSc's options work as usual): the directions given are kept
// and the others filled, where PETSc's DMSetFromOptions overrode one direction of the code's own layout and
// DMSetUp stopped with "m 2 * n 2 * p 1 != size 2". tests/mpi/test_grid_options.cpp has the layouts themselves.
TEST(InputErrors, ProcessGridOptionsInARun) {
  const std::string P = std::to_string(fb::testing::comm_size());
  EXPECT_EQ(error_of(kOk + "-da_processors_x " + P), "");
  EXPECT_EQ(error_of(kOk + "-da_processors_z " + P), "");
  std::string m = error_of(kOk + "-da_processors_x " + std::to_string(fb::testing::comm_size() + 1));
  EXPECT_MENTIONS(m, "the product must equal the " + P + " ranks (mpiexec -n " + P + ")");
  if (fb::testing::comm_size() > 1) {
    m = error_of(kOk + "-da_processors_x 1 -da_processors_y 1 -da_processors_z 1");
    EXPECT_MENTIONS(m, "-da_processors_x 1 x -da_processors_y 1 x -da_processors_z 1 = 1: the product must equal");
  }
}

TEST(InputErrors, DuplicateKeysAreRefused) {
  std::string m = error_of(kOk, write_file("dup.yaml", "dem:\n  e_n: 0.8\n  e_t: 0.5\n  e_n: 0.9\n"));
  EXPECT_MENTIONS(m, "'e_n' is given twice in 'dem:' (lines 2 and 4");
  m = error_of(kOk, write_file("dup2.yaml", "dem: {e_n: 0.8}\ndem_e_n: 0.9\n"));
  EXPECT_MENTIONS(m, "key 'dem_e_n' is given twice (lines 1 and 2");
  m = error_of(kOk, write_file("dup3.yaml", "dem: {e_n: 0.8}\nbed: {seed: 2}\ndem: {e_t: 0.5}\n"));
  EXPECT_MENTIONS(m, "'dem' is given twice in the file (lines 1 and 3");
}

TEST(InputErrors, UnusedOptionsAreRefusedWithSuggestions) {
  std::string m = error_of(kOk + "-foo_bar 1");
  EXPECT_MENTIONS(m, "option -foo_bar 1 (on the command line) is not read by anything");
  // a solver option nobody reads, with and without the gas (the prefix's solver exists only with the gas)
  m = error_of(kOk + "-gas_enabled -run_time 1e-4 -pressure_ksp_typo cg");
  EXPECT_MENTIONS(m, "-pressure_ksp_typo cg");
  EXPECT_MENTIONS(m, "Did you mean -pressure_ksp_type?");
  m = error_of(kOk + "-gas_enabled -run_time 1e-4 -pressure_ksp_rtl 1e-9");
  EXPECT_MENTIONS(m, "Did you mean -pressure_ksp_rtol?");
  m = error_of(kOk + "-ksp_type cg"); // no KSP without a prefix here
  EXPECT_MENTIONS(m, "option -ksp_type cg");
  // in a case file too
  m = error_of(kOk, write_file("unused.yaml", "pressure: {ksp_tpye: cg}\n"));
  EXPECT_MENTIONS(m, "-pressure_ksp_tpye");
  // what PETSc and the solvers do read passes
  EXPECT_EQ(error_of(kOk + "-gas_enabled -run_time 1e-4 -pressure_ksp_type cg -pressure_mg_levels_ksp_max_it 2 "
                           "-options_left 0"),
            "");
}

TEST(InputErrors, IdleKeysAreWarnedAtTheStart) {
  Capture c;
  EXPECT_EQ(error_of(kOk + "-gas_inflow_velocity 0.3 -bed_file x.data"), "");
  if (fb::testing::comm_rank() == 0) { // PetscPrintf prints on rank 0
    EXPECT_MENTIONS(Capture::text(), "WARNING: 'gas_inflow_velocity' (on the command line) does nothing in this run: gas_enabled is false");
    EXPECT_MENTIONS(Capture::text(), "WARNING: 'bed_file' (on the command line) does nothing in this run: bed_source is random");
  }
}

TEST(InputErrors, RunTimeLimits) {
  EXPECT_MENTIONS(error_of(kBox + "-bed_count 200 -checkpoint_at_end false -run_time"), "'run_time' has no value");
  std::string m = error_of(kBox + "-bed_count 200 -checkpoint_at_end false -run_time 1e18");
  EXPECT_MENTIONS(m, "more than a run can count");
  m = error_of(kOk + "-gas_enabled -run_time 5e-5"); // half a flow step
  EXPECT_MENTIONS(m, "shorter than one flow step (gas_flow_step)");
  // a run time that is no whole number of flow steps ends at the last step before it, never one after
  run::RunSummary s;
  const std::string dir = fb::testing::scratch_dir("runtime");
  Capture c;
  ASSERT_EQ(run_case(kOk + "-gas_enabled -run_time 1.5e-4 -output_dir " + dir, &s), 0);
  EXPECT_NEAR(s.clock.t, 1e-4, 1e-12);
  if (fb::testing::comm_rank() == 0) {
    EXPECT_MENTIONS(Capture::text(), "the run ends at t = 0.0001 s");
  }
}

TEST(InputErrors, BedFiles) {
  const std::string R = "0.0005 925 ";
  // the title is free text
  EXPECT_EQ(error_of(kFile + write_file("title.data", lammps("LIGGGHTS data: 2 atoms settled", {R + "0.002 0.002 0.0003", R + "0.005 0.005 0.0003"}))), "");
  std::string m = error_of(kFile + write_file("overlap.data", lammps("t", {R + "0.005 0.005 0.002", R + "0.00505 0.005 0.002"})));
  EXPECT_MENTIONS(m, "particles 1 (line 12) and 2 (line 13) overlap by 0.9 d");
  EXPECT_MENTIONS(m, "bed_overlap_tolerance");
  m = error_of(kFile + write_file("density.data", lammps("t", {"0.0005 2500 0.005 0.005 0.002"})));
  EXPECT_MENTIONS(m, "line 12: particle 1 has density 2500"); // (PETSc prints %g as "2500.")
  EXPECT_MENTIONS(m, "dem_density is 925");
  m = error_of(kFile + write_file("floor.data", lammps("t", {R + "0.005 0.005 -0.001"})));
  EXPECT_MENTIONS(m, "particle 1 at z = -0.001 m lies below the floor at z = 0");
  m = error_of(kFile + write_file("wall.data", lammps("t", {R + "0.0101 0.005 0.002"})));
  EXPECT_MENTIONS(m, "particle 1 at x = 0.0101 m (radius 0.00025 m) lies outside the box's walls");
  EXPECT_MENTIONS(m, "(domain_lx)");
  m = error_of(kFile + write_file("box.data", lammps("t", {R + "0.005 0.005 0.002"}, "0 0.02 xlo xhi\n0 0.01 ylo yhi\n0 0.01 zlo zhi\n")));
  EXPECT_MENTIONS(m, "the file's box is x in [0");
  EXPECT_MENTIONS(m, "set domain_lx to 0.02 m");
  // every message names the key as well as the file (a bed_file given deep in a case file is found by its key)
  EXPECT_MENTIONS(m, "bed_file '");
  m = error_of(kFile + write_file("floor2.data", lammps("t", {R + "0.005 0.005 -0.001"})));
  EXPECT_MENTIONS(m, "bed_file '");
  EXPECT_MENTIONS(m, "floor2.data' line 12: particle 1 at z = -0.001 m lies below the floor");
}

// A file that is no LAMMPS data file, or a directory, was said to have "header says -1 atoms" (no such header);
// an Atoms section of another atom style (atomic: no diameter and density columns) was read as sphere style.
TEST(InputErrors, BedFilesThatAreNotSphereDataFiles) {
  std::string path = write_file("garbage.data", "garbage\n");
  std::string m = error_of(kFile + path);
  EXPECT_MENTIONS(m, "bed_file '" + path + "' is not a LAMMPS data file: no 'N atoms' line in its header");
  EXPECT_EQ(m.find("-1 atoms"), std::string::npos) << m;
  path = write_file("text.data", "LAMMPS data file\n\nsome words here\nand more\n");
  EXPECT_MENTIONS(error_of(kFile + path),
                  "bed_file '" + path + "' is not a LAMMPS data file: no 'N atoms' line in its header");
  const std::string dir = fb::testing::scratch_dir("bed_dir");
  m = error_of(kFile + dir);
  EXPECT_MENTIONS(m, "bed_file '" + dir + "' is a directory, not a LAMMPS data file");
  // atom style atomic (id type x y z), whose columns happen to parse as sphere style's
  std::string atomic = lammps("t", {"0.0005 925 0.005 0.005 0.002"});
  atomic.replace(atomic.find("Atoms # sphere"), 14, "Atoms # atomic");
  m = error_of(kFile + write_file("atomic.data", atomic));
  EXPECT_MENTIONS(m, "line 10: the Atoms section is of atom style 'atomic'");
  EXPECT_MENTIONS(m, "bed_file takes atom style sphere");
  // no style named (a file by hand, or an older writer): the columns are read as sphere style; sphere is sphere
  std::string plain = lammps("t", {"0.0005 925 0.005 0.005 0.002"});
  plain.replace(plain.find("Atoms # sphere"), 14, "Atoms");
  EXPECT_EQ(error_of(kFile + write_file("plain.data", plain)), "");
  std::string spaced = lammps("t", {"0.0005 925 0.005 0.005 0.002"});
  spaced.replace(spaced.find("Atoms # sphere"), 14, "Atoms  #sphere");
  EXPECT_EQ(error_of(kFile + write_file("spaced.data", spaced)), "");
  // a header with atoms but no Atoms lines keeps its own message
  std::string empty = lammps("t", {});
  empty.replace(empty.find("0 atoms"), 7, "2 atoms");
  EXPECT_MENTIONS(error_of(kFile + write_file("empty.data", empty)),
                  "header says 2 atoms but 0 Atoms lines were read");
}

TEST(InputErrors, RestartRefusesChangedPhysicsAndNothingToDo) {
  const std::string dir = fb::testing::scratch_dir("restart_changed"), other = fb::testing::scratch_dir("restart_other");
  const std::string run = kBox + "-bed_count 200 -checkpoint_at_end true ";
  ASSERT_EQ(run_case(run + "-run_time 2e-5 -output_dir " + dir), 0);
  std::string m = error_of(run + "-run_time 4e-5 -restart " + dir + " -dem_diameter 0.0006 -dem_density 1000");
  EXPECT_MENTIONS(m, "dem_diameter: 0.00050000000000000001 in the checkpoint, 0.00059999999999999995 on the command line");
  EXPECT_MENTIONS(m, "dem_density: 925 in the checkpoint, 1000 on the command line");
  EXPECT_MENTIONS(m, "-restart_accept dem_diameter,dem_density");
  // told to accept it, it goes
  EXPECT_EQ(error_of(run + "-run_time 4e-5 -restart " + dir + " -dem_density 1000 -restart_accept dem_density"), "");
  // another box: a changed model key, and accepted, a bed that does not fit
  m = error_of(run + "-run_time 6e-5 -restart " + dir + " -domain_lx 0.004 -grid_nx 4");
  EXPECT_MENTIONS(m, "domain_lx: 0.01 in the checkpoint, 0.0040000000000000001 on the command line");
  m = error_of(run + "-run_time 6e-5 -restart " + dir + " -domain_lx 0.004 -grid_nx 4 -restart_accept domain_lx");
  EXPECT_MENTIONS(m, "outside this run's box");
  // nothing to do: run_time at or before the checkpoint's time
  m = error_of(run + "-run_time 1e-5 -restart " + dir);
  EXPECT_MENTIONS(m, "nothing to do");
  EXPECT_MENTIONS(m, "give run_time at least"); // the first time that does go on: one step past the checkpoint
  m = error_of(run + "-run_time 4e-5 -restart " + dir + " -restart_accept dem_typo");
  EXPECT_MENTIONS(m, "restart_accept names dem_typo");
}

// ---- as a user runs them: mpiexec, exit status, one line ----
namespace {
using fb::testing::expect_clean_error;
using fb::testing::Outcome;
Outcome run_exe(const std::string &args, int np) {
  return fb::testing::run_mpiexec(args, np, fb::testing::scratch_dir("exe"));
}
} // namespace

TEST(InputErrors, TheExecutablesEndWithOneLine) {
  // from the 1-rank entry only: each case runs under its own mpiexec on 1 and 2 ranks
  if (fb::testing::comm_size() != 1) GTEST_SKIP() << "runs the executables itself, once";
  const std::string bin = FLUIDBED_BIN_DIR, fb_ = bin + "/fluidbed ", mix = bin + "/fluidbed-mixing ";
  const std::string dir = fb::testing::scratch_dir("exe");
  std::ofstream(dir + "/types.yaml") << "grid: {nx: 2.5}\n";
  std::ofstream(dir + "/title.data") << lammps("1 atoms in a title", {"0.0005 925 0.005 0.005 0.0003"});
  std::ofstream(dir + "/a.yaml") << "run: {time: 1e-5}\n";
  // every class on 2 ranks (an error on several ranks must print once); the first ones on 1 and 3 ranks too
  for (int np : {2, 1, 3}) {
    SCOPED_TRACE("ranks " + std::to_string(np));
    expect_clean_error(run_exe(fb_ + "-case types.yaml", np), "fluidbed", "types.yaml line 1");
    expect_clean_error(run_exe(mix + "nonexistent_run", np), "fluidbed-mixing", "nonexistent_run");
    if (np != 2) continue;
    expect_clean_error(run_exe(fb_ + "-case a.yaml -case types.yaml", np), "fluidbed", "-case is given twice");
    expect_clean_error(run_exe(fb_ + "a.yaml -case types.yaml", np), "fluidbed", "two case files");
    expect_clean_error(run_exe(fb_ + "-case a.yaml " + kBox + "-bed_count 20 -foo_bar 1 -output_dir o", np), "fluidbed",
                       "-foo_bar");
    expect_clean_error(run_exe(fb_ + "-case missing.yaml", np), "fluidbed", "cannot be opened");
    expect_clean_error(run_exe(fb_ + "-case . " + kBox + "-bed_count 20 -output_dir o", np), "fluidbed",
                       "case file '.' is a directory");
    expect_clean_error(run_exe(fb_ + "-case '' -bed_count 20", np), "fluidbed", "-case needs a file");
    expect_clean_error(run_exe(fb_ + "'' -bed_count 20", np), "fluidbed", "the case file, is empty");
    // A direct solver PETSc has not for a parallel matrix passes the option checks and fails only in the first
    // solve's set-up, deep in PCSetUp: a raw traceback that named no option. Now one line naming the solver in use
    // and the options that choose it. (PETSc's traceback of an internal error lists the options nothing has read,
    // and fluidbed reads -case itself: "Option left: name:-case value: a.yaml" must not appear either.)
    {
      const Outcome o = run_exe(fb_ + "-case a.yaml " + kBox + "-bed_count 20 -gas_enabled -run_time 1e-4 "
                                "-pressure_pc_type lu -pressure_pc_factor_mat_solver_type petsc -output_dir o", np);
      expect_clean_error(o, "fluidbed",
                         "the pressure solver cannot be set up with -pressure_ksp_type cg -pressure_pc_type lu "
                         "-pressure_pc_factor_mat_solver_type petsc on 2 rank(s): PETSc says: MatSolverType petsc "
                         "does not support matrix type mpiaij");
      EXPECT_EQ(o.text.find("name:-case"), std::string::npos) << o.text;
    }
    // a case larger than the memory a process may have: one line that says so, not PETSc's allocator traceback
    {
      Outcome o;
      o.status = fb::testing::run_shell("sh -c 'ulimit -v 1000000 && exec " + std::string(FLUIDBED_MPIEXEC) + " -n 2 " +
                                            fb_ + "-bed_count 20 -run_time 1e-5 -grid_nx 400 -grid_ny 400 "
                                            "-grid_nz 400 -output_dir o'",
                                        &o.text, dir);
      expect_clean_error(o, "fluidbed", "out of memory (allocating in ");
      EXPECT_NE(o.text.find("Use fewer gas cells (grid_nx, grid_ny, grid_nz)"), std::string::npos) << o.text;
    }
    expect_clean_error(run_exe(fb_ + kBox + "-bed_count 20 -run_time 1e-5 -pressure_ksp_rtol abc -gas_enabled -output_dir o", np),
                       "fluidbed", "-pressure_ksp_rtol");
    // the title says "atoms": it is read as the free text it is
    const Outcome t = run_exe(fb_ + kBox + "-bed_source file -bed_file title.data -run_time 1e-5 -output_dir o", np);
    EXPECT_EQ(t.status, 0) << t.text;
    // fluidbed-mixing's input errors
    expect_clean_error(run_exe(mix + "o -mixing_windows -3", np), "fluidbed-mixing", "-mixing_windows");
    expect_clean_error(run_exe(mix + "o -mixing_window_length abc", np), "fluidbed-mixing", "-mixing_window_length");
    expect_clean_error(run_exe(mix + "o -mixing_directions w", np), "fluidbed-mixing", "unknown direction 'w'");
    expect_clean_error(run_exe(mix + "o -mixing_frobnicate 1", np), "fluidbed-mixing", "-mixing_frobnicate");
    expect_clean_error(run_exe(mix + "o", np), "fluidbed-mixing", "o"); // a run without snapshots
    // fluidbed-partition-report (one process): a case key it reads is checked as typed (4294967304 cells
    // wrapped to 8 through PetscOptionsGetInt), a rank count too, and the errors are one line like the others'
    if (np == 2) {
      const std::string pr = bin + "/fluidbed-partition-report ";
      ASSERT_EQ(run_exe(fb_ + kBox + "-bed_count 20 -run_time 2e-5 -output_interval 1e-5 -output_dir pr", 1).status, 0);
      std::ofstream(dir + "/wrap.yaml") << "grid: {nx: 4294967304}\n";
      std::ofstream(dir + "/badd.yaml") << "dem: {diameter: -1}\n";
      expect_clean_error(run_exe(pr + "-snapshot pr/snap_000001.h5 -case wrap.yaml", 1), "fluidbed-partition-report",
                         "case file wrap.yaml: grid_nx = '4294967304' (it must be a whole number from 1 to 2147483647)");
      expect_clean_error(run_exe(pr + "-snapshot pr/snap_000001.h5 -case badd.yaml", 1), "fluidbed-partition-report",
                         "dem_diameter = '-1' (it must be a number > 0)");
      expect_clean_error(run_exe(pr + "-snapshot pr/snap_000001.h5 -ranks 8,0", 1), "fluidbed-partition-report",
                         "-ranks: 0 is not a rank count");
      const Outcome ok = run_exe(pr + "-snapshot pr/snap_000001.h5 -ranks 2", 1);
      EXPECT_EQ(ok.status, 0) << ok.text;
      EXPECT_NE(ok.text.find("| 2 | METIS |"), std::string::npos) << ok.text;
    }
  }
}
