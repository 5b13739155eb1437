# Test areas. Each area's folder lists its own targets (patina_add_gtest / patina_add_fuzzer /
# add_test); an area appears here once it exists.
foreach(area
    support unit/protocol unit/blobstore unit/catalog unit/ingest unit/pipeline unit/hierarchy unit/lighting unit/server unit/color
    unit/sun unit/deviation unit/print unit/export
    hard-cases integration soak fuzz e2e web bench export)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
# protocol/openapi.yaml against outside tools (its own npm lockfile; deploy/install-deps.sh).
add_subdirectory(contract)

# The house style, as tests so that deploy/test.sh fails when it fails (deploy/lint.sh).
add_test(NAME lint.clang-format COMMAND ${PROJECT_SOURCE_DIR}/deploy/lint.sh --only clang-format)
add_test(NAME lint.eslint COMMAND ${PROJECT_SOURCE_DIR}/deploy/lint.sh --only eslint)
set_tests_properties(lint.clang-format lint.eslint PROPERTIES LABELS lint)
# clang-tidy over every project unit of this build's compile_commands.json, in batches
# (deploy/clang_tidy_cached.py). A cold run is ~1,000 s of CPU (166 units, measured
# 2026-12-17), so units whose key (preprocessed source + flags + clang-tidy + .clang-tidy) is in
# the committed deploy/clang-tidy-verdicts.txt or the local cache are not checked again: a clean
# clone checks only what changed since the last `deploy/lint.sh --record-tidy`.
option(PATINA_CLANG_TIDY_TEST "register clang-tidy as the ctest test lint.clang-tidy" ON)
if(PATINA_CLANG_TIDY_TEST)
  add_test(NAME lint.clang-tidy
    COMMAND ${PROJECT_SOURCE_DIR}/deploy/lint.sh --only clang-tidy --build-dir ${PROJECT_BINARY_DIR})
  set_tests_properties(lint.clang-tidy PROPERTIES TIMEOUT 3600 COST 100000 LABELS lint)
endif()
