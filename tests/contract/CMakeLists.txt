# protocol/openapi.yaml checked by outside tools, pinned in this folder's package-lock.json
# (deploy/install-deps.sh runs `npm ci` here): Redocly's linter (0 errors), swagger-parser's
# validator (the OpenAPI 3.0 schema, every $ref resolved), and a walk of every
# route through Stoplight Prism's validating proxy in front of a real patina-server with one
# patina-bake worker on 127.0.0.1 (0 violations, 0 5xx).
find_program(NODE node REQUIRED)
# Offline and quiet: no telemetry, no update check.
set(redocly_env "REDOCLY_TELEMETRY=off;REDOCLY_SUPPRESS_UPDATE_NOTICE=true;NO_COLOR=1")
add_test(NAME contract.openapi_lint
  COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/redocly_lint.js ${PROJECT_SOURCE_DIR}/protocol/openapi.yaml
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(contract.openapi_lint PROPERTIES
  TIMEOUT 60 LABELS "contract;server" ENVIRONMENT "${redocly_env}")
add_test(NAME contract.openapi_swagger_parser
  COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/swagger_parser_validate.js ${PROJECT_SOURCE_DIR}/protocol/openapi.yaml
  WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(contract.openapi_swagger_parser PROPERTIES TIMEOUT 60 LABELS "contract;server")
if(TARGET patina-server AND TARGET patina-bake)
  add_test(NAME contract.prism_walk
    COMMAND ${NODE} ${CMAKE_CURRENT_SOURCE_DIR}/prism_walk.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(contract.prism_walk PROPERTIES
    TIMEOUT 180 LABELS "contract;server" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;FORCE_COLOR=0")
endif()
