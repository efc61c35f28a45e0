#pragma once
// Which case keys a run may change on a restart and still be the same run: the solver's restart check
// (run_output.cpp) and fluidbed-mixing's check that one directory holds one run (analysis) share this list.
#include <string>

namespace fb::io {

// Keys of the model sections (dem_, domain_, gas_, grid_, coupling_) that a restart may change without
// restart_accept: the numerical keys that move the trajectory at round-off only (the lists' skin and order, the
// pressure preconditioner's schedule), the guards (stability, small cells, the dp warning), and the two switches
// of the staged workflows (gas_enabled: settle, then fluidize; dem_frozen: settle, then blow through a fixed bed).
inline bool restart_may_change(const std::string &k) {
  static const char *keys[] = {"dem_allow_unstable_step", "dem_skin", "dem_frozen", "gas_enabled",
                               "gas_allow_unstable",      "gas_allow_small_cells", "gas_min_cell_diameters",
                               "gas_dp_warn",             "gas_amg_rebuild_interval", "gas_amg_reuse",
                               "dem_sort_plane_bins"};
  for (const char *n : keys)
    if (k == n) return true;
  return false;
}

// Whether a restart_accept value ("dem_kn,dem_diameter", "all") lists key k.
inline bool accept_lists(const std::string &accept, const std::string &k) {
  size_t a = 0;
  while (a <= accept.size()) {
    size_t b = accept.find(',', a);
    if (b == std::string::npos) b = accept.size();
    const std::string item = accept.substr(a, b - a);
    if (item == k || item == "all") return true;
    a = b + 1;
  }
  return false;
}

} // namespace fb::io
