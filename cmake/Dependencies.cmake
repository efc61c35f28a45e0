# Finds the stack (MPI, PETSc, parallel HDF5, METIS, libyaml, GoogleTest) and stops at configure time with what to
# install or set when one is missing. docs/install.md gives the routes:
#   Debian:        the packages of tools/setup.sh, found by pkg-config (petsc, hdf5-openmpi) and the default paths.
#   Spack/modules: PETSC_DIR (+ PETSC_ARCH) for PETSc; HDF5_DIR (its hdf5-config.cmake) or HDF5_ROOT, or CMake's
#                  own search (h5pcc on PATH), for HDF5, which must be the parallel build; METIS_DIR, or the METIS
#                  PETSc was built with (--download-metis); YAML_DIR, or PETSc's libyaml (--download-yaml).
# Each is taken from a CMake variable (-DPETSC_DIR=...) or the environment variable of the same name.
# Every target links the interface libraries fluidbed::petsc, fluidbed::hdf5, fluidbed_metis and fluidbed_yaml.

function(fluidbed_missing what pkg)
  message(FATAL_ERROR
    "fluidbed: ${what} was not found.\n"
    "  Debian/Ubuntu:  apt-get install ${pkg}   (or run tools/setup.sh, which installs every dependency and builds)\n"
    "  Cluster:        see docs/install.md (PETSC_DIR/PETSC_ARCH, HDF5_DIR or HDF5_ROOT, METIS_DIR, YAML_DIR)")
endfunction()

# A path setting from -DNAME=... or the environment.
macro(fluidbed_path_setting name)
  if(NOT DEFINED ${name} AND DEFINED ENV{${name}})
    set(${name} "$ENV{${name}}")
  endif()
endmacro()
foreach(v PETSC_DIR PETSC_ARCH HDF5_DIR HDF5_ROOT METIS_DIR YAML_DIR)
  fluidbed_path_setting(${v})
endforeach()

# ---- MPI ----
find_package(MPI COMPONENTS C CXX QUIET)
if(NOT MPI_FOUND)
  fluidbed_missing("MPI (compilers and headers; on a cluster: module load an MPI)" "openmpi-bin libopenmpi-dev")
endif()

find_package(PkgConfig QUIET)

# ---- PETSc: PETSC_DIR/PETSC_ARCH, else pkg-config 'petsc' ----
add_library(fluidbed_petsc INTERFACE)
add_library(fluidbed::petsc ALIAS fluidbed_petsc)
if(PETSC_DIR)
  set(_petsc_prefix "${PETSC_DIR}")
  if(PETSC_ARCH)
    set(_petsc_prefix "${PETSC_DIR}/${PETSC_ARCH}")
  endif()
  find_path(PETSC_CONF_INCLUDE_DIR petscconf.h PATHS ${_petsc_prefix}/include NO_DEFAULT_PATH)
  find_path(PETSC_INCLUDE_DIR petscsys.h PATHS ${PETSC_DIR}/include ${_petsc_prefix}/include NO_DEFAULT_PATH)
  find_library(PETSC_LIBRARY NAMES petsc petsc_real PATHS ${_petsc_prefix}/lib NO_DEFAULT_PATH)
  if(NOT PETSC_CONF_INCLUDE_DIR OR NOT PETSC_INCLUDE_DIR OR NOT PETSC_LIBRARY)
    message(FATAL_ERROR "fluidbed: PETSC_DIR='${PETSC_DIR}' PETSC_ARCH='${PETSC_ARCH}' holds no PETSc "
      "(looked for ${_petsc_prefix}/include/petscconf.h and ${_petsc_prefix}/lib/libpetsc*). Set PETSC_DIR to the "
      "installation prefix (PETSC_ARCH empty), or to the source tree with its PETSC_ARCH.")
  endif()
  file(STRINGS ${PETSC_INCLUDE_DIR}/petscversion.h _pv REGEX "^#define PETSC_VERSION_(MAJOR|MINOR|SUBMINOR) ")
  set(PETSC_VERSION "")
  foreach(part MAJOR MINOR SUBMINOR)
    string(REGEX MATCH "PETSC_VERSION_${part} +([0-9]+)" _m "${_pv}")
    list(APPEND PETSC_VERSION ${CMAKE_MATCH_1})
  endforeach()
  string(REPLACE ";" "." PETSC_VERSION "${PETSC_VERSION}")
  target_include_directories(fluidbed_petsc INTERFACE ${PETSC_CONF_INCLUDE_DIR} ${PETSC_INCLUDE_DIR})
  target_link_libraries(fluidbed_petsc INTERFACE ${PETSC_LIBRARY})
  # a static libpetsc needs the libraries PETSc was configured with (a shared one carries them)
  if(PETSC_LIBRARY MATCHES "\\.a$" AND EXISTS ${_petsc_prefix}/lib/petsc/conf/petscvariables)
    file(STRINGS ${_petsc_prefix}/lib/petsc/conf/petscvariables _ext REGEX "^PETSC_EXTERNAL_LIB_BASIC =")
    string(REGEX REPLACE "^PETSC_EXTERNAL_LIB_BASIC = *" "" _ext "${_ext}")
    separate_arguments(_ext UNIX_COMMAND "${_ext}")
    target_link_libraries(fluidbed_petsc INTERFACE ${_ext})
  endif()
  set(_petsc_how "PETSC_DIR ${_petsc_prefix}")
else()
  if(PKG_CONFIG_FOUND)
    pkg_check_modules(PETSC QUIET IMPORTED_TARGET petsc)
  endif()
  if(NOT PETSC_FOUND)
    fluidbed_missing("PETSc (set PETSC_DIR [and PETSC_ARCH], or make pkg-config find 'petsc')" "petsc-dev")
  endif()
  target_link_libraries(fluidbed_petsc INTERFACE PkgConfig::PETSC)
  set(_petsc_how "pkg-config")
endif()
if(PETSC_VERSION VERSION_LESS 3.18)
  message(FATAL_ERROR "fluidbed needs PETSc >= 3.18, found ${PETSC_VERSION} (${_petsc_how}).")
endif()

# ---- parallel HDF5: HDF5_DIR/HDF5_ROOT through CMake's FindHDF5, else pkg-config 'hdf5-openmpi', else FindHDF5 ----
add_library(fluidbed_hdf5 INTERFACE)
add_library(fluidbed::hdf5 ALIAS fluidbed_hdf5)
set(_hdf5_done FALSE)
if(NOT HDF5_DIR AND NOT HDF5_ROOT AND PKG_CONFIG_FOUND)
  pkg_check_modules(HDF5P QUIET IMPORTED_TARGET hdf5-openmpi)
  if(HDF5P_FOUND)
    target_link_libraries(fluidbed_hdf5 INTERFACE PkgConfig::HDF5P)
    set(HDF5_VERSION ${HDF5P_VERSION})
    set(_hdf5_how "pkg-config hdf5-openmpi")
    set(_hdf5_done TRUE)
  endif()
endif()
if(NOT _hdf5_done)
  set(HDF5_PREFER_PARALLEL TRUE)
  find_package(HDF5 COMPONENTS C QUIET)
  if(NOT HDF5_FOUND)
    fluidbed_missing("parallel HDF5 (set HDF5_DIR to the directory of hdf5-config.cmake, or HDF5_ROOT to the "
                     "prefix, or put h5pcc on PATH)" "libhdf5-openmpi-dev")
  endif()
  if(NOT HDF5_IS_PARALLEL)
    message(FATAL_ERROR "fluidbed: the HDF5 found (${HDF5_INCLUDE_DIRS}${HDF5_DIR}) is a serial build; fluidbed "
      "writes its files with MPI-IO and needs parallel HDF5 (Spack: hdf5+mpi; modules: the *-mpi or phdf5 one). "
      "Point HDF5_DIR or HDF5_ROOT at it.")
  endif()
  if(TARGET hdf5::hdf5)
    target_link_libraries(fluidbed_hdf5 INTERFACE hdf5::hdf5)
  else()
    target_include_directories(fluidbed_hdf5 INTERFACE ${HDF5_INCLUDE_DIRS})
    target_compile_definitions(fluidbed_hdf5 INTERFACE ${HDF5_DEFINITIONS})
    target_link_libraries(fluidbed_hdf5 INTERFACE ${HDF5_LIBRARIES})
  endif()
  set(_hdf5_how "find_package(HDF5), parallel")
endif()

# ---- METIS (METIS_DIR, PETSc's own, the system) and libyaml (YAML_DIR, PETSc's own, the system) ----
set(_petsc_hints "")
if(PETSC_DIR)
  list(APPEND _petsc_hints ${_petsc_prefix})
endif()
# One header and one library, by <PREFIX>_DIR, PETSc's prefix or the system, as the INTERFACE target fluidbed_<name>;
# the cache variables <PREFIX>_INCLUDE_DIR and <PREFIX>_LIBRARY say what was found.
function(fluidbed_find_plain name prefix header lib what pkg)
  find_path(${prefix}_INCLUDE_DIR ${header} HINTS ${${prefix}_DIR} ${_petsc_hints} PATH_SUFFIXES include)
  find_library(${prefix}_LIBRARY ${lib} HINTS ${${prefix}_DIR} ${_petsc_hints} PATH_SUFFIXES lib lib64)
  if(NOT ${prefix}_INCLUDE_DIR OR NOT ${prefix}_LIBRARY)
    fluidbed_missing("${what} (${header}, lib${lib}; set ${prefix}_DIR)" "${pkg}")
  endif()
  add_library(fluidbed_${name} INTERFACE)
  target_include_directories(fluidbed_${name} INTERFACE ${${prefix}_INCLUDE_DIR})
  target_link_libraries(fluidbed_${name} INTERFACE ${${prefix}_LIBRARY})
endfunction()
fluidbed_find_plain(metis METIS metis.h metis "METIS" "libmetis-dev")
# libyaml: the case-file reader (every key's line in the messages). PETSc's YAML support uses the same library.
fluidbed_find_plain(yaml YAML yaml.h yaml "libyaml" "libyaml-dev")

if(FLUIDBED_TESTS OR NOT DEFINED FLUIDBED_TESTS)
  find_package(GTest QUIET)
  if(NOT GTest_FOUND)
    message(FATAL_ERROR "fluidbed: GoogleTest was not found, and the test suite needs it.\n"
      "  Debian/Ubuntu:  apt-get install libgtest-dev googletest\n"
      "  Cluster:        configure with -DFLUIDBED_TESTS=OFF (or -DGTest_ROOT=<prefix>)")
  endif()
endif()

message(STATUS "fluidbed: PETSc ${PETSC_VERSION} (${_petsc_how}), HDF5 ${HDF5_VERSION} (${_hdf5_how}), "
  "MPI ${MPI_CXX_VERSION}, METIS ${METIS_LIBRARY}, libyaml ${YAML_LIBRARY}")
