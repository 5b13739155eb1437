# Issue 19 item 6: the soak and the faults, against real patina-server and patina-bake processes
# (tests/integration/server_harness.h). SQLite only: the checks read DATA/patina.sqlite.
# - soak_test: viewers (HTTP, WebSocket), staff (tus, PUT, bakes) and admins (tokens) at once,
#   RSS / descriptors / threads / latency sampled; 90 s in ctest, `--minutes 30 --csv F` by hand.
# - kill_test: SIGKILL of the server and of workers at random points of upload, bake and publish,
#   each followed by a restart and the check of catalog, files and uploads; `--kills N`.
# - disk_full_test: uploads and bakes on a small tmpfs (root only; skipped otherwise).
function(patina_add_soak_test name timeout)
  patina_add_gtest(NAME ${name}
    SOURCES ${name}.cpp
    LIBS patina_catalog patina_test_postgres patina_bake_lib SQLite::SQLite3 Boost::headers Threads::Threads
    LABELS soak
    TIMEOUT ${timeout})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration)
  add_dependencies(${name} patina-server patina-bake)
endfunction()

patina_add_soak_test(soak_test 300)
patina_add_soak_test(kill_test 480)
patina_add_soak_test(disk_full_test 240)
