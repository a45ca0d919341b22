find_package(Threads REQUIRED)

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
  PRIVATE_DEPS PNG::PNG ZLIB::ZLIB fmt::fmt Threads::Threads)
