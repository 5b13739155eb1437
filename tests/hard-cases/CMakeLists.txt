# Hard cases: inputs that trip naive code, and regressions of fuzzer-found crashes.
# One executable per owner; file names carry the owner's prefix (ingest_, hierarchy_, ...).
patina_add_gtest(NAME ingest_hard_cases_test
  SOURCES ingest_hard_cases_test.cpp
  LIBS patina_bake_lib
  LABELS ingest hard-cases
  TIMEOUT 60)

# --- hierarchy (issue 3) ---
patina_add_gtest(NAME hierarchy_hard_cases
  SOURCES hierarchy_hard_cases_test.cpp
  LIBS patina_bake_lib draco::draco
  LABELS hierarchy hard-cases
  TIMEOUT 120)
# --- end hierarchy ---
target_link_options(ingest_hard_cases_test PRIVATE LINKER:--as-needed)  # see tests/unit/ingest
