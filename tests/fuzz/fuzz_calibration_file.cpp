// libFuzzer target: parse_calibration must reject any input with scanmesh::Error, never crash; whatever it
// accepts has every field inside the ranges the file format states.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "scanmesh/acquisition/calibration_file.hpp"
#include "scanmesh/base/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const auto file = scanmesh::acquisition::parse_calibration(
        std::string_view(reinterpret_cast<const char*>(data), size), "fuzz-input");
    if (file.version < 1 || file.version > scanmesh::acquisition::CalibrationFile::current_version)
      __builtin_trap();
    if (file.camera) {
      const auto& k = file.camera->intrinsics;
      if (k.width < 1 || k.height < 1 || !(k.fx >= 1) || !(k.fy >= 1) || !std::isfinite(k.cx))
        __builtin_trap();
      for (const double d : k.distortion)
        if (!std::isfinite(d)) __builtin_trap();
    }
  } catch (const scanmesh::Error&) {
  }
  return 0;
}
