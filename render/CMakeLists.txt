# scanmesh_render: pictures for the operator -- grid pictures (texture, depth, lines), the region picture,
# the mesh-quality picture and the software 3D renders. No formats and no algorithms but drawing.
scanmesh_library(scanmesh_render
  SOURCES
    src/draw.cpp
    src/grid_pictures.cpp
    src/region_picture.cpp
    src/mesh_picture.cpp
    src/mesh_render.cpp
  PUBLIC_DEPS scanmesh_meshing scanmesh_base
  PRIVATE_DEPS fmt::fmt)
