// libFuzzer target: decode_mesh_state must reject any input with scanmesh::Error, never crash or allocate
// beyond what the input holds; whatever it accepts must encode and decode again to the same state.
#include <cstddef>
#include <cstdint>
#include <span>

#include "scanmesh/base/error.hpp"
#include "scanmesh/export/mesh_state.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanmesh::formats;
  try {
    const MeshState s = decode_mesh_state(std::span(data, size), "fuzz-input");
    const auto bytes = encode_mesh_state(s);
    const MeshState again = decode_mesh_state(bytes, "round-trip");
    if (again.snapshot.mesh.triangles != s.snapshot.mesh.triangles ||
        again.snapshot.mesh.segment_nodes != s.snapshot.mesh.segment_nodes ||
        again.snapshot.plans.size() != s.snapshot.plans.size() ||
        again.triangle_errors != s.triangle_errors || encode_mesh_state(again) != bytes)
      __builtin_trap();
  } catch (const scanmesh::Error&) {
  }
  return 0;
}
