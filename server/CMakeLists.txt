# patina_server_lib: HTTP/WebSocket API v1 over the catalog; patina-server: its thin main.
# The routes and what they need, without sockets: also compiled into tests/fuzz/route_fuzzer.
set(patina_server_route_sources
  src/http_util.cpp
  src/upload_store.cpp
  src/error_boundary.cpp
  src/router.cpp
  src/route_helpers.cpp
  src/routes.cpp
  src/model_routes.cpp
  src/upload_routes.cpp
  src/multipart_reader.cpp
  src/annotation_routes.cpp
  src/color_routes.cpp
  src/print_routes.cpp
  src/export_routes.cpp
  src/job_routes.cpp
  src/chunk_routes.cpp
  src/version_routes.cpp
  src/token_routes.cpp
  src/session_routes.cpp
  src/session_cookie.cpp
  src/token_guard.cpp
  src/rate_limiter.cpp
  src/version_cache.cpp
  src/immutable_response_cache.cpp
  src/job_watcher.cpp)
list(TRANSFORM patina_server_route_sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
set(PATINA_SERVER_ROUTE_SOURCES ${patina_server_route_sources} PARENT_SCOPE)
add_library(patina_server_lib STATIC
  ${patina_server_route_sources}
  src/static_files.cpp
  src/http_session.cpp
  src/websocket_session.cpp
  src/listener.cpp
  src/worker_supervisor.cpp
  src/server.cpp
  src/server_cli.cpp
)
target_include_directories(patina_server_lib PUBLIC src)
target_compile_definitions(patina_server_lib PRIVATE PATINA_VERSION="${PROJECT_VERSION}")
target_link_libraries(patina_server_lib
  PUBLIC patina_protocol patina_scan_archive patina_catalog patina_blobstore Boost::headers Threads::Threads
  PRIVATE patina_skyprobe SQLite::SQLite3 OpenSSL::Crypto ZLIB::ZLIB)
patina_set_warnings(patina_server_lib)

add_executable(patina-server src/main.cpp)
target_link_libraries(patina-server PRIVATE patina_server_lib)
patina_set_warnings(patina-server)
