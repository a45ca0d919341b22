// libFuzzer target: parse_mesh_document (mesh.json with its summary) must reject any input with
// scanmesh::Error, never crash; whatever it accepts must write and read back to the same document.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string_view>

#include "scanmesh/base/error.hpp"
#include "scanmesh/export/mesh_document.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanmesh::formats;
  try {
    const MeshDocument d =
        parse_mesh_document(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input");
    const std::string text = mesh_document_text(d);
    const MeshDocument again = parse_mesh_document(text, "round-trip");
    if (mesh_document_text(again) != text || again.summary.edits != d.summary.edits ||
        again.summary.regions.size() != d.summary.regions.size() ||
        again.job.plans.size() != d.job.plans.size())
      __builtin_trap();
  } catch (const scanmesh::Error&) {
  }
  return 0;
}
