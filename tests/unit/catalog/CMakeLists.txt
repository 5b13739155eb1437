# The catalog on real stores, both implementations: SQLite files and a PostgreSQL 15 server the
# test starts itself (tests/support/postgres_fixture.h): migrations, foreign keys, transactions,
# two writer processes, the job queue's lease/heartbeat/retry rules, reconnecting after a restart.
patina_add_gtest(NAME catalog_test
  SOURCES catalog_test.cpp
  LIBS patina_catalog patina_test_postgres SQLite::SQLite3 PostgreSQL::PostgreSQL
  LABELS unit catalog
  TIMEOUT 120)
# The server's JobWatcher over both catalogs (polling on SQLite, LISTEN/NOTIFY on PostgreSQL).
patina_add_gtest(NAME job_watcher_test
  SOURCES job_watcher_test.cpp
  LIBS patina_server_lib patina_catalog patina_test_postgres
  LABELS unit catalog
  TIMEOUT 120)
target_include_directories(job_watcher_test PRIVATE ${PROJECT_SOURCE_DIR}/server/src)
