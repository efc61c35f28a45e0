// Layer probe (tests/layers/CMakeLists.txt): compiled as a source of the analysis, which reads snapshots
// through io and may not reach the solver.
#include "fluidbed/dem/dem_system.hpp"
