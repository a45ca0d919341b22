// libFuzzer target: parse_ply must reject any input with scanmesh::Error, never crash or over-allocate, and
// whatever it accepts must be a valid mesh whose colours can be looked up.
#include <cstddef>
#include <cstdint>
#include <span>

#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/figure.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  scanmesh::sim::FigureMesh mesh;
  try {
    mesh = scanmesh::sim::parse_ply(std::span(data, size), "fuzz-input");
  } catch (const scanmesh::Error&) {
    return 0;
  }
  mesh.validate();  // an ArgumentError here escapes: the parser accepted an invalid mesh
  for (std::size_t t = 0; t < mesh.triangles.size() && t < 64; ++t) (void)mesh.color_at(t, 0.25f, 0.25f);
  return 0;
}
