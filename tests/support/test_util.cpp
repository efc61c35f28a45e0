#include "test_util.hpp"

#include "fluidbed/core/petsc_compat.hpp"

#include <cstdio>
#include <cstdlib>
#include <functional>

namespace fb::testing {

ScopedOptions::ScopedOptions(const std::string &opts) {
  PetscCallAbort(PETSC_COMM_WORLD, PetscOptionsCreate(&opts_));
  if (!opts.empty()) PetscCallAbort(PETSC_COMM_WORLD, PetscOptionsInsertString(opts_, opts.c_str()));
  // FLUIDBED_TEST_OPTIONS adds options to every scene (exploration: "-dem_steps_per_collision 40")
  if (const char *extra = std::getenv("FLUIDBED_TEST_OPTIONS"))
    PetscCallAbort(PETSC_COMM_WORLD, PetscOptionsInsertString(opts_, extra));
  PetscCallAbort(PETSC_COMM_WORLD, PetscOptionsPush(opts_));
}

ScopedOptions::~ScopedOptions() {
  PetscCallAbort(PETSC_COMM_WORLD, PetscOptionsPop());
  PetscCallAbort(PETSC_COMM_WORLD, PetscOptionsDestroy(&opts_));
}

bool all_ranks(bool cond, MPI_Comm comm) {
  int mine = cond ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, comm);
  return all == 1;
}

int comm_size(MPI_Comm comm) {
  int s;
  MPI_Comm_size(comm, &s);
  return s;
}

int comm_rank(MPI_Comm comm) {
  int r;
  MPI_Comm_rank(comm, &r);
  return r;
}

std::string source_path(const std::string &relative) {
  const char *env = std::getenv("FLUIDBED_SOURCE_DIR");
  std::string root = env ? env : FLUIDBED_SOURCE_DIR;
  return root + "/" + relative;
}

namespace {
std::string g_last_error;
PetscErrorCode capture_handler(MPI_Comm, int, const char *, const char *, PetscErrorCode n, PetscErrorType p,
                               const char *mess, void *) {
  if (p == PETSC_ERROR_INITIAL && mess) g_last_error = mess;
  return n;
}
} // namespace

PetscErrorCode expect_petsc_error(const std::function<PetscErrorCode()> &fn) {
  g_last_error.clear();
  PetscPushErrorHandler(capture_handler, nullptr);
  PetscErrorCode ierr = fn();
  PetscPopErrorHandler();
  return ierr;
}

const std::string &last_error_message() { return g_last_error; }

} // namespace fb::testing

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

namespace fb::testing {
std::string scratch_dir(const std::string &name) {
  // one directory per test and rank count, shared by the ranks of this run (rank 0's pid names it)
  long pid = (long)getpid();
  MPI_Bcast(&pid, 1, MPI_LONG, 0, PETSC_COMM_WORLD);
  std::string d = "/tmp/fluidbed-test-" + std::to_string(pid) + "-" + name;
  if (comm_rank() == 0) mkdir(d.c_str(), 0755);
  MPI_Barrier(PETSC_COMM_WORLD);
  return d;
}
int run_shell(const std::string &cmd, std::string *out, const std::string &dir) {
  const std::string full = (dir.empty() ? std::string() : "cd '" + dir + "' && ") +
                           "env -i PATH=\"$PATH\" HOME=\"${HOME:-/tmp}\" OMPI_ALLOW_RUN_AS_ROOT=1 "
                           "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1 "
                           "OMPI_MCA_btl_vader_single_copy_mechanism=none " +
                           cmd + " 2>&1";
  FILE *p = popen(full.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  out->clear();
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out->append(buf, n);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

Outcome run_mpiexec(const std::string &args, int np, const std::string &dir, int timeout_s, const std::string &env) {
  Outcome o;
  const std::string limit = timeout_s > 0 ? "timeout -k 5 " + std::to_string(timeout_s) + " " : "";
  o.status = run_shell((env.empty() ? "" : "env " + env + " ") + limit + FLUIDBED_MPIEXEC + " -n " +
                           std::to_string(np) + " " + args,
                       &o.text, dir);
  return o;
}

void expect_clean_error(const Outcome &o, const std::string &program, const std::string &what) {
  EXPECT_EQ(o.status, 1) << o.text;
  const std::string head = program + ": error: ";
  EXPECT_NE(o.text.find(head), std::string::npos) << o.text;
  EXPECT_EQ(o.text.find(head), o.text.rfind(head)) << "the message more than once: " << o.text;
  EXPECT_NE(o.text.find(what), std::string::npos) << "expected '" << what << "' in: " << o.text;
  EXPECT_EQ(o.text.find("PETSC ERROR"), std::string::npos) << o.text;
  EXPECT_EQ(o.text.find("MPI_ABORT"), std::string::npos) << o.text;
  EXPECT_EQ(o.text.find("terminate called"), std::string::npos) << o.text;
}

namespace {
bool g_echo = false;
}

Capture::Capture(bool echo) : old_(PetscVFPrintf), old_echo_(g_echo) {
  text().clear();
  g_echo = echo;
  PetscVFPrintf = &Capture::print;
}

Capture::~Capture() { PetscVFPrintf = old_, g_echo = old_echo_; }

std::string &Capture::text() {
  static std::string t;
  return t;
}

PetscErrorCode Capture::print(FILE *fd, const char *fmt, va_list ap) {
  char b[8192];
  va_list aq;
  va_copy(aq, ap);
  vsnprintf(b, sizeof b, fmt, aq);
  va_end(aq);
  text() += b;
  if (g_echo) std::fputs(b, fd);
  return PETSC_SUCCESS;
}

} // namespace fb::testing
