# libFuzzer targets, one per parser of untrusted bytes (patina_add_fuzzer in cmake/PatinaTesting.cmake).
# Each is also a ctest test that runs for a bounded time from its seed corpus in corpus/<name>/.
patina_add_fuzzer(NAME scene_fuzzer SOURCES scene_fuzzer.cpp LIBS patina_protocol CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/scene)
patina_add_fuzzer(NAME camera_fuzzer SOURCES camera_fuzzer.cpp LIBS patina_protocol CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/camera)
