// Layer probe (tests/layers/CMakeLists.txt): compiled as a source of the analysis, which may use io's reader.
#include "fluidbed/io/snapshot_reader.hpp"
