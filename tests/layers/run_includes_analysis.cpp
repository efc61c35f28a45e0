// Layer probe (tests/layers/CMakeLists.txt): compiled as a source of the run module, which may not use the
// analysis (the solver does not link it).
#include "fluidbed/analysis/mixing.hpp"
