# patina-server behaviour: HTTP helpers, the route table against protocol/openapi.yaml, and a
# real server process on 127.0.0.1 (ETag/304, Range, gzip, CORS, static files, hot spots and
# layouts with 412, WebSocket push and chunk priorities, limits, security with a catalog diff).
patina_add_gtest(NAME server_unit_test
  SOURCES http_util_test.cpp openapi_test.cpp error_boundary_test.cpp multipart_reader_test.cpp
  LIBS patina_server_lib
  LABELS unit server
  TIMEOUT 60)
patina_add_gtest(NAME server_http_test
  SOURCES server_http_test.cpp security_test.cpp request_hardening_test.cpp pack_serving_test.cpp version_routes_test.cpp annotation_routes_test.cpp open_versions_test.cpp
          scan_upload_test.cpp
  LIBS patina_catalog patina_test_postgres SQLite::SQLite3 Boost::headers Threads::Threads ZLIB::ZLIB ${PATINA_LIBZIP_LIBRARY}
  LABELS unit server
  TIMEOUT 120)
target_include_directories(server_http_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/integration)
add_dependencies(server_http_test patina-server)
