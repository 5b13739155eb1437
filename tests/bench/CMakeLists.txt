# Benchmark programs (not run by ctest; results go to docs/benchmarks.md with their commands).
# One section per area; each engineer edits only their own.
if(NOT PATINA_BUILD_BENCHMARKS)
  return()
endif()

# --- lighting (issue 7): tests/bench/lighting_bench.cpp ---
add_executable(lighting_bench lighting_bench.cpp)
target_link_libraries(lighting_bench PRIVATE patina_bake_lib embree Threads::Threads)
target_compile_definitions(lighting_bench PRIVATE PATINA_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
patina_set_warnings(lighting_bench)
set_target_properties(lighting_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end lighting ---
