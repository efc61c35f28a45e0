// Pressure fluctuations: reading OUT/pressure_series.csv, Welch's power spectrum of the bed pressure drop over the
// analysed period, per-run CSV and the summary over runs (docs/bubbles.md).
#include "fluidbed/analysis/pressure_spectrum.hpp"

#include "text.hpp"
#include "fluidbed/h5/h5.hpp"
#include "fluidbed/io/pressure_log.hpp"
#include "fluidbed/io/snapshot.hpp" // make_dirs

#include <algorithm>
#include <complex>
#include <cstdlib>
#include <fstream>
#include <numeric>
#include <sstream>

namespace fb::analysis::spectrum {

using namespace fb::io; // snapshots, h5, the id ranges

using namespace text;

namespace {
std::vector<std::string> split(const std::string &line) {
  std::vector<std::string> out;
  std::string item;
  std::stringstream ss(line);
  while (std::getline(ss, item, ',')) out.push_back(item);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}
bool parse_number(const std::string &s, double *v) {
  const char *b = s.c_str();
  char *e = nullptr;
  *v = std::strtod(b, &e);
  while (e && (*e == ' ' || *e == '\r')) ++e;
  return e != b && e && *e == 0 && std::isfinite(*v);
}
} // namespace

std::string read_series(const std::string &path, Series *s) {
  *s = Series();
  std::ifstream in(path);
  if (!in) return "cannot open '" + path + "'";
  std::string line;
  size_t columns = 0;
  int64_t lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    auto f = split(line);
    if (columns == 0) { // the header
      if (f.size() < 2 || f[0].rfind("t", 0) != 0 || f[1].rfind("dp_bed", 0) != 0)
        return "'" + path + "' line " + std::to_string(lineno) +
               ": expected the header 't [s],dp_bed [Pa],...' of a fluidbed pressure series, found '" + line + "'";
      columns = f.size();
      s->names.assign(f.begin() + 2, f.end());
      s->probes.assign(columns - 2, {});
      continue;
    }
    if (f.size() != columns)
      return "'" + path + "' line " + std::to_string(lineno) + ": " + std::to_string(f.size()) +
             " fields where the header has " + std::to_string(columns) + " (a truncated or mixed file?)";
    std::vector<double> row(columns);
    for (size_t c = 0; c < columns; ++c)
      if (!parse_number(f[c], &row[c]))
        return "'" + path + "' line " + std::to_string(lineno) + ": field " + std::to_string(c + 1) + " ('" + f[c] +
               "') is not a finite number";
    if (!s->t.empty() && !(row[0] > s->t.back()))
      return "'" + path + "' line " + std::to_string(lineno) + ": time " + fmt(row[0], "%.10g") +
             " s does not follow " + fmt(s->t.back(), "%.10g") +
             " s: rows must be in increasing time (two runs written into one directory?)";
    s->t.push_back(row[0]);
    s->dp.push_back(row[1]);
    for (size_t c = 2; c < columns; ++c) s->probes[c - 2].push_back(row[c]);
  }
  if (columns == 0) return "'" + path + "' has no header line 't [s],dp_bed [Pa],...'";
  return "";
}

namespace {
// In-place iterative radix-2 FFT (n a power of two).
void fft(std::vector<std::complex<double>> &a) {
  const size_t n = a.size();
  for (size_t i = 1, j = 0; i < n; ++i) {
    size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (size_t len = 2; len <= n; len <<= 1) {
    const double ang = -2.0 * M_PI / (double)len;
    const std::complex<double> wl(std::cos(ang), std::sin(ang));
    for (size_t i = 0; i < n; i += len) {
      std::complex<double> w(1.0, 0.0);
      for (size_t k = 0; k < len / 2; ++k) {
        const std::complex<double> u = a[i + k], v = a[i + k + len / 2] * w;
        a[i + k] = u + v, a[i + k + len / 2] = u - v;
        w *= wl;
      }
    }
  }
}
} // namespace

Welch welch(const std::vector<double> &x, double fs, int segment) {
  Welch W;
  W.fs = fs, W.segment = segment;
  if (segment < 4 || (int64_t)x.size() < segment || !(fs > 0)) return W;
  int nfft = 1;
  while (nfft < segment) nfft <<= 1;
  W.nfft = nfft, W.df = fs / nfft;
  std::vector<double> w(segment);
  double w2 = 0;
  for (int n = 0; n < segment; ++n) w2 += (w[n] = 0.5 - 0.5 * std::cos(2.0 * M_PI * n / segment)) * w[n];
  const int half = nfft / 2;
  W.psd.assign(half + 1, 0.0);
  std::vector<std::complex<double>> buf(nfft);
  const int64_t step = std::max(1, segment / 2);
  for (int64_t s0 = 0; s0 + segment <= (int64_t)x.size(); s0 += step) {
    double mean = 0;
    for (int n = 0; n < segment; ++n) mean += x[s0 + n];
    mean /= segment;
    std::fill(buf.begin(), buf.end(), std::complex<double>(0.0, 0.0));
    for (int n = 0; n < segment; ++n) buf[n] = (x[s0 + n] - mean) * w[n];
    fft(buf);
    for (int k = 0; k <= half; ++k) W.psd[k] += std::norm(buf[k]);
    ++W.segments;
  }
  const double scale = 1.0 / (fs * w2 * W.segments);
  W.f.resize(half + 1);
  for (int k = 0; k <= half; ++k) {
    W.f[k] = k * W.df;
    W.psd[k] *= scale * (k == 0 || k == half ? 1.0 : 2.0);
  }
  return W;
}

namespace {

// The computation on one rank: read, cut to the period, make uniform, std and spectrum.
std::string compute(const std::string &path, const Options &opt, RunSpectrum *r) {
  Series s;
  std::string err = read_series(path, &s);
  if (!err.empty()) return err;
  r->has_series = true;
  const double tol = 1e-9 * std::max(1.0, std::fabs(r->t1));
  std::vector<double> t, x;
  for (size_t i = 0; i < s.t.size(); ++i)
    if (s.t[i] >= r->t0 - tol && s.t[i] <= r->t1 + tol) t.push_back(s.t[i]), x.push_back(s.dp[i]);
  r->n_samples = (int64_t)t.size();
  if (t.size() < 8) {
    r->note = "the pressure series has " + std::to_string(t.size()) + " rows in the analysed period " +
              fmt(r->t0) + " .. " + fmt(r->t1) + " s: no statistics";
    return "";
  }
  r->t_first = t.front(), r->t_last = t.back();
  const double n = (double)x.size();
  r->dp_mean = std::accumulate(x.begin(), x.end(), 0.0) / n;
  double ss = 0;
  for (double v : x) ss += (v - r->dp_mean) * (v - r->dp_mean);
  r->dp_std = std::sqrt(ss / (n - 1));
  // A flow step is constant in a run, so the rows are uniform up to the printed digits of t; otherwise (a run
  // restarted with another flow step) the signal is interpolated linearly onto the median spacing.
  std::vector<double> d(t.size() - 1);
  for (size_t i = 1; i < t.size(); ++i) d[i - 1] = t[i] - t[i - 1];
  std::vector<double> sorted = d;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double dt = sorted[sorted.size() / 2];
  r->dt = dt;
  double worst = 0;
  for (double v : d) worst = std::max(worst, std::fabs(v - dt) / dt);
  std::vector<double> u;
  if (worst > 1e-3) {
    r->resampled = true;
    const int64_t m = (int64_t)std::floor((t.back() - t.front()) / dt + 1e-9) + 1;
    u.resize(m);
    size_t j = 0;
    for (int64_t k = 0; k < m; ++k) {
      const double tk = t.front() + k * dt;
      while (j + 2 < t.size() && t[j + 1] < tk) ++j;
      const double a = std::clamp((tk - t[j]) / (t[j + 1] - t[j]), 0.0, 1.0);
      u[k] = x[j] + a * (x[j + 1] - x[j]);
    }
    r->note = "sampling not uniform (spacing up to " + fmt(100 * worst, "%.2g") +
              " % off the median): resampled linearly at dt = " + fmt(dt) + " s for the spectrum";
  } else {
    u = x;
  }
  const double span = dt * (double)u.size();
  double seg = opt.segment > 0 ? opt.segment : std::min(2.0, span / 4);
  if (seg > span) {
    r->note += std::string(r->note.empty() ? "" : "; ") + "segment " + fmt(seg) + " s longer than the " + fmt(span) +
               " s of signal: one segment of the whole period";
    seg = span;
  }
  r->segment_length = seg;
  const int nseg = (int)std::min<double>(u.size(), std::llround(seg / dt));
  if (nseg < 16) {
    r->note += std::string(r->note.empty() ? "" : "; ") + "segment of " + std::to_string(nseg) +
               " samples is too short for a spectrum";
    return "";
  }
  r->welch = welch(u, 1.0 / dt, nseg);
  r->has_spectrum = r->welch.segments > 0;
  size_t best = 0;
  for (size_t k = 1; k < r->welch.psd.size(); ++k)
    if (best == 0 || r->welch.psd[k] > r->welch.psd[best]) best = k;
  if (best > 0) r->f_dominant = r->welch.f[best], r->psd_dominant = r->welch.psd[best];
  return "";
}

PetscErrorCode bcast_vector(MPI_Comm comm, std::vector<double> *v) {
  PetscFunctionBeginUser;
  int64_t n = (int64_t)v->size();
  PetscCallMPI(MPI_Bcast(&n, 1, MPI_INT64_T, 0, comm));
  v->resize(n);
  if (n) PetscCallMPI(MPI_Bcast(v->data(), (int)n, MPI_DOUBLE, 0, comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

PetscErrorCode analyse_run(MPI_Comm comm, const std::string &dir, const Options &opt, double t0, double t1,
                           RunSpectrum *out) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  const std::string label = out->label, gas = out->gas_pressure;
  *out = RunSpectrum();
  out->dir = dir, out->label = label, out->gas_pressure = gas, out->t0 = t0, out->t1 = t1;
  out->path = dir + "/" + kPressureSeriesFile;
  std::string err;
  int present = 0;
  if (rank == 0) {
    std::ifstream probe(out->path);
    present = probe.good();
    if (present) err = compute(out->path, opt, out);
    else
      out->note = "no " + std::string(kPressureSeriesFile) +
                  " in the run directory (a DEM-only run, or one written before the pressure series existed)";
  }
  PetscCall(bcast_string(comm, &err));
  PetscCheck(err.empty(), comm, PETSC_ERR_FILE_UNEXPECTED, "pressure series: %s", err.c_str());
  double v[16] = {(double)out->has_series, (double)out->has_spectrum, out->t_first, out->t_last,
                  (double)out->n_samples, out->dt, (double)out->resampled, out->dp_mean, out->dp_std,
                  out->segment_length, out->welch.fs, out->welch.df, (double)out->welch.segment,
                  (double)out->welch.nfft, (double)out->welch.segments, out->f_dominant};
  PetscCallMPI(MPI_Bcast(v, 16, MPI_DOUBLE, 0, comm));
  PetscCallMPI(MPI_Bcast(&out->psd_dominant, 1, MPI_DOUBLE, 0, comm));
  out->has_series = v[0] != 0, out->has_spectrum = v[1] != 0, out->t_first = v[2], out->t_last = v[3];
  out->n_samples = (int64_t)v[4], out->dt = v[5], out->resampled = v[6] != 0, out->dp_mean = v[7];
  out->dp_std = v[8], out->segment_length = v[9], out->welch.fs = v[10], out->welch.df = v[11];
  out->welch.segment = (int)v[12], out->welch.nfft = (int)v[13], out->welch.segments = (int)v[14];
  out->f_dominant = v[15];
  PetscCall(bcast_string(comm, &out->note));
  PetscCall(bcast_vector(comm, &out->welch.f));
  PetscCall(bcast_vector(comm, &out->welch.psd));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_run_csv(MPI_Comm comm, const RunSpectrum &r, const std::string &out_dir) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string err;
  if (rank == 0 && r.has_spectrum) {
    std::string s = "f,psd\n";
    for (size_t k = 0; k < r.welch.f.size(); ++k) s += num(r.welch.f[k]) + "," + num(r.welch.psd[k]) + "\n";
    err = io::make_dirs(out_dir);
    if (err.empty()) err = write_text(out_dir + "/pressure_spectrum_" + r.label + ".csv", s);
  }
  PetscCall(h5::collective_check(comm, err.empty(), "fluidbed-mixing output: " + err, PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_summary_csv(MPI_Comm comm, const std::vector<RunSpectrum> &runs, const std::string &out_dir) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  std::string err;
  if (rank == 0) {
    std::string s = "label,run,gas_pressure,t_start,t_end,n_samples,dt,resampled,dp_mean,dp_std,segment_length,"
                    "n_segments,nfft,df,f_dominant,psd_dominant,note\n";
    for (const auto &r : runs) {
      const bool sp = r.has_spectrum;
      s += csv(r.label) + "," + csv(r.dir) + "," + csv(r.gas_pressure) + "," + num(r.t_first) + "," + num(r.t_last) +
           "," + std::to_string(r.n_samples) + "," + num(r.dt) + "," + (r.resampled ? "1" : "0") + "," +
           num(r.dp_mean) + "," + num(r.dp_std) + "," + num(sp ? r.segment_length : NAN) + "," +
           std::to_string(sp ? r.welch.segments : 0) + "," + std::to_string(sp ? r.welch.nfft : 0) + "," +
           num(sp ? r.welch.df : NAN) + "," + num(r.f_dominant) + "," + num(r.psd_dominant) + "," + csv(r.note) +
           "\n";
    }
    err = io::make_dirs(out_dir);
    if (err.empty()) err = write_text(out_dir + "/pressure_summary.csv", s);
  }
  PetscCall(h5::collective_check(comm, err.empty(), "fluidbed-mixing output: " + err, PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::analysis::spectrum
