// fluidbed-test: ranks=1,2,3 timeout=60 labels=io
// The colouring rule of the mixing analysis (docs/mixing.md): order by (coordinate, id), the first floor(N/2)
// are white. The distributed selection must agree with a serial sort for ties, odd N and any scatter of the
// particles over the ranks, and the analysis must colour by exactly that rule.
#include "test_mixing_support.hpp"

using namespace fb::analysis::mixing;
using fb::testing::all_ranks;
using fb::testing::comm_rank;
using fb::testing::comm_size;
using fb::testing::mixing::Held;
using fb::testing::mixing::mix64;
using fb::testing::mixing::TempDir;

namespace {

// The threshold by brute force: sort all keys, take the one at position floor(N/2).
Key serial_threshold(const std::vector<double> &x) {
  std::vector<Key> all;
  for (size_t i = 0; i < x.size(); ++i) all.push_back(Key{x[i], (int64_t)i});
  std::sort(all.begin(), all.end());
  return all[x.size() / 2];
}

// Runs the distributed selection on values x[id] dealt to the ranks in random order; checks it against the
// serial answer and that exactly floor(N/2) particles are below it.
void check(const std::vector<double> &x, uint64_t seed) {
  const int64_t N = (int64_t)x.size();
  Held h;
  h.deal(N, seed);
  std::vector<double> mine(h.id.size());
  for (size_t i = 0; i < h.id.size(); ++i) mine[i] = x[h.id[i]];
  std::vector<Key> scratch;
  Key thr;
  ASSERT_EQ(median_threshold(PETSC_COMM_WORLD, (int64_t)mine.size(), mine.data(), 1, h.id.data(), &scratch, &thr), 0);
  const Key want = serial_threshold(x);
  EXPECT_TRUE(all_ranks(thr == want)) << "threshold (" << thr.x << ", " << thr.id << ") expected (" << want.x << ", "
                                      << want.id << ")";
  int64_t white = 0, total = 0;
  for (size_t i = 0; i < mine.size(); ++i) white += Key{mine[i], h.id[i]} < thr;
  MPI_Allreduce(&white, &total, 1, MPI_INT64_T, MPI_SUM, PETSC_COMM_WORLD);
  EXPECT_EQ(total, N / 2);
}

} // namespace

TEST(MedianSplit, AllCoordinatesEqualWhiteAreTheLowerIds) {
  std::vector<double> x(10, 0.5);
  check(x, 1);
  // Threshold is id 5: ids 0..4 white.
  Held h;
  h.deal(10, 1);
  std::vector<double> mine(h.id.size(), 0.5);
  std::vector<Key> s;
  Key thr;
  ASSERT_EQ(median_threshold(PETSC_COMM_WORLD, (int64_t)mine.size(), mine.data(), 1, h.id.data(), &s, &thr), 0);
  EXPECT_EQ(thr.id, 5);
}

TEST(MedianSplit, TiesAtTheMedianAreBrokenById) {
  // x = id % 3 for N = 11: (0: ids 0 3 6 9), (1: ids 1 4 7 10), (2: ids 2 5 8). floor(11/2) = 5 white:
  // 0 3 6 9 and 1; the threshold is (1, 4).
  std::vector<double> x(11);
  for (int i = 0; i < 11; ++i) x[i] = i % 3;
  check(x, 2);
  const Key t = serial_threshold(x);
  EXPECT_EQ(t.x, 1.0);
  EXPECT_EQ(t.id, 4);
}

TEST(MedianSplit, OddAndEvenCountsWithAndWithoutDuplicates) {
  for (int64_t N : {2, 3, 7, 64, 1001, 4096}) {
    std::vector<double> distinct(N), dup(N);
    for (int64_t i = 0; i < N; ++i) {
      distinct[i] = (double)(mix64(i) >> 11) / 9007199254740992.0;
      dup[i] = (double)(mix64(i + 77) % 17) * 0.125; // 17 levels: many ties everywhere
    }
    check(distinct, 10 + N);
    check(dup, 20 + N);
  }
}

TEST(MedianSplit, RanksWithoutParticles) {
  // Everything on the last rank.
  std::vector<double> x{0.3, 0.1, 0.1, 0.9, 0.5};
  std::vector<int64_t> id;
  std::vector<double> mine;
  if (comm_rank() == comm_size() - 1)
    for (int i = 0; i < 5; ++i) id.push_back(i), mine.push_back(x[i]);
  std::vector<Key> s;
  Key thr;
  ASSERT_EQ(median_threshold(PETSC_COMM_WORLD, (int64_t)mine.size(), mine.data(), 1, id.data(), &s, &thr), 0);
  // Order: (0.1,1) (0.1,2) (0.3,0) (0.5,4) (0.9,3): two white, threshold (0.3, 0).
  EXPECT_EQ(thr.x, 0.3);
  EXPECT_EQ(thr.id, 0);
}

// The analysis colours by the same rule: 5 particles (odd), three tied at the window start.
TEST(MedianSplit, AnalysisUsesTheTieRuleWithOddN) {
  TempDir tmp;
  const std::string run = tmp.path + "/ties";
  const int64_t N = 5;
  const int S = 7;
  const double dt = 0.1;
  // x of particle p at sample j; at j = 0: 0.5 0.5 0.5 0.2 0.8 -> order (0.2,3) (0.5,0) (0.5,1) (0.5,2) (0.8,4):
  // white = {3, 0}.
  auto xpos = [](int64_t p, int j) {
    const double x0[5] = {0.5, 0.5, 0.5, 0.2, 0.8};
    return j == 0 ? x0[p] : 0.1 + 0.8 * (double)((mix64(p * 100 + j) >> 11) / 9007199254740992.0);
  };
  {
    fb::Box box;
    box.hi = {1.0, 1.0, 1.0};
    fb::io::SnapshotSeries series;
    ASSERT_EQ(series.open(PETSC_COMM_WORLD, run), 0);
    Held h;
    h.deal(N, 5);
    for (int j = 0; j < S; ++j) {
      for (size_t i = 0; i < h.id.size(); ++i) {
        h.x[0][i] = xpos(h.id[i], j);
        h.x[1][i] = 0.1 * (double)h.id[i] + 0.05, h.x[2][i] = 0.5;
      }
      ASSERT_EQ(series.write(j * dt, j, h.view(N), nullptr, {}, nullptr, &box), 0);
    }
  }
  Options o;
  o.windows.start = 0, o.windows.length = (S - 1) * dt, o.windows.stride = 1.0;
  o.directions = {true, false, false};
  o.verbose = false, o.plot = false;
  RunResult r;
  ASSERT_EQ(analyse_run(PETSC_COMM_WORLD, run, o, &r), 0);
  ASSERT_EQ(r.fits.size(), 1u);
  const WindowFit &f = r.fits[0];
  ASSERT_EQ((int)f.M.size(), S);
  bool ok = true;
  for (int j = 0; j < S; ++j) {
    double all = 0;
    for (int p = 0; p < 5; ++p) all += xpos(p, j);
    const double white = (xpos(3, j) + xpos(0, j)) / 2.0, M = 2.0 * (white / (all / 5.0) - 0.5);
    ok = ok && std::fabs(f.M[j] - M) < 1e-12;
    EXPECT_NEAR(f.M[j], M, 1e-12) << "sample " << j;
  }
  EXPECT_TRUE(all_ranks(ok));
}
