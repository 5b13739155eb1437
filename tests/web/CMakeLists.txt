# The web client's core (web-client/src/core, no WebGL) under Node's test runner; the synthetic
# DAG generator lives beside the tests. Needs `npm ci` in web-client/ only for the Draco decode
# suite (it imports draco3d from web-client/node_modules).
find_program(NODE node REQUIRED)
add_test(NAME web.core
  COMMAND ${NODE} --test --test-reporter=spec ${CMAKE_CURRENT_SOURCE_DIR}/
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web.core PROPERTIES TIMEOUT 120 LABELS web)
