#pragma once
// Case parameters: YAML case files read into the PETSc options database.
//
// Every module declares its keys (name, unit, help, default or required, allowed range) on a Params object;
// Params::read() then queries all of them through PetscOptions* so that -help lists every key with its unit,
// validates ranges, and refuses unknown or misspelt keys. A nested YAML key maps to an option by joining with
// '_' (dem: {diameter: 5e-4} is -dem_diameter 5e-4), and the command line overrides the case file.
#include <petscsys.h>

#include "fluidbed/core/petsc_compat.hpp"

#include <functional>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace fb {

// An interval of allowed values; the message for a violation is built from it.
struct Range {
  double lo = -1e300, hi = 1e300;
  bool lo_open = false, hi_open = false;
  // One value outside the interval that is allowed too: a key's "automatic" value (dem_floor_height -1). Without
  // it the interval would have to reach down to the sentinel and take every value between as the sentinel.
  bool has_also = false;
  double also = 0;
  static Range any() { return {}; }
  static Range positive() { return {0.0, 1e300, true, false}; }
  static Range nonnegative() { return {0.0, 1e300, false, false}; }
  static Range closed(double a, double b) { return {a, b, false, false}; }
  static Range open_closed(double a, double b) { return {a, b, true, false}; }
  static Range open(double a, double b) { return {a, b, true, true}; }
  static Range at_least(double a) { return {a, 1e300, false, false}; }
  Range or_exactly(double v) const {
    Range r = *this;
    r.has_also = true, r.also = v;
    return r;
  }
  bool contains(double v) const;
  std::string describe(const std::string &key) const; // e.g. "0 < e_n <= 1", "floor_height = -1 or 0 <= floor_height"
};

class Params {
public:
  enum class Kind { Real, Int, Bool, Choice, Text };
  // What a whole-number key's value is stored in: Int32 for the keys their modules keep in an int (the most), Int64
  // for those kept in 64 bits (a count of particles, a seed). A value the type cannot hold is refused as typed.
  enum class IntType { Int32, Int64 };
  struct Spec {
    std::string name, unit, help, section;
    Kind kind = Kind::Real;
    bool required = false;
    std::string def; // default as text ("" with required)
    Range range;
    std::vector<std::string> choices;
    long long int_lo = 0, int_hi = 0; // Kind::Int: what its IntType holds
    std::function<std::string(double)> hint; // range_hint()
  };

  // ---- declaration (modules call these before read()) ----
  void real(const std::string &name, const std::string &unit, const std::string &help, std::optional<double> def,
            Range r = Range::any());
  void integer(const std::string &name, const std::string &unit, const std::string &help, std::optional<long> def,
               Range r = Range::any(), IntType type = IntType::Int32);
  void flag(const std::string &name, const std::string &help, bool def);
  void choice(const std::string &name, const std::string &help, const std::vector<std::string> &choices,
              std::optional<std::string> def);
  void text(const std::string &name, const std::string &unit, const std::string &help, std::optional<std::string> def);
  // What a value outside a declared key's range most likely means, added to its out-of-range message (a pressure
  // of 16 Pa is 16 bar given in the wrong unit). The function gets the value and returns a clause.
  void range_hint(const std::string &name, std::function<std::string(double)> hint);
  // Keys starting with this prefix are passed to PETSc untouched (e.g. "pressure_" for -pressure_ksp_type).
  void passthrough(const std::string &prefix, const std::string &help);
  // For a program that takes options only, no case file (fluidbed-mixing): -help titles the sections with the
  // program's name, the messages name options (-mixing_windows) and the command line, not case keys and files,
  // and the unknown options of a declared section are refused in one line, each with the nearest declared one.
  void options_only(const std::string &program) { program_ = program; }

  // ---- input ----
  // Reads a YAML case file into the global options database; options already set (the command line) win.
  // Malformed YAML (tabs, bytes that are not text, a document that is not a mapping of keys), anchors and a key
  // given twice are refused with the file and line.
  PetscErrorCode load_case_file(MPI_Comm comm, const std::string &path);
  // Queries every declared key (this is what -help prints), validates the type (a number, a whole number, true
  // or false, one value not a list) and the range of every value, and stops on unknown keys.
  PetscErrorCode read(MPI_Comm comm);
  // After set-up (every object has read its options): refuses every option that nothing read, like PETSc's
  // -options_left but before the run, with the nearest option that is read. Options PETSc reads only at the end
  // (-log_view, -malloc_dump, ...) are understood.
  // With solvers = false the options under a passthrough prefix (read by a solver at its first solve) are left
  // for a second call after the first step.
  PetscErrorCode check_unused(MPI_Comm comm, bool solvers) const;
  // Where a key's value came from: "in case file F line L" or "on the command line".
  std::string origin(const std::string &name) const;

  // ---- values (after read) ----
  double get_real(const std::string &name) const;
  long get_int(const std::string &name) const;
  bool get_flag(const std::string &name) const;
  std::string get_choice(const std::string &name) const;
  std::string get_text(const std::string &name) const;
  bool is_set(const std::string &name) const; // given by the user (case file or command line)
  bool is_declared(const std::string &name) const { return specs_.count(name) > 0; }
  const std::string &case_file() const { return case_file_; }
  const std::map<std::string, Spec> &specs() const { return specs_; }
  // All values as text in declaration order (for output attributes and the run log).
  std::vector<std::pair<std::string, std::string>> values_as_text() const;
  // The message that names a key and how to change it (used by modules for cross-key checks; it needs only the
  // name, so a module's set-up can say it from its parameter struct).
  static std::string where(const std::string &name);

  // Suggests the declared key nearest to a misspelt one ("" when none is close).
  std::string nearest_key(const std::string &name) const;

private:
  void add(Spec s);
  struct FileEntry {
    std::string value;
    int line = 0;
    bool list = false, null = false;
  };
  std::map<std::string, Spec> specs_;
  std::vector<std::string> order_;
  std::vector<std::pair<std::string, std::string>> passthrough_;
  std::map<std::string, std::string> values_;
  std::set<std::string> user_set_;
  std::set<std::string> from_case_file_;
  std::map<std::string, FileEntry> file_entries_; // every key of the case file, with its line
  std::set<std::string> overridden_;              // case-file keys the command line also gives
  std::string case_file_;
  std::string program_; // options_only(): the program's name
  std::string how_to_set(const std::string &name) const;
};

// The section of a key: its text up to the first '_' ("dem_diameter" -> "dem").
// A number as typed: finite, the whole text (trailing blanks allowed; blanks only are no 0).
bool parse_real(const std::string &s, double *v);
// A whole number in full, in 64 bits. Digits go through strtoll, whose overflow (ERANGE) is kept, never wrapped:
// the value was read through PETSc's 32-bit PetscInt once, and 4294967304 ran as 8. A whole number in real
// notation ("1e4", "2.0") goes through strtod, exact up to 2^53.
enum class IntRead {
  Ok,
  NotWhole, // text, "2.5", an empty value
  Overflow, // beyond 64 bits (*v: the nearest end, LLONG_MIN or LLONG_MAX)
  Inexact   // real notation beyond 2^53, where a double no longer holds every whole number (*v: the double's)
};
IntRead parse_int(const std::string &s, long long *v);

std::string key_section(const std::string &name);

} // namespace fb
