# scanmesh_meshing: animation lines -> regions -> advancing-front mesh (DESIGN.md section 4).
# The target exists so that the dependency order is fixed from the start; its algorithms arrive with the
# region and mesher work. It depends on scanmesh_grid only.
add_library(scanmesh_meshing INTERFACE)
target_link_libraries(scanmesh_meshing INTERFACE scanmesh_grid)
