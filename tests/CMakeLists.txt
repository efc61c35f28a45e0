# GoogleTest via CTest. Every tests/{unit,mpi,verification}/test_*.cpp is one executable. Its first lines may
# carry a registration header, read here so that adding a test never means editing this file:
#   // fluidbed-test: ranks=1,2,4 timeout=120 labels=dem;mpi
# ranks: each count is one CTest entry NAME.npN run under mpiexec (counts above the core count oversubscribe).
# Without a header a test runs on 1 rank with a 300 s timeout.
add_library(fluidbed_test_main STATIC support/mpi_gtest_main.cpp support/test_util.cpp support/dem_scene.cpp support/checkpoint_read.cpp)
target_include_directories(fluidbed_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(fluidbed_test_main PUBLIC fluidbed_all GTest::gtest)
# the executables, for the tests that run them as a user does (exit status, the one-line error, signals)
target_compile_definitions(fluidbed_test_main PUBLIC FLUIDBED_BIN_DIR="${PROJECT_BINARY_DIR}/bin"
  FLUIDBED_MPIEXEC="${MPIEXEC_EXECUTABLE}")

set(FLUIDBED_MPI_ENV
  "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1;OMPI_MCA_btl_vader_single_copy_mechanism=none;FLUIDBED_SOURCE_DIR=${PROJECT_SOURCE_DIR}")

file(GLOB FLUIDBED_TEST_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/mpi/test_*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/verification/test_*.cpp)

foreach(src ${FLUIDBED_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  get_filename_component(kind_dir ${src} DIRECTORY)
  get_filename_component(kind ${kind_dir} NAME)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE fluidbed_test_main)
  add_dependencies(${name} fluidbed fluidbed-mixing)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)

  set(ranks 1)
  set(timeout 300)
  set(labels ${kind})
  file(STRINGS ${src} header REGEX "^// fluidbed-test:" LIMIT_COUNT 1)
  if(header)
    if(header MATCHES "ranks=([0-9,]+)")
      string(REPLACE "," ";" ranks ${CMAKE_MATCH_1})
    endif()
    if(header MATCHES "timeout=([0-9]+)")
      set(timeout ${CMAKE_MATCH_1})
    endif()
    if(header MATCHES "labels=([A-Za-z0-9_;]+)")
      list(APPEND labels ${CMAKE_MATCH_1})
    endif()
  endif()
  foreach(np ${ranks})
    add_test(NAME ${kind}.${name}.np${np}
      COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} $<TARGET_FILE:${name}>
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
    set_tests_properties(${kind}.${name}.np${np} PROPERTIES TIMEOUT ${timeout} LABELS "${labels}"
      ENVIRONMENT "${FLUIDBED_MPI_ENV}" PROCESSORS ${np})
  endforeach()
endforeach()

# The layer probes and CTest unit.layers_build: an include across a forbidden edge fails to build.
add_subdirectory(layers)

# The cluster build (docs/install.md): a configure + build of the project into the build tree's cluster_build/
# with pkg-config blind to PETSc and HDF5 (PETSc by PETSC_DIR, here Debian's tree standing in for a site's; HDF5 by
# CMake's own search), installed and run. It rebuilds the code: ccache makes that cheap after the first time.
# Label 'cluster' (ctest -L cluster), in the default suite.
set(_cluster_petsc_dir "${PETSC_DIR}")
if(NOT _cluster_petsc_dir AND PKG_CONFIG_FOUND)
  pkg_get_variable(_cluster_petsc_dir petsc prefix)
endif()
find_program(FLUIDBED_CCACHE ccache)
if(_cluster_petsc_dir)
  add_test(NAME cluster.build_install
    COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DWORK=${PROJECT_BINARY_DIR}/cluster_build
      -DPETSC_DIR=${_cluster_petsc_dir} -DBUILD_TYPE=${CMAKE_BUILD_TYPE} -DNATIVE=${FLUIDBED_NATIVE}
      "-DLAUNCHER=${FLUIDBED_CCACHE}" -DMPIEXEC=${MPIEXEC_EXECUTABLE}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/cluster/build_install.cmake)
  set_tests_properties(cluster.build_install PROPERTIES TIMEOUT 1800 LABELS "cluster" ENVIRONMENT "${FLUIDBED_MPI_ENV}"
    PROCESSORS 2)
endif()
