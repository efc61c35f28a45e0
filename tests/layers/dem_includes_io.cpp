// Layer probe (tests/layers/CMakeLists.txt): compiled as a source of the dem module, which may not use io.
#include "fluidbed/io/snapshot.hpp"
