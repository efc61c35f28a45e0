#pragma once
// The smooth kernel that couples particles and grid: trilinear volume weighting ("cloud in cell") of a point
// onto the 8 surrounding nodes of a grid, cell centres for porosity and pressure, face points for each velocity
// component. The same weights spread a particle's volume and drag onto the grid and interpolate the gas fields
// back to it, so what the gas gives equals what the particles take (to round-off when B is built; over a flow step
// to first order in it, docs/coupling.md). Near a wall the weight that
// would fall on a node outside the box goes to the nearest inside node: the particle's volume stays in the box.
//
// Why trilinear, and not the cell the centre is in: with cells 2.5 diameters wide a centroid method makes the
// porosity jump as a particle crosses a face; the trilinear weight changes continuously (docs/coupling.md).
#include <algorithm>
#include <array>
#include <cmath>

#include "fluidbed/core/grid.hpp"

namespace fb::coupling {

struct KernelWeights {
  int i0[3];    // lower node per direction; the upper is i0 + 1 (its weight is 0 when clamped at a wall)
  double f[3];  // weight of the upper node per direction
  double w(int a, int b, int c) const {
    return (a ? f[0] : 1 - f[0]) * (b ? f[1] : 1 - f[1]) * (c ? f[2] : 1 - f[2]);
  }
};

// staggered[d]: the nodes sit at lo + i h (faces normal to d) instead of lo + (i + 1/2) h (centres). Nodes
// outside [first[d], last[d]] get no weight: it goes to the nearest node inside.
inline KernelWeights kernel_weights(const Grid &g, const double x[3], const bool staggered[3], const int first[3],
                                    const int last[3]) {
  KernelWeights k;
  for (int d = 0; d < 3; ++d) {
    double s = (x[d] - g.box().lo[d]) / g.h[d] - (staggered[d] ? 0.0 : 0.5);
    int i = (int)std::floor(s);
    double f = s - i;
    if (i < first[d]) i = first[d], f = 0.0;
    if (i >= last[d]) i = last[d], f = 0.0; // with f = 0 node i + 1 carries no weight and is never read
    k.i0[d] = i, k.f[d] = f;
  }
  return k;
}

// Cell centres (porosity, pressure): the cells from the particles' floor layer kfloor up. Below the floor
// (the plenum layer under the distributor, dem_floor_height) there is only gas: a particle on the distributor
// must not put volume there, nor read the plenum's porosity 1 as its own (it would feel a fraction of its drag
// and stay on the floor).
inline KernelWeights cell_kernel(const Grid &g, const double x[3], int kfloor = 0) {
  const bool st[3] = {false, false, false};
  const int first[3] = {0, 0, kfloor}, last[3] = {g.n[0] - 1, g.n[1] - 1, g.n[2] - 1};
  return kernel_weights(g, x, st, first, last);
}

// Faces of velocity component c: only the faces whose velocity the gas solves. The side walls (u = 0) and the
// inflow face (w = U / eps) are prescribed, so drag put there would be lost to the gas while the particles keep
// it: the momentum balance of the bed (pressure drop = weight) would leak through the boundary. The top face is
// solved (pressure outlet) and keeps its weight.
inline KernelWeights face_kernel(const Grid &g, const double x[3], int c, int kfloor = 0) {
  bool st[3] = {false, false, false};
  st[c] = true;
  int first[3] = {0, 0, kfloor}, last[3] = {g.n[0] - 1, g.n[1] - 1, g.n[2] - 1};
  first[c] = g.n[c] > 1 ? std::max(1, first[c]) : 0;
  last[c] = c == 2 ? g.n[2] : std::max(first[c], g.n[c] - 1);
  return kernel_weights(g, x, st, first, last);
}

// The cell kernel and the three face kernels of one point at once, as cell_kernel() and face_kernel() give them
// (the same numbers bit for bit): a face kernel of component c shares the cell kernel's node and weight in the
// two other directions (same clamps there), so per direction one cell-centred and one staggered floor suffice.
struct PointKernels {
  KernelWeights cell, face[3];
};
inline void point_kernels(const Grid &g, const double x[3], int kfloor, PointKernels *k) {
  for (int d = 0; d < 3; ++d) {
    const double s = (x[d] - g.box().lo[d]) / g.h[d];
    const int first = d == 2 ? kfloor : 0, last = g.n[d] - 1;
    { // cell centres, as kernel_weights with staggered[d] false
      const double sc = s - 0.5;
      int i = (int)std::floor(sc);
      double f = sc - i;
      if (i < first) i = first, f = 0.0;
      if (i >= last) i = last, f = 0.0;
      k->cell.i0[d] = i, k->cell.f[d] = f;
    }
    { // faces normal to d, as kernel_weights with staggered[d] true and face_kernel's clamps
      const int ffirst = g.n[d] > 1 ? std::max(1, first) : 0;
      const int flast = d == 2 ? g.n[2] : std::max(ffirst, g.n[d] - 1);
      const double sf = s - 0.0;
      int i = (int)std::floor(sf);
      double f = sf - i;
      if (i < ffirst) i = ffirst, f = 0.0;
      if (i >= flast) i = flast, f = 0.0;
      for (int c = 0; c < 3; ++c) {
        k->face[c].i0[d] = c == d ? i : k->cell.i0[d];
        k->face[c].f[d] = c == d ? f : k->cell.f[d];
      }
    }
  }
}

// The 8 weights of a kernel in node order n = x + 2 y + 4 z, each as KernelWeights::w computes it.
inline void weights8(const KernelWeights &k, double w[8]) {
  for (int z = 0; z < 2; ++z)
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x) w[x + 2 * y + 4 * z] = k.w(x, y, z);
}

} // namespace fb::coupling
