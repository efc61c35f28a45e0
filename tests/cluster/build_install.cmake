# The cluster build (issue 13), run by CTest as `cmake -P`: configure fluidbed as a site without Debian's pkg-config
# names would (pkg-config finds neither PETSc nor HDF5; PETSc by PETSC_DIR, parallel HDF5 by CMake's own search),
# build it, `cmake --install` it into a fresh prefix, and run the installed fluidbed: -help and a tiny run from the
# installed cases, and the installed fluidbed-mixing's default plotting script. Inputs (-D): SRC, WORK, PETSC_DIR,
# BUILD_TYPE, NATIVE, LAUNCHER (ccache or empty), MPIEXEC.
foreach(v SRC WORK PETSC_DIR BUILD_TYPE NATIVE MPIEXEC)
  if(NOT DEFINED ${v} OR "${${v}}" STREQUAL "")
    message(FATAL_ERROR "cluster build test: -D${v}=... is missing")
  endif()
endforeach()
file(REMOVE_RECURSE ${WORK}/build ${WORK}/prefix ${WORK}/run)
file(MAKE_DIRECTORY ${WORK}/no-pkgconfig ${WORK}/run)

function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err WORKING_DIRECTORY ${WORK}/run)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "cluster build test: ${what} failed (${rc}):\n${out}\n${err}")
  endif()
  set(step_output "${out}${err}" PARENT_SCOPE)
endfunction()

set(env ${CMAKE_COMMAND} -E env PKG_CONFIG_LIBDIR=${WORK}/no-pkgconfig PKG_CONFIG_PATH= PETSC_DIR=${PETSC_DIR}
    PETSC_ARCH= --unset=HDF5_DIR --unset=HDF5_ROOT)
set(launch "")
if(LAUNCHER)
  set(launch -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER} -DCMAKE_C_COMPILER_LAUNCHER=${LAUNCHER})
endif()
step("configure" ${env} ${CMAKE_COMMAND} -S ${SRC} -B ${WORK}/build -DFLUIDBED_TESTS=OFF -DCMAKE_BUILD_TYPE=${BUILD_TYPE}
     -DFLUIDBED_NATIVE=${NATIVE} ${launch})
foreach(route "PETSC_DIR ${PETSC_DIR}" "find_package(HDF5), parallel")
  string(FIND "${step_output}" "${route}" at)
  if(at LESS 0)
    message(FATAL_ERROR "cluster build test: the configure did not take the route '${route}':\n${step_output}")
  endif()
endforeach()
step("build" ${env} ${CMAKE_COMMAND} --build ${WORK}/build -j2)
step("install" ${CMAKE_COMMAND} --install ${WORK}/build --prefix ${WORK}/prefix)
foreach(f bin/fluidbed bin/fluidbed-mixing share/fluidbed/cases/demo.yaml share/fluidbed/tools/plot_mixing.py
          share/fluidbed/jobscripts/submit.sh)
  if(NOT EXISTS ${WORK}/prefix/${f})
    message(FATAL_ERROR "cluster build test: ${f} was not installed")
  endif()
endforeach()
step("installed fluidbed -help" ${WORK}/prefix/bin/fluidbed -help)
foreach(text "fluidbed: soft-sphere CFD-DEM" "-dem_diameter")
  string(FIND "${step_output}" "${text}" at)
  if(at LESS 0)
    message(FATAL_ERROR "cluster build test: the installed fluidbed -help does not print '${text}':\n${step_output}")
  endif()
endforeach()
# the installed fluidbed-mixing runs the installed plotting script, found from its own path (no -mixing_plot_script)
step("installed fluidbed-mixing -help" ${WORK}/prefix/bin/fluidbed-mixing -help)
string(FIND "${step_output}" "-mixing_plot_script <now ${WORK}/prefix/share/fluidbed/tools/plot_mixing.py" at)
if(at LESS 0)
  message(FATAL_ERROR "cluster build test: the installed fluidbed-mixing does not default to the installed "
          "plot_mixing.py:\n${step_output}")
endif()
step("installed fluidbed, a tiny run of an installed case" ${MPIEXEC} -n 1 ${WORK}/prefix/bin/fluidbed
     -case ${WORK}/prefix/share/fluidbed/cases/settle.yaml -bed_count 50 -run_time 2e-5 -output_dir ${WORK}/run/out
     -checkpoint_at_end false -run_progress_interval 0)
string(FIND "${step_output}" "done: " at)
if(at LESS 0)
  message(FATAL_ERROR "cluster build test: the installed fluidbed did not finish its run:\n${step_output}")
endif()
message(STATUS "cluster build test: configured without pkg-config's PETSc/HDF5, built, installed, ran")
