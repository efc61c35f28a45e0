// Layer probe (tests/layers/CMakeLists.txt): compiled as a source of the dem module, which may not use parallel
// (the particles do not know how ranks are mapped; the exception edge this used to pass through is gone).
#include "fluidbed/parallel/metis_partition.hpp"
