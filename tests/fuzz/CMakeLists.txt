# libFuzzer targets, one per parser of untrusted bytes (patina_add_fuzzer in cmake/PatinaTesting.cmake).
# Each is also a ctest test that runs for a bounded time from its seed corpus in corpus/<name>/.
patina_add_fuzzer(NAME scene_fuzzer SOURCES scene_fuzzer.cpp LIBS patina_protocol CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/scene)
patina_add_fuzzer(NAME camera_fuzzer SOURCES camera_fuzzer.cpp LIBS patina_protocol CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/camera)
# Mesh readers (ingest): each target compiles the readers and the ingest repairs directly, so
# they carry the fuzzer's ASan + UBSan instrumentation.
set(patina_ingest_fuzz_sources
  ${PROJECT_SOURCE_DIR}/bake-worker/src/ingest/ply_reader.cpp
  ${PROJECT_SOURCE_DIR}/bake-worker/src/ingest/obj_reader.cpp
  ${PROJECT_SOURCE_DIR}/bake-worker/src/ingest/stl_reader.cpp
  ${PROJECT_SOURCE_DIR}/bake-worker/src/ingest/gltf_reader.cpp
  ${PROJECT_SOURCE_DIR}/bake-worker/src/ingest/ingest.cpp
  ${PROJECT_SOURCE_DIR}/bake-worker/src/mesh/mesh_edges.cpp
  # the texture transfer ingest runs on a textured scan (ingestMesh only; the fuzzed
  # ingestMeshBytes reads no texture, but the unit is linked)
  ${PROJECT_SOURCE_DIR}/bake-worker/src/color/scan_color.cpp
  ${PROJECT_SOURCE_DIR}/bake-worker/src/color/color_space.cpp
  ${PROJECT_SOURCE_DIR}/bake-worker/src/color/photo_image.cpp
  ${PROJECT_SOURCE_DIR}/bake-worker/src/parallel_for.cpp)
foreach(format ply obj stl mtl gltf)
  patina_add_fuzzer(NAME ${format}_fuzz SOURCES ${format}_fuzz.cpp ${patina_ingest_fuzz_sources}
    INCLUDES ${PROJECT_SOURCE_DIR}/bake-worker/src
    LIBS patina_protocol ${PATINA_OIIO_LIBRARY} ${PATINA_OIIO_UTIL_LIBRARY} draco::draco Threads::Threads
    CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${format})
endforeach()
# The streamed binary-PLY ingest (issue 20 item 4) against the in-memory ingest of the same
# bytes: instrumented itself, the rest (the in-memory reference, the normals) from the library.
patina_add_fuzzer(NAME streamed_ply_fuzz
  SOURCES streamed_ply_fuzz.cpp ${PROJECT_SOURCE_DIR}/bake-worker/src/ingest/streamed_ply.cpp
  INCLUDES ${PROJECT_SOURCE_DIR}/bake-worker/src
  LIBS patina_bake_lib
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/streamed_ply)
# Every API route through the real router and error boundary, with fuzzed bodies (issue 12
# item 1): the server's route sources are compiled in, so they carry the instrumentation.
patina_add_fuzzer(NAME route_fuzzer SOURCES route_fuzzer.cpp ${PATINA_SERVER_ROUTE_SOURCES}
  INCLUDES ${PROJECT_SOURCE_DIR}/server/src
  LIBS patina_protocol patina_scan_archive patina_catalog patina_blobstore patina_skyprobe Boost::headers Threads::Threads SQLite::SQLite3 OpenSSL::Crypto ZLIB::ZLIB
  SECONDS 60 CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/route)
# PUT /cameras as multipart/form-data: the streaming reader (fed whole and in pieces must agree)
# and the registration its parts make.
patina_add_fuzzer(NAME multipart_fuzzer SOURCES multipart_fuzzer.cpp ${PROJECT_SOURCE_DIR}/server/src/multipart_reader.cpp
  INCLUDES ${PROJECT_SOURCE_DIR}/server/src
  LIBS patina_protocol
  CORPUS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/multipart)
if(TARGET route_fuzzer)
  target_compile_definitions(route_fuzzer PRIVATE PATINA_VERSION="${PROJECT_VERSION}")
endif()
