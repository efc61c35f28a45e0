// fluidbed-test: ranks=1 timeout=60 labels=mixing
// The pressure-fluctuation analysis (docs/bubbles.md): Welch's spectrum of a synthetic bed pressure drop of known
// frequency and amplitude plus white noise, sampled like a run's flow steps, gives the frequency within one bin and
// the standard deviation within a tolerance derived below; the series file in the format of pressure_log.cpp is
// read, cut to the analysed period and checked (malformed files stop with the line that is wrong).
#include "fluidbed/analysis/pressure_spectrum.hpp"

#include "fluidbed/io/pressure_log.hpp"
#include "test_util.hpp"

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <random>

using namespace fb::io;
using namespace fb::analysis;

namespace {

// dp(t) = P0 + a sin(2 pi f0 t + phi) + Gaussian noise of standard deviation sigma, every dt.
struct Signal {
  double P0 = 42.0, a = 5.0, f0 = 3.3, phi = 0.4, sigma = 2.0, dt = 1e-4;
  std::vector<double> t, x;
  void make(double t_begin, double t_end, uint64_t seed = 5) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n(0.0, sigma);
    t.clear(), x.clear();
    for (int64_t i = 1;; ++i) {
      const double ti = i * dt;
      if (ti > t_end + 1e-12) break;
      const double noise = n(rng);
      if (ti < t_begin - 1e-12) continue;
      t.push_back(ti);
      x.push_back(P0 + a * std::sin(2 * M_PI * f0 * ti + phi) + noise);
    }
  }
  // The file a coupled run writes (pressure_log.cpp), with two probe columns; before t_start_up the signal is a
  // start-up transient (a large ramp) that the analysis must leave out.
  std::string write(const std::string &dir, double t_start_up) const {
    const std::string path = dir + "/" + kPressureSeriesFile;
    std::FILE *f = std::fopen(path.c_str(), "w");
    std::fprintf(f, "# fluidbed pressure series: one row per flow step; pressures are gauge (p - p_top)\n");
    std::fprintf(f, "t [s],dp_bed [Pa],p(z=0.001 m) [Pa],p(z=0.02 m) [Pa]\n");
    for (int64_t i = 1; i * dt < t_start_up - 1e-12; ++i)
      std::fprintf(f, "%.10g,%.7e,%.7e,%.7e\n", i * dt, 1000.0 * i * dt, 1.0, 0.0);
    for (size_t i = 0; i < t.size(); ++i) std::fprintf(f, "%.10g,%.7e,%.7e,%.7e\n", t[i], x[i], x[i], 0.0);
    std::fclose(f);
    return path;
  }
};

std::string temp_dir() {
  char buf[] = "/tmp/fluidbed_pspec_XXXXXX";
  return mkdtemp(buf) ? std::string(buf) : std::string();
}

} // namespace

TEST(PressureSpectrum, WelchFindsTheFrequencyAndTheAmplitude) {
  Signal s;
  s.make(1.0, 9.0); // 8 s at 10 kHz: 80,000 samples
  const double fs = 1.0 / s.dt;
  const int L = 20000; // 2 s segments: 7 with 50 % overlap; zero-padded to 32768, bin fs/nfft = 0.305 Hz
  const auto W = spectrum::welch(s.x, fs, L);
  ASSERT_EQ(W.nfft, 32768);
  EXPECT_EQ(W.segments, 7);
  EXPECT_NEAR(W.df, fs / 32768, 1e-12);
  size_t best = 1;
  for (size_t k = 1; k < W.psd.size(); ++k)
    if (W.psd[k] > W.psd[best]) best = k;
  // Frequency within one bin of the grid.
  EXPECT_LE(std::fabs(W.f[best] - s.f0), W.df) << W.f[best];
  // Amplitude from the spectrum: the power within +-4 Hann main-lobe half-widths (fs/L each; the lobe holds
  // > 99.9 % of a sinusoid's power there) is a^2/2 plus the noise in that band, sigma^2 * (8 fs/L) / (fs/2) =
  // 0.0032 sigma^2 = 0.013 Pa^2 of 12.5: so a = sqrt(2 P) within 1 % (the noise's own scatter in the band, 7
  // segments of ~13 independent bins, is smaller still).
  double P = 0;
  for (size_t k = 0; k < W.psd.size(); ++k)
    if (std::fabs(W.f[k] - s.f0) <= 4 * fs / L) P += W.psd[k] * W.df;
  EXPECT_NEAR(std::sqrt(2 * P), s.a, 0.01 * s.a);
  // Total power: sum psd df is the windowed segments' mean square, the variance a^2/2 + sigma^2 = 16.5 Pa^2 up to
  // the sinusoid's windowed mean over 6.6 periods (< 1 %) and the noise estimate's scatter (< 1 %): 3 %.
  double total = 0;
  for (double p : W.psd) total += p * W.df;
  EXPECT_NEAR(total, s.a * s.a / 2 + s.sigma * s.sigma, 0.03 * 16.5);
}

TEST(PressureSpectrum, RunSeriesOverTheAnalysedPeriod) {
  const std::string dir = temp_dir();
  ASSERT_FALSE(dir.empty());
  Signal s;
  s.make(0.5, 9.0);
  s.write(dir, 0.5); // 0 .. 0.5 s: a start-up ramp of 500 Pa, outside the period
  spectrum::Options opt; // default segment: min(2 s, period / 4) = 2 s
  spectrum::RunSpectrum r;
  r.label = "synthetic", r.gas_pressure = "100000";
  ASSERT_EQ(spectrum::analyse_run(PETSC_COMM_WORLD, dir, opt, 1.0, 9.0, &r), 0);
  EXPECT_TRUE(r.has_series);
  ASSERT_TRUE(r.has_spectrum) << r.note;
  EXPECT_EQ(r.label, "synthetic");
  EXPECT_EQ(r.n_samples, 80001); // t = 1.0000 .. 9.0000 s inclusive
  EXPECT_NEAR(r.t_first, 1.0, 1e-9);
  EXPECT_NEAR(r.dt, 1e-4, 1e-12);
  EXPECT_FALSE(r.resampled);
  EXPECT_NEAR(r.segment_length, 2.0, 1e-12);
  EXPECT_LE(std::fabs(r.f_dominant - s.f0), r.welch.df);
  // Standard deviation: expected sqrt(a^2/2 + sigma^2) = 4.062 Pa. Its sample estimate over N = 80,001 samples
  // deviates in the variance by (i) the sinusoid's mean square over 26.4 periods, at most a^2 / (4 pi f0 T) =
  // 0.075 Pa^2, (ii) the noise variance's scatter, 4 sd = 4 sigma^2 sqrt(2/N) = 0.08 Pa^2, (iii) the cross term
  // 2 mean(a sin * noise), 4 sd = 4 sqrt(2 a^2 sigma^2 / N) = 0.063 Pa^2: 0.22 of 16.5 Pa^2, 0.7 % in the std.
  const double expect_std = std::sqrt(s.a * s.a / 2 + s.sigma * s.sigma);
  EXPECT_NEAR(r.dp_std, expect_std, 0.01 * expect_std);
  EXPECT_NEAR(r.dp_mean, s.P0, 0.05); // 4 sd of the noise mean plus the sinusoid's partial period
  ASSERT_EQ(spectrum::write_run_csv(PETSC_COMM_WORLD, r, dir + "/out"), 0);
  ASSERT_EQ(spectrum::write_summary_csv(PETSC_COMM_WORLD, {r}, dir + "/out"), 0);
  std::ifstream in(dir + "/out/pressure_spectrum_synthetic.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "f,psd");
  std::ifstream sm(dir + "/out/pressure_summary.csv");
  std::getline(sm, line);
  EXPECT_EQ(line.rfind("label,run,gas_pressure,t_start,t_end,n_samples,dt,resampled,dp_mean,dp_std,", 0), 0u);
  std::getline(sm, line);
  EXPECT_EQ(line.rfind("synthetic,", 0), 0u);
  EXPECT_NE(line.find(",100000,"), std::string::npos);
  int rc = std::system(("rm -rf " + dir).c_str());
  (void)rc;
}

TEST(PressureSpectrum, NonUniformSamplingIsResampled) {
  // A restart with another flow step: 1e-4 s, then 2e-4 s. The spectrum is computed on the median spacing.
  const std::string dir = temp_dir();
  ASSERT_FALSE(dir.empty());
  Signal s;
  s.sigma = 0;
  s.make(0.0, 4.0);
  Signal coarse = s;
  coarse.dt = 2e-4;
  coarse.make(4.0 + 2e-4, 8.0);
  s.t.insert(s.t.end(), coarse.t.begin(), coarse.t.end());
  s.x.insert(s.x.end(), coarse.x.begin(), coarse.x.end());
  s.write(dir, 0.0);
  spectrum::RunSpectrum r;
  ASSERT_EQ(spectrum::analyse_run(PETSC_COMM_WORLD, dir, spectrum::Options(), 0.5, 8.0, &r), 0);
  EXPECT_TRUE(r.resampled);
  EXPECT_NE(r.note.find("resampled"), std::string::npos);
  EXPECT_LE(std::fabs(r.f_dominant - s.f0), r.welch.df);
  EXPECT_NEAR(r.dp_std, s.a / std::sqrt(2.0), 0.01 * s.a);
  int rc = std::system(("rm -rf " + dir).c_str());
  (void)rc;
}

TEST(PressureSpectrum, MissingAndMalformedFiles) {
  const std::string dir = temp_dir();
  ASSERT_FALSE(dir.empty());
  spectrum::RunSpectrum r;
  ASSERT_EQ(spectrum::analyse_run(PETSC_COMM_WORLD, dir, spectrum::Options(), 0, 1, &r), 0); // not an error
  EXPECT_FALSE(r.has_series);
  EXPECT_NE(r.note.find("no pressure_series.csv"), std::string::npos);
  auto write = [&](const std::string &text) {
    std::ofstream f(dir + "/" + kPressureSeriesFile);
    f << text;
  };
  spectrum::Series ser;
  write("# c\nt [s],dp_bed [Pa],p [Pa]\n0.1,1,2\n0.1,1,2\n");
  EXPECT_NE(spectrum::read_series(dir + "/pressure_series.csv", &ser).find("line 4: time 0.1 s does not follow"),
            std::string::npos);
  write("t [s],dp_bed [Pa],p [Pa]\n0.1,1,2\n0.2,1\n");
  EXPECT_NE(spectrum::read_series(dir + "/pressure_series.csv", &ser).find("line 3: 2 fields where the header has 3"),
            std::string::npos);
  write("t [s],dp_bed [Pa]\n0.1,abc\n");
  EXPECT_NE(spectrum::read_series(dir + "/pressure_series.csv", &ser).find("field 2 ('abc') is not a finite number"),
            std::string::npos);
  write("time,pressure\n0.1,1\n");
  EXPECT_NE(spectrum::read_series(dir + "/pressure_series.csv", &ser).find("expected the header"), std::string::npos);
  EXPECT_NE(fb::testing::expect_petsc_error(
                [&] { return spectrum::analyse_run(PETSC_COMM_WORLD, dir, spectrum::Options(), 0, 1, &r); }),
            0);
  EXPECT_NE(fb::testing::last_error_message().find("expected the header"), std::string::npos);
  write("t [s],dp_bed [Pa],p(z=1 m) [Pa]\n0.1,1,2\n0.2,3,4\n");
  ASSERT_EQ(spectrum::read_series(dir + "/pressure_series.csv", &ser), "");
  EXPECT_EQ(ser.names, std::vector<std::string>{"p(z=1 m) [Pa]"});
  EXPECT_EQ(ser.dp, (std::vector<double>{1, 3}));
  EXPECT_EQ(ser.probes[0], (std::vector<double>{2, 4}));
  ASSERT_EQ(spectrum::analyse_run(PETSC_COMM_WORLD, dir, spectrum::Options(), 0, 1, &r), 0); // too short: a note
  EXPECT_FALSE(r.has_spectrum);
  EXPECT_NE(r.note.find("rows in the analysed period"), std::string::npos);
  int rc = std::system(("rm -rf " + dir).c_str());
  (void)rc;
}
