# scanmesh_grid: the scan as data. The cylindrical ScanGrid, its continuous surface, line sets in grid
# coordinates, and the file formats that hold them (.scan, Cyberware Echo).
scanmesh_library(scanmesh_grid
  SOURCES
    src/scan_grid.cpp
    src/surface.cpp
    src/scan_file.cpp
    src/echo_file.cpp
    src/line_set.cpp
    src/grid_file.cpp
  PUBLIC_DEPS scanmesh_base Eigen3::Eigen
  PRIVATE_DEPS nlohmann_json::nlohmann_json ZLIB::ZLIB fmt::fmt)
