// The motion-controller client against the simulated controller over loopback TCP and over the pty pair.
#include "scanmesh/drivers/motion_controller.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "drivers/motion_rig.hpp"

namespace scanmesh::test {
namespace {

using drivers::Axis;

class MotionController : public ::testing::TestWithParam<Wire> {};

TEST_P(MotionController, ReadsTheIdentity) {
  MotionRig rig(GetParam());
  const auto& id = rig.client->identity();
  EXPECT_EQ(id.vendor_id, 0x534D);
  EXPECT_EQ(id.model, 0x0C20);
  EXPECT_EQ(id.firmware_version, 0x0104);
  EXPECT_EQ(id.protocol_version, 1);
  EXPECT_EQ(id.serial, 20260001U);
}

TEST_P(MotionController, HomesAndMovesInPhysicalUnits) {
  MotionRig rig(GetParam());
  EXPECT_FALSE(rig.client->status(Axis::turntable).homed);
  EXPECT_THROW(rig.client->move_absolute(Axis::turntable, 90.0), DeviceError);  // not homed yet
  rig.client->home(Axis::turntable);
  rig.client->home(Axis::carriage);
  auto t = rig.client->status(Axis::turntable);
  EXPECT_TRUE(t.homed);
  EXPECT_TRUE(t.at_home_switch);
  EXPECT_EQ(t.counts, 0);
  EXPECT_EQ(rig.client->status(Axis::carriage).counts, 0);

  rig.client->move_absolute(Axis::turntable, 180.0);
  t = rig.client->status(Axis::turntable);
  EXPECT_EQ(t.counts, 25600);
  EXPECT_DOUBLE_EQ(t.position, 180.0);
  EXPECT_TRUE(t.in_position);
  EXPECT_FALSE(t.moving);

  rig.client->move_absolute(Axis::carriage, 120.5, {80.0, 400.0});
  EXPECT_EQ(rig.client->status(Axis::carriage).counts, 48200);
  rig.client->move_relative(Axis::carriage, -20.5);
  EXPECT_EQ(rig.sim.actual_counts(Axis::carriage), 40000);

  rig.client->start_move_absolute(Axis::turntable, -90.0);
  EXPECT_TRUE(rig.client->status(Axis::turntable).moving);
  rig.client->wait_move(Axis::turntable);
  EXPECT_EQ(rig.sim.actual_counts(Axis::turntable), -12800);
}

// Another build of the machine: other gearing, a shorter carriage, a slower top speed. The client reads
// the constants from the controller and converts with them, so degrees and millimetres still come out
// right; a controller whose constants make no sense is refused before anything is commanded.
TEST_P(MotionController, ConvertsWithTheMachineConstantsTheControllerReports) {
  sim::MachineConstants other;
  other.turntable_counts_per_rev = 40000;
  other.carriage_counts_per_mm = 320;
  other.carriage_travel_counts = 96000;  // 300 mm
  other.max_velocity_counts = 500000;
  MotionRig rig(GetParam(), 20.0, 7, other);
  const drivers::MachineConstants& m = rig.client->machine();
  EXPECT_EQ(m.turntable_counts_per_rev, 40000);
  EXPECT_EQ(m.carriage_counts_per_mm, 320);
  EXPECT_DOUBLE_EQ(m.carriage_travel_mm(), 300.0);
  EXPECT_EQ(m.max_velocity_counts, 500000);
  rig.client->home(Axis::turntable);
  rig.client->home(Axis::carriage);
  rig.client->move_absolute(Axis::turntable, 90.0);
  EXPECT_EQ(rig.sim.actual_counts(Axis::turntable), 10000);
  EXPECT_DOUBLE_EQ(rig.client->status(Axis::turntable).position, 90.0);
  rig.client->move_absolute(Axis::carriage, 100.0);
  EXPECT_EQ(rig.sim.actual_counts(Axis::carriage), 32000);
  EXPECT_THROW(rig.client->move_absolute(Axis::carriage, 350.0), DeviceError);  // past its travel
  EXPECT_THROW(rig.client->rotate_continuous(5000.0), ArgumentError);  // 555556 counts/s: too fast here
  rig.client->rotate_continuous(4000.0);
  rig.client->stop();

  sim::MachineConstants broken;
  broken.turntable_counts_per_rev = 0;
  try {
    MotionRig bad(GetParam(), 20.0, 7, broken);
    ADD_FAILURE() << "a controller reporting 0 counts per revolution was accepted";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.fault(), DeviceFault::protocol);
    EXPECT_NE(std::string(e.what()).find("reports 0 turntable counts per revolution"), std::string::npos)
        << e.what();
  }
}

TEST_P(MotionController, RotatesAndStops) {
  MotionRig rig(GetParam());
  rig.client->rotate_continuous(-120.0);
  ASSERT_TRUE(eventually([&] { return rig.sim.actual_counts(Axis::turntable) < -51200 * 2; }));
  rig.client->stop();
  EXPECT_FALSE(rig.sim.axis_moving(Axis::turntable));
  EXPECT_FALSE(rig.client->status(Axis::turntable).moving);
}

TEST_P(MotionController, TriggersAtEveryComparePositionOfARevolution) {
  MotionRig rig(GetParam());
  rig.client->home(Axis::turntable);
  rig.client->configure_trigger_degrees(0.0, 360.0 / 512.0, 512);
  EXPECT_EQ(rig.client->trigger_counter(), 0U);
  rig.client->rotate_continuous(180.0);
  ASSERT_TRUE(eventually([&] { return rig.client->trigger_counter() == 512; }));
  ASSERT_TRUE(eventually([&] { return rig.sim.actual_counts(Axis::turntable) > 2 * 51200; }));
  rig.client->stop();
  EXPECT_EQ(rig.client->trigger_counter(), 512U);  // no pulse past the programmed count
}

TEST_P(MotionController, TriggersOnlyAtComparePositionsPassed) {
  MotionRig rig(GetParam());
  rig.client->home(Axis::turntable);
  rig.client->configure_trigger(1000, 1000, 10);
  rig.client->move_absolute(Axis::turntable, 45.0);  // 6400 counts: 1000 .. 6000 passed
  EXPECT_EQ(rig.client->trigger_counter(), 6U);
  rig.client->move_absolute(Axis::turntable, 90.0);  // 12800: all ten
  EXPECT_EQ(rig.client->trigger_counter(), 10U);
  rig.client->configure_trigger(12800, -1600, 4);    // backwards from 90 deg: 12800, 11200, 9600, 8000
  rig.client->move_absolute(Axis::turntable, 60.0);  // 8533 counts
  EXPECT_EQ(rig.client->trigger_counter(), 3U);
}

TEST_P(MotionController, LaserPermitFollowsTheRequestAndTheInterlock) {
  MotionRig rig(GetParam());
  EXPECT_FALSE(rig.sim.laser_permit());
  rig.client->set_laser(true);
  EXPECT_TRUE(rig.sim.laser_permit());
  EXPECT_TRUE(rig.client->machine_state().laser_permit);
  rig.client->set_laser(false);
  EXPECT_FALSE(rig.sim.laser_permit());
  rig.sim.open_door();
  try {
    rig.client->set_laser(true);
    FAIL() << "laser on with the door open";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.fault(), DeviceFault::safety);
    EXPECT_STREQ(e.what(), "laser on refused: the door is open");
  }
  EXPECT_FALSE(rig.sim.laser_permit());
  rig.sim.close_door();
  rig.client->reset();
  rig.client->set_laser(true);
  EXPECT_TRUE(rig.sim.laser_permit());
}

TEST_P(MotionController, ReconnectsAfterTheClientIsRecreated) {
  MotionRig rig(GetParam());
  rig.client->home(Axis::carriage);
  rig.client.reset();
  rig.connect();
  EXPECT_TRUE(rig.client->status(Axis::carriage).homed);
}

// A client that closes says goodbye: laser off, both axes stopped, then the release (machine_command 2),
// so the controller's watchdog is disarmed instead of tripping a second later and refusing the next host.
TEST_P(MotionController, ClosingReleasesTheControllerSoTheNextSessionFindsItReady) {
  MotionRig rig(GetParam());
  rig.client->home(Axis::turntable);
  rig.client->set_laser(true);
  rig.client->rotate_continuous(30.0);
  ASSERT_TRUE(rig.sim.laser_permit());
  rig.client.reset();
  std::uint16_t command = 0, laser = 1;
  ASSERT_EQ(rig.sim.read_registers(23, 1, &command), 0);
  EXPECT_EQ(command, 2);  // what the client sent last
  ASSERT_EQ(rig.sim.read_registers(20, 1, &laser), 0);
  EXPECT_EQ(laser, 0);
  EXPECT_TRUE(eventually([&] { return !rig.sim.axis_moving(Axis::turntable); }));
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // past the rig's 1 s watchdog
  std::uint16_t tripped = 1;
  ASSERT_EQ(rig.sim.read_registers(18, 1, &tripped), 0);
  EXPECT_EQ(tripped, 0);
  rig.connect();
  EXPECT_FALSE(rig.client->machine_state().watchdog_tripped);
  rig.client->move_absolute(Axis::turntable, 90.0);  // homed still, and allowed
  EXPECT_EQ(rig.client->status(Axis::turntable).counts, 12800);
}

// A second client that only reads (a status from another shell) writes nothing: the first one's rotation
// goes on, its watchdog stays armed and fed, and no release or stop reached the controller. Over TCP: a
// serial line has one master.
// The heartbeat proves the control loop lives, not just the heartbeat thread: a loop that stops calling
// the client (hung with the turntable turning) has its heartbeat withheld after the liveness window, and
// the controller's watchdog stops the machine; a loop that only says it is alive keeps it going.
TEST(MotionControllerTcp, AHungControlLoopIsStoppedByTheWatchdog) {
  MotionRig rig(Wire::tcp);
  drivers::MotionOptions options;
  options.heartbeat_period = std::chrono::milliseconds(50);
  options.watchdog_timeout_ms = 1000;
  options.liveness = std::chrono::milliseconds(500);
  {
    drivers::MotionController alive(drivers::parse_modbus_uri(rig.server->uri()), options);
    alive.home(Axis::turntable);
    alive.rotate_continuous(30.0);
    for (int i = 0; i < 20; ++i) {  // 2 s of work elsewhere, saying so
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      alive.note_progress();
    }
    EXPECT_TRUE(rig.sim.axis_moving(Axis::turntable));
    EXPECT_FALSE(alive.heartbeat_error().has_value());
  }
  rig.client.reset();
  drivers::MotionController hung(drivers::parse_modbus_uri(rig.server->uri()), options);
  hung.home(Axis::turntable);
  hung.rotate_continuous(30.0);
  // No call at all from here: the watchdog trips about 1.5 s later (the 0.5 s window, then its 1 s).
  ASSERT_TRUE(eventually([&] {
    std::uint16_t tripped = 0;
    return rig.sim.read_registers(18, 1, &tripped) == 0 && tripped == 1;
  }));
  EXPECT_FALSE(rig.sim.axis_moving(Axis::turntable));
  const auto why = hung.heartbeat_error();
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("heartbeat withheld: the control loop made no request for"), std::string::npos) << *why;
}

// A client that only reads writes nothing at all, not even its session key: the server in front of the
// simulator hears no write from it, so a controller that refuses writes still answers a status.
TEST(MotionControllerTcp, AReadOnlyClientWritesNothing) {
  MotionRig rig(Wire::tcp);
  rig.server->clear_writes();
  {
    drivers::MotionController reader(drivers::parse_modbus_uri(rig.server->uri()), drivers::MotionOptions{});
    (void)reader.status(Axis::turntable);
    (void)reader.machine_state();
    (void)reader.trigger_counter();
  }
  EXPECT_TRUE(rig.server->writes().empty()) << rig.server->writes().front().address;
  // The first command writes the key before taking control.
  rig.client->home(Axis::turntable);
  const auto writes = rig.server->writes();
  ASSERT_FALSE(writes.empty());
  EXPECT_EQ(writes.front().address, 32);
}

TEST(MotionControllerTcp, AReadOnlyClientNeverStopsWhatAnotherRuns) {
  MotionRig rig(Wire::tcp);
  rig.client->rotate_continuous(30.0);
  const auto stops_before = rig.sim.command_count(Axis::turntable);
  {
    drivers::MotionOptions options;
    options.heartbeat_period = std::chrono::milliseconds(50);
    options.watchdog_timeout_ms = 1000;
    drivers::MotionController reader(drivers::parse_modbus_uri(rig.server->uri()), options);
    EXPECT_TRUE(reader.status(Axis::turntable).moving);
    EXPECT_FALSE(reader.armed());
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(rig.sim.axis_moving(Axis::turntable));
  EXPECT_EQ(rig.sim.command_count(Axis::turntable), stops_before);  // no stop command arrived
  std::uint16_t command = 9, tripped = 1;
  ASSERT_EQ(rig.sim.read_registers(23, 1, &command), 0);
  EXPECT_EQ(command, 0);  // no release either
  ASSERT_EQ(rig.sim.read_registers(18, 1, &tripped), 0);
  EXPECT_EQ(tripped, 0);
  EXPECT_TRUE(rig.client->armed());
}

TEST(MotionControllerTcp, OnlyTheSessionThatArmedTheWatchdogCommandsAndAnyoneMayStop) {
  MotionRig rig(Wire::tcp);
  rig.client->rotate_continuous(30.0);
  const auto commands_by_first = rig.sim.command_count(Axis::turntable);
  drivers::MotionOptions options;
  options.heartbeat_period = std::chrono::milliseconds(50);
  options.watchdog_timeout_ms = 1000;
  {
    // A second session that tries to command is refused before anything moves, with the reason; since it
    // never armed, its end releases nothing: the first session's rotation runs on, still watched.
    drivers::MotionController second(drivers::parse_modbus_uri(rig.server->uri()), options);
    try {
      second.rotate_continuous(-30.0);
      ADD_FAILURE() << "a second master commanded the turntable";
    } catch (const DeviceError& e) {
      EXPECT_EQ(e.fault(), DeviceFault::in_use);
      EXPECT_EQ(std::string(e.what()),
                "taking control of the scanner refused: another session controls the scanner (it armed the "
                "controller's watchdog and feeds it); wait for it to finish, or stop it with `scanmesh "
                "device stop`");
    }
    EXPECT_FALSE(second.armed());
    EXPECT_THROW(second.set_laser(true), DeviceError);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(rig.sim.axis_moving(Axis::turntable));
  EXPECT_EQ(rig.sim.command_count(Axis::turntable), commands_by_first);
  std::uint16_t control = 0, command = 9;
  ASSERT_EQ(rig.sim.read_registers(23, 1, &command), 0);
  EXPECT_EQ(command, 0);  // no release reached the controller
  EXPECT_TRUE(rig.client->armed());
  // A stop is taken from anyone: a second shell's `device stop` halts what the first one runs.
  drivers::MotionController third(drivers::parse_modbus_uri(rig.server->uri()), options);
  third.stop();
  EXPECT_FALSE(rig.sim.axis_moving(Axis::turntable));
  EXPECT_EQ(rig.sim.command_count(Axis::turntable), commands_by_first + 1);
  EXPECT_FALSE(third.armed());
  // The first session still holds control, and reads it so.
  ASSERT_EQ(rig.sim.read_registers(34, 1, &control, 99), 0);
  EXPECT_EQ(control, 2);
}

INSTANTIATE_TEST_SUITE_P(Wire, MotionController, ::testing::Values(Wire::tcp, Wire::pty),
                         [](const ::testing::TestParamInfo<Wire>& wire) {
                           return wire.param == Wire::tcp ? "tcp" : "pty";
                         });

}  // namespace
}  // namespace scanmesh::test
