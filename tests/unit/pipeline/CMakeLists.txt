patina_add_gtest(NAME pipeline_unit_tests
  SOURCES pipeline_test.cpp
  LIBS patina_bake_lib patina_catalog
  LABELS hierarchy pipeline
  TIMEOUT 120)

# The bake cache (re-bakes rerun only what changed): real bakes of a generated mesh, real files.
patina_add_gtest(NAME bake_cache_unit_tests
  SOURCES bake_cache_test.cpp
  LIBS patina_bake_lib patina_catalog draco::draco SQLite::SQLite3
  LABELS pipeline
  TIMEOUT 120)

# bake::parallelFor (the bake's one thread pool) and a worker-thread exception in each stage.
patina_add_gtest(NAME parallel_for_unit_tests
  SOURCES parallel_for_test.cpp stage_failure_test.cpp
  LIBS patina_bake_lib patina_catalog
  LABELS pipeline
  TIMEOUT 120)

# The job runner when a job cannot be baked (malformed inputs, missing uploads, a stage or the
# backend throwing): a real catalog file, the real runner and pipeline.
patina_add_gtest(NAME job_runner_unit_tests
  SOURCES job_runner_test.cpp
  LIBS patina_bake_lib patina_catalog
  LABELS pipeline worker
  TIMEOUT 120)

# Issue 16: a scan uploaded file by file is staged beside its mesh in the job's scratch folder.
patina_add_gtest(NAME scan_staging_test
  SOURCES scan_staging_test.cpp
  LIBS patina_bake_lib patina_catalog
  LABELS pipeline worker ingest
  TIMEOUT 120)

# Issue 20: the streamed bake publishes the in-memory path's bytes; a patina-bake killed at any
# point of the stream (failpoints and timed SIGKILLs) leaves no partial version or temporary file.
patina_add_gtest(NAME stream_publish_tests
  SOURCES stream_publish_test.cpp
  LIBS patina_bake_lib
  LABELS pipeline publish
  TIMEOUT 300)
add_dependencies(stream_publish_tests patina-bake)

# Issue 20 item 4: the streamed binary-PLY ingest gives the in-memory ingest's mesh, report and
# errors, and a geometry-only bake routed from it publishes the in-memory path's bytes.
patina_add_gtest(NAME streamed_ingest_tests
  SOURCES streamed_ingest_test.cpp
  LIBS patina_bake_lib
  LABELS pipeline ingest
  TIMEOUT 300)
