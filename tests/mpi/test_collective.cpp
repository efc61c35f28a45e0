// fluidbed-test: ranks=1,2,3 timeout=60 labels=mpi
// fb::collective_check (include/fluidbed/core/collective.hpp): an error found on some ranks is raised on every
// rank, with the code asked for and the message of the lowest failing rank (or, keyed, of the failing rank with the
// smallest key); nothing is raised when all are ok.
#include <string>

#include "fluidbed/core/collective.hpp"
#include "test_util.hpp"

using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::comm_size;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;

TEST(CollectiveCheck, NothingWhenEveryRankIsOk) {
  const PetscErrorCode ierr = expect_petsc_error(
      [] { return fb::collective_check(PETSC_COMM_WORLD, true, "unused", PETSC_ERR_FP); });
  EXPECT_TRUE(all_ranks(ierr == PETSC_SUCCESS));
}

TEST(CollectiveCheck, TheLowestFailingRanksMessageOnEveryRank) {
  const int rank = comm_rank(), size = comm_size();
  // the upper half of the ranks fails (on one rank: rank 0), each with its own text
  const int first_bad = size / 2;
  const bool ok = rank < first_bad;
  const std::string mine = ok ? "" : "rank " + std::to_string(rank) + " found a bad value";
  const PetscErrorCode ierr =
      expect_petsc_error([&] { return fb::collective_check(PETSC_COMM_WORLD, ok, mine, PETSC_ERR_FP); });
  EXPECT_TRUE(all_ranks(ierr == PETSC_ERR_FP)) << "code " << ierr;
  const std::string want = "rank " + std::to_string(first_bad) + " found a bad value";
  EXPECT_TRUE(all_ranks(last_error_message() == want)) << "'" << last_error_message() << "'";
}

TEST(CollectiveCheck, AnEmptyMessageStillRaises) {
  const PetscErrorCode ierr = expect_petsc_error(
      [] { return fb::collective_check(PETSC_COMM_WORLD, comm_rank() != 0, "", PETSC_ERR_USER_INPUT); });
  EXPECT_TRUE(all_ranks(ierr == PETSC_ERR_USER_INPUT));
}

TEST(CollectiveCheck, WithAKeyTheSmallestKeysMessageOnEveryRank) {
  // every rank fails, each at a "file" numbered against its rank (rank r finds file 10 (size - r)): the first bad
  // file is on the highest rank, so its message must win, not rank 0's; and all ok with keys raises nothing
  const int rank = comm_rank(), size = comm_size();
  const int64_t key = 10 * (size - rank);
  const std::string mine = "file " + std::to_string(key) + " is bad";
  PetscErrorCode ierr =
      expect_petsc_error([&] { return fb::collective_check(PETSC_COMM_WORLD, false, key, mine, PETSC_ERR_FILE_READ); });
  EXPECT_TRUE(all_ranks(ierr == PETSC_ERR_FILE_READ)) << "code " << ierr;
  EXPECT_TRUE(all_ranks(last_error_message() == "file 10 is bad")) << "'" << last_error_message() << "'";
  ierr = expect_petsc_error([&] { return fb::collective_check(PETSC_COMM_WORLD, true, key, "unused", PETSC_ERR_FP); });
  EXPECT_TRUE(all_ranks(ierr == PETSC_SUCCESS));
}
