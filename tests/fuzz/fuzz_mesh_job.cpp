// libFuzzer target: parse_mesh_job must reject any input with scanmesh::Error, never crash; whatever it
// accepts must write and read back to the same job.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "scanmesh/base/error.hpp"
#include "scanmesh/export/mesh_document.hpp"

namespace {
bool same(const scanmesh::formats::MeshJob& a, const scanmesh::formats::MeshJob& b) {
  if (a.scan != b.scan || a.lines != b.lines || a.mode != b.mode || a.seed != b.seed ||
      a.flip_edges != b.flip_edges || a.smoothing_iterations != b.smoothing_iterations ||
      a.plans.size() != b.plans.size())
    return false;
  for (const auto& [name, p] : a.plans) {
    const auto it = b.plans.find(name);
    if (it == b.plans.end() || it->second.mode != p.mode || it->second.seed != p.seed ||
        it->second.target_edge_mm != p.target_edge_mm)
      return false;
  }
  return true;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace scanmesh::formats;
  try {
    const MeshJob job =
        parse_mesh_job(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input");
    std::string text = R"({"format":"scanmesh-mesh","version":1,"job":)";
    text += mesh_job_json(job);
    text += "}";
    if (!same(parse_mesh_job(text, "round-trip"), job)) __builtin_trap();
  } catch (const scanmesh::Error&) {
  }
  return 0;
}
