#include "scanmesh/sim/figure_camera.hpp"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <numbers>

#include "embree_scene.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/parallel.hpp"

namespace scanmesh::sim {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

struct Hit {
  bool hit = false;
  double t = 0;
  Eigen::Vector3d normal;  ///< unit, geometric
  unsigned prim = 0;
  float bu = 0, bv = 0;
};

Hit trace(RTCScene scene, const Eigen::Vector3d& org, const Eigen::Vector3d& dir, double tfar) {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh{};
  rh.ray.org_x = float(org.x()), rh.ray.org_y = float(org.y()), rh.ray.org_z = float(org.z());
  rh.ray.dir_x = float(dir.x()), rh.ray.dir_y = float(dir.y()), rh.ray.dir_z = float(dir.z());
  rh.ray.tnear = 0, rh.ray.tfar = float(tfar), rh.ray.mask = 0xffffffffu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene, &context, &rh);
  Hit h;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
  h.hit = true;
  h.t = rh.ray.tfar;
  h.normal = Eigen::Vector3d(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z).normalized();
  h.prim = rh.hit.primID;
  h.bu = rh.hit.u, h.bv = rh.hit.v;
  return h;
}

bool occluded(RTCScene scene, const Eigen::Vector3d& org, const Eigen::Vector3d& dir, double tfar) {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray{};
  ray.org_x = float(org.x()), ray.org_y = float(org.y()), ray.org_z = float(org.z());
  ray.dir_x = float(dir.x()), ray.dir_y = float(dir.y()), ray.dir_z = float(dir.z());
  ray.tnear = 0, ray.tfar = float(tfar), ray.mask = 0xffffffffu;
  rtcOccluded1(scene, &context, &ray);
  return ray.tfar < 0;  // Embree sets tfar to -inf on an occlusion
}

double grey_albedo(Rgb8 c) { return (0.3 * c.r + 0.59 * c.g + 0.11 * c.b) / 255.0; }

/// The surface's reflectance in channel `c` of `channels` (1: grey, the sensor's luminance; 3: R, G, B).
double albedo(Rgb8 colour, int c, int channels) {
  if (channels == 1) return grey_albedo(colour);
  return (c == 0 ? colour.r : c == 1 ? colour.g : colour.b) / 255.0;
}

}  // namespace

struct FigureCamera::Impl {
  FigureMesh figure;
  HeadOptics optics;
  SensorModel sensor;
  SceneLight light;
  EmbreeScene scene;
  /// Camera rays (head frame, unit) at the centres of 2 x 2 pixel blocks: the room-lit image is traced
  /// at half resolution and interpolated, its light varying slowly next to the stripe's.
  int half_w = 0, half_h = 0;
  std::vector<Eigen::Vector3f> half_rays;

  Impl(const FigureMesh& f, HeadOptics o, SensorModel s, SceneLight l)
      : figure(f), optics(std::move(o)), sensor(s), light(l), scene(figure, "figure camera") {
    const CameraModel& c = optics.camera;
    half_w = (c.width + 1) / 2, half_h = (c.height + 1) / 2;
    half_rays.resize(std::size_t(half_w) * half_h);
    for (int y = 0; y < half_h; ++y)
      for (int x = 0; x < half_w; ++x)
        half_rays[std::size_t(y) * half_w + x] = c.ray(2 * x + 0.5, 2 * y + 0.5).cast<float>();
  }
};

FigureCamera::FigureCamera(const FigureMesh& figure, HeadOptics optics, SensorModel sensor, SceneLight light)
    : impl_(std::make_unique<Impl>(figure, std::move(optics), sensor, light)) {}
FigureCamera::~FigureCamera() = default;
FigureCamera::FigureCamera(FigureCamera&&) noexcept = default;
FigureCamera& FigureCamera::operator=(FigureCamera&&) noexcept = default;
const HeadOptics& FigureCamera::optics() const noexcept { return impl_->optics; }

RenderedFrame FigureCamera::render(const AxesView& view, bool laser_on, std::uint32_t exposure_us,
                                   double gain_db, std::uint64_t seed, bool colour) const {
  const Impl& m = *impl_;
  const int channels = colour ? 3 : 1;
  const CameraModel& cam = m.optics.camera;
  const int w = cam.width, h = cam.height;
  const double exposure = double(exposure_us) / m.light.reference_exposure_us;
  // Head frame -> figure frame: undo the carriage's height, then the turntable's turn.
  const Eigen::Matrix3d to_figure =
      Eigen::AngleAxisd(-view.turntable_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d lift(0, 0, view.carriage_mm);
  const auto point_to_figure = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d {
    return to_figure * (p + lift);
  };
  const Eigen::Vector3d camera_fig = point_to_figure(cam.position);

  // The room-lit figure, at half resolution: a lamp beside the camera, so the shading follows the view.
  // Rows go in bands, one per core: a scan renders every frame while the host waits for it.
  const auto in_bands = [](int rows, const std::function<void(int, int)>& band) {
    constexpr int kBands = 8;
    std::vector<std::function<void()>> tasks;
    tasks.reserve(kBands);
    for (int b = 0; b < kBands; ++b)
      tasks.emplace_back([&band, rows, b] { band(rows * b / kBands, rows * (b + 1) / kBands); });
    run_tasks(tasks);
  };
  // Planar: channel c of pixel i at c * pixels + i (one plane in grey, R, G and B in colour).
  const std::size_t half_pixels = std::size_t(m.half_w) * m.half_h, pixels = std::size_t(w) * h;
  std::vector<float> half(half_pixels * channels);
  const double room = m.light.ambient_e * exposure;
  in_bands(m.half_h, [&](int y_begin, int y_end) {
    for (int y = y_begin; y < y_end; ++y)
      for (int x = 0; x < m.half_w; ++x) {
        const Eigen::Vector3d d = to_figure * m.half_rays[std::size_t(y) * m.half_w + x].cast<double>();
        const Hit hit = trace(m.scene.get(), camera_fig, d, 5000);
        const Rgb8 surface = hit.hit ? m.figure.color_at(hit.prim, hit.bu, hit.bv) : Rgb8{};
        const double shading = hit.hit ? 0.3 + 0.7 * std::abs(hit.normal.dot(d)) : 0;
        for (int c = 0; c < channels; ++c) {
          double e = 0.04 * room;  // the dark booth behind the figure
          if (hit.hit) e = room * albedo(surface, c, channels) * shading;
          half[c * half_pixels + std::size_t(y) * m.half_w + x] = float(e);
        }
      }
  });
  std::vector<float> ambient(pixels * channels), laser(pixels, 0.f);
  in_bands(h, [&](int y_begin, int y_end) {
    for (int c = 0; c < channels; ++c)
      for (int y = y_begin; y < y_end; ++y) {
        const double fy = std::clamp((y - 0.5) / 2, 0.0, m.half_h - 1.0);
        const int y0 = std::min(int(fy), std::max(0, m.half_h - 2));
        const double ty = fy - y0;
        for (int x = 0; x < w; ++x) {
          const double fx = std::clamp((x - 0.5) / 2, 0.0, m.half_w - 1.0);
          const int x0 = std::min(int(fx), std::max(0, m.half_w - 2));
          const double tx = fx - x0;
          const auto at = [&](int xx, int yy) {
            return half[c * half_pixels + std::size_t(std::min(yy, m.half_h - 1)) * m.half_w +
                        std::min(xx, m.half_w - 1)];
          };
          ambient[c * pixels + std::size_t(y) * w + x] =
              float((1 - ty) * ((1 - tx) * at(x0, y0) + tx * at(x0 + 1, y0)) +
                    ty * ((1 - tx) * at(x0, y0 + 1) + tx * at(x0 + 1, y0 + 1)));
        }
      }
  });

  RenderedFrame frame;
  frame.width = w, frame.height = h;
  frame.stripe_u.assign(std::size_t(h), nan);
  frame.stripe_point.assign(std::size_t(h), Eigen::Vector3d::Zero());
  if (laser_on) {
    // The sheet, sampled from the laser's exit: where each ray first lands is lit (what it cannot reach
    // is in the laser's shadow); a landing point the camera cannot see is occluded.
    const Eigen::Vector3d normal = m.optics.laser_normal.normalized();
    Eigen::Vector3d up = Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitZ().dot(normal) * normal;
    up.normalize();
    Eigen::Vector3d in = -m.optics.laser_origin - (-m.optics.laser_origin).dot(normal) * normal;
    in = (in - in.dot(up) * up).normalized();
    const double reach = std::atan(1.35 * (h / 2.0) / cam.fy);
    const int samples = 3 * h;
    struct Sample {
      bool seen = false;
      Eigen::Vector3d point;  // figure frame
      double u = 0, v = 0, intensity = 0, sigma = 1;
    };
    std::vector<Sample> lit(static_cast<std::size_t>(samples));
    const Eigen::Vector3d laser_fig = point_to_figure(m.optics.laser_origin);
    const Eigen::Vector3d normal_fig = to_figure * normal;
    const double half_thickness = m.optics.laser_thickness_mm / 2;  // the sheet's sigma across it
    for (int i = 0; i < samples; ++i) {
      const double phi = -reach + 2 * reach * (i + 0.5) / samples;
      const Eigen::Vector3d dir_head = std::cos(phi) * in + std::sin(phi) * up;
      const Eigen::Vector3d dir = to_figure * dir_head;
      const Hit hit = trace(m.scene.get(), laser_fig, dir, 5000);
      if (!hit.hit) continue;
      const Eigen::Vector3d p = laser_fig + hit.t * dir;
      const Eigen::Vector3d to_camera = camera_fig - p;
      const double distance = to_camera.norm();
      if (occluded(m.scene.get(), p + 0.02 * to_camera / distance, to_camera / distance, distance - 0.04))
        continue;
      if (hit.normal.dot(to_camera) * hit.normal.dot(-dir) <= 0)
        continue;  // lit and seen from opposite sides
      // Back to the head frame for the projection.
      const auto to_head = [&](const Eigen::Vector3d& q) -> Eigen::Vector3d {
        return to_figure.transpose() * q - lift;
      };
      const Eigen::Vector3d pc = cam.to_camera(to_head(p));
      if (pc.z() <= 0) continue;
      const Eigen::Vector2d px = cam.project_camera(pc);
      // The band's width: move across the sheet by one sigma within the surface's tangent plane.
      Eigen::Vector3d across = normal_fig - normal_fig.dot(hit.normal) * hit.normal;
      const double slope = across.norm();
      double sigma_px = 12;
      if (slope > 1e-3) {
        across /= slope;
        const double s = half_thickness / slope;
        const Eigen::Vector2d a = cam.project_camera(cam.to_camera(to_head(p + s * across)));
        const Eigen::Vector2d b = cam.project_camera(cam.to_camera(to_head(p - s * across)));
        sigma_px = std::clamp(std::abs(a.x() - b.x()) / 2, 0.5, 12.0);
      }
      const double cosine = std::abs(hit.normal.dot(dir));
      Sample& sample = lit[std::size_t(i)];
      sample = {
          true,
          p,
          px.x(),
          px.y(),
          m.light.laser_e * exposure * grey_albedo(m.figure.color_at(hit.prim, hit.bu, hit.bv)) * cosine,
          sigma_px};
    }
    // Rows between consecutive landing points on one surface get the stripe at the interpolated place.
    std::vector<int> crossings(std::size_t(h), 0);
    const double inv_sqrt2 = 1 / std::numbers::sqrt2;
    for (int i = 0; i + 1 < samples; ++i) {
      const Sample& a = lit[std::size_t(i)];
      const Sample& b = lit[std::size_t(i) + 1];
      if (!a.seen || !b.seen || (a.point - b.point).norm() > 1.5) continue;
      const double lo = std::min(a.v, b.v), hi = std::max(a.v, b.v);
      for (int row = int(std::ceil(lo)); row <= int(std::floor(hi)) && row < h; ++row) {
        if (row < 0 || (row == int(hi) && hi == std::floor(hi) && i + 2 < samples)) continue;  // counted once
        const double t = hi > lo ? (row - a.v) / (b.v - a.v) : 0.0;
        const double u = a.u + t * (b.u - a.u);
        const double intensity = a.intensity + t * (b.intensity - a.intensity);
        const double sigma = a.sigma + t * (b.sigma - a.sigma);
        ++crossings[std::size_t(row)];
        frame.stripe_u[std::size_t(row)] = u;
        frame.stripe_point[std::size_t(row)] = a.point + t * (b.point - a.point);
        // The Gaussian integrated over each pixel's width, its peak `intensity`.
        const double scale = intensity * sigma * std::sqrt(2 * std::numbers::pi) / 2;
        for (int x = std::max(0, int(u - 5 * sigma)); x <= std::min(w - 1, int(u + 5 * sigma) + 1); ++x) {
          const double area =
              std::erf((x + 0.5 - u) * inv_sqrt2 / sigma) - std::erf((x - 0.5 - u) * inv_sqrt2 / sigma);
          laser[std::size_t(row) * w + x] += float(scale * area);
        }
      }
    }
    for (int row = 0; row < h; ++row)
      if (crossings[std::size_t(row)] != 1) frame.stripe_u[std::size_t(row)] = nan;
    // Speckle: the laser light's own grain, fixed to the surface... here drawn per pixel and frame.
    for (std::size_t i = 0; i < laser.size(); ++i)
      if (laser[i] > 0)
        laser[i] *= float(std::max(0.0, 1 + m.light.speckle_contrast * normal_noise(seed ^ 0x5bec1e, i)));
  }
  // A red laser through the colour filters: nearly all of it in red, a little in green and blue.
  constexpr std::array<float, 3> laser_share{1.0f, 0.08f, 0.02f};
  std::vector<std::uint8_t> planes(ambient.size());
  in_bands(h, [&](int y_begin, int y_end) {
    const std::size_t begin = std::size_t(y_begin) * w, end = std::size_t(y_end) * w;
    for (int c = 0; c < channels; ++c) {
      const std::size_t plane = c * pixels;
      const float share = channels == 1 ? 1.0f : laser_share[std::size_t(c)];
      for (std::size_t i = begin; i < end; ++i) ambient[plane + i] += share * laser[i];
      // Each channel's noise its own (channel 0 keeps the grey frame's seed).
      expose_pixels(std::span(ambient).subspan(plane + begin, end - begin), m.sensor, gain_db,
                    seed ^ (std::uint64_t(c) * 0xc2b2ae3d27d4eb4fULL),
                    std::span(planes).subspan(plane + begin, end - begin), begin);
    }
  });
  frame.channels = channels;
  if (channels == 1) {
    frame.pixels = std::move(planes);
  } else {
    frame.pixels.resize(planes.size());
    for (std::size_t i = 0; i < pixels; ++i)
      for (int c = 0; c < channels; ++c) frame.pixels[i * channels + c] = planes[c * pixels + i];
  }
  return frame;
}

FigureFrameSource::FigureFrameSource(std::shared_ptr<const FigureCamera> camera, std::int32_t counts_per_rev,
                                     std::int32_t counts_per_mm, std::uint64_t seed)
    : camera_(std::move(camera)),
      rad_per_count_(2 * std::numbers::pi / std::max(counts_per_rev, 1)),
      mm_per_count_(1.0 / std::max(counts_per_mm, 1)),
      seed_(seed) {}

std::vector<std::uint8_t> FigureFrameSource::expose(const FrameRequest& r) {
  const AxesView view{r.turntable_counts * rad_per_count_, r.carriage_counts * mm_per_count_};
  // The noise is drawn from the pose, not from the frame's number: a scan resumed after a fault sees the
  // frames an uninterrupted one saw, so the two grids can be compared cell by cell.
  const auto turn = std::int64_t(std::llround(2 * std::numbers::pi / rad_per_count_));
  const std::int64_t angle = ((std::int64_t(r.turntable_counts) % turn) + turn) % turn;
  const std::uint64_t pose = std::uint64_t(angle) | (std::uint64_t(std::uint32_t(r.carriage_counts)) << 24) |
                             (std::uint64_t(r.laser_on) << 60);
  const RenderedFrame f =
      camera_->render(view, r.laser_on, r.exposure_us == 0 ? 2000 : r.exposure_us, r.gain_db10 / 10.0,
                      seed_ ^ (pose * 0x9e3779b97f4a7c15ULL), r.colour);
  if (r.width == f.width && r.height == f.height) return f.pixels;
  return frame_at_size(f.pixels, f.width, f.height, f.channels, r.width, r.height, f.channels);
}

std::vector<std::uint8_t> frame_at_size(std::span<const std::uint8_t> pixels, int width, int height,
                                        int channels, int out_width, int out_height, int out_channels) {
  const auto n = std::size_t(channels), out_n = std::size_t(out_channels);
  std::vector<std::uint8_t> out(std::size_t(out_width) * std::size_t(out_height) * out_n);
  for (int y = 0; y < out_height; ++y)
    for (int x = 0; x < out_width; ++x) {
      const std::size_t from = std::size_t(y * height / std::max(out_height, 1)) * std::size_t(width) +
                               std::size_t(x * width / std::max(out_width, 1));
      for (std::size_t c = 0; c < out_n; ++c)
        out[(std::size_t(y) * std::size_t(out_width) + std::size_t(x)) * out_n + c] =
            pixels[from * n + std::min(c, n - 1)];
    }
  return out;
}

}  // namespace scanmesh::sim
