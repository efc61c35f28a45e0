# fluidbed-bench-dem: the DEM benchmark of docs/benchmark.md (the protocol shared with the LIGGGHTS/LAMMPS
# peers). tools/bench-dem drives it; the files in peers/ are the peers' inputs, used unchanged or as noted there.
add_executable(fluidbed-bench-dem bench_dem.cpp)
target_link_libraries(fluidbed-bench-dem PRIVATE fluidbed_all)
set_target_properties(fluidbed-bench-dem PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
