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
# Bakes by blocks (issue 20): tests/bench/block_bench.cpp, error vs time vs memory.
add_executable(block_bench block_bench.cpp)
target_link_libraries(block_bench PRIVATE patina_bake_lib embree Threads::Threads)
patina_set_warnings(block_bench)
set_target_properties(block_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end lighting ---

# --- ingest (issue 2): tests/bench/ingest_bench.cpp, driven by tests/bench/ingest_bench.sh ---
add_executable(ingest_bench ingest_bench.cpp)
target_link_libraries(ingest_bench PRIVATE patina_bake_lib OpenMeshCore)
patina_set_warnings(ingest_bench)
set_target_properties(ingest_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end ingest ---

# --- colour (issue 6): tests/bench/color_bench.cpp ---
add_executable(color_bench color_bench.cpp)
target_link_libraries(color_bench PRIVATE patina_bake_lib)
target_compile_definitions(color_bench PRIVATE PATINA_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data"
                                               PATINA_BINARY_DIR="${PROJECT_BINARY_DIR}")
patina_set_warnings(color_bench)
set_target_properties(color_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end colour ---

# --- hierarchy (issue 3): tests/bench/hierarchy_bench.cpp ---
add_executable(hierarchy_bench hierarchy_bench.cpp)
target_link_libraries(hierarchy_bench PRIVATE patina_bake_lib draco::draco meshoptimizer::meshoptimizer
                                              OpenMeshCore OpenMeshTools)
patina_set_warnings(hierarchy_bench)
set_target_properties(hierarchy_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end hierarchy ---

# --- sun and sky: tests/bench/sun_bench.cpp ---
add_executable(sun_bench sun_bench.cpp)
target_link_libraries(sun_bench PRIVATE patina_bake_lib)
target_compile_definitions(sun_bench PRIVATE PATINA_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
patina_set_warnings(sun_bench)
set_target_properties(sun_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end sun and sky ---

# --- deviation maps (issue 15 item 2): tests/bench/deviation_bench.cpp ---
add_executable(deviation_bench deviation_bench.cpp)
target_link_libraries(deviation_bench PRIVATE patina_bake_lib)
target_compile_definitions(deviation_bench PRIVATE PATINA_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
patina_set_warnings(deviation_bench)
set_target_properties(deviation_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end deviation maps ---

# --- catalog (issue 13): tests/bench/catalog_bench.cpp, job claims/s on SQLite vs PostgreSQL ---
add_executable(catalog_bench catalog_bench.cpp)
target_link_libraries(catalog_bench PRIVATE patina_catalog patina_test_postgres)
patina_set_warnings(catalog_bench)
set_target_properties(catalog_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end catalog ---

# --- technical prints (issue 14): tests/bench/print_bench.cpp, tests/bench/print_bench.sh ---
add_executable(print_bench print_bench.cpp)
find_library(PATINA_PRINT_BENCH_OIIO OpenImageIO REQUIRED)
find_library(PATINA_PRINT_BENCH_OIIO_UTIL OpenImageIO_Util REQUIRED)
target_link_libraries(print_bench PRIVATE patina_bake_lib ${PATINA_PRINT_BENCH_OIIO} ${PATINA_PRINT_BENCH_OIIO_UTIL})
patina_set_warnings(print_bench)
set_target_properties(print_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end technical prints ---

# --- scan colour (issue 16): tests/bench/scan_color_bench.cpp ---
add_executable(scan_color_bench scan_color_bench.cpp)
target_link_libraries(scan_color_bench PRIVATE patina_bake_lib)
patina_set_warnings(scan_color_bench)
set_target_properties(scan_color_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
# --- end scan colour ---
# --- glTF input (issue 16): tests/bench/gltf_bench.cpp (GLB ingest MB/s, plain and Draco) ---
add_executable(gltf_bench gltf_bench.cpp)
target_link_libraries(gltf_bench PRIVATE patina_bake_lib)
patina_set_warnings(gltf_bench)
set_target_properties(gltf_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
