# patina_server_lib: HTTP/WebSocket API v1 over the catalog; patina-server: its thin main.
add_library(patina_server_lib STATIC
  src/server.cpp
)
target_include_directories(patina_server_lib PUBLIC src)
target_link_libraries(patina_server_lib
  PUBLIC patina_protocol patina_catalog Boost::headers Threads::Threads
  PRIVATE SQLite::SQLite3 OpenSSL::Crypto ZLIB::ZLIB)
patina_set_warnings(patina_server_lib)

add_executable(patina-server src/main.cpp)
target_link_libraries(patina-server PRIVATE patina_server_lib)
patina_set_warnings(patina-server)
