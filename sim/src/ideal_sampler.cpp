// The ideal cylindrical sampler: one Embree scene, one triangle geometry, a stream of radial rays per row.
#include "scanmesh/sim/ideal_sampler.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>
#include <numbers>
#include <thread>

#include <fmt/format.h>

#include "embree_scene.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::sim {
namespace {

std::string utc_now_iso8601() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

void check_options(const IdealScanOptions& o) {
  const auto bad = [](const std::string& what) { throw ArgumentError("ideal scan: " + what); };
  if (o.n_angle < 3 || o.n_angle > ScanGrid::kMaxSize)
    bad(fmt::format("n_angle {} is outside [3, {}]", o.n_angle, ScanGrid::kMaxSize));
  if (o.n_height < 2 || o.n_height > ScanGrid::kMaxSize)
    bad(fmt::format("n_height {} is outside [2, {}]", o.n_height, ScanGrid::kMaxSize));
  if (!std::isfinite(o.angle_origin_rad)) bad("angle_origin_rad is not finite");
  if (!std::isfinite(o.height_origin_mm)) bad("height_origin_mm is not finite");
  if (!(o.height_step_mm > 0) || !std::isfinite(o.height_step_mm))
    bad(fmt::format("height_step_mm {} must be positive", o.height_step_mm));
  if (!(o.max_radius_mm > 0) || !std::isfinite(o.max_radius_mm) || o.max_radius_mm > 1e6)
    bad(fmt::format("max_radius_mm {} must be in (0, 1e6]", o.max_radius_mm));
}

}  // namespace

ScanGrid ideal_scan(const FigureMesh& figure, const IdealScanOptions& options) {
  check_options(options);
  figure.validate();
  if (figure.triangles.size() > std::size_t(std::numeric_limits<unsigned>::max() / 4)) {
    throw ArgumentError("ideal scan: too many triangles for one Embree geometry");
  }
  double reach = 0;
  for (const auto& v : figure.vertices) reach = std::max(reach, double(std::hypot(v.x(), v.y())));
  if (reach >= options.max_radius_mm) {
    throw ArgumentError(
        fmt::format("ideal scan: the figure reaches {:.3f} mm from the axis, beyond max_radius_mm {}", reach,
                    options.max_radius_mm));
  }

  GridMetadata meta;
  meta.angle_origin_rad = options.angle_origin_rad;
  meta.angle_step_rad = 2.0 * std::numbers::pi / options.n_angle;
  meta.height_origin_mm = options.height_origin_mm;
  meta.height_step_mm = options.height_step_mm;
  meta.units = "mm";
  meta.device_id = options.device_id;
  meta.capture_time = utc_now_iso8601();
  meta.notes = figure.name.empty() ? "ideal cylindrical scan"
                                   : "ideal cylindrical scan of figure '" + figure.name + "'";
  ScanGrid grid(options.n_angle, options.n_height, meta);

  const EmbreeScene scene(figure, "ideal scan");

  // Ray directions, the same for every row.
  const int n_angle = options.n_angle;
  std::vector<float> cos_t(n_angle), sin_t(n_angle);
  for (int u = 0; u < n_angle; ++u) {
    const double theta = grid.angle_at(u);
    cos_t[u] = float(std::cos(theta));
    sin_t[u] = float(std::sin(theta));
  }
  const float r_max = float(options.max_radius_mm);

  // Rows are shared out between two threads; every ray is independent, so the result does not depend on it.
  const auto scan_rows = [&](int row_begin, int row_end) {
    std::vector<RTCRayHit> rays(n_angle);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    for (int v = row_begin; v < row_end; ++v) {
      const float z = float(grid.height_at(v));
      for (int u = 0; u < n_angle; ++u) {
        RTCRayHit& rh = rays[u];
        rh.ray.org_x = r_max * cos_t[u];
        rh.ray.org_y = r_max * sin_t[u];
        rh.ray.org_z = z;
        rh.ray.dir_x = -cos_t[u];
        rh.ray.dir_y = -sin_t[u];
        rh.ray.dir_z = 0.0f;
        rh.ray.tnear = 0.0f;
        rh.ray.tfar = r_max;  // up to the axis: the first hit is the outermost surface
        rh.ray.time = 0.0f;
        rh.ray.mask = 0xFFFFFFFFu;
        rh.ray.id = unsigned(u);
        rh.ray.flags = 0;
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect1M(scene.get(), &context, rays.data(), unsigned(n_angle), sizeof(RTCRayHit));
      for (int u = 0; u < n_angle; ++u) {
        const RTCRayHit& rh = rays[u];
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;  // void, black texture
        grid.set_radius(u, v, std::max(0.0f, r_max - rh.ray.tfar));
        grid.set_texture(u, v, figure.color_at(rh.hit.primID, rh.hit.u, rh.hit.v));
      }
    }
  };
  const int n_height = options.n_height;
  std::thread second([&] { scan_rows(n_height / 2, n_height); });
  scan_rows(0, n_height / 2);
  second.join();
  scene.check("trace the rays");
  return grid;
}

}  // namespace scanmesh::sim
