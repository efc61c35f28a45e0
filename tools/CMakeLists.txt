# Each tool with compiled sources lives in its own folder here (tools/mixing -> fluidbed-mixing, ...);
# every folder that has a CMakeLists.txt is added. Scripts (setup.sh, bench-dem, plots) need no build.
file(GLOB FLUIDBED_TOOL_DIRS CONFIGURE_DEPENDS LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d ${FLUIDBED_TOOL_DIRS})
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
