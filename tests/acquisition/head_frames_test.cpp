// Rendered frames through the drivers' real path: the simulated scanner's head renders the figure on the
// turntable at the encoder counts latched with each position-compare pulse, the frames travel the head's
// TCP protocol, and the stripe in them triangulates onto the figure at the angle the frame carries.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "acquisition/true_geometry.hpp"
#include "scanmesh/acquisition/peaks.hpp"
#include "scanmesh/acquisition/triangulation.hpp"
#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/drivers/motion_controller.hpp"
#include "scanmesh/drivers/motion_endpoint.hpp"
#include "scanmesh/sim/figure_camera.hpp"
#include "scanmesh/sim/scanner_sim.hpp"

namespace scanmesh::acquisition {
namespace {

TEST(HeadFrames, StrobedFramesOfTheCylinderTriangulateOntoItAtTheirLatchedAngles) {
  const sim::HeadOptics optics = sim::HeadOptics::cls20();
  auto camera = std::make_shared<const sim::FigureCamera>(sim::make_figure("calibration-cylinder"), optics);
  sim::ScannerSimOptions o;
  o.motion.time_scale = 4.0;
  o.motion.seed = 3;
  o.head.width = std::uint16_t(optics.camera.width);
  o.head.height = std::uint16_t(optics.camera.height);
  o.head.frames = std::make_shared<sim::FigureFrameSource>(camera, motion::turntable_counts_per_rev,
                                                           motion::carriage_counts_per_mm, 17);
  sim::ScannerSim scanner(o);
  drivers::MotionOptions mo;
  mo.heartbeat_period = std::chrono::milliseconds(50);
  mo.watchdog_timeout_ms = 3000;
  drivers::MotionController motion(drivers::parse_modbus_uri(scanner.motion_uri()), mo);
  drivers::SensorHeadOptions ho;
  ho.frame_timeout = std::chrono::milliseconds(5000);
  drivers::SensorHead head = drivers::SensorHead::open(scanner.head_uri(), ho);

  motion.home(drivers::Axis::carriage);
  motion.move_absolute(drivers::Axis::carriage, 100.0);
  motion.home(drivers::Axis::turntable);
  motion.set_laser(true);
  head.set_laser(true);
  head.set_trigger_mode(head::TriggerMode::external_strobed);
  head.start_streaming();
  // Every eighth of the scan's 512 profiles: 800 counts, 5.625 degrees.
  constexpr double kStep = 8 * 360.0 / 512;
  motion.configure_trigger_degrees(kStep, kStep, 6);
  motion.move_absolute(drivers::Axis::turntable, 36.0);

  // Geometry: the truth, so that only the frames' path is measured.
  const sim::CameraModel& c = optics.camera;
  const ScannerGeometry g = testing::true_geometry(optics);

  int on_frames = 0;
  for (int k = 0; k < 6; k += 2) {
    const drivers::HeadFrame on = head.next_frame();
    const drivers::HeadFrame off = head.next_frame();
    ASSERT_TRUE(on.header.laser_on);
    ASSERT_FALSE(off.header.laser_on);
    ASSERT_EQ(on.pixels.size(), std::size_t(c.width) * std::size_t(c.height));
    const double angle = on.header.turntable_counts * 2 * std::numbers::pi / motion::turntable_counts_per_rev;
    const double carriage = double(on.header.carriage_counts) / motion::carriage_counts_per_mm;
    EXPECT_NEAR(angle * 180 / std::numbers::pi, kStep * (k + 1), 1e-9) << "the compare position, exactly";
    EXPECT_NEAR(carriage, 100.0, 0.01);
    // The cylinder looks the same at every angle, so the next (laser-off) frame serves as this one's.
    const auto on_view = GreyView::of(on.pixels, c.width, c.height);
    const auto off_view = GreyView::of(off.pixels, c.width, c.height);
    const auto points = triangulate(find_peaks(on_view, &off_view), g, angle, carriage);
    ASSERT_GT(points.size(), 900u);
    double sum = 0;
    for (const ProfilePoint& p : points) sum += std::pow(p.r_mm - 60.0, 2);
    EXPECT_LT(std::sqrt(sum / double(points.size())), 0.05) << "frame " << k;
    ++on_frames;
  }
  EXPECT_EQ(on_frames, 3);
  head.stop_streaming();
  head.set_laser(false);
  motion.set_laser(false);
}

}  // namespace
}  // namespace scanmesh::acquisition
