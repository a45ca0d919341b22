// The scanner session on the in-process simulator (sim://): states, status snapshots, the safe stop, and
// what a failed call leaves.
#include "scanmesh/app/scanner_session.hpp"

#include <gtest/gtest.h>

#include "scanmesh/app/device_operations.hpp"
#include "scanmesh/app/views.hpp"
#include "scanmesh/protocol/device_error.hpp"

#include <nlohmann/json.hpp>

namespace scanmesh::app {
namespace {

TEST(ScannerSession, TheSimulatorByDefaultFromConnectedToHomed) {
  const auto s = ScannerSession::open(device_config(""));
  ScannerStatus st = s->status();
  EXPECT_TRUE(st.simulated);
  EXPECT_EQ(st.state, SessionState::connected);
  EXPECT_FALSE(st.turntable.homed);
  EXPECT_EQ(st.motion_uri.rfind("modbus-tcp://127.0.0.1:", 0), 0U) << st.motion_uri;
  EXPECT_EQ(st.head_uri.rfind("tcp://127.0.0.1:", 0), 0U) << st.head_uri;
  EXPECT_FALSE(st.head_identity.serial.empty());
  EXPECT_TRUE(home_axis(*s, Axis::turntable).homed);
  EXPECT_EQ(s->state(), SessionState::connected);  // the carriage is not homed yet
  EXPECT_TRUE(home_axis(*s, Axis::carriage).homed);
  EXPECT_EQ(s->state(), SessionState::homed);
  const drivers::AxisStatus a = move_axis(*s, Axis::turntable, 90.0, false, 0.0);
  EXPECT_NEAR(a.position, 90.0, 0.01);
  const nlohmann::json j = to_json(s->status());
  EXPECT_EQ(j["state"], "homed");
  EXPECT_NEAR(j["turntable"]["position"].get<double>(), 90.0, 0.01);
  EXPECT_TRUE(j["simulated"].get<bool>());
}

TEST(ScannerSession, AFailedCallStopsTheMachineAndIsReportedAsFaulted) {
  const auto s = ScannerSession::open(device_config(""));
  s->set_laser(true);
  EXPECT_TRUE(s->status().machine.laser_enable);
  // A move before homing is refused by the controller.
  try {
    s->move(Axis::carriage, 10.0, false);
    FAIL() << "a move before homing was accepted";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.fault(), DeviceFault::refused) << e.what();
  }
  const ScannerStatus after = s->status();
  EXPECT_EQ(after.state, SessionState::faulted);  // the call before failed
  EXPECT_FALSE(after.machine.laser_enable);       // and left the laser off
  EXPECT_FALSE(after.laser_emitting());
  EXPECT_FALSE(after.turntable.moving);
  EXPECT_EQ(s->state(), SessionState::connected);  // a call that works clears it
}

TEST(ScannerSession, TheSafeStopSwitchesTheLaserOffAndStopsTheTurntable) {
  const auto s = ScannerSession::open(device_config(""));
  home_axis(*s, Axis::turntable);
  s->set_laser(true);
  s->rotate(30.0);
  EXPECT_TRUE(s->status().turntable.moving);
  s->safe_stop();
  const ScannerStatus st = s->status();
  EXPECT_FALSE(st.machine.laser_enable);
  EXPECT_FALSE(st.laser_emitting());
  EXPECT_FALSE(st.turntable.moving);
}

TEST(ScannerSession, ARotationEndsWhenItsProgressIsCancelled) {
  const auto s = ScannerSession::open(device_config(""));
  home_axis(*s, Axis::turntable);
  Progress progress;
  progress.cancel();
  const auto t0 = std::chrono::steady_clock::now();
  // It ends at once, stopped, and says it was cut short rather than returning as if its hour had passed.
  try {
    rotate_for(*s, 20.0, 3600.0, progress);
    ADD_FAILURE() << "a cancelled rotation returned as done";
  } catch (const Cancelled& c) {
    EXPECT_NE(std::string(c.what()).find("s of 3600 s: the laser was switched off and both axes stopped"),
              std::string::npos)
        << c.what();
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(30));
  EXPECT_FALSE(s->status().turntable.moving);
}

TEST(ScannerSession, TheDemoCheckCountsATurnOfTriggers) {
  const DeviceCheck c = check_simulated_devices();
  EXPECT_EQ(c.triggers, 512U);
  EXPECT_EQ(c.motion_uri.rfind("modbus-tcp://", 0), 0U);
  EXPECT_FALSE(c.head_serial.empty());
}

TEST(ScannerSession, AnUnknownAxisNameIsRefusedNamingIt) {
  try {
    (void)parse_axis("elevator");
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_EQ(std::string(e.what()), "unknown axis \"elevator\": expected turntable or carriage");
  }
}

}  // namespace
}  // namespace scanmesh::app
