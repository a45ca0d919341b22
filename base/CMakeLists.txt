find_package(Threads REQUIRED)
# xxHash (Debian libxxhash-dev ships a pkg-config file): the content hash of FileFingerprint.
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)

# scanmesh_base: what every module stands on and nothing else -- the error types, crash-safe files, RGB
# images and their PNG codec, strict JSON field reading, byte order helpers, progress and cancellation.
scanmesh_library(scanmesh_base
  SOURCES
    src/atomic_file.cpp
    src/image.cpp
    src/section_file.cpp
    src/progress.cpp
    src/parallel.cpp
  PUBLIC_DEPS
  PRIVATE_DEPS PNG::PNG ZLIB::ZLIB fmt::fmt Threads::Threads PkgConfig::XXHASH)
