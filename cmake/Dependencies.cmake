# Finds the stack (Open MPI, PETSc, parallel HDF5, METIS, GoogleTest) and stops at configure time with the
# Debian package to install when one is missing. tools/setup.sh installs all of them.

function(fluidbed_missing what pkg)
  message(FATAL_ERROR
    "fluidbed: ${what} was not found.\n"
    "  Install the Debian package:  apt-get install ${pkg}\n"
    "  (or run tools/setup.sh, which installs every dependency and builds).")
endfunction()

find_package(MPI COMPONENTS C CXX QUIET)
if(NOT MPI_FOUND)
  fluidbed_missing("MPI (Open MPI compilers and headers)" "openmpi-bin libopenmpi-dev")
endif()

find_package(PkgConfig QUIET)
if(NOT PKG_CONFIG_FOUND)
  fluidbed_missing("pkg-config" "pkg-config")
endif()

pkg_check_modules(PETSC QUIET IMPORTED_TARGET petsc)
if(NOT PETSC_FOUND)
  fluidbed_missing("PETSc (pkg-config 'petsc')" "petsc-dev")
endif()
if(PETSC_VERSION VERSION_LESS 3.18)
  message(FATAL_ERROR "fluidbed needs PETSc >= 3.18, found ${PETSC_VERSION}. Install petsc-dev from Debian 12 or newer.")
endif()

pkg_check_modules(HDF5P QUIET IMPORTED_TARGET hdf5-openmpi)
if(NOT HDF5P_FOUND)
  fluidbed_missing("parallel HDF5 (pkg-config 'hdf5-openmpi')" "libhdf5-openmpi-dev")
endif()

find_path(METIS_INCLUDE_DIR metis.h)
find_library(METIS_LIBRARY metis)
if(NOT METIS_INCLUDE_DIR OR NOT METIS_LIBRARY)
  fluidbed_missing("METIS (metis.h, libmetis)" "libmetis-dev")
endif()
add_library(fluidbed_metis INTERFACE)
target_include_directories(fluidbed_metis INTERFACE ${METIS_INCLUDE_DIR})
target_link_libraries(fluidbed_metis INTERFACE ${METIS_LIBRARY})

# libyaml: the case-file reader (every key's line in the messages). PETSc's YAML support uses the same library.
find_path(YAML_INCLUDE_DIR yaml.h HINTS ${YAML_DIR}/include $ENV{YAML_DIR}/include)
find_library(YAML_LIBRARY yaml HINTS ${YAML_DIR}/lib $ENV{YAML_DIR}/lib)
if(NOT YAML_INCLUDE_DIR OR NOT YAML_LIBRARY)
  fluidbed_missing("libyaml (yaml.h, libyaml)" "libyaml-dev")
endif()
add_library(fluidbed_yaml INTERFACE)
target_include_directories(fluidbed_yaml INTERFACE ${YAML_INCLUDE_DIR})
target_link_libraries(fluidbed_yaml INTERFACE ${YAML_LIBRARY})

if(FLUIDBED_TESTS OR NOT DEFINED FLUIDBED_TESTS)
  find_package(GTest QUIET)
  if(NOT GTest_FOUND)
    fluidbed_missing("GoogleTest" "libgtest-dev googletest")
  endif()
endif()

message(STATUS "fluidbed: PETSc ${PETSC_VERSION}, HDF5 ${HDF5P_VERSION}, MPI ${MPI_CXX_VERSION}, METIS ${METIS_LIBRARY}")
