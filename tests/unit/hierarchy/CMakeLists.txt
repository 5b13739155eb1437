patina_add_gtest(NAME hierarchy_unit_tests
  SOURCES hierarchy_test.cpp patch_encoder_test.cpp igea_test.cpp surface_test.cpp out_of_core_test.cpp
          stream_test.cpp
  LIBS patina_bake_lib draco::draco
  LABELS hierarchy
  TIMEOUT 120)
