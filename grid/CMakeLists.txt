# scanmesh_grid: the foundation every other module stands on. The cylindrical ScanGrid, its continuous
# surface, line sets in grid coordinates, images, and the file formats that hold them.
scanmesh_library(scanmesh_grid
  SOURCES
    src/scan_grid.cpp
    src/surface.cpp
    src/atomic_file.cpp
    src/scan_file.cpp
    src/echo_file.cpp
    src/line_set.cpp
    src/image.cpp
    src/grid_file.cpp
  PUBLIC_DEPS Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json ZLIB::ZLIB PNG::PNG fmt::fmt)
