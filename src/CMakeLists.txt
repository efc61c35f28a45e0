# One static library per module (docs/architecture.md, "The layers the build enforces"). A module's sources see
# the headers of the modules it may use and no others, so an #include across a forbidden edge fails to compile
# ("fluidbed/io/snapshot.hpp: No such file or directory"); tests/layers proves it (CTest unit.layers_build).
#
# How: the headers stay in include/fluidbed/<module>/, but no target gets include/ itself. Each module has an
# include root of its own in the build tree, build/layers/<module>/fluidbed/<module>/*.hpp, symbolic links to its
# headers only, which is the module's PUBLIC include directory. A module links the modules it may use PRIVATE:
# its sources get their roots, while a module above it gets only the roots of what it links itself (a static
# library's PRIVATE links still reach the final link line). So the include path of a module's sources is its own
# root plus those of exactly the modules of its USES list, the table of docs/architecture.md.
#
# New sources and headers are picked up by the globs (CONFIGURE_DEPENDS re-runs cmake on the next build).
set(FLUIDBED_LAYERS ${PROJECT_BINARY_DIR}/layers)

# Links include/<header> for every header given (paths relative to include/) into <root>/<header>.
function(fluidbed_header_root root)
  file(REMOVE_RECURSE ${root})
  foreach(h ${ARGN})
    get_filename_component(dir ${root}/${h} DIRECTORY)
    file(MAKE_DIRECTORY ${dir})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/include/${h} ${root}/${h} SYMBOLIC)
  endforeach()
endfunction()

# fluidbed_module(<module> SOURCES <files> HEADERS <globs relative to include/> USES <modules it may use>)
# makes the library fluidbed_<module>.
function(fluidbed_module name)
  cmake_parse_arguments(M "" "" "SOURCES;HEADERS;USES" ${ARGN})
  set(headers)
  foreach(g ${M_HEADERS})
    file(GLOB found RELATIVE ${PROJECT_SOURCE_DIR}/include CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/${g})
    list(APPEND headers ${found})
  endforeach()
  fluidbed_header_root(${FLUIDBED_LAYERS}/${name} ${headers})
  add_library(fluidbed_${name} STATIC ${M_SOURCES})
  target_include_directories(fluidbed_${name} PUBLIC ${FLUIDBED_LAYERS}/${name})
  foreach(u ${M_USES})
    target_link_libraries(fluidbed_${name} PRIVATE fluidbed_${u})
  endforeach()
  # fluidbed::<module>: the library with the roots its public headers may reach (its own and its USES), for the
  # executables and tests that use the module from outside
  add_library(fluidbed_${name}_view INTERFACE)
  add_library(fluidbed::${name} ALIAS fluidbed_${name}_view)
  target_link_libraries(fluidbed_${name}_view INTERFACE fluidbed_${name})
  foreach(u ${M_USES})
    target_link_libraries(fluidbed_${name}_view INTERFACE fluidbed_${u})
  endforeach()
endfunction()

macro(fluidbed_sources var)
  file(GLOB ${var} CONFIGURE_DEPENDS ${ARGN})
endmacro()

# core: the vocabulary (Params, Grid, collective_check, json, Progress, Rng); it carries the third-party
# libraries and the build's definitions for everyone (PUBLIC).
fluidbed_sources(src_core ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp)
fluidbed_module(core SOURCES ${src_core} HEADERS fluidbed/core/*.hpp)
target_link_libraries(fluidbed_core PUBLIC fluidbed::petsc fluidbed::hdf5 MPI::MPI_CXX MPI::MPI_C fluidbed_metis
                      fluidbed_yaml)
target_compile_definitions(fluidbed_core PUBLIC FLUIDBED_VERSION="${PROJECT_VERSION}"
  FLUIDBED_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# h5: the checked parallel-HDF5 layer, below dem and gas so that the modules can save themselves with it.
fluidbed_sources(src_h5 ${CMAKE_CURRENT_SOURCE_DIR}/h5/*.cpp)
fluidbed_module(h5 SOURCES ${src_h5} HEADERS fluidbed/h5/*.hpp USES core)

fluidbed_sources(src_dem ${CMAKE_CURRENT_SOURCE_DIR}/dem/*.cpp)
fluidbed_module(dem SOURCES ${src_dem} HEADERS fluidbed/dem/*.hpp USES core h5)
# The batched pair kernel's evaluation loop (dem/pair_batch.cpp) is an `omp simd` loop (vectorised, no OpenMP
# runtime). It vectorises only with square roots that need not set errno (their arguments are never negative)
# and, without AVX-512's masked operations, with floating-point operations that may be speculated (the loop
# makes no inf or NaN, so -fp_trap still works). Neither changes a value. Only that file gets them: the scalar
# kernel compiled with -fno-trapping-math contracts differently (other last bits).
set_source_files_properties(dem/pair_batch.cpp PROPERTIES COMPILE_OPTIONS
  "-fopenmp-simd;-fno-math-errno;-fno-trapping-math")

fluidbed_sources(src_gas ${CMAKE_CURRENT_SOURCE_DIR}/gas/*.cpp)
fluidbed_module(gas SOURCES ${src_gas} HEADERS fluidbed/gas/*.hpp USES core h5)

fluidbed_sources(src_parallel ${CMAKE_CURRENT_SOURCE_DIR}/parallel/*.cpp)
fluidbed_module(parallel SOURCES ${src_parallel} HEADERS fluidbed/parallel/*.hpp USES core h5 dem)

fluidbed_sources(src_coupling ${CMAKE_CURRENT_SOURCE_DIR}/coupling/*.cpp)
fluidbed_module(coupling SOURCES ${src_coupling} HEADERS fluidbed/coupling/*.hpp USES core h5 dem gas parallel)
# The held gas force of the DEM sub-steps (coupling/held_force.cpp) vectorises only with square roots that need
# not set errno (a sum of squares: never negative); that changes no value. Only that file gets it.
set_source_files_properties(coupling/held_force.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno")

fluidbed_sources(src_io ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp)
fluidbed_module(io SOURCES ${src_io} HEADERS fluidbed/io/*.hpp USES core h5 dem gas parallel coupling)

# analysis: what fluidbed-mixing computes from finished runs; it reads snapshots through io, never the solver.
fluidbed_sources(src_analysis ${CMAKE_CURRENT_SOURCE_DIR}/analysis/*.cpp)
fluidbed_module(analysis SOURCES ${src_analysis} HEADERS fluidbed/analysis/*.hpp USES core h5 io)
# an installed fluidbed-mixing finds its plotting scripts in PREFIX/<datadir>/fluidbed/tools (mixing_params.cpp)
target_compile_definitions(fluidbed_analysis PRIVATE FLUIDBED_INSTALL_DATADIR="${CMAKE_INSTALL_DATADIR}")

fluidbed_sources(src_run ${CMAKE_CURRENT_SOURCE_DIR}/run/*.cpp)
fluidbed_module(run SOURCES ${src_run} HEADERS fluidbed/run/*.hpp USES core h5 dem gas parallel coupling io)

# No exception edges: the last two breaks (dem -> parallel, dem -> io) were removed by moving BlockMap and the
# redistribution by id into core and ParticleExchange into dem (docs/architecture.md). A new break fails to
# compile; tools/layer-graph --check (KNOWN_BREAKS empty) fails on one the include paths cannot see.

# Everything (the tests and the tools, which may use any module).
add_library(fluidbed_all INTERFACE)
target_link_libraries(fluidbed_all INTERFACE fluidbed_core fluidbed_h5 fluidbed_dem fluidbed_gas fluidbed_parallel
                      fluidbed_coupling fluidbed_io fluidbed_analysis fluidbed_run)

# The solver: the run and what it uses, not the analysis.
add_executable(fluidbed main.cpp)
target_link_libraries(fluidbed PRIVATE fluidbed::run)
set_target_properties(fluidbed PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
