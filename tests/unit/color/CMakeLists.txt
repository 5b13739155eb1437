# Unit and ground-truth tests of the colour bake (bake-worker/src/color, stage bakeColor).
patina_add_gtest(NAME color_unit_tests
  SOURCES robust_blend_test.cpp color_space_test.cpp view_maps_test.cpp color_mapping_test.cpp bake_color_test.cpp color_correction_test.cpp photo_image_test.cpp camera_files_test.cpp
  LIBS patina_bake_lib
  LABELS color
  TIMEOUT 240)
# photo_image_test writes its inputs (16-bit TIFF, EXR, EXIF orientation) with OpenImageIO itself.
target_link_libraries(color_unit_tests PRIVATE ${PATINA_OIIO_LIBRARY} ${PATINA_OIIO_UTIL_LIBRARY})
# Colour from the scan (issue 16): Spot's texture onto its vertices, materials, texture errors.
patina_add_gtest(NAME scan_color_test
  SOURCES scan_color_test.cpp
  LIBS patina_bake_lib
  LABELS color ingest
  TIMEOUT 120)
target_link_libraries(scan_color_test PRIVATE ${PATINA_OIIO_LIBRARY} ${PATINA_OIIO_UTIL_LIBRARY})
# Colour mapping by blocks (issue 20 item 3): bit-identical to the single BVH on a relief with
# many blocks, independent of the thread count, no files left when cancelled, the stage without a mesh.
patina_add_gtest(NAME color_blocks_test
  SOURCES color_blocks_test.cpp
  LIBS patina_bake_lib
  LABELS color
  TIMEOUT 300)
target_link_libraries(color_blocks_test PRIVATE ${PATINA_OIIO_LIBRARY} ${PATINA_OIIO_UTIL_LIBRARY})
