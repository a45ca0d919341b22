# scanmesh_acquisition: frames -> calibrated points -> ScanGrid (DESIGN.md section 5).
# Declared now to fix the dependency order; it uses drivers and grid, never a socket directly.
add_library(scanmesh_acquisition INTERFACE)
target_link_libraries(scanmesh_acquisition INTERFACE scanmesh_drivers scanmesh_grid)
