# The catalog on real SQLite files: migrations, foreign keys, transactions, two writer processes,
# the job queue's lease/heartbeat/retry rules.
patina_add_gtest(NAME catalog_test
  SOURCES catalog_test.cpp
  LIBS patina_catalog SQLite::SQLite3
  LABELS unit catalog
  TIMEOUT 60)
