#include "fluidbed/parallel/partition_report.hpp"

#include <algorithm>
#include <cmath>

namespace fb::parallel {

double PartitionStats::owned_mean() const {
  double s = 0;
  for (long v : owned) s += v;
  return P ? s / P : 0.0;
}
long PartitionStats::owned_max() const { return owned.empty() ? 0 : *std::max_element(owned.begin(), owned.end()); }
double PartitionStats::owned_imbalance() const { return owned_mean() > 0 ? owned_max() / owned_mean() : 1.0; }
double PartitionStats::ghosts_mean() const {
  double s = 0;
  for (long v : ghosts) s += v;
  return P ? s / P : 0.0;
}
long PartitionStats::ghosts_max() const { return ghosts.empty() ? 0 : *std::max_element(ghosts.begin(), ghosts.end()); }
double PartitionStats::neighbours_mean() const {
  double s = 0;
  for (int v : neighbours) s += v;
  return P ? s / P : 0.0;
}
int PartitionStats::neighbours_max() const {
  return neighbours.empty() ? 0 : *std::max_element(neighbours.begin(), neighbours.end());
}

PartitionStats partition_stats(const BlockMap &g, const std::vector<int> &owner, int P, double cutoff,
                               const std::vector<std::array<double, 3>> &x) {
  PartitionStats s;
  s.P = P;
  s.owned.assign(P, 0);
  s.ghosts.assign(P, 0);
  s.neighbours.assign(P, 0);
  const double c2 = cutoff * cutoff;
  int sent[27];
  for (const auto &p : x) {
    const int bi = g.coord(0, p[0]), bj = g.coord(1, p[1]), bk = g.coord(2, p[2]);
    const int o = owner[g.index(bi, bj, bk)];
    ++s.owned[o];
    int ns = 0; // ranks this particle is a ghost on (each once), as ParticleExchange::exchange_ghosts decides
    for (int dk = -1; dk <= 1; ++dk)
      for (int dj = -1; dj <= 1; ++dj)
        for (int di = -1; di <= 1; ++di) {
          const int a = bi + di, b = bj + dj, c = bk + dk;
          if (a < 0 || b < 0 || c < 0 || a >= g.nb[0] || b >= g.nb[1] || c >= g.nb[2]) continue;
          const int q = owner[g.index(a, b, c)];
          if (q == o || std::find(sent, sent + ns, q) != sent + ns) continue;
          if (g.dist2_to_block(p.data(), a, b, c) < c2) sent[ns++] = q, ++s.ghosts[q];
        }
  }
  std::vector<long> pairs; // (rank, neighbour) keys
  for (int k = 0; k < g.nb[2]; ++k)
    for (int j = 0; j < g.nb[1]; ++j)
      for (int i = 0; i < g.nb[0]; ++i) {
        const int o = owner[g.index(i, j, k)];
        for (int dk = -1; dk <= 1; ++dk)
          for (int dj = -1; dj <= 1; ++dj)
            for (int di = -1; di <= 1; ++di) {
              const int a = i + di, b = j + dj, c = k + dk;
              if (a < 0 || b < 0 || c < 0 || a >= g.nb[0] || b >= g.nb[1] || c >= g.nb[2]) continue;
              const int q = owner[g.index(a, b, c)];
              if (q != o) pairs.push_back((long)o * P + q);
            }
      }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  for (long key : pairs) ++s.neighbours[key / P];
  return s;
}

std::vector<std::array<double, 3>> tile_bed(const std::vector<std::array<double, 3>> &src, const Box &sb,
                                            double src_floor, const Box &db, double dst_floor, long n_target,
                                            double d) {
  // 1. mirror tiling across the cross-section
  std::vector<std::array<double, 3>> h;
  const double L[2] = {sb.length(0), sb.length(1)}, T[2] = {db.length(0), db.length(1)};
  const int nt[2] = {(int)std::ceil(T[0] / L[0] - 1e-12), (int)std::ceil(T[1] / L[1] - 1e-12)};
  for (int ty = 0; ty < nt[1]; ++ty)
    for (int tx = 0; tx < nt[0]; ++tx)
      for (const auto &p : src) {
        double u = p[0] - sb.lo[0], v = p[1] - sb.lo[1];
        u = std::clamp(u, 0.0, L[0]), v = std::clamp(v, 0.0, L[1]);
        if (tx % 2) u = L[0] - u;
        if (ty % 2) v = L[1] - v;
        u += tx * L[0], v += ty * L[1];
        if (u >= T[0] || v >= T[1]) continue;
        h.push_back({db.lo[0] + u, db.lo[1] + v, p[2] - sb.lo[2] - src_floor});
      }
  std::vector<std::array<double, 3>> out;
  if (h.empty() || n_target <= 0) return out;
  // 2. vertical stretch with repeated copies, exactly n_target in all
  const double s = (double)n_target / (double)h.size();
  const long base = (long)std::floor(s);
  const double frac = s - base;
  out.reserve(n_target);
  const double zlo = db.lo[2] + dst_floor + 0.5 * d, zhi = db.hi[2] - 0.5 * d;
  for (size_t i = 0; i < h.size() && (long)out.size() < n_target; ++i) {
    const long k = base + (long)(std::floor((i + 1) * frac + 1e-9) - std::floor(i * frac + 1e-9));
    const double zeta = 0.5 * d + s * std::max(0.0, h[i][2] - 0.5 * d); // a particle on the floor stays there
    for (long c = 0; c < k && (long)out.size() < n_target; ++c)
      out.push_back({h[i][0], h[i][1], std::clamp(db.lo[2] + dst_floor + zeta + c * d, zlo, zhi)});
  }
  while ((long)out.size() < n_target) out.push_back(out[out.size() % h.size()]); // rounding remainder, if any
  return out;
}

} // namespace fb::parallel
