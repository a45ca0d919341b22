// The calibration stages against the simulator's ground truth: the camera renders a chessboard held
// before it, OpenCV calibrates from the frames, and the result is compared with the camera that made them.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "scanmesh/acquisition/intrinsics.hpp"
#include "scanmesh/sim/optics.hpp"

namespace scanmesh::acquisition {
namespace {

Image grey_image(const std::vector<std::uint8_t>& pixels, int width, int height) {
  Image image(width, height);
  for (std::size_t i = 0; i < pixels.size(); ++i) image.pixels[i] = {pixels[i], pixels[i], pixels[i]};
  return image;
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

TEST(RenderedIntrinsics, TheHeadCameraCalibratesToItsTrueFocalLengthAndCentre) {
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
}

}  // namespace
}  // namespace scanmesh::acquisition
