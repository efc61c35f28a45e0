# The solver library: every module under src/ except the analysis and main.cpp. New modules are picked up by the
# glob, so adding a physics part does not mean editing this file (re-run cmake; CONFIGURE_DEPENDS does it on the
# next build).
file(GLOB_RECURSE FLUIDBED_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
list(FILTER FLUIDBED_CORE_SOURCES EXCLUDE REGEX "/src/analysis/")

add_library(fluidbed_core STATIC ${FLUIDBED_CORE_SOURCES})
target_include_directories(fluidbed_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(fluidbed_core PUBLIC fluidbed::petsc fluidbed::hdf5 MPI::MPI_CXX MPI::MPI_C fluidbed_metis fluidbed_yaml)
target_compile_definitions(fluidbed_core PUBLIC FLUIDBED_VERSION="${PROJECT_VERSION}"
  FLUIDBED_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(fluidbed main.cpp)
target_link_libraries(fluidbed PRIVATE fluidbed_core)
set_target_properties(fluidbed PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

# The analysis of finished runs (src/analysis: mixing, bubbles, pressure spectra, pictures; docs/mixing.md): its own
# library, linked by fluidbed-mixing and the tests, not by the solver executable. It reads snapshots through io.
file(GLOB FLUIDBED_ANALYSIS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/analysis/*.cpp)
add_library(fluidbed_analysis STATIC ${FLUIDBED_ANALYSIS_SOURCES})
target_link_libraries(fluidbed_analysis PUBLIC fluidbed_core)
