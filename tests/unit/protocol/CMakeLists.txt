# Unit tests of patina_protocol: Status, the scene document, camera registrations.
patina_add_gtest(NAME protocol_unit_tests
  SOURCES status_test.cpp scene_test.cpp camera_test.cpp
  LIBS patina_protocol
  LABELS protocol)
