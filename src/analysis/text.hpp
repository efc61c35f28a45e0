#pragma once
// Small text helpers shared by the analysis' sources (mixing, bubbles, pressure spectra, pictures): number
// formatting, CSV fields, whole-file writes, a string broadcast. Private to src/analysis (not part of the public API).
#include <petscsys.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

namespace fb::analysis::text {

inline std::string fmt(double v, const char *f = "%.6g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}
// A CSV number; an undefined value (NaN) is an empty field, so that charts and spreadsheets leave it out.
inline std::string num(double v) { return std::isfinite(v) ? fmt(v, "%.10g") : std::string(); }
// A CSV number that spells an undefined value "nan" (the mixing analysis' per-window files, docs/mixing.md).
inline std::string num_or_nan(double v) { return std::isfinite(v) ? fmt(v, "%.10g") : std::string("nan"); }
inline std::string csv(const std::string &s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}
// Writes a whole file; returns "" or what went wrong.
inline std::string write_text(const std::string &path, const std::string &text) {
  std::ofstream f(path);
  if (!f) return "cannot create '" + path + "': " + std::strerror(errno);
  f << text;
  f.close();
  if (!f) return "cannot write '" + path + "' (disk full?)";
  return "";
}
inline PetscErrorCode bcast_string(MPI_Comm comm, std::string *s, int root = 0) {
  PetscFunctionBeginUser;
  int len = (int)s->size();
  PetscCallMPI(MPI_Bcast(&len, 1, MPI_INT, root, comm));
  s->resize(len);
  if (len) PetscCallMPI(MPI_Bcast(s->data(), len, MPI_CHAR, root, comm));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::analysis::text
