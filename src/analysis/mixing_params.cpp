// fluidbed-mixing's options as Params declarations (mixing_params.hpp). The names, defaults and meanings are those
// of the PetscOptions* blocks they replace; the ranges are the checks those blocks made by hand.
#include "fluidbed/analysis/mixing_params.hpp"

#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <utility>
#include <vector>

namespace fb::analysis {

namespace {

// "1.5,3" -> {1.5, 3}; false with *bad the first item that is not a finite number.
bool real_list(const std::string &text, std::vector<double> *out, std::string *bad) {
  out->clear();
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    char *end = nullptr;
    errno = 0;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end == item.c_str() || *end != 0 || !std::isfinite(v) || errno == ERANGE) {
      *bad = item;
      return false;
    }
    out->push_back(v);
  }
  return true;
}

} // namespace

std::string default_tools_dir() {
  // Installed: PREFIX/bin/fluidbed-mixing beside PREFIX/share/fluidbed/tools (CMakeLists.txt's install rules).
  char exe[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n > 0) {
    exe[n] = 0;
    std::string dir(exe);
    dir = dir.substr(0, dir.rfind('/')); // PREFIX/bin
    const auto up = dir.rfind('/');
    if (up != std::string::npos) {
      const std::string tools = dir.substr(0, up) + "/" FLUIDBED_INSTALL_DATADIR "/fluidbed/tools";
      if (access((tools + "/plot_mixing.py").c_str(), R_OK) == 0) return tools;
    }
  }
  return std::string(FLUIDBED_SOURCE_DIR) + "/tools"; // the build tree: the scripts of the source it was built from
}

void MixingParams::declare(Params &P) {
  const mixing::Options d; // the defaults
  P.real("mixing_window_length", "s",
         "Analysis window length (default 0: the paper's 2 s, or 20% of a shorter run)", d.windows.length,
         Range::nonnegative()); // 0 and -1 below: the automatic values, which can be typed too
  P.real("mixing_window_start", "s", "Start of the first window (default -1: 1 s, or 10% into a shorter run)",
         d.windows.start, Range::nonnegative().or_exactly(-1));
  P.real("mixing_window_stride", "s", "Time between window starts (default 0: 1 s, or 10% of a shorter run)",
         d.windows.stride, Range::nonnegative());
  P.integer("mixing_windows", "-",
            "Maximum number of windows (default 0: 8 with the default windows, else all that fit)",
            d.windows.max_count, Range::at_least(0));
  P.text("mixing_directions", "-", "Directions to analyse, a comma list of x, y, z", std::string("x,y,z"));
  P.text("mixing_out", "path", "Output directory for CSV and PNG files", d.out_dir);
  P.integer("mixing_pdf_bins", "bins", "Bins of the porosity PDF over [0, 1]", d.pdf_bins,
            Range::closed(1, mixing::kMaxPdfBins)); // why the cap: kMaxPdfBins
  P.choice("mixing_pdf_mode",
           "Porosity PDF samples: every cell of every snapshot (instantaneous, the paper's Fig. 2) or each cell's "
           "time average (cell_mean)",
           {"instantaneous", "cell_mean"}, std::string(d.pdf_cell_mean ? "cell_mean" : "instantaneous"));
  P.flag("mixing_plot", "Run the plotting scripts (tools/plot_mixing.py, plot_bubbles.py, plot_pictures.py)",
         d.plot);
  // the default is where the script is, so that -help shows which one runs
  P.text("mixing_plot_script", "path",
         "Plotting script; the charts of the bubbles and pictures come from the scripts beside it",
         d.plot_script.empty() ? default_tools_dir() + "/plot_mixing.py" : d.plot_script);
  P.text("mixing_python", "path", "Python interpreter with matplotlib (default: /usr/bin/python3, else python3)",
         d.python);
  // bubbles, pressure fluctuations, pictures (bed_analysis.hpp, docs/bubbles.md)
  P.flag("mixing_bubbles", "Detect and track bubbles in the porosity fields", d.bubbles.enabled);
  P.real("mixing_bubble_threshold", "-", "A cell is in a bubble when its porosity exceeds this (e.g. 0.8)",
         d.bubbles.threshold, Range::open(0.0, 1.0));
  P.integer("mixing_bubble_min_cells", "cells", "Smallest region counted as a bubble", (long)d.bubbles.min_cells,
            Range::at_least(1));
  P.real("mixing_bubble_search_radius", "m",
         "Tracking: largest centroid displacement between snapshots (default 0: the previous bubble's equivalent "
         "diameter)",
         d.bubbles.search_radius, Range::positive());
  P.flag("mixing_pressure", "Standard deviation and Welch spectrum of the bed pressure drop (pressure_series.csv)",
         d.spectrum.enabled);
  P.real("mixing_pressure_segment", "s",
         "Welch segment length (default 0: 2 s, or a quarter of a shorter analysed period)", d.spectrum.segment,
         Range::positive());
  P.flag("mixing_pictures", "Slice pictures of the paper's Figs. 1 and 3", d.pictures.enabled);
  P.text("mixing_picture_times", "s",
         "Fig. 1: times of the slice pictures, a comma list (default: the middle of the analysed period)",
         std::string(""));
  P.integer("mixing_picture_window", "-", "Fig. 3: the analysis window (0 = the first)", d.pictures.window,
            Range::nonnegative());
  P.text("mixing_picture_window_times", "s",
         "Fig. 3: times from the window start, a comma list (default: 0, L/8, L/4, L/2, L)", std::string(""));
  P.real("mixing_picture_diameter", "m",
         "Disc diameter of the particles in the pictures (default 0: the case's dem_diameter)", d.pictures.diameter,
         Range::positive());
  P.passthrough("mixing_fit_", "the fit's TAO solver (default -mixing_fit_tao_type brgn)");
}

PetscErrorCode MixingParams::parse(MPI_Comm comm, const Params &P, mixing::Options *opt) {
  PetscFunctionBeginUser;
  opt->windows.length = P.get_real("mixing_window_length");
  opt->windows.start = P.get_real("mixing_window_start");
  opt->windows.stride = P.get_real("mixing_window_stride");
  opt->windows.max_count = (int)P.get_int("mixing_windows");
  {
    opt->directions = {false, false, false};
    std::stringstream ss(P.get_text("mixing_directions"));
    for (std::string item; std::getline(ss, item, ',');) {
      int d = item == "x" || item == "0" ? 0 : item == "y" || item == "1" ? 1 : item == "z" || item == "2" ? 2 : -1;
      PetscCheck(d >= 0, comm, PETSC_ERR_USER_INPUT,
                 "-mixing_directions: unknown direction '%s'; give a comma list of x, y, z", item.c_str());
      opt->directions[d] = true;
    }
  }
  opt->out_dir = P.get_text("mixing_out");
  opt->pdf_bins = (int)P.get_int("mixing_pdf_bins");
  opt->pdf_cell_mean = P.get_choice("mixing_pdf_mode") == "cell_mean";
  opt->plot = P.get_flag("mixing_plot");
  opt->plot_script = P.get_text("mixing_plot_script");
  opt->python = P.get_text("mixing_python");

  opt->bubbles.enabled = P.get_flag("mixing_bubbles");
  opt->bubbles.threshold = P.get_real("mixing_bubble_threshold");
  opt->bubbles.min_cells = P.get_int("mixing_bubble_min_cells");
  opt->bubbles.search_radius = P.get_real("mixing_bubble_search_radius");
  opt->spectrum.enabled = P.get_flag("mixing_pressure");
  opt->spectrum.segment = P.get_real("mixing_pressure_segment");
  opt->pictures.enabled = P.get_flag("mixing_pictures");
  const std::pair<const char *, std::string> lists[] = {{"mixing_picture_times", P.get_text("mixing_picture_times")},
                                                        {"mixing_picture_window_times",
                                                         P.get_text("mixing_picture_window_times")}};
  for (const auto &[name, text] : lists) {
    auto &dst = std::string(name) == "mixing_picture_times" ? opt->pictures.times : opt->pictures.window_times;
    std::string bad;
    PetscCheck(real_list(text, &dst, &bad), comm, PETSC_ERR_USER_INPUT,
               "-%s: '%s' is not a time; give a comma list of times [s], e.g. -%s 1,2.5", name, bad.c_str(), name);
    for (double x : dst) PetscCheck(x >= 0, comm, PETSC_ERR_USER_INPUT, "-%s: time %g is negative", name, x);
  }
  opt->pictures.window = (int)P.get_int("mixing_picture_window");
  opt->pictures.diameter = P.get_real("mixing_picture_diameter");
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::analysis
