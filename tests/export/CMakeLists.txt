# Issue 16: Patina's exports read by outside tools (export_tools.test.js): the Khronos
# glTF-Validator, three.js GLTFLoader + DRACOLoader and loaders.gl in Node, Blender's importer
# (headless, with the Draco decoder library below: Debian's blender lacks its own), CesiumJS in
# Debian's Chromium. The npm packages are this folder's (package.json, deploy/install-deps.sh).
add_library(patina_blender_draco SHARED blender_draco.cpp)
target_link_libraries(patina_blender_draco PRIVATE draco::draco)
set_target_properties(patina_blender_draco PROPERTIES OUTPUT_NAME extern_draco
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

find_program(NODE node)
if(NODE AND TARGET patina-bake)
  add_test(NAME export.outside_tools
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/export_tools.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(export.outside_tools PROPERTIES
    TIMEOUT 900 LABELS "export;outside" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_BAKE=$<TARGET_FILE:patina-bake>;PATINA_BLENDER_DRACO=$<TARGET_FILE:patina_blender_draco>;PATINA_DATA=${PROJECT_SOURCE_DIR}/../shared/data")
endif()
# The routes: patina-server + one worker, export.glb and the tiles served from the blob store.
if(NODE AND TARGET patina-server AND TARGET patina-bake)
  add_test(NAME export.routes
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/export_routes.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(export.routes PROPERTIES
    TIMEOUT 600 LABELS "export;integration" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>")
endif()
