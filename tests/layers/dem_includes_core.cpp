// Layer probe (tests/layers/CMakeLists.txt): compiled as a source of the dem module, which may use core and
// its own headers (dem_system.hpp brings the block map from core and the particle exchange from dem).
#include "fluidbed/core/params.hpp"
#include "fluidbed/dem/dem_system.hpp"
