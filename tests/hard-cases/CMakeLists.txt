# Hard cases, one executable per area (file prefix = the area).

# --- hierarchy (issue 3) ---
patina_add_gtest(NAME hierarchy_hard_cases
  SOURCES hierarchy_hard_cases_test.cpp
  LIBS patina_bake_lib draco::draco)
# --- end hierarchy ---
