#pragma once
// Shared by the mixing tests: temporary directories every rank names alike, particles scattered over the ranks
// in random order, and a synthetic snapshot series whose mixing numbers follow known curves exactly.
#include "fluidbed/core/grid.hpp"
#include "fluidbed/analysis/mixing.hpp"
#include "fluidbed/io/snapshot.hpp"
#include "test_util.hpp"

#include <petscdmda.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <array>
#include <cstdlib>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace fb::testing::mixing {

inline uint64_t mix64(uint64_t z) { // splitmix64
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

struct TempDir {
  std::string path;
  TempDir() {
    char buf[64] = "/tmp/fluidbed_mix_XXXXXX";
    if (comm_rank() == 0 && !mkdtemp(buf)) buf[0] = 0;
    MPI_Bcast(buf, sizeof buf, MPI_CHAR, 0, PETSC_COMM_WORLD);
    path = buf;
  }
  ~TempDir() { // FLUIDBED_TEST_KEEP=1 keeps the files for inspection
    MPI_Barrier(PETSC_COMM_WORLD);
    if (std::getenv("FLUIDBED_TEST_KEEP")) {
      if (comm_rank() == 0) std::printf("kept %s\n", path.c_str());
      return;
    }
    if (comm_rank() == 0 && !path.empty()) {
      int rc = std::system(("rm -rf " + path).c_str());
      (void)rc;
    }
  }
};

// Particles held by this rank: ids dealt to ranks by a hash of (id, seed), shuffled; positions filled per call.
struct Held {
  std::vector<int64_t> id;
  std::vector<double> x[3], v[3], w[3];
  void deal(int64_t n, uint64_t seed) {
    id.clear();
    const int P = comm_size(), r = comm_rank();
    for (int64_t i = 0; i < n; ++i)
      if ((int)(mix64((uint64_t)i * 31 + seed) % P) == r) id.push_back(i);
    std::mt19937_64 rng(seed * 7 + r);
    std::shuffle(id.begin(), id.end(), rng);
    for (int d = 0; d < 3; ++d) x[d].assign(id.size(), 0.0), v[d].assign(id.size(), 0.0), w[d].assign(id.size(), 0.0);
  }
  fb::io::ParticleView view(int64_t n) const {
    fb::io::ParticleView p;
    p.n_global = n, p.n_local = (int64_t)id.size(), p.id = id.data();
    for (int d = 0; d < 3; ++d) p.x[d] = x[d].data(), p.v[d] = v[d].data(), p.w[d] = w[d].data();
    return p;
  }
};

// The synthetic run. K cycles of one second; in cycle k the samples are t = k + j*dt (j = 0 .. J-1, J*dt < 1).
// Along direction d the particles form two groups of N/2: white(k, d) = bit d of id XOR (k & 1). Each particle
// sits at u = c(t) +- a(id) (u = (x - lo)/L), the sign from bit (d+1)%3 of id and the amplitude from the other
// bits, so every group's offsets cancel exactly in pairs. The white centre is c_w = M/4 + 1/4 with
// M = 1 - A e^{-gamma t} cos(omega t), the black one 1 - c_w: the mean of all is L/2 and the normalised white
// mean is 2 c_w = M/2 + 1/2, i.e. the mixing number is M exactly. At each cycle start the groups are apart
// (white below black), so the median colouring picks the white group again.
struct Synthetic {
  int64_t N = 400;        // multiple of 8
  int K = 3;              // cycles (windows)
  int J = 24;             // samples per cycle
  double dt = 0.04;       // sample spacing [s]
  fb::Box box;            // lower wall away from 0, to test the shift
  std::array<int, 3> cells{6, 6, 6};
  Synthetic() {
    box.lo = {-0.5, 0.2, 0.0};
    box.hi = {0.5, 0.7, 2.0};
  }
  static double A(int k, int d) { return 0.9 + 0.05 * k + 0.02 * d; }
  static double gamma(int k, int d) { return 3.5 + 0.5 * k + 0.4 * d; }
  static double omega(int k, int d) { return 9.0 + 2.0 * k + 1.5 * d; }
  static double t95(int k, int d) { return -std::log(0.05 / A(k, d)) / gamma(k, d); }
  static bool white(int64_t id, int k, int d) { return (((id >> d) & 1) ^ (k & 1)) == 0; }
  static double offset(int64_t id, int d) {
    const int e = (d + 1) % 3;
    const int64_t rest = id & ~((int64_t(1) << d) | (int64_t(1) << e));
    const double a = 0.15 * (1.0 + (double)(mix64((uint64_t)rest * 3 + d) % 100)) / 101.0;
    return ((id >> e) & 1) ? a : -a;
  }
  double u(int64_t id, int k, int d, double t) const {
    const double cw = 0.25 * fb::analysis::mixing::model(A(k, d), gamma(k, d), omega(k, d), t) + 0.25;
    return (white(id, k, d) ? cw : 1.0 - cw) + offset(id, d);
  }
  // Porosity: by z-layer pairs 0.41, 0.65, 0.95 (bin centres of a 50-bin histogram), +-0.02 alternating in time.
  static double porosity(int k_cell, int sample) {
    const double base = k_cell < 2 ? 0.41 : (k_cell < 4 ? 0.65 : 0.95);
    return base + (sample % 2 ? -0.02 : 0.02);
  }

  // Writes the series into dir (collective). The particles are dealt to ranks anew every cycle.
  PetscErrorCode write(const std::string &dir, bool with_gas = true) const {
    PetscFunctionBeginUser;
    fb::Grid grid;
    PetscCall(grid.create(PETSC_COMM_WORLD, box, cells));
    Vec por;
    PetscCall(DMCreateGlobalVector(grid.dm(), &por));
    fb::io::SnapshotSeries series;
    PetscCall(series.open(PETSC_COMM_WORLD, dir));
    Held h;
    const fb::io::ParamList params{{"gas_pressure", "400000"}, {"case", "synthetic mixing"}};
    int sample = 0;
    for (int k = 0; k < K; ++k) {
      h.deal(N, 1000 + k);
      for (int j = 0; j < J; ++j, ++sample) {
        const double t = j * dt;
        for (size_t i = 0; i < h.id.size(); ++i)
          for (int d = 0; d < 3; ++d) h.x[d][i] = box.lo[d] + box.length(d) * u(h.id[i], k, d, t);
        PetscScalar ***a;
        PetscCall(DMDAVecGetArray(grid.dm(), por, &a));
        for (int kk = grid.lo[2]; kk < grid.hi[2]; ++kk)
          for (int jj = grid.lo[1]; jj < grid.hi[1]; ++jj)
            for (int ii = grid.lo[0]; ii < grid.hi[0]; ++ii) a[kk][jj][ii] = porosity(kk, sample);
        PetscCall(DMDAVecRestoreArray(grid.dm(), por, &a));
        fb::io::GasView gas{&grid, with_gas ? por : nullptr, nullptr, nullptr};
        PetscCall(series.write(k + t, (int64_t)sample * 200, h.view(N), &gas, params));
      }
    }
    PetscCall(VecDestroy(&por));
    PetscFunctionReturn(PETSC_SUCCESS);
  }

  // The analysis options matching the series: windows [k, k + (J-1) dt].
  fb::analysis::mixing::Options options(const std::string &out) const {
    fb::analysis::mixing::Options o;
    o.out_dir = out;
    o.windows.start = 0.0;
    o.windows.length = (J - 1) * dt;
    o.windows.stride = 1.0;
    o.plot = false;
    o.verbose = false;
    return o;
  }
};

// A series whose mixing numbers, measured from the particles' own walls, follow given curves M(k, d, t) exactly:
// K windows of length T sampled every dt, window k starting at k (T + gap). The particles' box `walls` may lie
// inside the gas grid's box `domain` (a floor h0 above the box bottom, as over the plenum of a coupled run; side
// walls moved in, which a run does not do but which shows that the tool reads them). Along direction d white is
// bit d of id; a particle sits at u = c +- a(id) of the walls' span L_d (offsets cancel in pairs, as in
// Synthetic), with the white centre c_w = (M + 1)/4 and the black 1 - c_w: mean(all) = L_d/2 from the wall and
// mean(white)/mean(all) = (M + 1)/2, so the tool's M is M exactly when it measures from the walls. Measured from
// the box instead it would read alpha + (1 - alpha) M with alpha = h0 / (h0 + L_d/2) (expected_from_box).
// Written with the project's snapshot writer; record_walls = false leaves particles_lo/hi out (older files).
// The gas grid's porosity: 1 in the plenum planes (centre below the floor), 0.41 / 0.65 alternating by plane above.
struct CurveSeries {
  int64_t N = 256; // multiple of 8
  int K = 2;
  double T = 2.0, dt = 0.04, gap = 0.5;
  fb::Box domain, walls;
  std::array<int, 3> cells{4, 2, 20};
  bool record_walls = true;
  std::function<double(int k, int d, double t)> M;
  CurveSeries() {
    domain.lo = {-0.01, 0.0, 0.0};
    domain.hi = {0.01, 0.004, 0.04};
    walls = domain;
    walls.lo[2] += 0.04 / 20; // one gas cell: the plenum
  }
  int samples() const { return (int)std::lround(T / dt) + 1; }
  double t_start(int k) const { return k * (T + gap); }
  double h0(int d) const { return walls.lo[d] - domain.lo[d]; }
  // What an analysis measuring from the box bottom (domain_lo) would read, given the true M.
  double alpha(int d) const { return h0(d) / (h0(d) + 0.5 * walls.length(d)); }
  static double offset(int64_t id, int d) { return Synthetic::offset(id, d); }
  double u(int64_t id, int k, int d, double t) const {
    const double cw = 0.25 * (M(k, d, t) + 1.0);
    return (Synthetic::white(id, 0, d) ? cw : 1.0 - cw) + offset(id, d);
  }
  static double porosity(int plane, int plenum) { return plane < plenum ? 1.0 : (plane % 2 ? 0.65 : 0.41); }
  int plenum() const {
    int k = 0;
    const double dz = domain.length(2) / cells[2];
    while (k < cells[2] && domain.lo[2] + (k + 0.5) * dz < walls.lo[2]) ++k;
    return k;
  }

  PetscErrorCode write(const std::string &dir) const {
    PetscFunctionBeginUser;
    fb::Grid grid;
    PetscCall(grid.create(PETSC_COMM_WORLD, domain, cells));
    Vec por;
    PetscCall(DMCreateGlobalVector(grid.dm(), &por));
    PetscScalar ***a;
    PetscCall(DMDAVecGetArray(grid.dm(), por, &a));
    for (int kk = grid.lo[2]; kk < grid.hi[2]; ++kk)
      for (int jj = grid.lo[1]; jj < grid.hi[1]; ++jj)
        for (int ii = grid.lo[0]; ii < grid.hi[0]; ++ii) a[kk][jj][ii] = porosity(kk, plenum());
    PetscCall(DMDAVecRestoreArray(grid.dm(), por, &a));
    PetscCall(fb::io::make_directories(dir));
    Held h;
    const fb::io::ParamList params{{"gas_pressure", "100000"}, {"case", "synthetic floor"}};
    int64_t step = 0;
    for (int k = 0; k < K; ++k) {
      h.deal(N, 2000 + k);
      for (int j = 0; j < samples(); ++j, ++step) {
        const double t = j * dt;
        for (size_t i = 0; i < h.id.size(); ++i)
          for (int d = 0; d < 3; ++d) h.x[d][i] = walls.lo[d] + walls.length(d) * u(h.id[i], k, d, t);
        fb::io::ParticleView pv = h.view(N);
        pv.box = record_walls ? &walls : nullptr;
        fb::io::GasView gas{&grid, por, nullptr, nullptr};
        PetscCall(fb::io::write_snapshot(PETSC_COMM_WORLD, dir + "/" + fb::io::SnapshotSeries::file_name(step),
                                         t_start(k) + t, step * 100, pv, &gas, params));
      }
    }
    PetscCall(VecDestroy(&por));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  fb::analysis::mixing::Options options(const std::string &out) const {
    fb::analysis::mixing::Options o;
    o.out_dir = out;
    o.windows.start = 0.0, o.windows.length = T, o.windows.stride = T + gap;
    o.plot = false, o.verbose = false;
    return o;
  }
};

} // namespace fb::testing::mixing
