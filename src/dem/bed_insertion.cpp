#include "fluidbed/dem/bed_insertion.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "fluidbed/core/rng.hpp"

namespace fb {

void BedInsertion::declare(Params &P) {
  P.choice("bed_source", "Initial particles: 'random' insertion in a region (then settling), or a LAMMPS 'sphere' data 'file'",
           {"random", "file"}, std::string("random"));
  P.choice("bed_insertion",
           "How random particles are placed: 'random' sequential addition (up to a packing fraction of 0.30 in the "
           "region), or 'lattice', random sites of a jittered cubic lattice (up to 0.45: dense beds, the seed's box)",
           {"random", "lattice"}, std::string("random"));
  P.integer("bed_count", "-", "Number of particles for random insertion (required with bed_source random)", 0,
            Range::nonnegative());
  P.text("bed_file", "path", "LAMMPS/LIGGGHTS data file (atom_style sphere) with bed_source file", std::string(""));
  P.real("bed_zmin", "m", "Bottom of the insertion region", 0.0, Range::nonnegative());
  P.real("bed_zmax", "m", "Top of the insertion region (0: the top of the box)", 0.0, Range::nonnegative());
  P.real("bed_gap", "m", "Smallest surface gap between inserted particles", 1.0e-5, Range::nonnegative());
  P.integer("bed_seed", "-", "Seed of the insertion and initial-velocity random numbers", 1, Range::at_least(0));
  P.real("bed_velocity_rms", "m/s", "RMS speed of random initial velocities (0: at rest)", 0.0, Range::nonnegative());
}

PetscErrorCode BedInsertion::create(MPI_Comm comm, const Params &P, const ContactModel &cm, const Box &box,
                                    std::vector<ParticleInit> &out) {
  PetscFunctionBeginUser;
  if (P.get_choice("bed_source") == "file") {
    PetscCheck(!P.get_text("bed_file").empty(), comm, PETSC_ERR_USER_INPUT,
               "bed_source is 'file' but bed_file is empty: give the data file with -bed_file PATH");
    PetscCall(read_lammps_data(comm, P.get_text("bed_file"), cm, box, out));
  } else {
    const long n = P.get_int("bed_count");
    PetscCheck(n > 0, comm, PETSC_ERR_USER_INPUT,
               "bed_count is required with bed_source random (number of particles to insert, > 0); %s",
               P.where("bed_count").c_str());
    Box region = box;
    region.lo[2] = std::max(box.lo[2], P.get_real("bed_zmin"));
    region.hi[2] = P.get_real("bed_zmax") > 0 ? P.get_real("bed_zmax") : box.hi[2];
    PetscCheck(region.hi[2] <= box.hi[2] && region.lo[2] < region.hi[2], comm, PETSC_ERR_USER_INPUT,
               "the insertion region z in [%g, %g] m must lie inside the particles' box [%g, %g] m (above the floor, "
               "dem_floor_height): fix bed_zmin/bed_zmax",
               region.lo[2], region.hi[2], box.lo[2], box.hi[2]);
    if (P.get_choice("bed_insertion") == "lattice")
      PetscCall(lattice(comm, n, cm.d, P.get_real("bed_gap"), region, (uint64_t)P.get_int("bed_seed"), out));
    else PetscCall(random(comm, n, cm.d, P.get_real("bed_gap"), region, (uint64_t)P.get_int("bed_seed"), out));
  }
  const double vrms = P.get_real("bed_velocity_rms");
  if (vrms > 0) {
    const double s = vrms / std::sqrt(3.0);
    for (size_t i = 0; i < out.size(); ++i)
      for (int c = 0; c < 3; ++c) out[i].v[c] = s * hashed_normal((uint64_t)P.get_int("bed_seed"), i, c);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode BedInsertion::random(MPI_Comm comm, long n, double d, double gap, const Box &region, uint64_t seed,
                                    std::vector<ParticleInit> &out) {
  PetscFunctionBeginUser;
  const double R = 0.5 * d, dmin = d + gap;
  Box c; // admissible centres: the region shrunk by a radius (and half the gap) at every side
  for (int k = 0; k < 3; ++k) c.lo[k] = region.lo[k] + R + 0.5 * gap, c.hi[k] = region.hi[k] - R - 0.5 * gap;
  PetscCheck(c.hi[0] > c.lo[0] && c.hi[1] > c.lo[1] && c.hi[2] > c.lo[2], comm, PETSC_ERR_USER_INPUT,
             "the insertion region is narrower than one particle (diameter %g m): enlarge the box (domain_l*) or the "
             "region (bed_zmin/bed_zmax)",
             d);
  const double vp = 3.14159265358979323846 / 6.0 * d * d * d;
  const double phi = n * vp / region.volume();
  PetscCheck(phi <= kMaxInsertionFraction, comm, PETSC_ERR_USER_INPUT,
             "bed_count = %ld particles of diameter %g m need a packing fraction of %.3f in the insertion region "
             "(%.4g x %.4g x %.4g m), more than random insertion reaches (%.2f): lower bed_count, or enlarge the "
             "region (bed_zmax, domain_lx/ly/lz)",
             n, d, phi, region.length(0), region.length(1), region.length(2), kMaxInsertionFraction);
  // cell list with cells >= dmin: a candidate only meets particles in its 27 neighbouring cells
  std::array<int, 3> nc;
  for (int k = 0; k < 3; ++k) nc[k] = std::max(1, (int)std::floor((c.hi[k] - c.lo[k]) / dmin));
  std::vector<int> head((size_t)nc[0] * nc[1] * nc[2], -1), next;
  next.reserve(n);
  out.clear();
  out.reserve(n);
  Rng rng(seed);
  auto cell = [&](int k, double x) { return std::clamp((int)((x - c.lo[k]) / (c.hi[k] - c.lo[k]) * nc[k]), 0, nc[k] - 1); };
  const long max_tries = 2000 * n + 100000;
  long tries = 0;
  while ((long)out.size() < n) {
    PetscCheck(++tries <= max_tries, comm, PETSC_ERR_USER_INPUT,
               "random insertion placed only %zu of %ld particles after %ld attempts: the region is too dense; "
               "lower bed_count or enlarge the region (bed_zmax)",
               out.size(), n, max_tries);
    double p[3] = {rng.uniform(c.lo[0], c.hi[0]), rng.uniform(c.lo[1], c.hi[1]), rng.uniform(c.lo[2], c.hi[2])};
    int ci = cell(0, p[0]), cj = cell(1, p[1]), ck = cell(2, p[2]);
    bool ok = true;
    for (int dk = -1; dk <= 1 && ok; ++dk)
      for (int dj = -1; dj <= 1 && ok; ++dj)
        for (int di = -1; di <= 1 && ok; ++di) {
          int a = ci + di, b = cj + dj, e = ck + dk;
          if (a < 0 || b < 0 || e < 0 || a >= nc[0] || b >= nc[1] || e >= nc[2]) continue;
          for (int q = head[a + nc[0] * (b + nc[1] * e)]; q >= 0; q = next[q]) {
            double dx = out[q].x[0] - p[0], dy = out[q].x[1] - p[1], dz = out[q].x[2] - p[2];
            if (dx * dx + dy * dy + dz * dz < dmin * dmin) {
              ok = false;
              break;
            }
          }
        }
    if (!ok) continue;
    int h = ci + nc[0] * (cj + nc[1] * ck);
    next.push_back(head[h]);
    head[h] = (int)out.size();
    out.push_back({{p[0], p[1], p[2]}, {0, 0, 0}, {0, 0, 0}});
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode BedInsertion::lattice(MPI_Comm comm, long n, double d, double gap, const Box &region, uint64_t seed,
                                     std::vector<ParticleInit> &out) {
  PetscFunctionBeginUser;
  const double R = 0.5 * d, s = 1.05 * (d + gap); // lattice spacing, with room for a jitter of +-(s - d - gap)/2
  const double vp = 3.14159265358979323846 / 6.0 * d * d * d;
  const double phi = n * vp / region.volume();
  std::array<long, 3> m;
  std::array<double, 3> lo;
  for (int k = 0; k < 3; ++k) {
    const double len = region.length(k) - 2 * R - gap;
    m[k] = len >= 0 ? (long)std::floor(len / s) + 1 : 0;
    lo[k] = region.lo[k] + R + 0.5 * gap + 0.5 * (len - (m[k] - 1) * s); // centre the lattice in the region
  }
  const long sites = m[0] * m[1] * m[2];
  PetscCheck(phi <= kMaxLatticeFraction && sites >= n, comm, PETSC_ERR_USER_INPUT,
             "bed_count = %ld particles of diameter %g m do not fit the insertion region (%.4g x %.4g x %.4g m) on a "
             "lattice: %ld sites, packing fraction %.3f (at most %.2f); lower bed_count or enlarge the region "
             "(bed_zmax, domain_lx/ly/lz)",
             n, d, region.length(0), region.length(1), region.length(2), sites, phi, kMaxLatticeFraction);
  // n distinct sites at random (partial Fisher-Yates), then in site order so that neighbours are close in memory
  std::vector<long> idx(sites);
  for (long i = 0; i < sites; ++i) idx[i] = i;
  Rng rng(seed);
  for (long i = 0; i < n; ++i) std::swap(idx[i], idx[i + (long)(rng.uniform() * (sites - i))]);
  std::sort(idx.begin(), idx.begin() + n);
  const double jitter = 0.5 * (s - d - gap);
  out.assign(n, ParticleInit{});
  for (long i = 0; i < n; ++i) {
    const long q = idx[i];
    const long c[3] = {q % m[0], (q / m[0]) % m[1], q / (m[0] * m[1])};
    for (int k = 0; k < 3; ++k) out[i].x[k] = lo[k] + c[k] * s + jitter * (2 * rng.uniform() - 1);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode BedInsertion::read_lammps_data(MPI_Comm comm, const std::string &path, const ContactModel &cm,
                                              const Box &box, std::vector<ParticleInit> &out) {
  PetscFunctionBeginUser;
  std::ifstream in(path);
  PetscCheck(in.good(), comm, PETSC_ERR_FILE_OPEN, "bed_file '%s' cannot be opened: give an existing LAMMPS data file",
             path.c_str());
  std::string line;
  long natoms = -1;
  std::map<long, ParticleInit> atoms;
  bool in_atoms = false, in_vel = false;
  std::map<long, std::array<double, 6>> vel;
  long lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    auto hash = line.find('#');
    std::string body = line.substr(0, hash);
    std::istringstream ss(body);
    std::string first;
    if (!(ss >> first)) continue;
    if (body.find("atoms") != std::string::npos && natoms < 0 && !in_atoms) {
      natoms = std::stol(first);
      continue;
    }
    if (first == "Atoms") { in_atoms = true, in_vel = false; continue; }
    if (first == "Velocities") { in_vel = true, in_atoms = false; continue; }
    if (std::isalpha((unsigned char)first[0])) { in_atoms = in_vel = false; continue; }
    if (in_atoms) {
      std::istringstream ls(body);
      long id, type;
      double diam, dens, x, y, z;
      PetscCheck((bool)(ls >> id >> type >> diam >> dens >> x >> y >> z), comm, PETSC_ERR_FILE_UNEXPECTED,
                 "%s line %ld: an Atoms line must read 'id type diameter density x y z' (atom_style sphere)",
                 path.c_str(), lineno);
      PetscCheck(std::fabs(diam - cm.d) <= 1e-6 * cm.d, comm, PETSC_ERR_USER_INPUT,
                 "%s line %ld: particle diameter %g m differs from dem_diameter %g m (one species only)", path.c_str(),
                 lineno, diam, cm.d);
      for (int k = 0; k < 3; ++k) {
        double p = k == 0 ? x : (k == 1 ? y : z);
        PetscCheck(p >= box.lo[k] && p <= box.hi[k], comm, PETSC_ERR_USER_INPUT,
                   "%s line %ld: particle %ld lies outside the box (domain_lx/ly/lz)", path.c_str(), lineno, id);
      }
      atoms[id] = {{x, y, z}, {0, 0, 0}, {0, 0, 0}};
    } else if (in_vel) {
      std::istringstream ls(body);
      long id;
      std::array<double, 6> vw{};
      if (ls >> id >> vw[0] >> vw[1] >> vw[2]) {
        ls >> vw[3] >> vw[4] >> vw[5];
        vel[id] = vw;
      }
    }
  }
  PetscCheck(natoms > 0 && (long)atoms.size() == natoms, comm, PETSC_ERR_FILE_UNEXPECTED,
             "%s: header says %ld atoms but %zu Atoms lines were read", path.c_str(), natoms, atoms.size());
  out.clear();
  out.reserve(natoms);
  for (auto &[id, p] : atoms) {
    auto it = vel.find(id);
    if (it != vel.end())
      for (int k = 0; k < 3; ++k) p.v[k] = it->second[k], p.w[k] = it->second[3 + k];
    out.push_back(p);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb
