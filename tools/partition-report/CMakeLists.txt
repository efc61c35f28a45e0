# fluidbed-partition-report: particles, ghosts and neighbour ranks per rank of the DMDA and the METIS particle
# maps for rank counts that are not run (docs/partition.md). The partitioner and the statistics live in
# the library fluidbed_parallel (src/parallel/metis_partition.cpp, partition_report.cpp), so the tests check what this
# reports.
add_executable(fluidbed-partition-report main.cpp)
target_link_libraries(fluidbed-partition-report PRIVATE fluidbed::io)
set_target_properties(fluidbed-partition-report PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
