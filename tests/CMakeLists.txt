# Test areas. Each area's folder lists its own targets (patina_add_gtest / patina_add_fuzzer /
# add_test); an area appears here once it exists.
foreach(area
    support unit/protocol unit/blobstore unit/catalog unit/ingest unit/pipeline unit/hierarchy unit/lighting unit/server unit/color
    unit/sun unit/deviation unit/print
    hard-cases integration fuzz e2e web bench)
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
