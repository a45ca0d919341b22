// The camera renderer, peak extraction and triangulation together, against the simulator's ground truth:
// profiles of the calibration cylinder and the head, rendered by Embree through the head's optics,
// extracted and triangulated with the true geometry.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "acquisition/true_geometry.hpp"
#include "scanmesh/acquisition/peaks.hpp"
#include "scanmesh/acquisition/triangulation.hpp"
#include "scanmesh/sim/figure_camera.hpp"

namespace scanmesh::acquisition {
namespace {

using testing::true_geometry;

struct Errors {
  std::vector<double> px, mm;
  double quantile(std::vector<double> v, double q) const {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
  }
};

TEST(RenderedScan, CylinderProfilesTriangulateOntoTheCylinder) {
  const sim::FigureMesh cylinder = sim::make_figure("calibration-cylinder");
  const sim::HeadOptics optics = sim::HeadOptics::cls20();
  const sim::FigureCamera camera(cylinder, optics);
  const ScannerGeometry g = true_geometry(optics);
  Errors e;
  double bias = 0;
  int n = 0;
  std::vector<double> radius_error;
  for (const double carriage : {40.0, 100.0, 160.0}) {
    for (int k = 0; k < 4; ++k) {
      const double angle = k * 0.7;
      const auto on = camera.render({angle, carriage}, true, 2000, 0, 10 + k);
      const auto off = camera.render({angle, carriage}, false, 2000, 0, 50 + k);
      const auto on_view = GreyView::of(on.pixels, on.width, on.height);
      const auto off_view = GreyView::of(off.pixels, off.width, off.height);
      const auto peaks = find_peaks(on_view, &off_view);
      for (int y = 0; y < on.height; ++y) {
        if (peaks[std::size_t(y)].status != PeakStatus::found || !std::isfinite(on.stripe_u[std::size_t(y)]))
          continue;
        const double d = peaks[std::size_t(y)].x - on.stripe_u[std::size_t(y)];
        e.px.push_back(std::abs(d));
        bias += d;
        ++n;
      }
      for (const ProfilePoint& p : triangulate(peaks, g, angle, carriage)) {
        if (!std::isfinite(on.stripe_u[std::size_t(p.row)])) continue;
        e.mm.push_back((p.point - on.stripe_point[std::size_t(p.row)]).norm());
        if (p.z_mm > 5 && p.z_mm < 195) radius_error.push_back(p.r_mm - 60);
      }
    }
  }
  bias /= std::max(n, 1);
  double rms = 0;
  for (double v : e.px) rms += v * v;
  rms = std::sqrt(rms / double(std::max<std::size_t>(e.px.size(), 1)));
  double r_rms = 0, r_max = 0;
  for (double v : radius_error) r_rms += v * v, r_max = std::max(r_max, std::abs(v));
  r_rms = std::sqrt(r_rms / double(std::max<std::size_t>(radius_error.size(), 1)));
  std::printf(
      "  %d rows: stripe centre bias %+.4f px, rms %.4f px; point error median %.4f mm, 95%% %.4f mm\n"
      "  radius error rms %.4f mm, max %.4f mm over %zu points\n",
      n, bias, rms, e.quantile(e.mm, 0.5), e.quantile(e.mm, 0.95), r_rms, r_max, radius_error.size());
  EXPECT_GT(n, 3000);
  EXPECT_LT(std::abs(bias), 0.02);
  EXPECT_LT(rms, 0.05);
  EXPECT_LT(e.quantile(e.mm, 0.5), 0.05);
  EXPECT_LT(e.quantile(e.mm, 0.95), 0.15);
  // With the true geometry, only extraction is measured: the scan's own target (after calibration) is
  // 0.1 mm rms and 0.3 mm at most.
  EXPECT_LT(r_rms, 0.05);
  EXPECT_LT(r_max, 0.2);
}

TEST(RenderedScan, TheHeadShowsVoidsWhereTheLaserOrTheCameraIsBlockedAndNothingElse) {
  const sim::FigureMesh head = sim::make_figure("head");
  const sim::HeadOptics optics = sim::HeadOptics::cls20();
  const sim::FigureCamera camera(head, optics);
  const ScannerGeometry g = true_geometry(optics);
  int lit_rows = 0, found_lit = 0, found_unlit = 0, unlit_rows = 0;
  std::vector<double> errors;
  for (int k = 0; k < 8; ++k) {
    const double angle = k * std::numbers::pi / 4;
    const auto on = camera.render({angle, 170}, true, 2000, 0, 70 + k);
    const auto off = camera.render({angle, 170}, false, 2000, 0, 90 + k);
    const auto on_view = GreyView::of(on.pixels, on.width, on.height);
    const auto off_view = GreyView::of(off.pixels, off.width, off.height);
    const auto peaks = find_peaks(on_view, &off_view);
    for (int y = 0; y < on.height; ++y) {
      const bool lit = std::isfinite(on.stripe_u[std::size_t(y)]);
      const bool found = peaks[std::size_t(y)].status == PeakStatus::found;
      lit_rows += lit, unlit_rows += !lit;
      found_lit += lit && found;
      found_unlit += !lit && found;
    }
    for (const ProfilePoint& p : triangulate(peaks, g, angle, 170))
      if (std::isfinite(on.stripe_u[std::size_t(p.row)]))
        errors.push_back((p.point - on.stripe_point[std::size_t(p.row)]).norm());
  }
  std::sort(errors.begin(), errors.end());
  std::printf(
      "  rows with the stripe %d (found %d), without %d (found %d); point error median %.4f mm, 95%% %.4f "
      "mm\n",
      lit_rows, found_lit, unlit_rows, found_unlit, errors[errors.size() / 2],
      errors[errors.size() * 95 / 100]);
  EXPECT_GT(unlit_rows, 200) << "the head has occluded rows at these angles";
  EXPECT_GT(found_lit, int(0.97 * lit_rows));
  EXPECT_LT(found_unlit, std::max(5, unlit_rows / 100)) << "no stripe is invented where none is";
  EXPECT_LT(errors[errors.size() / 2], 0.05);
  EXPECT_LT(errors[errors.size() * 95 / 100], 0.3);
}

}  // namespace
}  // namespace scanmesh::acquisition
