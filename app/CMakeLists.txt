# scanmesh_app: the operations both front-ends stand on (DESIGN.md section 3). It sequences the modules and
# owns lifetimes -- the scanner session, the mesh project with its edits, progress and cancellation -- and
# holds no geometry and no protocol of its own. Results are structs; views.hpp turns them into JSON.
scanmesh_library(scanmesh_app
  SOURCES
    src/scanner_session.cpp
    src/device_operations.cpp
    src/mesh_project.cpp
    src/operations.cpp
    src/acquisition_operations.cpp
    src/scan_operation.cpp
    src/calibration_operation.cpp
    src/views.cpp
  PUBLIC_DEPS scanmesh_acquisition scanmesh_export scanmesh_render scanmesh_meshing scanmesh_drivers scanmesh_sim scanmesh_grid
              scanmesh_base
  PRIVATE_DEPS nlohmann_json::nlohmann_json fmt::fmt)
