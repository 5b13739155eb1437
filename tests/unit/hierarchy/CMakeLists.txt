patina_add_gtest(NAME hierarchy_unit_tests
  SOURCES hierarchy_test.cpp
  LIBS patina_bake_lib)
