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
