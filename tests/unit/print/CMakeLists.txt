# Technical prints (issue 14): the calibration solid, prints of it baked by the real pipeline
# (size, scale tags read back by tiffinfo and iinfo, step edges and hole centres in the image,
# section discs and SVG profiles against closed forms), igea's open base section, refusals.
# srgb_byte_test: the exact sRGB byte table against the pow + lround code it replaced.
patina_add_gtest(NAME print_test
  SOURCES calibration_test.cpp print_test.cpp srgb_byte_test.cpp
  LIBS patina_bake_lib patina_catalog
  LABELS print
  TIMEOUT 300)
find_library(PATINA_PRINT_TEST_OIIO OpenImageIO REQUIRED)
find_library(PATINA_PRINT_TEST_OIIO_UTIL OpenImageIO_Util REQUIRED)
target_link_libraries(print_test PRIVATE ${PATINA_PRINT_TEST_OIIO} ${PATINA_PRINT_TEST_OIIO_UTIL})
