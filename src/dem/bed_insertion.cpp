#include "fluidbed/dem/bed_insertion.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "fluidbed/core/rng.hpp"

namespace fb::dem {

PetscErrorCode BedInsertion::create(MPI_Comm comm, const BedParams &p, const ContactModel &cm, const Box &box,
                                    std::vector<ParticleInit> &out) {
  PetscFunctionBeginUser;
  if (p.source == BedSource::File) {
    PetscCall(read_lammps_data(comm, p.file, cm, box, out, p.overlap_tolerance, p.file_origin));
  } else {
    const long n = p.count;
    PetscCheck(n > 0, comm, PETSC_ERR_USER_INPUT,
               "bed_count is required with bed_source random (number of particles to insert, > 0); %s",
               Params::where("bed_count").c_str());
    Box region = box;
    region.lo[2] = std::max(box.lo[2], p.zmin);
    region.hi[2] = p.zmax > 0 ? p.zmax : box.hi[2];
    PetscCheck(region.hi[2] <= box.hi[2] && region.lo[2] < region.hi[2], comm, PETSC_ERR_USER_INPUT,
               "the insertion region z in [%g, %g] m must lie inside the particles' box [%g, %g] m (above the floor, "
               "dem_floor_height): fix bed_zmin/bed_zmax",
               region.lo[2], region.hi[2], box.lo[2], box.hi[2]);
    if (p.placement == BedPlacement::Lattice) PetscCall(lattice(comm, n, cm.d, p.gap, region, p.seed, out));
    else PetscCall(random(comm, n, cm.d, p.gap, region, p.seed, out));
  }
  const double vrms = p.velocity_rms;
  if (vrms > 0) {
    const double s = vrms / std::sqrt(3.0);
    for (size_t i = 0; i < out.size(); ++i)
      for (int c = 0; c < 3; ++c) out[i].v[c] = s * hashed_normal(p.seed, i, c);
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

namespace {
// A header line "N keyword..." of a LAMMPS data file: the count when the words after it are exactly `kw`.
bool header_count(const std::vector<std::string> &tok, const std::vector<std::string> &kw, long *n) {
  if (tok.size() != kw.size() + 1) return false;
  for (size_t i = 0; i < kw.size(); ++i)
    if (tok[i + 1] != kw[i]) return false;
  char *end = nullptr;
  *n = std::strtol(tok[0].c_str(), &end, 10);
  return end && *end == 0;
}
} // namespace

PetscErrorCode BedInsertion::read_lammps_data(MPI_Comm comm, const std::string &path, const ContactModel &cm,
                                              const Box &box, std::vector<ParticleInit> &out, double max_overlap,
                                              const std::string &origin) {
  PetscFunctionBeginUser;
  const std::string given = origin.empty() ? "" : " (given " + origin + ")";
  const char *format = "A LAMMPS data file (atom_style sphere) holds a title line, header lines such as '2000 atoms' "
                       "and '0 0.01 xlo xhi', then 'Atoms # sphere' and one line 'id type diameter density x y z' per "
                       "particle.";
  // a directory opens as a stream that reads nothing, and was then said to have a header of -1 atoms
  std::error_code ec;
  PetscCheck(!std::filesystem::is_directory(path, ec), comm, PETSC_ERR_USER_INPUT,
             "bed_file '%s' is a directory, not a LAMMPS data file%s: give the data file, not its directory. %s",
             path.c_str(), given.c_str(), format);
  std::ifstream in(path);
  PetscCheck(in.good(), comm, PETSC_ERR_FILE_OPEN, "bed_file '%s' cannot be opened: give an existing LAMMPS data file",
             path.c_str());
  std::string line;
  long natoms = -1;
  std::map<long, ParticleInit> atoms;
  std::map<long, long> atom_line;
  bool in_atoms = false, in_vel = false;
  std::map<long, std::array<double, 6>> vel;
  long lineno = 0;
  double flo[3], fhi[3];
  bool fbox[3] = {false, false, false};
  const char *axis = "xyz";
  while (std::getline(in, line)) {
    ++lineno;
    if (lineno == 1) continue; // the title: free text (it may well say "atoms")
    auto hash = line.find('#');
    std::string body = line.substr(0, hash);
    std::istringstream ss(body);
    std::vector<std::string> tok;
    for (std::string t; ss >> t;) tok.push_back(t);
    if (tok.empty()) continue;
    const std::string &first = tok[0];
    if (!in_atoms && !in_vel) { // the header
      long n;
      if (header_count(tok, {"atoms"}, &n)) {
        natoms = n;
        continue;
      }
      bool bounds = false;
      for (int k = 0; k < 3; ++k)
        if (tok.size() == 4 && tok[2] == std::string(1, axis[k]) + "lo" && tok[3] == std::string(1, axis[k]) + "hi") {
          flo[k] = std::strtod(tok[0].c_str(), nullptr), fhi[k] = std::strtod(tok[1].c_str(), nullptr), fbox[k] = true;
          bounds = true;
        }
      if (bounds) continue;
    }
    if (first == "Atoms") {
      // "Atoms # atomic": LAMMPS names the style of the section's columns in its comment. Another style's columns
      // ('id type x y z' for atomic) may well parse as sphere's and be read as diameters and densities. A section
      // without the comment (by hand, or an older writer) is taken as sphere; LIGGGHTS's granular has its columns.
      std::istringstream cs(hash == std::string::npos ? std::string() : line.substr(hash + 1));
      std::string style;
      cs >> style;
      PetscCheck(style.empty() || style == "sphere" || style == "granular", comm, PETSC_ERR_USER_INPUT,
                 "bed_file '%s' line %ld: the Atoms section is of atom style '%s'%s; bed_file takes atom style sphere, "
                 "one line 'id type diameter density x y z' per particle: write the bed with atom_style sphere",
                 path.c_str(), lineno, style.c_str(), given.c_str());
      in_atoms = true, in_vel = false;
      continue;
    }
    if (first == "Velocities") { in_vel = true, in_atoms = false; continue; }
    if (std::isalpha((unsigned char)first[0])) { in_atoms = in_vel = false; continue; }
    if (in_atoms) {
      std::istringstream ls(body);
      long id, type;
      double diam, dens, x, y, z;
      PetscCheck((bool)(ls >> id >> type >> diam >> dens >> x >> y >> z), comm, PETSC_ERR_FILE_UNEXPECTED,
                 "bed_file '%s' line %ld: an Atoms line must read 'id type diameter density x y z' (atom_style sphere)",
                 path.c_str(), lineno);
      PetscCheck(!atoms.count(id), comm, PETSC_ERR_FILE_UNEXPECTED, "bed_file '%s' line %ld: particle %ld is listed twice (also line %ld)",
                 path.c_str(), lineno, id, atom_line[id]);
      PetscCheck(std::fabs(diam - cm.d) <= 1e-6 * cm.d, comm, PETSC_ERR_USER_INPUT,
                 "bed_file '%s' line %ld: particle diameter %g m differs from dem_diameter %g m (one species only)", path.c_str(),
                 lineno, diam, cm.d);
      PetscCheck(std::fabs(dens - cm.rho) <= 1e-6 * cm.rho, comm, PETSC_ERR_USER_INPUT,
                 "bed_file '%s' line %ld: particle %ld has density %g kg/m^3, dem_density is %g kg/m^3 (one species only): set "
                 "dem_density to the file's, or use a file of this material",
                 path.c_str(), lineno, id, dens, cm.rho);
      const double p[3] = {x, y, z}, R = 0.5 * cm.d, slack = max_overlap * cm.d;
      PetscCheck(z >= box.lo[2], comm, PETSC_ERR_USER_INPUT,
                 "bed_file '%s' line %ld: particle %ld at z = %g m lies below the floor at z = %g m (dem_floor_height)",
                 path.c_str(), lineno, id, z, box.lo[2]);
      for (int k = 0; k < 3; ++k)
        PetscCheck(p[k] - R >= box.lo[k] - slack && p[k] + R <= box.hi[k] + slack, comm, PETSC_ERR_USER_INPUT,
                   "bed_file '%s' line %ld: particle %ld at %c = %g m (radius %g m) %s the box's %s, %c in [%g, %g] m "
                   "(domain_l%c%s), by more than bed_overlap_tolerance (%g d)",
                   path.c_str(), lineno, id, axis[k], p[k], R,
                   p[k] < box.lo[k] || p[k] > box.hi[k] ? "lies outside" : "cuts into",
                   k == 2 && p[k] - R < box.lo[2] ? "floor" : "walls", axis[k], box.lo[k], box.hi[k], axis[k],
                   k == 2 ? ", dem_floor_height" : "", max_overlap);
      atoms[id] = {{x, y, z}, {0, 0, 0}, {0, 0, 0}};
      atom_line[id] = lineno;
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
  // no header count at all: not a data file (its -1 was once printed as "header says -1 atoms")
  PetscCheck(natoms >= 0, comm, PETSC_ERR_USER_INPUT,
             "bed_file '%s' is not a LAMMPS data file: no 'N atoms' line in its header%s. %s", path.c_str(),
             given.c_str(), format);
  PetscCheck(natoms > 0 && (long)atoms.size() == natoms, comm, PETSC_ERR_FILE_UNEXPECTED,
             "bed_file '%s': header says %ld atoms but %zu Atoms lines were read", path.c_str(), natoms, atoms.size());
  // The file's box must be this run's in x and y (a bed settled in another column does not fit this one); its
  // bottom is the floor or the domain's bottom (a plenum below the distributor).
  for (int k = 0; k < 2; ++k)
    PetscCheck(!fbox[k] || (std::fabs(flo[k] - box.lo[k]) <= 1e-6 * box.length(k) &&
                            std::fabs(fhi[k] - box.hi[k]) <= 1e-6 * box.length(k)),
               comm, PETSC_ERR_USER_INPUT,
               "bed_file '%s': the file's box is %c in [%g, %g] m, this run's is [%g, %g] m: set domain_l%c to %g m, or use a "
               "bed written for this box",
               path.c_str(), axis[k], flo[k], fhi[k], box.lo[k], box.hi[k], axis[k], fhi[k] - flo[k]);
  // Overlapping particles would fly apart at the first step: pairs closer than (1 - tolerance) d are refused,
  // found with a cell list of cells >= d.
  {
    std::vector<long> ids;
    std::vector<std::array<double, 3>> xs;
    for (const auto &[id, p] : atoms) ids.push_back(id), xs.push_back({p.x[0], p.x[1], p.x[2]});
    const double d = cm.d, dmin = d * (1 - max_overlap);
    std::array<int, 3> nc;
    for (int k = 0; k < 3; ++k) nc[k] = std::clamp((int)std::floor(box.length(k) / d), 1, 1 << 10);
    auto cell = [&](int k, double x) {
      return std::clamp((int)((x - box.lo[k]) / box.length(k) * nc[k]), 0, nc[k] - 1);
    };
    std::map<long, std::vector<int>> cells; // sparse: a bed fills a small part of a tall box
    auto key = [&](int a, int b, int c) { return (long)a + (long)nc[0] * ((long)b + (long)nc[1] * c); };
    for (size_t i = 0; i < xs.size(); ++i) cells[key(cell(0, xs[i][0]), cell(1, xs[i][1]), cell(2, xs[i][2]))].push_back((int)i);
    std::string bad;
    int n_bad = 0;
    double worst = 0;
    for (size_t i = 0; i < xs.size(); ++i) {
      const int ci = cell(0, xs[i][0]), cj = cell(1, xs[i][1]), ck = cell(2, xs[i][2]);
      for (int dk = -1; dk <= 1; ++dk)
        for (int dj = -1; dj <= 1; ++dj)
          for (int di = -1; di <= 1; ++di) {
            const int a = ci + di, b = cj + dj, c = ck + dk;
            if (a < 0 || b < 0 || c < 0 || a >= nc[0] || b >= nc[1] || c >= nc[2]) continue;
            auto it = cells.find(key(a, b, c));
            if (it == cells.end()) continue;
            for (int j : it->second) {
              if (j <= (int)i) continue;
              double r2 = 0;
              for (int k = 0; k < 3; ++k) r2 += (xs[i][k] - xs[j][k]) * (xs[i][k] - xs[j][k]);
              if (r2 >= dmin * dmin) continue;
              const double ov = 1 - std::sqrt(r2) / d;
              worst = std::max(worst, ov);
              if (++n_bad <= 3) {
                char b2[256];
                std::snprintf(b2, sizeof b2, "%s%ld (line %ld) and %ld (line %ld) overlap by %.3g d", bad.empty() ? "" : "; ",
                              ids[i], atom_line[ids[i]], ids[j], atom_line[ids[j]], ov);
                bad += b2;
              }
            }
          }
    }
    PetscCheck(n_bad == 0, comm, PETSC_ERR_USER_INPUT,
               "bed_file '%s': %d pair%s of particles overlap by more than bed_overlap_tolerance (%g d; the largest %.3g d): "
               "particles %s. Such a bed blows apart at the first step: settle it again, or raise "
               "bed_overlap_tolerance if the overlaps are a soft contact's",
               path.c_str(), n_bad, n_bad > 1 ? "s" : "", max_overlap, worst, bad.c_str());
  }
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

} // namespace fb::dem
