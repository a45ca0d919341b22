// The simulated scanner as a whole, through the real clients: the head exposes one frame per trigger pulse
// of the turntable's position compare, and its laser obeys the controller's permit.
#include "scanmesh/sim/scanner_sim.hpp"

#include <gtest/gtest.h>

#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/drivers/motion_controller.hpp"
#include "scanmesh/drivers/motion_endpoint.hpp"

namespace scanmesh::drivers {
namespace {

sim::ScannerSimOptions options(double time_scale) {
  sim::ScannerSimOptions o;
  o.motion.time_scale = time_scale;
  o.motion.seed = 7;
  return o;
}
MotionOptions motion_options() {
  MotionOptions mo;
  mo.heartbeat_period = std::chrono::milliseconds(50);
  mo.watchdog_timeout_ms = 2000;  // wall time, whatever the machine's time scale
  return mo;
}
SensorHeadOptions head_options() {
  SensorHeadOptions ho;
  ho.frame_timeout = std::chrono::milliseconds(3000);
  return ho;
}

/// The simulated scanner at `time_scale`, and a client for each of its devices.
struct Rig {
  explicit Rig(double time_scale)
      : scanner(options(time_scale)),
        motion(parse_modbus_uri(scanner.motion_uri()), motion_options()),
        head(SensorHead::open(scanner.head_uri(), head_options())) {}
  sim::ScannerSim scanner;
  MotionController motion;
  SensorHead head;
};

TEST(ScannerSim, FramesAtTheTurntablesTriggerPositionsWithTheLaserPermitted) {
  Rig rig(20.0);
  sim::ScannerSim& scanner = rig.scanner;
  MotionController& motion = rig.motion;
  SensorHead& head = rig.head;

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

// A scan's rotation, as the scan loop runs it: continuous at 90 °/s, one pulse per profile. Each frame
// carries the encoder counts latched at its pulse, exactly the compare position (a compare once per 1 ms
// control cycle would be up to 12.8 counts late), the carriage's height, and the exposure and gain it was
// taken with. In the strobed mode the laser-on and laser-off frames alternate, on first.
TEST(ScannerSim, TriggeredFramesCarryTheEncoderCountsLatchedAtTheirPulse) {
  Rig rig(1.0);
  MotionController& motion = rig.motion;
  SensorHead& head = rig.head;

  motion.home(Axis::turntable);
  motion.home(Axis::carriage);
  motion.move_absolute(Axis::carriage, 12.5);  // 5000 counts
  motion.set_laser(true);
  head.set_laser(true);
  head.set_exposure(std::chrono::microseconds(2500));
  head.set_gain(6.5);
  EXPECT_EQ(head.status().gain_db10, 65);
  for (const auto mode : {head::TriggerMode::external, head::TriggerMode::external_strobed}) {
    head.set_trigger_mode(mode);
    EXPECT_EQ(head.status().trigger_mode, mode);
    head.start_streaming();
    const std::int32_t start = motion.status(Axis::turntable).counts + 200;
    motion.configure_trigger(start, 100, 24);
    motion.rotate_continuous(90.0);
    const std::uint32_t seen_before = head.status().triggers_seen;
    for (std::uint32_t k = 0; k < 24; ++k) {
      const HeadFrame f = head.next_frame();
      EXPECT_EQ(f.header.trigger_counter, seen_before + k + 1);
      EXPECT_EQ(f.header.turntable_counts, start + std::int32_t(k) * 100) << "pulse " << k + 1;
      EXPECT_EQ(f.header.carriage_counts, 5000);
      EXPECT_EQ(f.header.exposure_us, 2500U);
      EXPECT_EQ(f.header.gain_db10, 65);
      const bool lit = mode == head::TriggerMode::external || k % 2 == 0;
      EXPECT_EQ(f.header.laser_on, lit) << "pulse " << k + 1;
    }
    motion.stop();
    head.stop_streaming();
  }
  EXPECT_THROW(head.set_gain(24.1), ArgumentError);
}

}  // namespace
}  // namespace scanmesh::drivers
