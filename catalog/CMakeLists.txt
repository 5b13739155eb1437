# patina_catalog: the SQLite catalog shared by server and workers (DESIGN.md "Storage"), and the
# reader of published patina-model/1 version files.
add_library(patina_catalog STATIC
  src/catalog.cpp
  src/model_file.cpp
)
target_include_directories(patina_catalog PUBLIC include)
target_link_libraries(patina_catalog PUBLIC patina_protocol PRIVATE SQLite::SQLite3 OpenSSL::Crypto Threads::Threads)
patina_set_warnings(patina_catalog)
