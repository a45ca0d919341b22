# scanmesh_export: the mesh's files -- OBJ + MTL, binary PLY, glTF binary (tinygltf), and mesh.json, whose
# whole schema (job, edits, summary) has its one owner here. Namespace scanmesh::formats ("export" is a C++
# keyword). Debian ships tinygltf as a shared library with a CMake config (README.Debian): link it, and
# define no TINYGLTF_IMPLEMENTATION here. Only src/mesh_io.cpp includes it.
find_package(TinyGLTF REQUIRED)
scanmesh_library(scanmesh_export
  SOURCES
    src/mesh_io.cpp
    src/mesh_document.cpp
    src/mesh_state.cpp
  PUBLIC_DEPS scanmesh_meshing scanmesh_base
  PRIVATE_DEPS TinyGLTF::TinyGLTF fmt::fmt nlohmann_json::nlohmann_json)
