# fluidbed-mixing: the solids-mixing analysis of a run's snapshots (docs/mixing.md). The analysis itself lives in
# the library fluidbed_analysis (src/analysis/) so that the tests exercise exactly what this executable runs.
add_executable(fluidbed-mixing main.cpp)
target_link_libraries(fluidbed-mixing PRIVATE fluidbed::analysis)
set_target_properties(fluidbed-mixing PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
