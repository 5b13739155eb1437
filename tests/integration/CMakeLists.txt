# patina_add_server_test(NAME n SOURCES files... [LIBS libs...] LABELS labels... TIMEOUT s
#                        DEPENDS targets... [POSTGRES])
# A gtest binary that drives real patina-server / patina-bake processes through server_harness.h.
# POSTGRES registers its cases a second time, as pg.<case> with the label `postgres` and
# PATINA_TEST_CATALOG=postgresql: the same tests on a PostgreSQL catalog the test process starts
# (tests/support/test_catalog.h).
function(patina_add_server_test)
  cmake_parse_arguments(T "POSTGRES" "NAME;TIMEOUT" "SOURCES;LIBS;LABELS;DEPENDS" ${ARGN})
  patina_add_gtest(NAME ${T_NAME}
    SOURCES ${T_SOURCES}
    LIBS patina_catalog patina_test_postgres ${T_LIBS} SQLite::SQLite3 Boost::headers Threads::Threads
    LABELS ${T_LABELS}
    TIMEOUT ${T_TIMEOUT})
  add_dependencies(${T_NAME} ${T_DEPENDS})
  if(T_POSTGRES)
    gtest_discover_tests(${T_NAME}
      TEST_PREFIX pg.
      WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
      PROPERTIES TIMEOUT ${T_TIMEOUT} ENVIRONMENT PATINA_TEST_CATALOG=postgresql
      TEST_LIST ${T_NAME}_PG_TESTS
      DISCOVERY_TIMEOUT 60)
    patina_label_discovered_tests(${T_NAME}_PG_TESTS "${T_LABELS};postgres")
  endif()
endfunction()

# A real patina-server on 127.0.0.1 (ephemeral port) with real patina-bake worker processes and
# a real catalog: uploads (PUT, tus interrupted and resumed), bakes, chunks over HTTP and
# WebSocket decoded with Draco, worker/server SIGKILL recovery, failed bakes.
patina_add_server_test(NAME server_integration_test
  SOURCES server_integration_test.cpp
  LIBS patina_bake_lib draco::draco
  LABELS integration server
  TIMEOUT 180
  DEPENDS patina-server patina-bake
  POSTGRES)

# Issue 6 item 4 / issue 4: photos + cameras uploaded through the API, the colour quality report
# and the staff adjustment routes (weight, exclusion, correction) re-baking through a real worker.
patina_add_server_test(NAME color_integration_test
  SOURCES color_integration_test.cpp
  LIBS patina_bake_lib draco::draco
  LABELS integration server color
  TIMEOUT 180
  DEPENDS patina-server patina-bake
  POSTGRES)

# Issue 18 item 6: sky probes uploaded through the API (checked on arrival, listed, removed) and a
# site baked with them through a real worker (sky.probe in the published index).
patina_add_server_test(NAME probe_integration_test
  SOURCES probe_integration_test.cpp
  LIBS patina_bake_lib ${PATINA_OIIO_LIBRARY} ${PATINA_OIIO_UTIL_LIBRARY}
  LABELS integration server sun
  TIMEOUT 180
  DEPENDS patina-server patina-bake)

# Re-bakes through the API (POST /bake with one effect changed) reuse the worker's bake cache.
patina_add_server_test(NAME rebake_integration_test
  SOURCES rebake_integration_test.cpp
  LIBS patina_bake_lib draco::draco
  LABELS integration server pipeline
  TIMEOUT 180
  DEPENDS patina-server patina-bake
  POSTGRES)

# Issue 4 item 4: WebSocket chunk requests against a real patina-server with a saturated send
# queue: priority order, cancellation, bounded server memory (RSS) while the client reads nothing.
patina_add_server_test(NAME ws_priority_integration_test
  SOURCES ws_priority_integration_test.cpp
  LABELS integration server
  TIMEOUT 120
  DEPENDS patina-server
  POSTGRES)

# Issue 12 item 4: no worker holds a socket of the server (restart right after kill -9 binds the
# same port; a respawned worker holds none of the clients' sockets), and a bake cut off by a
# server stop (SIGTERM or SIGKILL) is requeued without using an attempt.
patina_add_server_test(NAME server_lifecycle_test
  SOURCES server_lifecycle_test.cpp
  LABELS integration server
  TIMEOUT 240
  DEPENDS patina-server patina-bake
  POSTGRES)

# Issue 13 item 4: two patina-servers, three stand-alone workers sharing one catalog (PostgreSQL
# started by the test, and SQLite) and blob root, Debian's nginx in front
# (deploy/nginx/patina.conf); the walk and the faults (server killed mid-upload, worker killed
# mid-bake, PostgreSQL restarted mid-bake, blob store out of space), then the catalog, files and
# uploads checked.
patina_add_server_test(NAME multinode_test
  SOURCES multinode_test.cpp
  LIBS draco::draco
  LABELS integration multinode
  TIMEOUT 300
  DEPENDS patina-server patina-bake)

# deploy/: the systemd units (systemd-analyze verify), the Kubernetes manifests (parsed, their
# references checked) and the nginx template (nginx -t), by deploy/check_deploy.py.
add_test(NAME deploy.systemdUnitsVerify COMMAND python3 ${PROJECT_SOURCE_DIR}/deploy/check_deploy.py systemd
                                                ${PROJECT_BINARY_DIR}/bin)
add_test(NAME deploy.kubernetesManifestsHold COMMAND python3 ${PROJECT_SOURCE_DIR}/deploy/check_deploy.py kubernetes)
add_test(NAME deploy.nginxConfigParses COMMAND python3 ${PROJECT_SOURCE_DIR}/deploy/check_deploy.py nginx)
set_tests_properties(deploy.systemdUnitsVerify deploy.kubernetesManifestsHold deploy.nginxConfigParses
                     PROPERTIES LABELS deploy)

# The viewer (Debian Chromium, tests/e2e/PatinaStack.js) renders igea through nginx, over the
# WebSocket and over HTTP.
find_program(NODE node)
if(NODE AND PATINA_BUILD_WEB AND TARGET patina-server AND TARGET patina-bake)
  add_test(NAME multinode.viewerThroughNginx
    COMMAND ${NODE} --test --test-reporter=spec --test-concurrency=1 ${CMAKE_CURRENT_SOURCE_DIR}/multinode_viewer.test.js
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(multinode.viewerThroughNginx PROPERTIES
    TIMEOUT 240 LABELS "integration;multinode;e2e;web" RUN_SERIAL TRUE
    ENVIRONMENT "PATINA_SERVER=$<TARGET_FILE:patina-server>;PATINA_WEB_DIST=${PROJECT_SOURCE_DIR}/web-client/dist;PATINA_ARTIFACTS=${PROJECT_BINARY_DIR}/test-artifacts")
endif()

# Issue 13 item 2: publishing through the blob store, crash-safe between its steps (a worker
# killed by PATINA_FAILPOINT after writing the files, after the commit) and out of space (the
# worker's --blob-quota).
patina_add_server_test(NAME publish_crash_test
  SOURCES publish_crash_test.cpp
  LIBS patina_bake_lib
  LABELS integration pipeline
  TIMEOUT 180
  DEPENDS patina-server patina-bake
  POSTGRES)

# Issue 15 item 2: a deviation reference resolved (or refused, naming it) when the bake is queued,
# and measured by a real worker against the reference version's file.
patina_add_server_test(NAME deviation_integration_test
  SOURCES deviation_integration_test.cpp
  LIBS patina_bake_lib draco::draco
  LABELS integration server deviation
  TIMEOUT 180
  DEPENDS patina-server patina-bake
  POSTGRES)

# Issue 14: technical prints through the API and real workers (rendered, served, refused, a worker
# killed mid-print and retried). SQLite only: the test opens DATA/patina.sqlite itself.
patina_add_server_test(NAME print_job_test
  SOURCES print_job_test.cpp
  LIBS patina_bake_lib
  LABELS integration server print
  TIMEOUT 240
  DEPENDS patina-server patina-bake)

# Issue 19 items 1, 4, 5: token lifecycle (revoked and expired tokens refused, their WebSockets
# closed with the reason), admin-only routes, one audit row per write, heavy-route rate limits.
patina_add_server_test(NAME staff_integration_test
  SOURCES staff_integration_test.cpp
  LABELS integration server
  TIMEOUT 120
  DEPENDS patina-server
  POSTGRES)

# Issue 19 item 3: model management (rename, visibility, delete with shared uploads kept,
# thumbnails rendered at publish).
patina_add_server_test(NAME manage_integration_test
  SOURCES manage_integration_test.cpp
  LIBS patina_bake_lib ${PATINA_OIIO_LIBRARY} ${PATINA_OIIO_UTIL_LIBRARY}
  LABELS integration server
  TIMEOUT 300
  DEPENDS patina-server patina-bake
  POSTGRES)

# Issue 19 item 2: sign-in for the web pages (session cookie, CSRF, Origin, logout, --trust-proxy),
# cookie and first-message WebSocket authentication.
patina_add_server_test(NAME session_integration_test
  SOURCES session_integration_test.cpp
  LABELS integration server
  TIMEOUT 120
  DEPENDS patina-server
  POSTGRES)
