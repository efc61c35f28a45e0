#pragma once
// Pressure fluctuations of a run (docs/bubbles.md): the standard deviation of the bed pressure drop and its power
// spectrum (Welch: Hann windows, 50 % overlap), with the dominant frequency, over the analysed period. The signal
// is OUT/pressure_series.csv, written by coupled runs every flow step (pressure_log.hpp); the fluctuations of
// the bed pressure drop are the standard diagnostic of bubbling and of its change with pressure.
#include <petscsys.h>

#include "fluidbed/core/petsc_compat.hpp"

#include <cmath>
#include <string>
#include <vector>

namespace fb::analysis::spectrum {

struct Options {
  bool enabled = true;       // -mixing_pressure
  double segment = 0;        // -mixing_pressure_segment [s]; <= 0: min(2 s, period / 4)
};

// The columns of a pressure series: time, bed pressure drop, and the probe pressures (names from the header).
struct Series {
  std::vector<std::string> names; // header fields after t and dp_bed, e.g. "p(z=0.001875 m) [Pa]"
  std::vector<double> t, dp;
  std::vector<std::vector<double>> probes; // [probe][row]
};
// Reads a pressure_series.csv (rank-local): '#' comment lines, the header `t [s],dp_bed [Pa],...`, rows of as many
// numbers with strictly increasing t. Returns "" or what is wrong (file and line).
std::string read_series(const std::string &path, Series *s);

struct Welch {
  double fs = 0, df = 0;       // sampling and frequency-grid spacing [Hz]
  int segment = 0, nfft = 0;   // samples per segment, FFT length (segment zero-padded to a power of two)
  int segments = 0;            // number of averaged segments
  std::vector<double> f, psd;  // one-sided PSD [unit^2/Hz], f = k df, k = 0 .. nfft/2
};
// Welch's estimate of the one-sided power spectral density of x (sampled at fs): segments of `segment` samples
// with 50 % overlap, each with its mean removed and a periodic Hann window, zero-padded to nfft, |FFT|^2 scaled by
// 1 / (fs sum w^2) (doubled except at 0 and Nyquist) and averaged. Then sum(psd) df is the mean square of the
// windowed segments, the variance for a stationary signal. Needs segment >= 4 and x.size() >= segment.
Welch welch(const std::vector<double> &x, double fs, int segment);

struct RunSpectrum {
  std::string dir, label, gas_pressure, path;
  bool has_series = false, has_spectrum = false;
  std::string note;            // why a part is missing, or what was adjusted
  double t0 = 0, t1 = 0;       // analysed period (requested) and the samples' span inside it
  double t_first = NAN, t_last = NAN;
  int64_t n_samples = 0;
  double dt = NAN;             // sampling interval [s] (the median spacing; resampled when not uniform)
  bool resampled = false;
  double dp_mean = NAN, dp_std = NAN; // [Pa]; std: sample standard deviation (n - 1)
  double segment_length = NAN; // [s]
  Welch welch;
  double f_dominant = NAN, psd_dominant = NAN; // the PSD's maximum above f = 0
};
// The spectrum of OUT/pressure_series.csv of run directory dir over [t0, t1] (rank 0 computes, every rank returns
// the same). A missing file is not an error (note); a malformed one is.
PetscErrorCode analyse_run(MPI_Comm comm, const std::string &dir, const Options &opt, double t0, double t1,
                           RunSpectrum *out);
// out_dir/pressure_spectrum_<label>.csv (f, psd); nothing without a spectrum. Rank 0 writes.
PetscErrorCode write_run_csv(MPI_Comm comm, const RunSpectrum &r, const std::string &out_dir);
// out_dir/pressure_summary.csv, one row per run.
PetscErrorCode write_summary_csv(MPI_Comm comm, const std::vector<RunSpectrum> &runs, const std::string &out_dir);

} // namespace fb::analysis::spectrum
