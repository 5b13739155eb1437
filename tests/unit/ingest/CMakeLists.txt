# Ingest: format readers, validation and repair, the generator, and the ingest/generate
# subcommands of the real patina-bake binary.
patina_add_gtest(NAME ingest_test
  SOURCES ply_reader_test.cpp obj_reader_test.cpp stl_reader_test.cpp ingest_test.cpp generate_test.cpp
          cli_ingest_test.cpp
  LIBS patina_bake_lib nlohmann_json::nlohmann_json
  LABELS ingest
  TIMEOUT 120)
add_dependencies(ingest_test patina-bake)
# Only the libraries the ingest code uses are loaded (patina_bake_lib's link interface carries
# OpenImageIO & co., whose loading costs ~0.5 s per test process on the 2-core machine).
target_link_options(ingest_test PRIVATE LINKER:--as-needed)
# A scan as one ZIP (issue 16): unpacking rules, Spot zipped, errors naming the entry.
patina_add_gtest(NAME scan_archive_test
  SOURCES scan_archive_test.cpp
  LIBS patina_bake_lib patina_scan_archive ${PATINA_LIBZIP_LIBRARY}
  LABELS ingest
  TIMEOUT 120)
# glTF 2.0 / GLB input (issue 16): hand-built files, a Draco GLB from the exporter, the bad-input
# errors, and Spot converted to GLB by Debian's Blender (headless) against the OBJ.
patina_add_gtest(NAME gltf_test
  SOURCES gltf_reader_test.cpp
  LIBS patina_bake_lib nlohmann_json::nlohmann_json
  LABELS ingest
  TIMEOUT 300)
