# Every third-party dependency, found once (all from Debian's packages: deploy/install-deps.sh).
find_package(Threads REQUIRED)
find_package(Boost 1.81 REQUIRED)                 # Asio + Beast, header-only
find_package(nlohmann_json 3.11 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)                 # libpq (Debian libpq-dev): the PostgreSQL catalog
find_package(draco REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(embree 3 REQUIRED)
find_package(OpenImageIO REQUIRED)
find_package(meshoptimizer REQUIRED)
find_package(ZLIB REQUIRED)
find_package(OpenSSL REQUIRED)                    # SHA-256 for content addressing and token hashes
# Debian libzip-dev: scans uploaded as one ZIP (issue 16). By library file: Debian's libzip CMake
# package also imports the zipcmp/zipmerge tools of libzip-tools and fails without them.
find_library(PATINA_LIBZIP_LIBRARY zip REQUIRED)
find_path(PATINA_LIBZIP_INCLUDE_DIR zip.h REQUIRED)
# Debian libtinygltf-dev: glTF 2.0 / GLB scan input (header-only; its stb_image / json come with it).
find_path(PATINA_TINYGLTF_INCLUDE_DIR tiny_gltf.h REQUIRED)
