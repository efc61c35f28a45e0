#include "fluidbed/core/params.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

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
} // namespace

std::string key_section(const std::string &name) {
  auto p = name.find('_');
  return p == std::string::npos ? name : name.substr(0, p);
}

bool Range::contains(double v) const {
  if (!std::isfinite(v)) return false;
  bool ok_lo = lo_open ? v > lo : v >= lo;
  bool ok_hi = hi_open ? v < hi : v <= hi;
  return ok_lo && ok_hi;
}

std::string Range::describe(const std::string &key) const {
  bool has_lo = lo > -1e299, has_hi = hi < 1e299;
  std::string s;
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
                     std::optional<long> def, Range r) {
  Spec s;
  s.name = name, s.unit = unit, s.help = help, s.kind = Kind::Int, s.range = r;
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

void Params::passthrough(const std::string &prefix, const std::string &help) {
  passthrough_.emplace_back(prefix, help);
}

std::string Params::where(const std::string &name) const {
  return "set it with -" + name + " on the command line or as '" + yaml_spelling(name) + "' in the case file";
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
  int readable = 0;
  if (rank == 0) readable = std::ifstream(path).good() ? 1 : 0;
  PetscCallMPI(MPI_Bcast(&readable, 1, MPI_INT, 0, comm));
  PetscCheck(readable, comm, PETSC_ERR_FILE_OPEN,
             "case file '%s' cannot be opened (%s). Give an existing YAML case file with -case PATH "
             "(see cases/ for examples).",
             path.c_str(), std::strerror(ENOENT));
  case_file_ = path;

  // Read into a private database first: every key it holds is then known (and checked against the
  // declarations in read()), and a key already given on the command line is not overwritten.
  PetscOptions file_opts;
  PetscCall(PetscOptionsCreate(&file_opts));
  PetscCall(PetscOptionsInsertFileYAML(comm, file_opts, path.c_str(), PETSC_TRUE));
  PetscInt n;
  char **names, **vals;
  PetscCall(PetscOptionsLeftGet(file_opts, &n, &names, &vals));
  for (PetscInt i = 0; i < n; ++i) {
    std::string key = names[i];
    from_case_file_.insert(key);
    PetscBool has;
    std::string opt = "-" + key;
    PetscCall(PetscOptionsHasName(nullptr, nullptr, opt.c_str(), &has));
    if (!has) PetscCall(PetscOptionsSetValue(nullptr, opt.c_str(), vals[i]));
  }
  PetscCall(PetscOptionsLeftRestore(file_opts, &n, &names, &vals));
  PetscCall(PetscOptionsDestroy(&file_opts));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode Params::read(MPI_Comm comm) {
  PetscFunctionBeginUser;
  std::vector<std::string> sections;
  for (const auto &k : order_) {
    const auto &sec = specs_.at(k).section;
    if (std::find(sections.begin(), sections.end(), sec) == sections.end()) sections.push_back(sec);
  }
  std::vector<std::string> errors;

  for (const auto &sec : sections) {
    std::string title = "fluidbed case keys '" + sec + ":' (also command-line options -" + sec + "_*)";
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
      switch (s.kind) {
      case Kind::Real: {
        PetscReal v = s.required ? 0.0 : std::strtod(s.def.c_str(), nullptr);
        PetscCall(PetscOptionsReal(opt.c_str(), help.c_str(), nullptr, v, &v, &set));
        char b[64];
        std::snprintf(b, sizeof b, "%.17g", (double)v);
        values_[k] = b;
        if (set && !s.range.contains(v))
          errors.push_back("'" + s.name + "' = " + fmt_num(v) + " is out of range: it must satisfy " +
                           s.range.describe(s.name) + " [" + s.unit + "]; " + where(s.name) + ".");
        break;
      }
      case Kind::Int: {
        PetscInt v = s.required ? 0 : (PetscInt)std::strtol(s.def.c_str(), nullptr, 10);
        PetscCall(PetscOptionsInt(opt.c_str(), help.c_str(), nullptr, v, &v, &set));
        values_[k] = std::to_string((long)v);
        if (set && !s.range.contains((double)v))
          errors.push_back("'" + s.name + "' = " + std::to_string((long)v) + " is out of range: it must satisfy " +
                           s.range.describe(s.name) + " [" + s.unit + "]; " + where(s.name) + ".");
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
          errors.push_back("'" + s.name + "' = '" + values_[k] + "' is not one of: " + list + "; " + where(s.name) +
                           ".");
        }
        break;
      }
      }
      if (set) user_set_.insert(k);
      if (s.required && !set)
        errors.push_back("required key '" + s.name + "' (" + s.help + " [" + s.unit + "]) is missing; " +
                         where(s.name) + ".");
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
  for (const auto &key : from_case_file_)
    if (!allowed(key) && !petsc_family(key)) errors.push_back(unknown_msg(key, ("in case file " + case_file_).c_str()));
  PetscInt n;
  char **names, **vals;
  PetscCall(PetscOptionsLeftGet(nullptr, &n, &names, &vals));
  for (PetscInt i = 0; i < n; ++i) {
    std::string key = names[i];
    if (from_case_file_.count(key)) continue;
    if (declared_sections.count(key_section(key)) && !allowed(key))
      errors.push_back(unknown_msg(key, "on the command line"));
  }
  PetscCall(PetscOptionsLeftRestore(nullptr, &n, &names, &vals));

  if (!errors.empty()) {
    std::string all;
    for (size_t i = 0; i < errors.size(); ++i) all += (i ? "\n  " : "") + errors[i];
    SETERRQ(comm, PETSC_ERR_USER_INPUT, "invalid case input:\n  %s", all.c_str());
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

double Params::get_real(const std::string &name) const { return std::strtod(values_.at(name).c_str(), nullptr); }
long Params::get_int(const std::string &name) const { return std::strtol(values_.at(name).c_str(), nullptr, 10); }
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
