// libFuzzer target: parse_obj must reject any input with scanmesh::Error, never crash or over-allocate, and
// whatever it accepts must be a valid mesh whose colours can be looked up.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/figure.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  scanmesh::sim::FigureMesh mesh;
  try {
    // Material libraries resolve against a directory that does not exist: mtllib is an error path here.
    mesh = scanmesh::sim::parse_obj(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input",
                                    "/nonexistent-fuzz-dir");
  } catch (const scanmesh::Error&) {
    return 0;
  }
  mesh.validate();  // an ArgumentError here escapes: the parser accepted an invalid mesh
  for (std::size_t t = 0; t < mesh.triangles.size() && t < 64; ++t) (void)mesh.color_at(t, 0.25f, 0.25f);
  return 0;
}
