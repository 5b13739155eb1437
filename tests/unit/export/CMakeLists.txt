# Exports (issue 16): the cut of the DAG at an error, the export jobs' inputs, the GLB writer
# (frame, attributes, Draco read back), the 3D Tiles tree of a baked model and the ENU frame.
# The outside tools' side is tests/export/.
patina_add_gtest(NAME export_test
  SOURCES export_test.cpp
  LIBS patina_bake_lib patina_catalog patina_protocol
  LABELS export
  TIMEOUT 300)
target_link_libraries(export_test PRIVATE draco::draco)
