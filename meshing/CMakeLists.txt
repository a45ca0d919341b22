# scanmesh_meshing: animation lines -> regions -> advancing-front mesh (DESIGN.md section 4).
# Depends on scanmesh_grid only. CGAL stays inside the .cpp files: no public header includes it.
find_package(CGAL REQUIRED)

scanmesh_library(scanmesh_meshing
  SOURCES
    src/regions.cpp
    src/region_prepare.cpp
    src/crossings.cpp
    src/region_finish.cpp
    src/boundary.cpp
    src/construction.cpp
    src/mesh.cpp
    src/mesher.cpp
    src/region_cdt.cpp
    src/flat_chart.cpp
    src/construction_modes.cpp
    src/front_mesh.cpp
    src/refine.cpp
    src/assemble.cpp
    src/size_field.cpp
    src/quality.cpp
    src/hausdorff.cpp
    src/mesh_measures.cpp
    src/mesh_edit.cpp
  PUBLIC_DEPS scanmesh_grid
  PRIVATE_DEPS CGAL::CGAL fmt::fmt)

# CGAL's arrangement iterators downcast its DCEL records in a way UBSan's vptr check rejects (inside CGAL's
# own headers); every other sanitizer check stays on for this module.
if(SCANMESH_SANITIZE)
  target_compile_options(scanmesh_meshing PRIVATE -fno-sanitize=vptr)
endif()
