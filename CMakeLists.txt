cmake_minimum_required(VERSION 3.20)
project(fluidbed VERSION 0.1.0 LANGUAGES C CXX)

# fluidbed: CFD-DEM of dense gas-fluidized beds (see README.md and docs/).
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type (Release, Debug, RelWithDebInfo)" FORCE)
endif()
# -O3 with the host's instruction set: the DEM contact kernel vectorises better with it.
# FLUIDBED_NATIVE=OFF gives a portable binary for heterogeneous clusters (a login node's CPU may not be the compute
# nodes'; docs/install.md).
option(FLUIDBED_NATIVE "Optimise for the build machine's CPU (-march=native)" ON)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O3 -g -DNDEBUG")
if(FLUIDBED_NATIVE)
  add_compile_options($<$<CONFIG:Release,RelWithDebInfo>:-march=native>)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter $<$<COMPILE_LANGUAGE:CXX>:-Wno-restrict>)

include(cmake/Dependencies.cmake)

# An installed fluidbed finds its site's PETSc, HDF5 and MPI where it was linked against them (no LD_LIBRARY_PATH).
include(GNUInstallDirs)
set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)

add_subdirectory(src)
add_subdirectory(tools)

# cmake --install build --prefix PREFIX: the executables in PREFIX/bin; the cases, the scripts of tools/ and the
# jobscripts in PREFIX/share/fluidbed (docs/install.md).
install(TARGETS fluidbed fluidbed-mixing fluidbed-partition-report fluidbed-bench-dem
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY cases/ DESTINATION ${CMAKE_INSTALL_DATADIR}/fluidbed/cases FILES_MATCHING PATTERN "*.yaml")
install(DIRECTORY tools/ DESTINATION ${CMAKE_INSTALL_DATADIR}/fluidbed/tools USE_SOURCE_PERMISSIONS
        PATTERN "CMakeLists.txt" EXCLUDE PATTERN "*.cpp" EXCLUDE PATTERN "*.hpp" EXCLUDE PATTERN "__pycache__" EXCLUDE)
install(DIRECTORY jobscripts/ DESTINATION ${CMAKE_INSTALL_DATADIR}/fluidbed/jobscripts USE_SOURCE_PERMISSIONS)

option(FLUIDBED_TESTS "Build the GoogleTest suite" ON)
if(FLUIDBED_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
