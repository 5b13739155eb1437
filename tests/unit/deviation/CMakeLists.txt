# The deviation map (issue 15 item 2): bakeDeviation inside runBake on real model files: a bumped
# relief against its reference, ICP on igea (../shared/data), no overlap, no effect.
patina_add_gtest(NAME deviation_test
  SOURCES deviation_stage_test.cpp
  LIBS patina_bake_lib patina_catalog draco::draco
  LABELS deviation
  TIMEOUT 300)
