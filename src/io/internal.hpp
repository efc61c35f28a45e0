#pragma once
// Declarations shared between the io sources only (not part of the public API).
#include "fluidbed/io/snapshot.hpp"

#include <string>
#include <vector>

namespace fb::io::detail {

std::string particles_xdmf(const std::vector<XdmfEntry> &entries);
std::string gas_xdmf(const std::vector<XdmfEntry> &entries);
// Writes the XDMF files of a directory; returns "" or what went wrong (rank-local, no PETSc error).
std::string write_xdmf(const std::string &dir, const std::vector<XdmfEntry> &entries);
// Writes text to path through path + ".tmp" and rename(), so path is always complete (the old or the new text);
// rank-local. Returns "" or what went wrong, with the system's reason ("No space left on device").
std::string write_atomically(const std::string &path, const std::string &text);
using io::make_dirs; // public in snapshot.hpp (the analysis uses it too)

} // namespace fb::io::detail
