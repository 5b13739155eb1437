# patina_catalog: the catalog and job queue shared by server and workers (DESIGN.md "Storage",
# "Beyond one machine"): SQLite (embedded default) and PostgreSQL implementations, and the reader of
# published patina-model/1 version files.
add_library(patina_catalog STATIC
  src/catalog.cpp
  src/postgres_catalog.cpp
  src/sqlite_catalog.cpp
  src/version_files.cpp
  src/model_file.cpp
)
target_include_directories(patina_catalog PUBLIC include)
target_link_libraries(patina_catalog PUBLIC patina_protocol patina_blobstore PRIVATE SQLite::SQLite3 PostgreSQL::PostgreSQL OpenSSL::Crypto Threads::Threads)
patina_set_warnings(patina_catalog)
