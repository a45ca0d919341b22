// The calibration stages against the simulator's ground truth: the camera renders a chessboard held
// before it, OpenCV calibrates from the frames, and the result is compared with the camera that made them.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "scanmesh/acquisition/geometry_calibration.hpp"
#include "scanmesh/acquisition/intrinsics.hpp"
#include "scanmesh/acquisition/triangulation.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/figure_camera.hpp"
#include "scanmesh/sim/optics.hpp"

namespace scanmesh::acquisition {
namespace {

Image grey_image(const std::vector<std::uint8_t>& pixels, int width, int height) {
  Image image(width, height);
  for (std::size_t i = 0; i < pixels.size(); ++i) image.pixels[i] = {pixels[i], pixels[i], pixels[i]};
  return image;
}

// A stage that found nothing still draws its picture: every view crossed out, and the verdict and the
// reason in red below them.
TEST(StagePicture, AFailedStageStillDrawsItsViewsCrossedOutAndItsReason) {
  CameraIntrinsics camera;
  camera.width = 1280, camera.height = 1024, camera.fx = camera.fy = 2300, camera.cx = 640, camera.cy = 512;
  const StandingBoard board;
  std::vector<GeometryView> views(3);
  for (std::size_t i = 0; i < views.size(); ++i) {
    views[i].name = fmt::format("view {}", i + 1);
    views[i].board.assign(std::size_t(camera.width) * camera.height, 12);  // too dark for any board
    views[i].carriage_mm = 55.0 + 6.0 * double(i);
  }
  const CarriageCalibration carriage = calibrate_carriage(views, camera, board);
  ASSERT_EQ(carriage.report.verdict, Verdict::failed);
  const Image picture = stage_picture(carriage.report, views, camera, board, {&carriage});
  EXPECT_EQ(picture.width, 640);
  EXPECT_EQ(picture.height, 512 + 128 + 70);  // the panel, one row of thumbnails, the strip
  const auto red_in = [&](int x0, int x1, int y0, int y1) {
    std::size_t n = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const Rgb8 p = picture.at(x, y);
        n += p.r > 180 && p.g < 110 && p.b < 110;
      }
    return n;
  };
  for (int i = 0; i < 3; ++i)
    EXPECT_GT(red_in(160 * i, 160 * (i + 1), 512, 640), 300u) << "thumbnail " << i + 1 << " crossed out";
  EXPECT_LT(red_in(480, 640, 512, 640), 10u) << "no fourth view";
  EXPECT_GT(red_in(0, 640, 640, 710), 50u) << "the verdict and the reason in red";
  EXPECT_THROW(stage_picture(carriage.report, views, CameraIntrinsics{}, board, {&carriage}), ArgumentError);
}

TEST(SimOptics, ProjectionAndRayAreInverse) {
  const sim::CameraModel c = sim::HeadOptics::cls20().camera;
  for (const auto& [u, v] :
       std::vector<std::pair<double, double>>{{0, 0}, {640, 512}, {1279, 1023}, {100.25, 900.5}}) {
    const Eigen::Vector3d r = c.ray_camera(u, v);
    const Eigen::Vector2d back = c.project_camera(r * 437.0);
    EXPECT_NEAR(back.x(), u, 1e-9);
    EXPECT_NEAR(back.y(), v, 1e-9);
  }
}

/// The intrinsics stage on 15 views of the board held before the camera, against the true camera; the
/// intrinsics it found, for the later stages.
CameraIntrinsics check_held_board_intrinsics() {
  const sim::CameraModel truth = sim::HeadOptics::cls20().camera;
  const sim::ChessboardTarget board;
  const auto poses = sim::held_board_poses(truth, board, 15, 11);
  std::vector<NamedPhoto> views;
  for (std::size_t k = 0; k < poses.size(); ++k)
    views.push_back(
        {fmt::format("view{:02}", k),
         grey_image(sim::render_chessboard(truth, board, poses[k], sim::SensorModel{}, 0, 100 + k),
                    truth.width, truth.height)});
  const IntrinsicsReport r =
      calibrate_intrinsics(views, ChessboardPattern{board.cols, board.rows, board.square_mm});
  std::printf(
      "  fx %.2f (true %.2f)  fy %.2f (%.2f)  cx %.2f (%.2f)  cy %.2f (%.2f)  k1 %.4f (%.4f)  k2 %.4f "
      "(%.4f)\n"
      "  rms %.3f px over %d views, coverage %.0f %%, verdict %s\n",
      r.camera.fx, truth.fx, r.camera.fy, truth.fy, r.camera.cx, truth.cx, r.camera.cy, truth.cy,
      r.camera.distortion[0], truth.distortion[0], r.camera.distortion[1], truth.distortion[1], r.rms_px,
      r.views_used, 100 * r.coverage, std::string(to_string(r.verdict)).c_str());
  for (const auto& reason : r.reasons) std::printf("  reason: %s\n", reason.c_str());
  EXPECT_EQ(r.views_used, 15);
  EXPECT_LT(r.rms_px, 0.3);
  EXPECT_NEAR(r.camera.fx, truth.fx, 0.005 * truth.fx);
  EXPECT_NEAR(r.camera.fy, truth.fy, 0.005 * truth.fy);
  // The principal point is the least determined intrinsic with a long lens: within 3 of its own
  // standard deviations.
  EXPECT_NEAR(r.camera.cx, truth.cx, 3 * r.std_px[2]);
  EXPECT_NEAR(r.camera.cy, truth.cy, 3 * r.std_px[3]);
  // The fitted model's rays against the true ones where the boards were seen (the image's extreme
  // corners are reached by no view, so neither is the model constrained there), less the common offset
  // at the centre that a principal point error gives and a pose absorbs: what is left is the focal
  // length and distortion error, in pixels.
  sim::CameraModel fitted = truth;
  fitted.fx = r.camera.fx, fitted.fy = r.camera.fy, fitted.cx = r.camera.cx, fitted.cy = r.camera.cy;
  fitted.distortion = r.camera.distortion;
  const auto offset = [&](double u, double v) {
    return Eigen::Vector2d((truth.ray_camera(u, v) - fitted.ray_camera(u, v)).head<2>() * truth.fx);
  };
  const Eigen::Vector2d common = offset(640, 512);
  for (const auto& [u, v] :
       std::vector<std::pair<double, double>>{{160, 128}, {1120, 896}, {640, 128}, {160, 896}})
    EXPECT_LT((offset(u, v) - common).norm(), 0.5) << u << ", " << v;
  EXPECT_NE(r.verdict, Verdict::failed);
  return r.camera;
}

GeometryView turntable_view(const sim::HeadOptics& optics, const sim::TurntableBoard& board, double angle,
                            double carriage, bool laser, std::uint64_t seed) {
  GeometryView v;
  v.name = fmt::format("{:.0f} deg, {:.0f} mm", angle * 180 / 3.14159265, carriage);
  v.turntable_rad = angle;
  v.carriage_mm = carriage;
  const sim::BoardPose pose = sim::board_on_turntable(optics, board, angle, carriage);
  // With the laser, both frames at half the exposure, so that the stripe on white paper stays below the
  // sensor's full well.
  const double exposure = laser ? 0.5 : 1.0;
  v.board = sim::render_chessboard(optics.camera, board.board, pose, sim::SensorModel{}, 0, seed, nullptr,
                                   exposure);
  if (laser) {
    sim::SheetLight sheet = sim::sheet_in_camera(optics);
    sheet.peak_e = 12000;
    v.laser_on = sim::render_chessboard(optics.camera, board.board, pose, sim::SensorModel{}, 0, seed + 1,
                                        &sheet, exposure);
  }
  return v;
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 / 3.14159265358979;
}

/// The geometry stages' frames, rendered once: the board standing on the turntable, seen from five
/// carriage heights, at nine turntable angles (laser off and on), and further out at five more (for the
/// laser's plane).
struct GeometryFrames {
  sim::HeadOptics optics = sim::HeadOptics::cls20();
  sim::TurntableBoard placement;
  StandingBoard board{{placement.board.cols, placement.board.rows, placement.board.square_mm},
                      placement.stand_height_mm()};
  std::vector<GeometryView> lift, turns, sheet;
  GeometryFrames() {
    constexpr double deg = 3.14159265358979 / 180;
    for (const double h : {55.0, 61.0, 67.0, 73.0, 79.0})
      lift.push_back(turntable_view(optics, placement, 0, h, false, 500 + std::uint64_t(h)));
    for (int k = -4; k <= 4; ++k)
      turns.push_back(
          turntable_view(optics, placement, k * 10 * deg, 67, true, 600 + std::uint64_t(k + 10) * 2));
    sheet = turns;
    sim::TurntableBoard outer = placement;
    outer.radius_mm = 75;
    for (int k = -4; k <= 0; ++k)
      sheet.push_back(turntable_view(optics, outer, k * 10 * deg, 67, true, 700 + std::uint64_t(k + 10) * 2));
    // The board's corners found once per frame, as the calibration run does for stages sharing frames.
    for (auto* views : {&lift, &turns, &sheet})
      for (GeometryView& v : *views)
        v.corners = find_board_corners(v.board, optics.camera.width, optics.camera.height, board.pattern);
  }
};

const GeometryFrames& geometry_frames() {
  static const GeometryFrames frames;
  return frames;
}

struct Stages {
  CarriageCalibration carriage;
  TurntableCalibration turntable;
  LaserCalibration laser;
};

Stages run_stages(const CameraIntrinsics& camera) {
  const GeometryFrames& f = geometry_frames();
  Stages s;
  s.carriage = calibrate_carriage(f.lift, camera, f.board);
  s.turntable = calibrate_turntable(f.turns, camera, f.board, s.carriage);
  s.laser = calibrate_laser(f.sheet, camera, f.board);
  for (const StageReport* r : {&s.carriage.report, &s.turntable.report, &s.laser.report}) {
    std::printf("  %s: %s, residual %.4f mm, %d of %d views\n", r->stage.c_str(),
                std::string(to_string(r->verdict)).c_str(), r->residual_mm, r->views_used, r->views);
    for (const auto& reason : r->reasons) std::printf("    %s\n", reason.c_str());
  }
  return s;
}

/// Given the true camera, each geometry stage against the true geometry in the camera's frame.
void check_stages_given_the_true_camera() {
  const GeometryFrames& f = geometry_frames();
  const sim::CameraModel& c = f.optics.camera;
  const Stages s = run_stages({c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.distortion});
  const Eigen::Vector3d true_up = c.rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d true_axis_point = -(c.rotation * c.position);
  const sim::SheetLight true_sheet = sim::sheet_in_camera(f.optics);

  EXPECT_NE(s.carriage.report.verdict, Verdict::failed);
  EXPECT_LT(angle_deg(s.carriage.direction, true_up), 0.1);
  EXPECT_NEAR(s.carriage.scale, 1.0, 0.002);

  // The fitted axis against the true one: direction, and distance at the turntable and 200 mm up.
  const auto off_axis = [&](double z) {
    const Eigen::Vector3d d = true_axis_point + z * true_up - s.turntable.axis_point;
    return (d - d.dot(s.turntable.axis_direction) * s.turntable.axis_direction).norm();
  };
  const double height_error = (s.turntable.axis_point - true_axis_point).dot(true_up);
  std::printf(
      "  axis off by %.4f deg, %.4f mm at 0 and %.4f mm at 200 mm up, height origin %+.4f mm, turns %.4f deg "
      "rms\n",
      angle_deg(s.turntable.axis_direction, true_up), off_axis(0), off_axis(200), height_error,
      s.turntable.angle_error_deg);
  EXPECT_NE(s.turntable.report.verdict, Verdict::failed);
  EXPECT_LT(angle_deg(s.turntable.axis_direction, true_up), 0.05);
  EXPECT_LT(off_axis(0), 0.1);
  EXPECT_LT(off_axis(200), 0.1);
  EXPECT_LT(std::abs(height_error), 0.1);

  // The fitted plane against the true one where the camera sees the sheet: 80 mm above and below the
  // head, from the axis to 120 mm out.
  Eigen::Vector3d normal = s.laser.normal;
  double offset = s.laser.offset_mm;
  if (normal.dot(true_sheet.normal) < 0) normal = -normal, offset = -offset;
  double worst = 0;
  const Eigen::Vector3d along = true_sheet.normal.cross(true_up).normalized();
  for (const double z : {-80.0, 0.0, 80.0})
    for (const double r : {0.0, 60.0, 120.0}) {
      Eigen::Vector3d p = true_axis_point + z * true_up + r * along;
      p += (true_sheet.offset_mm - true_sheet.normal.dot(p)) * true_sheet.normal;
      worst = std::max(worst, std::abs(normal.dot(p) - offset));
    }
  std::printf("  laser normal off by %.4f deg, plane off by up to %.4f mm where the camera sees it\n",
              angle_deg(normal, true_sheet.normal), worst);
  EXPECT_NE(s.laser.report.verdict, Verdict::failed);
  EXPECT_LT(angle_deg(normal, true_sheet.normal), 0.05);
  EXPECT_LT(worst, 0.1);
  EXPECT_LT(s.laser.report.residual_mm, 0.1);
}

// One test, so that its frames are rendered and the board found in them once: each stage against the
// truth, then the whole chain on the reference cylinder.
TEST(RenderedCalibration, EveryStageAgainstTheTruthThenTheChainOnTheReferenceCylinder) {
  const CameraIntrinsics camera = check_held_board_intrinsics();
  check_stages_given_the_true_camera();
  // Every stage from frames only: intrinsics from the held board, then carriage, turntable and laser.
  // The geometry is then relative to a camera frame that differs from the truth's by the intrinsics'
  // errors, so what is compared is what the scanner measures: the cylinder's radius and height.
  const GeometryFrames& f = geometry_frames();
  const Stages s = run_stages(camera);
  for (const StageReport* r : {&s.carriage.report, &s.turntable.report, &s.laser.report})
    EXPECT_NE(r->verdict, Verdict::failed) << r->stage;
  const ScannerGeometry g = assemble_geometry(camera, s.carriage, s.turntable, s.laser);
  const sim::FigureCamera scanner(sim::make_figure("calibration-cylinder"), f.optics);
  std::vector<double> radius_error, height_error;
  for (const double carriage : {40.0, 100.0, 160.0})
    for (int k = 0; k < 6; ++k) {
      const double angle = k * 1.05;
      const auto on = scanner.render({angle, carriage}, true, 2000, 0, 900 + k);
      const auto off = scanner.render({angle, carriage}, false, 2000, 0, 950 + k);
      const auto on_view = GreyView::of(on.pixels, on.width, on.height);
      const auto off_view = GreyView::of(off.pixels, off.width, off.height);
      for (const ProfilePoint& p : triangulate(find_peaks(on_view, &off_view), g, angle, carriage)) {
        if (!std::isfinite(on.stripe_u[std::size_t(p.row)])) continue;
        const Eigen::Vector3d& truth = on.stripe_point[std::size_t(p.row)];
        height_error.push_back(p.z_mm - truth.z());
        if (p.z_mm > 5 && p.z_mm < 195) radius_error.push_back(p.r_mm - std::hypot(truth.x(), truth.y()));
      }
    }
  const auto rms = [](const std::vector<double>& v) {
    double sum = 0;
    for (double x : v) sum += x * x;
    return std::sqrt(sum / double(std::max<std::size_t>(v.size(), 1)));
  };
  double worst = 0;
  for (double x : radius_error) worst = std::max(worst, std::abs(x));
  std::printf("  cylinder radius error rms %.4f mm, max %.4f mm; height error rms %.4f mm (%zu points)\n",
              rms(radius_error), worst, rms(height_error), radius_error.size());
  EXPECT_GT(radius_error.size(), 10000u);
  EXPECT_LT(rms(radius_error), 0.1);
  EXPECT_LT(worst, 0.3);
  EXPECT_LT(rms(height_error), 0.2);
}

}  // namespace
}  // namespace scanmesh::acquisition
