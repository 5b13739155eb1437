# Helpers that several test areas share: a real PostgreSQL server started by the test itself
# (catalog tests on both backends, the multi-node test), and the catalog the integration tests
# run on (SQLite, or PostgreSQL with PATINA_TEST_CATALOG=postgresql).
add_library(patina_test_postgres STATIC postgres_fixture.cpp test_catalog.cpp)
target_include_directories(patina_test_postgres PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(patina_test_postgres PUBLIC patina_catalog PostgreSQL::PostgreSQL)
patina_set_warnings(patina_test_postgres)
