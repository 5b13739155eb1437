patina_add_gtest(NAME pipeline_unit_tests
  SOURCES pipeline_test.cpp
  LIBS patina_bake_lib patina_catalog
  LABELS hierarchy pipeline
  TIMEOUT 120)
