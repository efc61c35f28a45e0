// Layer probe (tests/layers/CMakeLists.txt): compiled as a source of the dem module, which may use core and
// its own headers (and, by the documented exception, parallel/particle_exchange.hpp).
#include "fluidbed/core/params.hpp"
#include "fluidbed/dem/dem_system.hpp"
