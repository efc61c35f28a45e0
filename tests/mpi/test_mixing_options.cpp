// fluidbed-test: ranks=1,2 timeout=60 labels=io
// fluidbed-mixing's options are Params declarations (analysis/mixing_params.hpp), like the solver's case keys:
// without options they give the analysis the defaults it always had, every option still arrives, a misspelt
// option is refused naming the one it resembles, a value out of range naming the range, and -help lists them
// with their units and ranges.
#include <gtest/gtest.h>

#include <string>

#include "fluidbed/analysis/mixing.hpp"
#include "fluidbed/analysis/mixing_params.hpp"
#include "test_util.hpp"

using namespace fb::analysis::mixing;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;
using fb::testing::ScopedOptions;

namespace {

// options_from_command_line with `options` in the database and "fluidbed-mixing runA" as argv
PetscErrorCode parse(const std::string &options, Options *o) {
  ScopedOptions so(options);
  char prog[] = "fluidbed-mixing", dir[] = "runA";
  char *argv[] = {prog, dir, nullptr};
  return options_from_command_line(PETSC_COMM_WORLD, 2, argv, o);
}

std::string error_of(const std::string &options) {
  Options o;
  const PetscErrorCode ierr = expect_petsc_error([&] { return parse(options, &o); });
  return ierr ? last_error_message() : std::string("(no error)");
}

} // namespace

TEST(MixingOptions, NoOptionsGiveTheDefaults) {
  const Options d;
  Options o;
  ASSERT_EQ(parse("", &o), 0);
  EXPECT_EQ(o.runs, std::vector<std::string>{"runA"});
  EXPECT_EQ(o.out_dir, d.out_dir);
  EXPECT_EQ(o.windows.length, d.windows.length);
  EXPECT_EQ(o.windows.start, d.windows.start);
  EXPECT_EQ(o.windows.stride, d.windows.stride);
  EXPECT_EQ(o.windows.max_count, d.windows.max_count);
  EXPECT_EQ(o.directions, d.directions);
  EXPECT_EQ(o.pdf_bins, d.pdf_bins);
  EXPECT_EQ(o.pdf_cell_mean, d.pdf_cell_mean);
  EXPECT_EQ(o.plot, d.plot);
  EXPECT_EQ(o.python, d.python);
  EXPECT_EQ(o.plot_script, fb::analysis::default_tools_dir() + "/plot_mixing.py");
  EXPECT_EQ(o.bubbles.enabled, d.bubbles.enabled);
  EXPECT_EQ(o.bubbles.threshold, d.bubbles.threshold);
  EXPECT_EQ(o.bubbles.min_cells, d.bubbles.min_cells);
  EXPECT_EQ(o.bubbles.search_radius, d.bubbles.search_radius);
  EXPECT_EQ(o.spectrum.enabled, d.spectrum.enabled);
  EXPECT_EQ(o.spectrum.segment, d.spectrum.segment);
  EXPECT_EQ(o.pictures.enabled, d.pictures.enabled);
  EXPECT_EQ(o.pictures.times, d.pictures.times);
  EXPECT_EQ(o.pictures.window, d.pictures.window);
  EXPECT_EQ(o.pictures.window_times, d.pictures.window_times);
  EXPECT_EQ(o.pictures.diameter, d.pictures.diameter);
}

TEST(MixingOptions, EveryOptionArrives) {
  Options o;
  ASSERT_EQ(parse("-mixing_window_length 1.5 -mixing_window_start 0.5 -mixing_window_stride 0.25 -mixing_windows 3 "
                  "-mixing_directions z,x -mixing_out res -mixing_pdf_bins 20 -mixing_pdf_mode cell_mean "
                  "-mixing_plot false -mixing_plot_script /p/plot.py -mixing_python /usr/bin/py "
                  "-mixing_bubbles no -mixing_bubble_threshold 0.7 -mixing_bubble_min_cells 4 "
                  "-mixing_bubble_search_radius 0.002 -mixing_pressure 0 -mixing_pressure_segment 0.5 "
                  "-mixing_pictures false -mixing_picture_times 1,2.5 -mixing_picture_window 2 "
                  "-mixing_picture_window_times 0,0.25 -mixing_picture_diameter 0.001 -mixing_fit_tao_type blmvm",
                  &o),
            0);
  EXPECT_EQ(o.windows.length, 1.5);
  EXPECT_EQ(o.windows.start, 0.5);
  EXPECT_EQ(o.windows.stride, 0.25);
  EXPECT_EQ(o.windows.max_count, 3);
  EXPECT_EQ(o.directions, (std::array<bool, 3>{true, false, true}));
  EXPECT_EQ(o.out_dir, "res");
  EXPECT_EQ(o.pdf_bins, 20);
  EXPECT_TRUE(o.pdf_cell_mean);
  EXPECT_FALSE(o.plot);
  EXPECT_EQ(o.plot_script, "/p/plot.py");
  EXPECT_EQ(o.python, "/usr/bin/py");
  EXPECT_FALSE(o.bubbles.enabled);
  EXPECT_EQ(o.bubbles.threshold, 0.7);
  EXPECT_EQ(o.bubbles.min_cells, 4);
  EXPECT_EQ(o.bubbles.search_radius, 0.002);
  EXPECT_FALSE(o.spectrum.enabled);
  EXPECT_EQ(o.spectrum.segment, 0.5);
  EXPECT_FALSE(o.pictures.enabled);
  EXPECT_EQ(o.pictures.times, (std::vector<double>{1, 2.5}));
  EXPECT_EQ(o.pictures.window, 2);
  EXPECT_EQ(o.pictures.window_times, (std::vector<double>{0, 0.25}));
  EXPECT_EQ(o.pictures.diameter, 0.001);
}

TEST(MixingOptions, AMisspeltOptionNamesTheOneItResembles) {
  const std::string m = error_of("-mixing_windwos 3");
  EXPECT_NE(m.find("unknown option(s) -mixing_windwos (did you mean -mixing_windows: Maximum number of windows"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("fluidbed-mixing -help lists the -mixing_* options"), std::string::npos) << m;
  // two at once, one line; one nothing resembles has no suggestion
  const std::string two = error_of("-mixing_bubble_treshold 0.7 -mixing_frobnicate 1");
  EXPECT_NE(two.find("-mixing_bubble_treshold (did you mean -mixing_bubble_threshold"), std::string::npos) << two;
  EXPECT_NE(two.find("-mixing_frobnicate"), std::string::npos) << two;
  EXPECT_EQ(two.find("-mixing_frobnicate (did you mean"), std::string::npos) << two;
}

// An option outside -mixing_* that nothing reads was ignored without a word (the analysis ran on): a misspelt
// PETSc option, or one of another program's.
TEST(MixingOptions, AnOptionNothingReadsIsRefused) {
  std::string m = error_of("-ksp_monitr");
  EXPECT_NE(m.find("option -ksp_monitr (on the command line) is not read by anything in this run. Did you mean "
                   "-ksp_monitor?"),
            std::string::npos)
      << m;
  m = error_of("-bogus 1");
  EXPECT_NE(m.find("option -bogus 1 (on the command line) is not read by anything"), std::string::npos) << m;
  EXPECT_EQ(error_of("-log_view -mixing_windows 3"), "(no error)"); // PETSc's own are read at the end
  // the fit's solver options are read later, at the first fit: the first check leaves them, the second does not
  Options o;
  {
    ScopedOptions so("-mixing_fit_tao_max_it 50");
    char prog[] = "fluidbed-mixing", dir[] = "runA";
    char *argv[] = {prog, dir, nullptr};
    EXPECT_EQ(options_from_command_line(PETSC_COMM_WORLD, 2, argv, &o), 0);
    const PetscErrorCode ierr = expect_petsc_error([&] { return check_unused_options(PETSC_COMM_WORLD, true); });
    EXPECT_NE(ierr, 0);
    EXPECT_NE(last_error_message().find("option -mixing_fit_tao_max_it 50 (on the command line) is not read"),
              std::string::npos)
        << last_error_message();
  }
  EXPECT_EQ(o.runs, std::vector<std::string>{"runA"});
}

TEST(MixingOptions, AValueOutOfRangeNamesTheRange) {
  std::string m = error_of("-mixing_bubble_threshold 1.5");
  EXPECT_NE(m.find("-mixing_bubble_threshold 1.5 is out of range: it must satisfy 0 < mixing_bubble_threshold < 1"),
            std::string::npos)
      << m;
  m = error_of("-mixing_windows -1");
  EXPECT_NE(m.find("-mixing_windows -1 is out of range: it must satisfy 0 <= mixing_windows"),
            std::string::npos)
      << m;
  // the automatic values the help names can be typed as well (a script passing the defaults on): nothing else
  // between them and the range
  EXPECT_EQ(error_of("-mixing_windows 0 -mixing_window_start -1 -mixing_window_length 0 -mixing_window_stride 0"),
            "(no error)");
  m = error_of("-mixing_window_start -0.5");
  EXPECT_NE(m.find("-mixing_window_start -0.5 is out of range: it must satisfy mixing_window_start = -1 or 0 <= "
                   "mixing_window_start"),
            std::string::npos)
      << m;
  // a whole number beyond 32 bits is refused as typed, not wrapped (4294967306 bins ran with 10), against the
  // key's own range (at most 100000 bins) when that is the tighter bound, and against 32 bits for a key without one
  m = error_of("-mixing_pdf_bins 4294967306");
  EXPECT_NE(m.find("-mixing_pdf_bins 4294967306 is out of range: it must satisfy 1 <= mixing_pdf_bins <= 100000"),
            std::string::npos)
      << m;
  m = error_of("-mixing_windows 4294967306");
  EXPECT_NE(m.find("-mixing_windows 4294967306 is out of range: at most 2147483647"), std::string::npos) << m;
  m = error_of("-mixing_window_length -2");
  EXPECT_NE(m.find("-mixing_window_length -2 is out of range: it must satisfy 0 <= mixing_window_length [s]"),
            std::string::npos)
      << m;
  // 2e9 bins asked for a 16-GB histogram before anything was read
  m = error_of("-mixing_pdf_bins 2000000000");
  EXPECT_NE(m.find("-mixing_pdf_bins 2000000000 is out of range: it must satisfy 1 <= mixing_pdf_bins <= 100000"),
            std::string::npos)
      << m;
  EXPECT_EQ(error_of("-mixing_pdf_bins 100000"), "(no error)");
  m = error_of("-mixing_pdf_mode mean");
  EXPECT_NE(m.find("-mixing_pdf_mode 'mean' is not one of: instantaneous, cell_mean"), std::string::npos) << m;
  m = error_of("-mixing_picture_times 1,x");
  EXPECT_NE(m.find("-mixing_picture_times: 'x' is not a time"), std::string::npos) << m;
  m = error_of("-mixing_picture_window_times 0,-1");
  EXPECT_NE(m.find("-mixing_picture_window_times: time -1"), std::string::npos) << m;
  // the messages speak of options: fluidbed-mixing reads no case file
  EXPECT_EQ(m.find("case file"), std::string::npos) << m;
}

TEST(MixingOptions, HelpListsThemWithUnitsAndRanges) {
  if (fb::testing::comm_size() != 1) GTEST_SKIP() << "runs the executable itself, once";
  const auto o = fb::testing::run_mpiexec(std::string(FLUIDBED_BIN_DIR) + "/fluidbed-mixing -help", 1);
  ASSERT_EQ(o.status, 0) << o.text;
  for (const char *want :
       {"fluidbed-mixing options -mixing_*", "-mixing_window_length <0. : 0.>: Analysis window length",
        "[s] (0 <= window_length)", "-mixing_windows <now 0 : formerly 0>", "(0 <= windows)",
        "-mixing_bubble_threshold <0.8 : 0.8>", "(0 < bubble_threshold < 1)", "-mixing_pdf_mode",
        "(one of: instantaneous cell_mean)", "-mixing_picture_diameter", "[m] (0 < picture_diameter)",
        "-mixing_plot_script <now "})
    EXPECT_NE(o.text.find(want), std::string::npos) << "expected '" << want << "' in:\n" << o.text;
  // the plotting script -help names is the one the build tree's executable runs
  EXPECT_NE(o.text.find(std::string(FLUIDBED_SOURCE_DIR) + "/tools/plot_mixing.py"), std::string::npos) << o.text;
}
