// The simulated scanner as a whole, through the real clients: the head exposes one frame per trigger pulse
// of the turntable's position compare, and its laser obeys the controller's permit.
#include "scanmesh/sim/scanner_sim.hpp"

#include <gtest/gtest.h>

#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/drivers/motion_controller.hpp"
#include "scanmesh/drivers/motion_endpoint.hpp"

namespace scanmesh::drivers {
namespace {

TEST(ScannerSim, FramesAtTheTurntablesTriggerPositionsWithTheLaserPermitted) {
  sim::ScannerSimOptions o;
  o.motion.time_scale = 20.0;
  o.motion.seed = 7;
  sim::ScannerSim scanner(o);
  MotionOptions mo;
  mo.heartbeat_period = std::chrono::milliseconds(50);
  mo.watchdog_timeout_ms = 2000;  // wall time, whatever the machine's time scale
  MotionController motion(parse_modbus_uri(scanner.motion_uri()), mo);
  SensorHeadOptions ho;
  ho.frame_timeout = std::chrono::milliseconds(3000);
  SensorHead head = SensorHead::open(scanner.head_uri(), ho);

  motion.home(Axis::turntable);
  motion.set_laser(true);
  head.set_laser(true);
  head.set_trigger_mode(head::TriggerMode::external);
  head.start_streaming();
  // Ten pulses a scan's profile apart (360 / 512 degrees, 100 counts), from the second profile on: a move
  // to 9 degrees passes them all.
  constexpr double kProfile = 360.0 / 512.0;
  motion.configure_trigger_degrees(kProfile, kProfile, 10);
  motion.move_absolute(Axis::turntable, 9.0);
  ASSERT_EQ(motion.trigger_counter(), 10U);
  for (std::uint32_t k = 1; k <= 10; ++k) {
    const HeadFrame f = head.next_frame();
    EXPECT_EQ(f.header.trigger_counter, k);
    EXPECT_TRUE(f.header.laser_on) << "frame " << k;
  }
  // The door opens: the controller drops the permit and the head's frames report the laser off.
  scanner.motion().open_door();
  EXPECT_THROW(motion.move_absolute(Axis::turntable, 20.0), DeviceError);
  EXPECT_FALSE(scanner.motion().laser_permit());
  EXPECT_FALSE(scanner.head().laser_emitting());
  head.stop_streaming();
}

}  // namespace
}  // namespace scanmesh::drivers
