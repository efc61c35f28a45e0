// fluidbed-test: ranks=1 timeout=60 labels=input
// Params on its own (include/fluidbed/core/params.hpp), without a run: defaults, ranges and their boundaries,
// choices, required keys, did-you-mean for misspelt keys, the case file under the command line, and the messages
// that name the key and how to set it. The keys are a test section 't_' of our own, so nothing here depends on
// what the modules declare (tests/unit/test_case_input.cpp checks the real keys through whole runs).
#include <fstream>
#include <limits>
#include <string>

#include "fluidbed/core/params.hpp"
#include "run_case.hpp"
#include "test_util.hpp"

using fb::Params;
using fb::Range;
using fb::testing::expect_petsc_error;
using fb::testing::last_error_message;
using fb::testing::ScopedOptions;

namespace {

void declare(Params &P) {
  P.real("t_length", "m", "A length", 0.25, Range::positive());
  P.real("t_e", "-", "A restitution", 0.8, Range::open_closed(0.0, 1.0));
  P.integer("t_count", "-", "A count", 10, Range::at_least(1));
  P.flag("t_on", "A switch", false);
  P.choice("t_law", "A law", {"koch_hill", "gidaspow", "beetstra"}, std::string("koch_hill"));
  P.text("t_name", "-", "A name", std::string("bed"));
}

// Reads P with the options; returns "" or the error message. The options live only for this call.
std::string read_error(Params &P, const std::string &options, const std::string &case_file = "") {
  ScopedOptions opts(options);
  const PetscErrorCode ierr = expect_petsc_error([&]() -> PetscErrorCode {
    PetscFunctionBeginUser;
    if (!case_file.empty()) PetscCall(P.load_case_file(PETSC_COMM_WORLD, case_file));
    PetscCall(P.read(PETSC_COMM_WORLD));
    PetscFunctionReturn(PETSC_SUCCESS);
  });
  return ierr ? last_error_message() : std::string();
}

std::string write_case(const std::string &name, const std::string &text) {
  const std::string path = fb::testing::scratch_dir("params") + "/" + name;
  std::ofstream(path) << text;
  return path;
}

#define EXPECT_MENTIONS(msg, text) EXPECT_NE((msg).find(text), std::string::npos) << "message: " << (msg)

} // namespace

TEST(Params, DefaultsWhenNothingIsGiven) {
  Params P;
  declare(P);
  ASSERT_EQ(read_error(P, ""), "");
  EXPECT_EQ(P.get_real("t_length"), 0.25);
  EXPECT_EQ(P.get_real("t_e"), 0.8);
  EXPECT_EQ(P.get_int("t_count"), 10);
  EXPECT_FALSE(P.get_flag("t_on"));
  EXPECT_EQ(P.get_choice("t_law"), "koch_hill");
  EXPECT_EQ(P.get_text("t_name"), "bed");
  for (const char *k : {"t_length", "t_e", "t_count", "t_on", "t_law", "t_name"}) EXPECT_FALSE(P.is_set(k)) << k;
  EXPECT_TRUE(P.is_declared("t_law"));
  EXPECT_FALSE(P.is_declared("t_lwa"));
  // the values in declaration order, as the output attributes and the run log list them
  const auto all = P.values_as_text();
  ASSERT_EQ(all.size(), 6u);
  EXPECT_EQ(all[0].first, "t_length");
  EXPECT_EQ(all[2], std::make_pair(std::string("t_count"), std::string("10")));
  EXPECT_EQ(all[5].first, "t_name");
}

TEST(Params, GivenValuesAreReadAndMarkedSet) {
  Params P;
  declare(P);
  ASSERT_EQ(read_error(P, "-t_length 1.5e-3 -t_count 7 -t_on -t_law beetstra -t_name column"), "");
  EXPECT_EQ(P.get_real("t_length"), 1.5e-3);
  EXPECT_EQ(P.get_int("t_count"), 7);
  EXPECT_TRUE(P.get_flag("t_on")); // a bare flag is true
  EXPECT_EQ(P.get_choice("t_law"), "beetstra");
  EXPECT_EQ(P.get_text("t_name"), "column");
  EXPECT_TRUE(P.is_set("t_length"));
  EXPECT_FALSE(P.is_set("t_e"));
  Params Q;
  declare(Q);
  ASSERT_EQ(read_error(Q, "-t_on false"), "");
  EXPECT_FALSE(Q.get_flag("t_on"));
  EXPECT_TRUE(Q.is_set("t_on"));
}

TEST(Params, RangesAndTheirBoundaries) {
  // 0 < e <= 1: the closed end is allowed, the open end and beyond are refused with the range in the message
  {
    Params P;
    declare(P);
    EXPECT_EQ(read_error(P, "-t_e 1"), "");
    EXPECT_EQ(P.get_real("t_e"), 1.0);
  }
  for (const char *bad : {"0", "1.0000001", "-0.5"}) {
    Params P;
    declare(P);
    const std::string m = read_error(P, std::string("-t_e ") + bad);
    EXPECT_MENTIONS(m, "'t_e' = ");
    EXPECT_MENTIONS(m, "is out of range: it must satisfy 0 < t_e <= 1 [-]");
    EXPECT_MENTIONS(m, "set it with -t_e on the command line or as 't: e:' in the case file");
  }
  {
    Params P;
    declare(P);
    const std::string m = read_error(P, "-t_count 0");
    EXPECT_MENTIONS(m, "'t_count' = 0 is out of range: it must satisfy 1 <= t_count");
  }
  {
    Params P;
    declare(P);
    EXPECT_MENTIONS(read_error(P, "-t_length 0"), "0 < t_length [m]");
  }
  // every error of one read is reported at once, not the first only
  {
    Params P;
    declare(P);
    const std::string m = read_error(P, "-t_length -1 -t_count 0");
    EXPECT_MENTIONS(m, "'t_length'");
    EXPECT_MENTIONS(m, "'t_count'");
  }
  // the range on its own: NaN and infinity are never inside, whatever the bounds
  EXPECT_TRUE(Range::any().contains(-1e200));
  EXPECT_FALSE(Range::any().contains(std::numeric_limits<double>::quiet_NaN()));
  EXPECT_FALSE(Range::nonnegative().contains(std::numeric_limits<double>::infinity()));
  EXPECT_TRUE(Range::nonnegative().contains(0.0));
  EXPECT_FALSE(Range::positive().contains(0.0));
  EXPECT_TRUE(Range::open(0, 1).contains(0.5));
  EXPECT_FALSE(Range::open(0, 1).contains(1.0));
  EXPECT_TRUE(Range::closed(0, 1).contains(1.0));
  EXPECT_EQ(Range::closed(0, 1).describe("x"), "0 <= x <= 1");
  EXPECT_EQ(Range::open(0, 1).describe("x"), "0 < x < 1");
  EXPECT_EQ(Range::any().describe("x"), "x finite");
  // an interval with one value outside it (a key's "automatic" -1), and nothing between the two
  const Range floor = Range::nonnegative().or_exactly(-1.0);
  EXPECT_TRUE(floor.contains(-1.0));
  EXPECT_TRUE(floor.contains(0.0));
  EXPECT_FALSE(floor.contains(-0.5));
  EXPECT_FALSE(floor.contains(-1.0001));
  EXPECT_EQ(floor.describe("x"), "x = -1 or 0 <= x");
}

// A whole number was read through PETSc's 32-bit PetscInt and wrapped without a word: 4294967304 ran as 8,
// -4294967288 as 8, 99999999999 as 1215752191. It is read as 64 bits in full, and a value the key's type cannot
// hold is refused with the value as it was typed.
TEST(Params, IntegersThatDoNotFitAreRefusedAsTyped) {
  for (const char *bad : {"4294967304", "2147483648", "99999999999", "99999999999999999999", "1e30"}) {
    Params P;
    declare(P);
    const std::string m = read_error(P, std::string("-t_count ") + bad);
    EXPECT_MENTIONS(m, std::string("'t_count' = ") + bad + " is out of range: at most 2147483647");
    EXPECT_MENTIONS(m, "(on the command line)");
    EXPECT_MENTIONS(m, "set it with -t_count");
  }
  // below the declared range, the declared range's message, with the value itself (not what it wrapped to)
  for (const char *bad : {"-4294967288", "-99999999999999999999", "-1e30"}) {
    Params P;
    declare(P);
    EXPECT_MENTIONS(read_error(P, std::string("-t_count ") + bad),
                    std::string("'t_count' = ") + bad + " is out of range: it must satisfy 1 <= t_count");
  }
  // the largest value a 32-bit key holds is read as it is; a whole number in real notation still is one
  {
    Params P;
    declare(P);
    ASSERT_EQ(read_error(P, "-t_count 2147483647"), "");
    EXPECT_EQ(P.get_int("t_count"), 2147483647L);
    Params Q;
    declare(Q);
    ASSERT_EQ(read_error(Q, "-t_count 1e4"), "");
    EXPECT_EQ(Q.get_int("t_count"), 10000);
  }
  // not a whole number stays that, whatever its size
  for (const char *bad : {"2.5", "12abc", "4294967304x", "1.5e0"}) {
    Params P;
    declare(P);
    EXPECT_MENTIONS(read_error(P, std::string("-t_count ") + bad),
                    std::string("'t_count' = '") + bad + "' is not a whole number");
  }
  // blanks only are no number (strtoll converts nothing; skipping the blanks after it read them as 0)
  {
    const std::string blank = write_case("blank.yaml", "t:\n  count: \"   \"\n");
    Params P;
    declare(P);
    EXPECT_MENTIONS(read_error(P, "", blank), "is not a whole number");
    const std::string blank_real = write_case("blank_real.yaml", "t:\n  length: \"  \"\n");
    Params Q;
    declare(Q);
    EXPECT_NE(read_error(Q, "", blank_real), "");
  }
  // in a case file, with its line
  const std::string path = write_case("wide.yaml", "t:\n  length: 2.0\n  count: 4294967304\n");
  Params P;
  declare(P);
  const std::string m = read_error(P, "", path);
  EXPECT_MENTIONS(m, "'t_count' = 4294967304 is out of range: at most 2147483647");
  EXPECT_MENTIONS(m, "(in case file " + path + " line 3)");
}

TEST(Params, ChoiceOutsideItsListIsRefused) {
  Params P;
  declare(P);
  const std::string m = read_error(P, "-t_law stokes");
  EXPECT_MENTIONS(m, "'t_law' = 'stokes' is not one of: koch_hill, gidaspow, beetstra");
  EXPECT_MENTIONS(m, "-t_law");
}

TEST(Params, RequiredKeyMustBeGiven) {
  auto declare_required = [](Params &P) {
    declare(P);
    P.real("t_height", "m", "A height without a default", std::nullopt, Range::positive());
    P.text("t_file", "path", "A file without a default", std::nullopt);
  };
  {
    Params P;
    declare_required(P);
    const std::string m = read_error(P, "-t_file bed.data");
    EXPECT_MENTIONS(m, "required key 't_height' (A height without a default [m]) is missing");
    EXPECT_MENTIONS(m, "set it with -t_height");
    EXPECT_EQ(m.find("'t_file'"), std::string::npos) << m;
  }
  {
    Params P;
    declare_required(P);
    ASSERT_EQ(read_error(P, "-t_height 0.02 -t_file bed.data"), "");
    EXPECT_EQ(P.get_real("t_height"), 0.02);
    EXPECT_EQ(P.get_text("t_file"), "bed.data");
  }
}

TEST(Params, MisspeltKeysAreRefusedWithTheNearestKey) {
  Params P;
  declare(P);
  EXPECT_EQ(P.nearest_key("t_lenght"), "t_length");
  EXPECT_EQ(P.nearest_key("t_cuont"), "t_count");
  EXPECT_EQ(P.nearest_key("t_law"), "t_law");
  EXPECT_EQ(P.nearest_key("something_else_entirely"), ""); // too far from every key: no suggestion
  const std::string m = read_error(P, "-t_lenght 0.1");
  EXPECT_MENTIONS(m, "unknown key 't_lenght' on the command line");
  EXPECT_MENTIONS(m, "Did you mean 't_length' (A length)?");
  // a key too far from any declared one points at -help instead of guessing
  Params Q;
  declare(Q);
  EXPECT_MENTIONS(read_error(Q, "-t_qqqqqqqqqqqq 1"), "Run with -help to list every key");
}

TEST(Params, PetscAndPassthroughOptionsAreLeftAlone) {
  Params P;
  declare(P);
  P.passthrough("t_pressure_", "the pressure solver's own PETSc options");
  // -t_pressure_ksp_type: ours to pass on; -ksp_rtol: PETSc's; -other_key: a section nobody here declared
  EXPECT_EQ(read_error(P, "-t_pressure_ksp_type cg -ksp_rtol 1e-8 -other_key 3"), "");
}

TEST(Params, TheCommandLineWinsOverTheCaseFile) {
  const std::string path = write_case("params.yaml", "t:\n  length: 2.0\n  count: 3\n  law: gidaspow\n");
  Params P;
  declare(P);
  ASSERT_EQ(read_error(P, "-t_length 5.0", path), "");
  EXPECT_EQ(P.get_real("t_length"), 5.0);    // the command line
  EXPECT_EQ(P.get_int("t_count"), 3);        // the file
  EXPECT_EQ(P.get_choice("t_law"), "gidaspow");
  EXPECT_EQ(P.get_real("t_e"), 0.8);         // neither: the default
  EXPECT_TRUE(P.is_set("t_count"));          // a value from the file counts as given
  EXPECT_FALSE(P.is_set("t_e"));
  EXPECT_EQ(P.case_file(), path);
  // a bad value in the file is refused, and the command line can correct it
  const std::string bad = write_case("bad.yaml", "t: {e: 1.7}\n");
  Params Q;
  declare(Q);
  EXPECT_MENTIONS(read_error(Q, "", bad), "'t_e' = 1.7 is out of range");
  Params R;
  declare(R);
  EXPECT_EQ(read_error(R, "-t_e 0.9", bad), "");
  EXPECT_EQ(R.get_real("t_e"), 0.9);
}

TEST(Params, UnknownKeyInTheCaseFileNamesTheFile) {
  const std::string path = write_case("misspelt.yaml", "t:\n  lenght: 2.0\n");
  Params P;
  declare(P);
  const std::string m = read_error(P, "", path);
  EXPECT_MENTIONS(m, "unknown key 't_lenght' in case file " + path);
  EXPECT_MENTIONS(m, "Did you mean 't_length'");
  // a file that is not there is refused before anything is read, with the option to fix it
  Params Q;
  declare(Q);
  const std::string missing = read_error(Q, "", "/nonexistent/case.yaml");
  EXPECT_MENTIONS(missing, "case file '/nonexistent/case.yaml' cannot be opened");
  EXPECT_MENTIONS(missing, "-case PATH");
}

TEST(Params, KeySectionAndWhere) {
  EXPECT_EQ(fb::key_section("dem_diameter"), "dem");
  EXPECT_EQ(fb::key_section("gas_flow_step"), "gas");
  EXPECT_EQ(fb::key_section("restart"), "restart");
  Params P;
  declare(P);
  EXPECT_EQ(P.where("t_length"), "set it with -t_length on the command line or as 't: length:' in the case file");
}
