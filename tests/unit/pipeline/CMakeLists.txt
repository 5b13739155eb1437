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
