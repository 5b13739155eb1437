# Test helpers, used by every tests/*/CMakeLists.txt.
find_package(GTest REQUIRED)
include(GoogleTest)

# patina_add_gtest(NAME <name> SOURCES <files...> LIBS <targets...> [LABELS <labels...>] [TIMEOUT s])
# One GoogleTest executable; every TEST() becomes one ctest test. Tests run from the source root
# so `../shared/data/...` resolves as the README promises.
function(patina_add_gtest)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_compile_definitions(${T_NAME} PRIVATE
    PATINA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PATINA_BINARY_DIR="${PROJECT_BINARY_DIR}"
    PATINA_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
  # tests/support: the helpers every test area may use (test_files.h, ...).
  target_include_directories(${T_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  patina_set_warnings(${T_NAME})
  set_target_properties(${T_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  gtest_discover_tests(${T_NAME}
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
    PROPERTIES TIMEOUT ${T_TIMEOUT}
    TEST_LIST ${T_NAME}_TESTS
    DISCOVERY_TIMEOUT 60)
  if(T_LABELS)
    patina_label_discovered_tests(${T_NAME}_TESTS "${T_LABELS}")
  endif()
endfunction()

# patina_label_discovered_tests(<TEST_LIST variable> <labels>)
# gtest_discover_tests flattens a list-valued LABELS property ("unit;catalog" becomes two
# words), so labels are set by a second include file that runs after the discovered tests.
function(patina_label_discovered_tests list labels)
  set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${list}_labels.cmake)
  file(WRITE ${labels_file} "if(${list})\n  set_tests_properties(\${${list}} PROPERTIES LABELS \"${labels}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_file})
endfunction()

# patina_add_fuzzer(NAME <name> SOURCES <files...> [INCLUDES dirs] [LIBS libs] [SECONDS n] [CORPUS dir])
# A libFuzzer target (clang only) built with ASan + UBSan, and a ctest test that runs it for a
# bounded time from its seed corpus. A crash fails the test; the crashing input is left in
# build/fuzz-artifacts/ to become a regression test.
function(patina_add_fuzzer)
  cmake_parse_arguments(F "" "NAME;SECONDS;CORPUS" "SOURCES;INCLUDES;LIBS" ${ARGN})
  if(NOT PATINA_FUZZ OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    return()
  endif()
  if(NOT F_SECONDS)
    set(F_SECONDS 20)
  endif()
  add_executable(${F_NAME} ${F_SOURCES})
  target_include_directories(${F_NAME} PRIVATE ${F_INCLUDES})
  target_compile_options(${F_NAME} PRIVATE ${PATINA_FUZZ_FLAGS})
  target_link_options(${F_NAME} PRIVATE ${PATINA_FUZZ_FLAGS})
  target_link_libraries(${F_NAME} PRIVATE ${F_LIBS})
  set_target_properties(${F_NAME} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set(artifacts ${PROJECT_BINARY_DIR}/fuzz-artifacts/${F_NAME}/)
  set(work ${PROJECT_BINARY_DIR}/fuzz-corpus/${F_NAME})
  add_test(NAME fuzz.${F_NAME}
    COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1
      sh -c "mkdir -p '${artifacts}' '${work}' && exec '$<TARGET_FILE:${F_NAME}>' -max_total_time=${F_SECONDS} -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 -artifact_prefix='${artifacts}' '${work}' ${F_CORPUS}")
  set_tests_properties(fuzz.${F_NAME} PROPERTIES TIMEOUT 600 LABELS fuzz)
endfunction()
