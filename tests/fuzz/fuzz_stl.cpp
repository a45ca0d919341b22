// libFuzzer target: parse_stl must reject any input with scanmesh::Error, never crash or over-allocate, and
// whatever it accepts must be a valid mesh.
#include <cstddef>
#include <cstdint>
#include <span>

#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/figure.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  scanmesh::sim::FigureMesh mesh;
  try {
    mesh = scanmesh::sim::parse_stl(std::span(data, size), "fuzz-input");
  } catch (const scanmesh::Error&) {
    return 0;
  }
  mesh.validate();  // an ArgumentError here escapes: the parser accepted an invalid mesh
  if (mesh.triangles.empty()) __builtin_trap();
  return 0;
}
