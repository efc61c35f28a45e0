# The proof that the build enforces the layers (docs/architecture.md): each probe is one source compiled exactly as
# a source of a module is (that module's include directories, definitions and options), outside the default build.
# CTest unit.layers_build (check.cmake) builds them one by one: a forbidden include must fail to compile, naming
# the header it cannot find; an allowed one must compile (so that the test can fail, and fails if the mechanism
# broke everything).
#   probe                   module    includes                            expected
set(FLUIDBED_LAYER_PROBES
    dem_includes_io         dem       fluidbed/io/snapshot.hpp            fail
    dem_includes_parallel   dem       fluidbed/parallel/metis_partition.hpp fail
    dem_includes_core       dem       -                                   pass
    gas_includes_dem        gas       fluidbed/dem/particles.hpp          fail
    analysis_includes_dem   analysis  fluidbed/dem/dem_system.hpp         fail
    analysis_includes_io    analysis  -                                   pass
    run_includes_analysis   run       fluidbed/analysis/mixing.hpp        fail)

set(_cases)
list(LENGTH FLUIDBED_LAYER_PROBES _n)
math(EXPR _last "${_n} - 1")
foreach(i RANGE 0 ${_last} 4)
  math(EXPR j1 "${i} + 1")
  math(EXPR j2 "${i} + 2")
  math(EXPR j3 "${i} + 3")
  list(GET FLUIDBED_LAYER_PROBES ${i} probe)
  list(GET FLUIDBED_LAYER_PROBES ${j1} module)
  list(GET FLUIDBED_LAYER_PROBES ${j2} header)
  list(GET FLUIDBED_LAYER_PROBES ${j3} expected)
  add_library(layer_probe_${probe} OBJECT EXCLUDE_FROM_ALL ${probe}.cpp)
  foreach(prop INCLUDE_DIRECTORIES COMPILE_DEFINITIONS COMPILE_OPTIONS)
    set_property(TARGET layer_probe_${probe} PROPERTY ${prop} "$<TARGET_PROPERTY:fluidbed_${module},${prop}>")
  endforeach()
  list(APPEND _cases "${probe}:${expected}:${header}")
endforeach()

add_test(NAME unit.layers_build
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} "-DCASES=${_cases}"
    -P ${CMAKE_CURRENT_SOURCE_DIR}/check.cmake)
set_tests_properties(unit.layers_build PROPERTIES TIMEOUT 300 LABELS "unit;architecture")
