#include "fluidbed/core/params.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include <yaml.h>

namespace fb {

namespace {
std::string fmt_num(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

// Edit distance for "did you mean" suggestions.
size_t levenshtein(const std::string &a, const std::string &b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

// The YAML spelling of a key: "dem_e_n" -> "dem: e_n:".
std::string yaml_spelling(const std::string &name) {
  auto p = name.find('_');
  if (p == std::string::npos) return name + ":";
  return name.substr(0, p) + ": " + name.substr(p + 1) + ":";
}

// PETSc's own option families may appear in a case file (solver choices, logging).
const char *kPetscPrefixes[] = {"ksp_", "pc_", "log_", "options_", "malloc", "info", "mat_", "vec_", "dm_", "da_",
                                "tao_", "mg_", "help", "version", "viewer_", "petsc", "fp_trap", "on_error",
                                "start_in_debugger", "error_output", "check_pointer", "memory_view", "history"};
bool petsc_family(const std::string &name) {
  for (const char *p : kPetscPrefixes)
    if (name.rfind(p, 0) == 0) return true;
  return false;
}

// Options PETSc reads only when the run ends (or that only steer PETSc itself): never "unused".
const char *kLateOptions[] = {"log_view", "log_", "malloc", "memory_view", "options_left", "objects_dump", "info",
                              "help", "version", "checkstack", "history", "fp_trap", "on_error", "start_in_debugger",
                              "error_output", "check_pointer", "viewfromoptions", "nox", "options_", "petsc",
                              "skip_petscrc", "use_gpu_aware_mpi", "device_", "mpi_", "saws_", "vecscatter_"};

// Common KSP/PC options, for "did you mean" on a passthrough prefix (-pressure_ksp_rtl -> -pressure_ksp_rtol).
const char *kSolverOptions[] = {
    "ksp_type", "ksp_rtol", "ksp_atol", "ksp_divtol", "ksp_max_it", "ksp_monitor", "ksp_view", "ksp_converged_reason",
    "ksp_initial_guess_nonzero", "ksp_norm_type", "ksp_monitor_true_residual", "ksp_error_if_not_converged",
    "pc_type", "pc_gamg_type", "pc_gamg_threshold", "pc_gamg_reuse_interpolation", "pc_gamg_agg_nsmooths",
    "pc_gamg_square_graph", "pc_gamg_aggressive_coarsening", "pc_mg_levels", "pc_factor_mat_solver_type",
    "pc_hypre_type", "pc_jacobi_type", "mg_levels_ksp_type", "mg_levels_pc_type", "mg_coarse_ksp_type",
    "mg_coarse_pc_type", "sub_pc_type", "sub_ksp_type", "tao_type", "tao_gatol", "tao_grtol", "tao_max_it",
    "tao_monitor"};

// ---- the case file: YAML through libyaml, with the line of every key ----
struct YamlEntry {
  std::string key, value;
  int line = 0;
  bool list = false, null = false;
};

std::string line_text(const std::string &text, size_t line) { // 1-based
  size_t pos = 0;
  for (size_t l = 1; l < line && pos != std::string::npos; ++l) pos = text.find('\n', pos), pos += pos != std::string::npos;
  if (pos == std::string::npos || pos >= text.size()) return "";
  return text.substr(pos, text.find('\n', pos) - pos);
}

// Reads the YAML text of `path` into flat keys (nested mappings joined by '_', lists joined by ','). Returns ""
// or the message (with the line) of the first problem.
std::string parse_case_yaml(const std::string &path, const std::string &text, std::vector<YamlEntry> *out) {
  out->clear();
  yaml_parser_t parser;
  if (!yaml_parser_initialize(&parser)) return "case file '" + path + "': cannot start the YAML parser";
  yaml_parser_set_input_string(&parser, (const unsigned char *)text.data(), text.size());
  struct Ctx {
    bool map = true;
    std::string prefix;
    bool expect_key = true;
    std::string key;
    int key_line = 0;
    std::map<std::string, int> seen;
    std::vector<std::string> items; // a list's values
  };
  std::vector<Ctx> st;
  std::map<std::string, int> full_seen;
  std::string err;
  int docs = 0;
  auto at = [&](int line) { return "case file '" + path + "' line " + std::to_string(line) + ": "; };
  auto join = [](const std::string &a, const std::string &b) { return a.empty() ? b : a + "_" + b; };
  auto emit = [&](YamlEntry e) {
    auto it = full_seen.find(e.key);
    if (it != full_seen.end()) {
      err = at(e.line) + "key '" + e.key + "' is given twice (lines " + std::to_string(it->second) + " and " +
            std::to_string(e.line) + "; a nested key and its '_' spelling are the same key): keep one";
      return;
    }
    full_seen[e.key] = e.line;
    out->push_back(std::move(e));
  };
  // a new value in the mapping on top of the stack: its key was the last scalar
  for (bool done = false; !done && err.empty();) {
    yaml_event_t ev;
    if (!yaml_parser_parse(&parser, &ev)) {
      const bool reader = parser.error == YAML_READER_ERROR;
      size_t line = 1;
      if (reader) {
        for (size_t i = 0; i < parser.problem_offset && i < text.size(); ++i) line += text[i] == '\n';
      } else line = parser.problem_mark.line + 1;
      std::string problem = parser.problem ? parser.problem : "malformed YAML";
      if (parser.context) problem += std::string(" ") + parser.context;
      err = at((int)line) + "not valid YAML (" + problem + ")";
      const std::string lt = line_text(text, line), prev = line > 1 ? line_text(text, line - 1) : "";
      if (reader) err += ": the file holds bytes that are not text (is it a YAML case file?)";
      else if (lt.find('\t') != std::string::npos || prev.find('\t') != std::string::npos)
        err += ": a tab indents this line; YAML indents with spaces only";
      else if (!lt.empty()) err += ": the line reads '" + lt + "'";
      err += ". A case file is YAML like 'dem: {diameter: 5e-4}' (see cases/)";
      break;
    }
    const int line = (int)ev.start_mark.line + 1;
    switch (ev.type) {
    case YAML_STREAM_END_EVENT: done = true; break;
    case YAML_DOCUMENT_START_EVENT:
      if (++docs > 1) err = at(line) + "a second YAML document ('---'): a case file holds one";
      break;
    case YAML_ALIAS_EVENT: err = at(line) + "anchors and aliases (*name) are not supported in a case file"; break;
    case YAML_MAPPING_START_EVENT:
    case YAML_SEQUENCE_START_EVENT: {
      const bool map = ev.type == YAML_MAPPING_START_EVENT;
      if (st.empty()) {
        if (!map) {
          err = at(line) + "the file is a list, not a mapping of keys: a case file is YAML like "
                           "'dem: {diameter: 5e-4}' (see cases/)";
          break;
        }
        st.push_back(Ctx{});
        break;
      }
      Ctx &top = st.back();
      if (!top.map) {
        err = at(line) + "a list inside the list of '" + top.prefix + "': a key takes one value or a list of values";
        break;
      }
      if (top.expect_key) {
        err = at(line) + "a key must be a plain name, not a " + (map ? "mapping" : "list");
        break;
      }
      Ctx c;
      c.map = map;
      c.prefix = join(top.prefix, top.key);
      c.key_line = top.key_line;
      top.expect_key = true;
      st.push_back(std::move(c));
      break;
    }
    case YAML_MAPPING_END_EVENT: st.pop_back(); break;
    case YAML_SEQUENCE_END_EVENT: {
      Ctx c = std::move(st.back());
      st.pop_back();
      YamlEntry e;
      e.key = c.prefix, e.line = c.key_line, e.list = true;
      for (size_t i = 0; i < c.items.size(); ++i) e.value += (i ? "," : "") + c.items[i];
      emit(std::move(e));
      break;
    }
    case YAML_SCALAR_EVENT: {
      const std::string v((const char *)ev.data.scalar.value, ev.data.scalar.length);
      if (st.empty()) {
        std::string lt = line_text(text, line);
        err = at(line) + "the file is not a mapping of keys (it reads '" + (lt.size() > 60 ? lt.substr(0, 60) + "..." : lt) +
              "'): a case file is YAML like 'dem: {diameter: 5e-4}' (see cases/)";
        break;
      }
      Ctx &top = st.back();
      if (!top.map) {
        top.items.push_back(v);
        break;
      }
      if (top.expect_key) {
        auto it = top.seen.find(v);
        if (it != top.seen.end()) {
          err = at(line) + "'" + v + "' is given twice in " + (top.prefix.empty() ? "the file" : "'" + top.prefix + ":'") +
                " (lines " + std::to_string(it->second) + " and " + std::to_string(line) +
                "; YAML would keep the last silently): give it once";
          break;
        }
        top.seen[v] = line;
        top.key = v, top.key_line = line, top.expect_key = false;
        break;
      }
      YamlEntry e;
      e.key = join(top.prefix, top.key), e.value = v, e.line = top.key_line;
      e.null = ev.data.scalar.style == YAML_PLAIN_SCALAR_STYLE && (v.empty() || v == "~" || v == "null" || v == "Null" || v == "NULL");
      top.expect_key = true;
      emit(std::move(e));
      break;
    }
    default: break;
    }
    yaml_event_delete(&ev);
  }
  yaml_parser_delete(&parser);
  return err;
}

bool not_finite(std::string s) { // inf, .inf, -Infinity, nan, .NaN: a YAML or C spelling of a non-finite value
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return (char)std::tolower(c); });
  return s.find("inf") != std::string::npos || s.find("nan") != std::string::npos;
}
int parse_bool(std::string s) { // 1, 0, or -1 (not a truth value)
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return (char)std::tolower(c); });
  if (s == "" || s == "true" || s == "yes" || s == "on" || s == "1") return 1; // "": a bare flag (-gas_enabled)
  if (s == "false" || s == "no" || s == "off" || s == "0") return 0;
  return -1;
}
} // namespace

// A number in full ("2.5e-3", not "2.5 mm"); false for text, an empty value and .inf/.nan/inf.
bool parse_real(const std::string &s, double *v) {
  if (s.empty()) return false;
  char *end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  if (end == s.c_str()) return false; // nothing converted: text, or blanks only ("   " is no 0)
  while (end && *end == ' ') ++end;
  return end && *end == 0 && std::isfinite(*v);
}
static_assert(sizeof(long) == sizeof(long long), "Params::get_int returns long: it must hold an Int64 key's value");
IntRead parse_int(const std::string &s, long long *v) {
  if (s.empty()) return IntRead::NotWhole;
  errno = 0;
  char *end = nullptr;
  const long long ll = std::strtoll(s.c_str(), &end, 10);
  const bool overflow = errno == ERANGE;
  const bool converted = end != s.c_str(); // blanks only convert nothing: no 0 (trailing blanks are allowed)
  while (converted && end && *end == ' ') ++end;
  if (converted && end && *end == 0) {
    *v = ll;
    return overflow ? IntRead::Overflow : IntRead::Ok;
  }
  double d;
  if (!parse_real(s, &d) || d != std::floor(d)) return IntRead::NotWhole;
  if (std::fabs(d) >= 9.223372036854775807e18) {
    *v = d < 0 ? LLONG_MIN : LLONG_MAX;
    return IntRead::Overflow;
  }
  *v = (long long)d;
  return std::fabs(d) > 9.007199254740992e15 ? IntRead::Inexact : IntRead::Ok;
}

std::string key_section(const std::string &name) {
  auto p = name.find('_');
  return p == std::string::npos ? name : name.substr(0, p);
}

bool Range::contains(double v) const {
  if (!std::isfinite(v)) return false;
  if (has_also && v == also) return true;
  bool ok_lo = lo_open ? v > lo : v >= lo;
  bool ok_hi = hi_open ? v < hi : v <= hi;
  return ok_lo && ok_hi;
}

std::string Range::describe(const std::string &key) const {
  bool has_lo = lo > -1e299, has_hi = hi < 1e299;
  std::string s = has_also ? key + " = " + fmt_num(also) + " or " : "";
  if (has_lo) s += fmt_num(lo) + (lo_open ? " < " : " <= ");
  s += key;
  if (has_hi) s += std::string(hi_open ? " < " : " <= ") + fmt_num(hi);
  if (!has_lo && !has_hi) s += " finite";
  return s;
}

void Params::add(Spec s) {
  s.section = key_section(s.name);
  if (!specs_.count(s.name)) order_.push_back(s.name);
  specs_[s.name] = std::move(s);
}

void Params::real(const std::string &name, const std::string &unit, const std::string &help,
                  std::optional<double> def, Range r) {
  Spec s;
  s.name = name, s.unit = unit, s.help = help, s.kind = Kind::Real, s.range = r;
  s.required = !def.has_value();
  if (def) {
    char b[64];
    std::snprintf(b, sizeof b, "%.17g", *def);
    s.def = b;
  }
  add(std::move(s));
}

void Params::integer(const std::string &name, const std::string &unit, const std::string &help,
                     std::optional<long> def, Range r, IntType type) {
  Spec s;
  s.name = name, s.unit = unit, s.help = help, s.kind = Kind::Int, s.range = r;
  s.int_lo = type == IntType::Int32 ? INT_MIN : LLONG_MIN;
  s.int_hi = type == IntType::Int32 ? INT_MAX : LLONG_MAX;
  s.required = !def.has_value();
  if (def) s.def = std::to_string(*def);
  add(std::move(s));
}

void Params::flag(const std::string &name, const std::string &help, bool def) {
  Spec s;
  s.name = name, s.unit = "-", s.help = help, s.kind = Kind::Bool, s.def = def ? "true" : "false";
  add(std::move(s));
}

void Params::choice(const std::string &name, const std::string &help, const std::vector<std::string> &choices,
                    std::optional<std::string> def) {
  Spec s;
  s.name = name, s.unit = "-", s.help = help, s.kind = Kind::Choice, s.choices = choices;
  s.required = !def.has_value();
  if (def) s.def = *def;
  add(std::move(s));
}

void Params::text(const std::string &name, const std::string &unit, const std::string &help,
                  std::optional<std::string> def) {
  Spec s;
  s.name = name, s.unit = unit, s.help = help, s.kind = Kind::Text;
  s.required = !def.has_value();
  if (def) s.def = *def;
  add(std::move(s));
}

void Params::range_hint(const std::string &name, std::function<std::string(double)> hint) {
  specs_.at(name).hint = std::move(hint); // a key declared before: a misspelt name throws at start-up, in testing
}

void Params::passthrough(const std::string &prefix, const std::string &help) {
  passthrough_.emplace_back(prefix, help);
}

std::string Params::where(const std::string &name) {
  return "set it with -" + name + " on the command line or as '" + yaml_spelling(name) + "' in the case file";
}

std::string Params::how_to_set(const std::string &name) const {
  return program_.empty() ? where(name) : "give it as -" + name + " VALUE (" + program_ + " -help lists the options)";
}

std::string Params::nearest_key(const std::string &name) const {
  std::string best;
  size_t bd = 1000;
  for (const auto &k : order_) {
    size_t d = levenshtein(name, k);
    if (d < bd) bd = d, best = k;
  }
  return bd <= std::max<size_t>(3, name.size() / 4) ? best : "";
}

PetscErrorCode Params::load_case_file(MPI_Comm comm, const std::string &path) {
  PetscFunctionBeginUser;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  // rank 0 reads and parses; every rank gets the keys (or the message) in one broadcast
  PetscCheck(!path.empty(), comm, PETSC_ERR_USER_INPUT,
             "the case file's path is empty: give a YAML case file (-case PATH)");
  std::string packed;
  if (rank == 0) {
    // a directory opens as a file and reads as nothing, which would run the built-in defaults without a word
    struct stat st;
    const bool dir = stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
    std::ifstream in;
    if (!dir) in.open(path, std::ios::binary);
    if (dir) packed = "D";
    else if (!in.good()) packed = "E" + std::string(std::strerror(errno));
    else {
      std::stringstream ss;
      ss << in.rdbuf();
      std::vector<YamlEntry> entries;
      std::string err = parse_case_yaml(path, ss.str(), &entries);
      if (!err.empty()) packed = "Y" + err;
      else {
        packed = "K";
        for (const auto &e : entries)
          packed += e.key + '\x1f' + e.value + '\x1f' + std::to_string(e.line) + '\x1f' + (e.list ? "1" : "0") +
                    (e.null ? "1" : "0") + '\x1e';
      }
    }
  }
  long n = (long)packed.size();
  PetscCallMPI(MPI_Bcast(&n, 1, MPI_LONG, 0, comm));
  packed.resize(n);
  PetscCallMPI(MPI_Bcast(packed.data(), (int)n, MPI_CHAR, 0, comm));
  PetscCheck(packed[0] != 'D', comm, PETSC_ERR_USER_INPUT,
             "case file '%s' is a directory: give a YAML case file (-case PATH; see cases/ for examples)",
             path.c_str());
  PetscCheck(packed[0] != 'E', comm, PETSC_ERR_FILE_OPEN,
             "case file '%s' cannot be opened (%s). Give an existing YAML case file with -case PATH "
             "(see cases/ for examples).",
             path.c_str(), packed.c_str() + 1);
  PetscCheck(packed[0] != 'Y', comm, PETSC_ERR_USER_INPUT, "%s", packed.c_str() + 1);
  case_file_ = path;
  // Every key the file holds is known (and checked against the declarations in read()); a key already given on
  // the command line is not overwritten.
  std::stringstream rec(packed.substr(1));
  for (std::string r; std::getline(rec, r, '\x1e');) {
    std::stringstream f(r);
    std::string key, value, line, flags;
    std::getline(f, key, '\x1f'), std::getline(f, value, '\x1f'), std::getline(f, line, '\x1f'), std::getline(f, flags);
    FileEntry e;
    e.value = value, e.line = std::atoi(line.c_str()), e.list = flags.size() > 0 && flags[0] == '1',
    e.null = flags.size() > 1 && flags[1] == '1';
    file_entries_[key] = e;
    from_case_file_.insert(key);
    PetscBool has;
    std::string opt = "-" + key;
    PetscCall(PetscOptionsHasName(nullptr, nullptr, opt.c_str(), &has));
    bool section = false; // 'output:' with its keys commented out: an empty section, nothing to set
    for (const auto &[k, sp] : specs_) section = section || (e.null && sp.section == key);
    if (section) continue;
    if (has) overridden_.insert(key);
    else PetscCall(PetscOptionsSetValue(nullptr, opt.c_str(), e.null ? nullptr : value.c_str()));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

std::string Params::origin(const std::string &name) const {
  auto it = file_entries_.find(name);
  if (it != file_entries_.end() && !overridden_.count(name))
    return "in case file " + case_file_ + " line " + std::to_string(it->second.line);
  return "on the command line";
}

PetscErrorCode Params::read(MPI_Comm comm) {
  PetscFunctionBeginUser;
  std::vector<std::string> sections;
  for (const auto &k : order_) {
    const auto &sec = specs_.at(k).section;
    if (std::find(sections.begin(), sections.end(), sec) == sections.end()) sections.push_back(sec);
  }
  std::vector<std::string> errors;
  // how a message names a key: 'dem_diameter' (a case key), or -mixing_windows (an option of options_only())
  auto named = [&](const std::string &name) { return program_.empty() ? "'" + name + "'" : "-" + name; };
  auto valued = [&](const std::string &name, const std::string &v) { // 'dem_kn' = -1, or -mixing_windows 0
    return program_.empty() ? "'" + name + "' = " + v : "-" + name + " " + v;
  };

  for (const auto &sec : sections) {
    std::string title = program_.empty()
                            ? "fluidbed case keys '" + sec + ":' (also command-line options -" + sec + "_*)"
                            : program_ + " options -" + sec + "_*";
    PetscOptionsBegin(comm, nullptr, title.c_str(), nullptr);
    for (const auto &k : order_) {
      const Spec &s = specs_.at(k);
      if (s.section != sec) continue;
      std::string opt = "-" + s.name;
      std::string help = s.help + " [" + s.unit + "]";
      if (s.kind == Kind::Real || s.kind == Kind::Int) {
        std::string rd = s.range.describe(s.name.substr(s.section.size() + (s.name.size() > s.section.size())));
        if (rd.find(" finite") == std::string::npos) help += " (" + rd + ")";
      }
      if (s.kind == Kind::Choice) {
        help += " (one of:";
        for (const auto &c : s.choices) help += " " + c;
        help += ")";
      }
      if (s.required) help += " REQUIRED";
      PetscBool set = PETSC_FALSE;
      // The value's type first, in our words (PETSc's own parser would stop with a traceback that names neither
      // the key nor the file): a number, a whole number, a truth value, one value and not a list.
      {
        std::string bad;
        auto fe = file_entries_.find(k);
        const bool from_file = fe != file_entries_.end() && !overridden_.count(k);
        char raw[PETSC_MAX_PATH_LEN] = {0};
        PetscBool given = PETSC_FALSE;
        PetscCall(PetscOptionsGetString(nullptr, nullptr, opt.c_str(), raw, sizeof raw, &given));
        const std::string v = raw;
        std::string accepts;
        switch (s.kind) {
        case Kind::Real: accepts = "a number [" + s.unit + "]"; break;
        case Kind::Int: accepts = "a whole number"; break;
        case Kind::Bool: accepts = "true or false"; break;
        case Kind::Choice: {
          accepts = "one of:";
          for (const auto &c : s.choices) accepts += " " + c;
          break;
        }
        case Kind::Text: accepts = "a text [" + s.unit + "]"; break;
        }
        std::string out_of_range; // a whole number outside the key's range or its type, with the value as typed
        if (given) {
          double d;
          long long l = 0;
          const IntRead ir = s.kind == Kind::Int ? parse_int(v, &l) : IntRead::Ok;
          if (from_file && fe->second.list) bad = "is a list [" + v + "]";
          else if (from_file && fe->second.null)
            bad = "has no value (nothing after the key)";
          else if (s.kind == Kind::Real && !parse_real(v, &d))
            bad = v.empty() ? "has no value" : "= '" + v + "' is not a " + (not_finite(v) ? "finite number" : "number");
          else if (s.kind == Kind::Int && ir == IntRead::NotWhole)
            bad = v.empty() ? "has no value" : "= '" + v + "' is not a whole number";
          else if (s.kind == Kind::Bool && parse_bool(v) < 0) bad = "= '" + v + "' is not true or false";
          else if ((s.kind == Kind::Choice || s.kind == Kind::Text) && v.empty()) bad = "has no value";
          if (bad.empty() && s.kind == Kind::Int) {
            // checked here, on the 64-bit value and the text as typed: what PETSc reads afterwards is only the
            // digits of a value that fits
            const bool above = l > s.int_hi || (ir == IntRead::Overflow && l > 0);
            const bool below = l < s.int_lo || (ir == IntRead::Overflow && l < 0);
            const std::string tail = " (" + origin(k) + "); " + how_to_set(s.name) + ".";
            if (!s.range.contains((double)l))
              out_of_range = valued(s.name, v) + " is out of range: it must satisfy " + s.range.describe(s.name) +
                             " [" + s.unit + "] (" + origin(k) + ")" + (s.hint ? ": " + s.hint((double)l) : "") +
                             "; " + how_to_set(s.name) + ".";
            else if (above || below)
              out_of_range = valued(s.name, v) + " is out of range: " +
                             (above ? "at most " + std::to_string(s.int_hi) : "at least " + std::to_string(s.int_lo)) +
                             " (" + s.name + " is a " + (s.int_hi == INT_MAX ? "32" : "64") +
                             "-bit whole number; it must satisfy " + s.range.describe(s.name) + " [" + s.unit + "])" +
                             tail;
            else if (ir == IntRead::Inexact)
              bad = "= '" + v + "' is beyond what real notation gives exactly (2^53): write its digits";
            else if (v != std::to_string(l)) // "1e4": give PETSc the digits
              PetscCall(PetscOptionsSetValue(nullptr, opt.c_str(), std::to_string(l).c_str()));
          }
          if (bad.empty() && s.kind == Kind::Bool && v.empty() && from_file) bad = "has no value";
        }
        if (!bad.empty()) {
          errors.push_back(named(s.name) + " " + bad + " (" + (from_file ? origin(k) : "-" + s.name + " " + v + " on the command line") +
                           "): it takes " + (from_file && fe->second.list ? "one value, " : "") + accepts + " (" + s.help + "); " + how_to_set(s.name) + ".");
          continue;
        }
        if (!out_of_range.empty()) {
          errors.push_back(out_of_range);
          continue;
        }
      }
      switch (s.kind) {
      case Kind::Real: {
        PetscReal v = s.required ? 0.0 : std::strtod(s.def.c_str(), nullptr);
        PetscCall(PetscOptionsReal(opt.c_str(), help.c_str(), nullptr, v, &v, &set));
        char b[64];
        std::snprintf(b, sizeof b, "%.17g", (double)v);
        values_[k] = b;
        if (set && !s.range.contains(v))
          errors.push_back(valued(s.name, fmt_num(v)) + " is out of range: it must satisfy " +
                           s.range.describe(s.name) + " [" + s.unit + "] (" + origin(k) + ")" +
                           (s.hint ? ": " + s.hint(v) : std::string()) + "; " + how_to_set(s.name) + ".");
        break;
      }
      case Kind::Int: {
        // queried as text, not through PetscOptionsInt: PetscInt is 32 bits in this build, and a 64-bit key's
        // value (a seed) would not survive it. The value was checked above and is now its digits.
        const std::string def = s.required ? "0" : s.def;
        char buf[64];
        PetscCall(PetscOptionsString(opt.c_str(), help.c_str(), nullptr, def.c_str(), buf, sizeof buf, &set));
        values_[k] = set ? std::string(buf) : def;
        break;
      }
      case Kind::Bool: {
        PetscBool v = s.def == "true" ? PETSC_TRUE : PETSC_FALSE;
        PetscCall(PetscOptionsBool(opt.c_str(), help.c_str(), nullptr, v, &v, &set));
        values_[k] = v ? "true" : "false";
        break;
      }
      case Kind::Choice:
      case Kind::Text: {
        char buf[PETSC_MAX_PATH_LEN];
        PetscCall(PetscOptionsString(opt.c_str(), help.c_str(), nullptr, s.def.c_str(), buf, sizeof buf, &set));
        values_[k] = set ? std::string(buf) : s.def;
        if (set && s.kind == Kind::Choice &&
            std::find(s.choices.begin(), s.choices.end(), values_[k]) == s.choices.end()) {
          std::string list;
          for (const auto &c : s.choices) list += (list.empty() ? "" : ", ") + c;
          errors.push_back(valued(s.name, "'" + values_[k] + "'") + " is not one of: " + list + " (" + origin(k) + "); " +
                           how_to_set(s.name) + ".");
        }
        break;
      }
      }
      if (set) user_set_.insert(k);
      if (s.required && !set)
        errors.push_back("required " + std::string(program_.empty() ? "key " : "option ") + named(s.name) + " (" +
                         s.help + " [" + s.unit + "]) is missing; " + how_to_set(s.name) + ".");
    }
    PetscOptionsEnd();
  }

  // Unknown keys: anything in the case file that is neither declared nor a PETSc/passthrough option, and any
  // command-line option in one of our sections that is not declared (a misspelling would otherwise be ignored).
  auto allowed = [&](const std::string &key) {
    if (specs_.count(key)) return true;
    for (const auto &p : passthrough_)
      if (key.rfind(p.first, 0) == 0) return true;
    return false;
  };
  std::set<std::string> declared_sections(sections.begin(), sections.end());
  auto unknown_msg = [&](const std::string &key, const char *origin) {
    std::string m = "unknown key '" + key + "' " + origin + ".";
    std::string near = nearest_key(key);
    if (!near.empty()) m += " Did you mean '" + near + "' (" + specs_.at(near).help + ")?";
    else m += " Run with -help to list every key with its unit.";
    return m;
  };
  for (const auto &key : from_case_file_) {
    // a section left empty ('output:' with its keys commented out) holds nothing
    const auto &fe = file_entries_.at(key);
    if (fe.null && declared_sections.count(key)) continue;
    if (!allowed(key) && !petsc_family(key)) errors.push_back(unknown_msg(key, (origin(key)).c_str()));
  }
  PetscInt n;
  char **names, **vals;
  PetscCall(PetscOptionsLeftGet(nullptr, &n, &names, &vals));
  std::string unknown_options; // options_only(): one line for all
  for (PetscInt i = 0; i < n; ++i) {
    std::string key = names[i];
    if (from_case_file_.count(key)) continue;
    if (!declared_sections.count(key_section(key)) || allowed(key)) continue;
    if (program_.empty()) {
      errors.push_back(unknown_msg(key, "on the command line"));
      continue;
    }
    const std::string near = nearest_key(key);
    unknown_options += (unknown_options.empty() ? " -" : ", -") + key;
    if (!near.empty()) unknown_options += " (did you mean -" + near + ": " + specs_.at(near).help + "?)";
  }
  PetscCall(PetscOptionsLeftRestore(nullptr, &n, &names, &vals));
  if (!unknown_options.empty()) {
    std::string listed;
    for (const auto &sec : sections) listed += (listed.empty() ? "-" : ", -") + sec + "_*";
    errors.push_back("unknown option(s)" + unknown_options + "; " + program_ + " -help lists the " + listed +
                     " options");
  }

  if (!errors.empty()) {
    std::string all;
    std::set<std::string> said; // PetscOptionsBegin may run its body more than once (-help)
    for (const auto &e : errors)
      if (said.insert(e).second) all += (all.empty() ? "" : "\n  ") + e;
    SETERRQ(comm, PETSC_ERR_USER_INPUT, "invalid %s:\n  %s", program_.empty() ? "case input" : "options", all.c_str());
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Params::check_unused(MPI_Comm comm, bool solvers) const {
  PetscFunctionBeginUser;
  PetscInt n;
  char **names, **vals;
  PetscCall(PetscOptionsLeftGet(nullptr, &n, &names, &vals));
  std::vector<std::string> errors;
  for (PetscInt i = 0; i < n; ++i) {
    const std::string key = names[i];
    bool late = key == "case";
    for (const char *p : kLateOptions) late = late || key.rfind(p, 0) == 0;
    if (late || specs_.count(key)) continue;
    bool solver = false;
    for (const auto &p : passthrough_) solver = solver || key.rfind(p.first, 0) == 0;
    if (solver && !solvers) continue;
    std::string m = "option -" + key + (vals[i] ? std::string(" ") + vals[i] : "") + " (" + origin(key) +
                    ") is not read by anything in this run";
    // the nearest option that is read: a declared key, or a solver option under the same passthrough prefix
    std::string near = nearest_key(key), prefix;
    for (const auto &p : passthrough_)
      if (key.rfind(p.first, 0) == 0) prefix = p.first;
    if (!prefix.empty() || petsc_family(key)) {
      size_t bd = 1000;
      for (const char *o : kSolverOptions) {
        const size_t d = levenshtein(key.substr(prefix.size()), o);
        if (d < bd && d <= 3) bd = d, near = prefix + o;
      }
    }
    if (!near.empty() && near != key) m += ". Did you mean -" + near + "?";
    else m += ": remove it, or check its spelling against -help.";
    if (!prefix.empty()) m += " (-" + prefix + "* options go to that PETSc solver; -help lists those it reads)";
    errors.push_back(m);
  }
  PetscCall(PetscOptionsLeftRestore(nullptr, &n, &names, &vals));
  if (!errors.empty()) {
    std::string all;
    for (const auto &e : errors) all += (all.empty() ? "" : "\n  ") + e;
    SETERRQ(comm, PETSC_ERR_USER_INPUT, "unused option%s (nothing would read them; the run would ignore them):\n  %s",
            errors.size() > 1 ? "s" : "", all.c_str());
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

double Params::get_real(const std::string &name) const { return std::strtod(values_.at(name).c_str(), nullptr); }
long Params::get_int(const std::string &name) const { return std::strtoll(values_.at(name).c_str(), nullptr, 10); }
bool Params::get_flag(const std::string &name) const { return values_.at(name) == "true"; }
std::string Params::get_choice(const std::string &name) const { return values_.at(name); }
std::string Params::get_text(const std::string &name) const { return values_.at(name); }
bool Params::is_set(const std::string &name) const { return user_set_.count(name) > 0; }

std::vector<std::pair<std::string, std::string>> Params::values_as_text() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto &k : order_) {
    auto it = values_.find(k);
    if (it != values_.end()) out.emplace_back(k, it->second);
  }
  return out;
}

} // namespace fb
