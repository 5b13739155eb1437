cmake_minimum_required(VERSION 3.25)
project(patina VERSION 0.1.0 LANGUAGES C CXX)

option(PATINA_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(PATINA_FUZZ "Build the libFuzzer targets (needs clang)" ON)
option(PATINA_BUILD_TESTS "Build the test suite" ON)
option(PATINA_BUILD_BENCHMARKS "Build the Google Benchmark programs (not run by ctest)" ON)
option(PATINA_BUILD_WEB "Bundle the web client with npm (needs web-client/node_modules)" ON)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PatinaWarnings)
include(PatinaSanitizers)
include(PatinaDependencies)

# Components, in dependency order. Each folder is one CMake target (plus a thin executable).
add_subdirectory(protocol)      # patina_protocol: Status, scene document, formats crossing processes
add_subdirectory(blobstore)     # patina_blobstore: every stored file (uploads, versions, cache) by key
add_subdirectory(catalog)       # patina_catalog: the SQLite catalog (models, versions, uploads, jobs, ...)
add_subdirectory(skyprobe)      # patina_skyprobe: reading and validating uploaded HDR sky probes (OpenImageIO)
add_subdirectory(bake-worker)   # patina_bake_lib + patina-bake
add_subdirectory(server)        # patina_server_lib + patina-server
add_subdirectory(web-client)    # patina_web: the bundled WebGL client

if(PATINA_BUILD_TESTS)
  enable_testing()
  include(PatinaTesting)
  add_subdirectory(tests)
endif()
