// fluidbed-test: ranks=1,2 timeout=120 labels=dem
// The half list in either bin order (NeighborList::set_axis_order: lexicographic, or cut into strips when a plane
// holds more than dem_sort_plane_bins bins) holds every pair closer than the cut-off with an owned particle
// exactly once, with the partner later in memory; the two orders list the same pairs and differ in memory order.
#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "dem_scene.hpp"

using namespace fb;
using fb::testing::DemScene;

namespace {
// the invariance scene's bed (1500 particles in a 10 mm box, 16 bins a side), after 200 steps of falling
const std::string kScene = fb::testing::kCollidingBed;

struct Listed {
  std::set<std::pair<int64_t, int64_t>> pairs; // (smaller id, larger id)
  std::vector<int64_t> ids;                    // the local particles in memory order
  long entries = 0, later = 0;                 // list entries, of which with the partner later in memory
};

Listed list_of(const std::string &options) {
  DemScene s(kScene + options);
  Listed L;
  if (s.create_from_case() || s.run(200) || s.dem.rebuild()) {
    ADD_FAILURE() << "scene " << options;
    return L;
  }
  const dem::ParticleStore &P = s.dem.particles();
  const dem::NeighborList &nl = s.dem.neighbor_list();
  const double c2 = s.dem.cutoff() * s.dem.cutoff();
  const size_t n = P.n_local;
  for (size_t a = 0; a < n; ++a) {
    L.ids.push_back(P.id[a]);
    for (int32_t e = nl.offset[a]; e < nl.offset[a + 1]; ++e) {
      const int32_t b = nl.partner(e);
      ++L.entries, L.later += b > (int32_t)a;
      L.pairs.insert({std::min(P.id[a], P.id[b]), std::max(P.id[a], P.id[b])});
    }
  }
  // every pair in reach with an owned particle, by brute force over the local particles (ghosts included)
  long in_reach = 0;
  for (size_t a = 0; a < n; ++a)
    for (size_t b = a + 1; b < n; ++b) {
      if (!P.owned[a] && !P.owned[b]) continue;
      double r2 = 0;
      for (int d = 0; d < 3; ++d) r2 += std::pow(P.x_ref[d][b] - P.x_ref[d][a], 2);
      if (r2 >= c2) continue;
      ++in_reach;
      EXPECT_TRUE(L.pairs.count({std::min(P.id[a], P.id[b]), std::max(P.id[a], P.id[b])}))
          << options << ": pair " << P.id[a] << "-" << P.id[b] << " missing";
    }
  EXPECT_EQ(L.entries, in_reach) << options << ": a pair listed twice, or one out of reach";
  EXPECT_EQ((long)L.pairs.size(), L.entries) << options << ": a pair listed twice";
  EXPECT_EQ(L.later, L.entries) << options << ": a partner before its particle in memory";
  EXPECT_GT(in_reach, 500) << "the scene has pairs to list"; // 1035 on 1 rank
  return L;
}
} // namespace

TEST(NeighborOrder, StripsListThePairsOfTheLexicographicOrder) {
  const Listed lex = list_of("-dem_sort_plane_bins 100000 ");
  const Listed strips = list_of("-dem_sort_plane_bins 40 "); // strips of 4 of the 16 columns
  EXPECT_EQ(lex.pairs, strips.pairs);
  EXPECT_NE(lex.ids, strips.ids) << "the strip order is not in force";
  // within a rank the same particles (the trajectories agree to round-off after 200 steps)
  std::vector<int64_t> a = lex.ids, b = strips.ids;
  std::sort(a.begin(), a.end()), std::sort(b.begin(), b.end());
  EXPECT_EQ(a, b);
}
