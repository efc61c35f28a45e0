// Layer probe (tests/layers/CMakeLists.txt): compiled as a source of the gas module, which knows no particles.
#include "fluidbed/dem/particles.hpp"
