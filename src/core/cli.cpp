#include "fluidbed/core/cli.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <new>
#include <vector>

namespace fb {

namespace {
std::string g_message; // the first user error raised on this rank
bool g_user = false;   // that error is a user error (else: internal, PETSc printed its traceback)

// PETSc's own option parsing (PetscOptionsStringToReal/Int/Bool) reports "Input string 2.5 has no integer value"
// without the option's name: find the option that holds the bad text and name it.
std::string name_the_option(const std::string &mess) {
  std::string bad;
  const std::string a = "Input string ", b = "Unknown logical value: ";
  if (mess.rfind(a, 0) == 0) bad = mess.substr(a.size(), mess.find(' ', a.size()) - a.size());
  else if (mess.rfind(b, 0) == 0) bad = mess.substr(b.size());
  std::string names;
  if (!bad.empty()) {
    PetscInt n;
    char **nm, **vals;
    if (PetscOptionsLeftGet(nullptr, &n, &nm, &vals) == PETSC_SUCCESS) {
      for (PetscInt i = 0; i < n; ++i)
        if (vals[i] && bad == vals[i]) names += (names.empty() ? "-" : ", -") + std::string(nm[i]);
      PetscOptionsLeftRestore(nullptr, &n, &nm, &vals);
    }
    // an option PETSc has already read is not "left": look through all of them
    if (names.empty()) {
      char *all = nullptr;
      if (PetscOptionsGetAll(nullptr, &all) == PETSC_SUCCESS && all) {
        std::vector<std::string> tok;
        for (char *p = std::strtok(all, " "); p; p = std::strtok(nullptr, " ")) tok.push_back(p);
        for (size_t i = 0; i + 1 < tok.size(); ++i)
          if (tok[i][0] == '-' && tok[i + 1] == bad) names += (names.empty() ? "" : ", ") + tok[i];
        PetscFree(all);
      }
    }
  }
  std::string m = mess;
  if (!names.empty()) m = "option " + names + " = '" + bad + "': " + mess;
  return m + " (give a value of the option's type; -help lists every option with its default)";
}

// Out of memory: the case is larger than the memory this process may use. PETSc's traceback ends in its allocator
// and names neither; the user's way out is a smaller case or more ranks (more nodes).
std::string out_of_memory(const std::string &detail) {
  return "out of memory (" + detail + ")" +
         ": this run needs more memory than this process may use (the machine's, or a limit such as ulimit -v). Use "
         "fewer gas cells (grid_nx, grid_ny, grid_nz) or particles, or spread the run over more ranks and nodes";
}

PetscErrorCode handler(MPI_Comm comm, int line, const char *fun, const char *file, PetscErrorCode n,
                       PetscErrorType p, const char *mess, void *ctx) {
  const bool option_parse = fun && std::strncmp(fun, "PetscOptionsStringTo", 20) == 0;
  // (PETSc 3.18's PetscMallocAlign raises its error with the caller's line number as the error code, not
  // PETSC_ERR_MEM: it is known by its function)
  const bool in_malloc = p == PETSC_ERROR_INITIAL && fun && std::strcmp(fun, "PetscMallocAlign") == 0;
  const bool oom = n == PETSC_ERR_MEM || in_malloc;
  if (is_user_error(n) || oom || (p == PETSC_ERROR_INITIAL && option_parse) || (g_user && p == PETSC_ERROR_REPEAT)) {
    if (p == PETSC_ERROR_INITIAL && g_message.empty()) {
      g_message = option_parse ? name_the_option(mess ? mess : "")
                  : oom        ? out_of_memory((in_malloc ? "allocating in " : "") + std::string(mess ? mess : ""))
                               : (mess ? mess : "(no message)");
      g_user = true;
    }
    return n;
  }
  return PetscTraceBackErrorHandler(comm, line, fun, file, n, p, mess, ctx);
}

double error_wait_seconds() {
  const char *e = std::getenv("FLUIDBED_ERROR_WAIT");
  const double w = e ? std::atof(e) : 30.0;
  return w > 0 ? w : 30.0;
}
} // namespace

bool is_user_error(PetscErrorCode code) {
  return code == PETSC_ERR_USER_INPUT || code == PETSC_ERR_FILE_OPEN || code == PETSC_ERR_FILE_READ ||
         code == PETSC_ERR_FILE_WRITE || code == PETSC_ERR_FILE_UNEXPECTED;
}

const std::string &first_user_error() { return g_message; }

int run_main(int argc, char **argv, const char *program, const char *help,
             const std::function<PetscErrorCode(MPI_Comm)> &body) {
  PetscErrorCode ierr = PetscInitialize(&argc, &argv, nullptr, help);
  if (ierr) return 1;
  MPI_Comm exit_comm; // the ranks' last agreement goes over its own communicator: it never matches a collective
  MPI_Comm_dup(PETSC_COMM_WORLD, &exit_comm); // that a failing rank left behind
  int rank = 0;
  MPI_Comm_rank(exit_comm, &rank);
  g_message.clear(), g_user = false;
  PetscPushErrorHandler(handler, nullptr);
  try {
    ierr = body(PETSC_COMM_WORLD);
  } catch (const std::bad_alloc &) { // a std::vector of the case's size: as PETSc's PETSC_ERR_MEM above
    if (g_message.empty()) g_message = out_of_memory("a C++ allocation"), g_user = true;
    ierr = PETSC_ERR_MEM;
  } catch (const std::exception &e) {
    std::fprintf(stderr, "[%d] %s: internal error: uncaught exception: %s\n", rank, program, e.what());
    ierr = PETSC_ERR_LIB;
  }
  // every rank: did any rank fail, and the lowest rank with a user error's message
  int mine[2] = {ierr ? 1 : 0, (ierr && g_user) ? -rank : -1000000000}, all[2] = {0, 0};
  MPI_Request req;
  MPI_Iallreduce(mine, all, 2, MPI_INT, MPI_MAX, exit_comm, &req);
  int done = 0;
  if (!ierr) MPI_Wait(&req, MPI_STATUS_IGNORE), done = 1; // a rank that finished waits for the others
  else {
    // a failed rank waits a while: the others reach this point too unless they are stuck in a collective
    // (an error found on this rank alone); then only an abort ends them
    const double t0 = MPI_Wtime(), wait = error_wait_seconds();
    while (!done && MPI_Wtime() - t0 < wait) {
      MPI_Test(&req, &done, MPI_STATUS_IGNORE);
      if (!done) usleep(2000);
    }
  }
  if (!done) {
    if (g_user) std::fprintf(stderr, "%s: error (rank %d): %s\n", program, rank, g_message.c_str());
    std::fprintf(stderr, "%s: rank %d stopped on an error that the other ranks did not see; ending the job\n",
                 program, rank);
    std::fflush(stderr);
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
  if (all[0] && all[1] == -rank && g_user) {
    std::fprintf(stderr, "%s: error: %s\n", program, g_message.c_str());
    std::fflush(stderr);
  }
  MPI_Comm_free(&exit_comm);
  PetscPopErrorHandler();
  PetscFinalize();
  return all[0] ? 1 : 0;
}

} // namespace fb
