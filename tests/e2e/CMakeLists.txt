# End-to-end tests of the web client: a real patina-server (+ one patina-bake worker) on
# 127.0.0.1 and Debian's chromium, headless with SwiftShader, driven by playwright-core from
# web-client/node_modules. Needs the bundle (PATINA_BUILD_WEB) and the two binaries.
find_program(NODE node)
if(NODE AND PATINA_BUILD_WEB AND TARGET patina-server AND TARGET patina-bake)
  add_test(NAME e2e.web
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/web_viewer.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.web PROPERTIES
    TIMEOUT 300 LABELS "e2e;web" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # The upload page's colour report (photos + cameras, x1/2 re-bake); patina-bake generate-photos
  # makes its photo set (patina-bake sits beside patina-server in bin/).
  add_test(NAME e2e.color
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/color_report.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.color PROPERTIES
    TIMEOUT 180 LABELS "e2e;web;color" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # Issue 15 items 3-5: versions (roll back on the staff page, shown by the viewer and the list),
  # hot-spot occlusion, list and keyboard, image uploads refused (400/413), the kiosk layout.
  add_test(NAME e2e.inspection
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/inspection_tools.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.inspection PROPERTIES
    TIMEOUT 420 LABELS "e2e;web" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # Issue 14 item 5: the viewer tools (orthographic views and scale bar, the section plane and
  # what it keeps from being fetched, measuring refined to full resolution, the Print… dialog).
  add_test(NAME e2e.viewer_tools
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/viewer_tools.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.viewer_tools PROPERTIES
    TIMEOUT 420 LABELS "e2e;web" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # Issue 19 item 3: thumbnails in the model list, rename / make private / delete on the staff
  # page, the "private" page a signed-out visitor gets.
  add_test(NAME e2e.model_management
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/model_management.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.model_management PROPERTIES
    TIMEOUT 300 LABELS "e2e;web" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # Issue 15 items 1 and 6: the compare view (linked cameras, unlinking, swipe, two versions, a
  # layout's pairing, bad sides named on the page) and the mini-view's dummy.
  add_test(NAME e2e.compare
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/compare_view.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.compare PROPERTIES
    TIMEOUT 420 LABELS "e2e;web" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # Issue 19 item 2: sign-in through the page (HttpOnly cookie, back to the page that sent one
  # there), an upload by the cookie alone, the admins' token page (create, shown once, revoke),
  # sign-out sending a staff page to sign-in.
  add_test(NAME e2e.signin
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/sign_in.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.signin PROPERTIES
    TIMEOUT 240 LABELS "e2e;web" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # Issue 15 item 7: the default look (crease contrast and clipping on igea with AO + SH).
  add_test(NAME e2e.look
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/default_look.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.look PROPERTIES
    TIMEOUT 240 LABELS "e2e;web" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # Issue 18 item 5: the upload page's site data (validated beside each field, the sun-path plot)
  # reaches the bake: the job's scene and the index schedule carry the latitude/date entered.
  add_test(NAME e2e.upload_site
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/upload_site.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.upload_site PROPERTIES
    TIMEOUT 240 LABELS "e2e;web;sun" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # Issue 18 items 1-4: a site's day — a generated temple front baked at Athens; sunrise dim and
  # warm against noon with auto exposure off, as bright with it on; the sky dome and the sun disc
  # at the step's direction; the time-lapse from ?play=1 and the keys.
  add_test(NAME e2e.site_day
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/site_day.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.site_day PROPERTIES
    TIMEOUT 300 LABELS "e2e;web" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
  # Issue 16: a plain mesh uploaded through the page with the default preset renders shaded grey
  # (pixels read back), never the no-data tint.
  add_test(NAME e2e.plain_mesh
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/plain_mesh_look.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.plain_mesh PROPERTIES
    TIMEOUT 180 LABELS "e2e;web;color" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
endif()
