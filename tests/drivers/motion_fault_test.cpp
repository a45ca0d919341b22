// Each fault of the simulator's fault plan: the client reports it with the exact DeviceFault and an operator
// message, the machine ends with the laser permit off and the axes stopped, no wait is unbounded, and
// commands work again after recovery.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "drivers/motion_rig.hpp"
#include "scanmesh/sim/motion_fault_plan.hpp"

namespace scanmesh::test {
namespace {

using drivers::Axis;
using sim::MotionFault;
using sim::MotionFaultKind;
using sim::MotionFaultPlan;

constexpr std::uint16_t turntable_status = 71;

MotionFault wire(MotionFaultKind kind, std::optional<std::uint8_t> function,
                 std::optional<std::uint16_t> address, int times) {
  MotionFault f;
  f.kind = kind;
  f.function = function;
  f.address = address;
  f.times = times;
  return f;
}
MotionFault machine(MotionFaultKind kind, std::optional<motion::Axis> axis, double after_ms) {
  MotionFault f;
  f.kind = kind;
  f.axis = axis;
  f.after_move_ms = after_ms;
  return f;
}

/// Runs `action`, expects a DeviceError of `fault` whose message contains `text`.
template <class F>
void expect_fault(F&& action, DeviceFault fault, const std::string& text) {
  try {
    action();
    ADD_FAILURE() << "no DeviceError";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.fault(), fault) << e.what();
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

/// The client itself made the machine safe, as the server in front of the simulator heard it: after its
/// last laser-on request, a laser-off, and after that a stop to each axis. The simulator stops on its own
/// on most faults, so its end state alone would not show what the client did.
void expect_client_sent_the_safe_stop(const MotionRig& rig) {
  const auto writes = rig.server->writes();
  const auto is = [](const sim::ModbusServer::Write& w, std::uint16_t address, std::uint16_t value) {
    return w.address == address && w.values == std::vector<std::uint16_t>{value};
  };
  std::size_t from = 0;
  for (std::size_t i = 0; i < writes.size(); ++i)
    if (is(writes[i], 20, 1)) from = i + 1;
  std::size_t off = from;
  while (off < writes.size() && !is(writes[off], 20, 0)) ++off;
  ASSERT_LT(off, writes.size()) << "no laser-off after the last laser-on";
  const auto stop = static_cast<std::uint16_t>(motion::Command::stop);
  for (const motion::Axis axis : motion::all_axes) {
    const auto command = motion::axis_register(axis, motion::axis_offset::command);
    EXPECT_TRUE(std::any_of(writes.begin() + std::ptrdiff_t(off), writes.end(),
                            [&](const auto& w) { return is(w, command, stop); }))
        << "no stop to the " << motion::axis_name(axis) << " after the laser-off";
  }
}

/// The machine is at rest with the laser permit off (bounded wait: the simulator stops on its own).
void expect_machine_safe(MotionRig& rig) {
  EXPECT_TRUE(eventually([&] {
    return !rig.sim.laser_permit() && !rig.sim.axis_moving(Axis::turntable) &&
           !rig.sim.axis_moving(Axis::carriage);
  }));
}

/// The machine is safe, and the client sent the laser-off and the stops itself.
void expect_safe(MotionRig& rig) {
  expect_machine_safe(rig);
  expect_client_sent_the_safe_stop(rig);
}

/// Commands work again: reset, home, move, laser.
void expect_recovered(MotionRig& rig) {
  rig.client->reset();
  rig.client->home(Axis::turntable);
  rig.client->move_absolute(Axis::turntable, 30.0);
  EXPECT_EQ(rig.sim.actual_counts(Axis::turntable), 4267);
  rig.client->set_laser(true);
  EXPECT_TRUE(rig.sim.laser_permit());
}

void arm(MotionRig& rig) {
  rig.client->home(Axis::turntable);
  rig.client->set_laser(true);
  ASSERT_TRUE(rig.sim.laser_permit());
}

TEST(MotionFaults, NoReplyToAReadIsRetried) {
  MotionRig rig(Wire::tcp);
  rig.sim.set_fault_plan({{wire(MotionFaultKind::no_reply, 3, turntable_status, 2)}});
  EXPECT_FALSE(rig.client->status(Axis::turntable).moving);  // third attempt answered
}

// A read that waits out lost replies holds the connection for one attempt at a time, so the heartbeat goes
// out between its attempts: five lost replies of 300 ms each (1.5 s) under a 1 s watchdog leave it fed. When
// the read held the connection through all its attempts, the watchdog tripped while the read succeeded.
TEST(MotionFaults, RetriesDoNotStarveTheHeartbeat) {
  MotionRig rig(Wire::tcp);
  drivers::ModbusEndpoint endpoint = drivers::parse_modbus_uri(rig.server->uri());
  endpoint.timeout_ms = 300;
  drivers::MotionOptions options;
  options.read_attempts = 6;
  options.heartbeat_period = std::chrono::milliseconds(50);
  options.watchdog_timeout_ms = 1000;
  rig.client.reset();  // its goodbye would disarm the watchdog the new one arms
  rig.client = std::make_unique<drivers::MotionController>(endpoint, options);
  rig.client->home(Axis::turntable);
  rig.sim.set_fault_plan({{wire(MotionFaultKind::no_reply, 3, turntable_status, 5)}});
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(rig.client->status(Axis::turntable).homed);  // the sixth attempt is answered
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1500));
  std::uint16_t tripped = 1;
  ASSERT_EQ(rig.sim.read_registers(18, 1, &tripped), 0);
  EXPECT_EQ(tripped, 0);
  EXPECT_EQ(rig.client->heartbeat_error(), std::nullopt);
  rig.client->move_absolute(Axis::turntable, 45.0);  // still allowed: nothing tripped
}

// A link that is slow but never fails: every read answered after 150 ms, one after the other for 3 s. The
// heartbeat thread waiting for the connection need not get it (a mutex is not fair), so each request lets
// a due heartbeat out first; the watchdog stays fed.
TEST(MotionFaults, ASlowLinkDoesNotStarveTheHeartbeat) {
  MotionRig rig(Wire::tcp);
  rig.client->home(Axis::turntable);
  auto slow = wire(MotionFaultKind::slow_reply, 3, std::nullopt, 100000);
  slow.delay_ms = 150;
  rig.sim.set_fault_plan({{slow}});
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  while (std::chrono::steady_clock::now() < until) EXPECT_TRUE(rig.client->status(Axis::turntable).homed);
  rig.sim.set_fault_plan({});
  std::uint16_t tripped = 1;
  ASSERT_EQ(rig.sim.read_registers(18, 1, &tripped), 0);
  EXPECT_EQ(tripped, 0);
}

// A value the controller refuses as out of range is reported as that, not as a watchdog not armed.
TEST(MotionFaults, AnOutOfRangeTargetIsReportedAsTheControllerAnswered) {
  MotionRig rig(Wire::tcp);
  rig.client->home(Axis::carriage);
  try {
    rig.client->move_absolute(Axis::carriage, 400.01);
    ADD_FAILURE() << "accepted";
  } catch (const DeviceError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("illegal data value (exception 3)"), std::string::npos) << what;
    EXPECT_EQ(what.find("watchdog"), std::string::npos) << what;
  }
}

// A watchdog shorter than a lost heartbeat behind a timed-out request is refused before connecting.
TEST(MotionFaults, AWatchdogTheHeartbeatCannotKeepIsRefused) {
  MotionRig rig(Wire::tcp);
  drivers::ModbusEndpoint endpoint = drivers::parse_modbus_uri(rig.server->uri());
  endpoint.timeout_ms = 400;
  drivers::MotionOptions options;
  options.heartbeat_period = std::chrono::milliseconds(250);
  options.watchdog_timeout_ms = 1000;
  try {
    drivers::MotionController c(endpoint, options);
    ADD_FAILURE() << "accepted";
  } catch (const ArgumentError& e) {
    EXPECT_STREQ(
        e.what(),
        "MotionOptions: a 1000 ms watchdog is shorter than the 1300 ms a 250 ms heartbeat with a 400 ms "
        "response timeout can leave it waiting");
  }
}

TEST(MotionFaults, NoReplyBeyondTheRetriesIsATimeout) {
  MotionRig rig(Wire::tcp);
  arm(rig);
  rig.sim.set_fault_plan({{wire(MotionFaultKind::no_reply, 3, turntable_status, 3)}});
  expect_fault([&] { rig.client->status(Axis::turntable); }, DeviceFault::timeout,
               "no reply to the turntable status within 0.20 s (3 attempts): check the cable");
  expect_safe(rig);
  expect_recovered(rig);
}

TEST(MotionFaults, LostMoveCommandIsNotRepeated) {
  MotionRig rig(Wire::tcp);
  arm(rig);
  const auto before = rig.sim.command_count(Axis::turntable);
  rig.sim.set_fault_plan({{wire(MotionFaultKind::no_reply, 16, turntable_status - 7, 1)}});
  expect_fault([&] { rig.client->move_absolute(Axis::turntable, 90.0); }, DeviceFault::timeout,
               "the turntable move to 90.00° was not applied and was not repeated");
  EXPECT_EQ(rig.sim.command_count(Axis::turntable), before + 1);  // only the client's stop
  expect_safe(rig);
  expect_recovered(rig);
}

TEST(MotionFaults, SlowReplyToAMoveIsRecognisedAsApplied) {
  MotionRig rig(Wire::tcp);
  arm(rig);
  const auto before = rig.sim.command_count(Axis::turntable);
  auto slow = wire(MotionFaultKind::slow_reply, 16, turntable_status - 7, 1);
  slow.delay_ms = 300;  // beyond the 200 ms response timeout
  rig.sim.set_fault_plan({{slow}});
  rig.client->move_absolute(Axis::turntable, 90.0);
  EXPECT_EQ(rig.sim.actual_counts(Axis::turntable), 12800);
  EXPECT_EQ(rig.sim.command_count(Axis::turntable), before + 1);  // sent once
}

TEST(MotionFaults, SlowReplyWithinTheTimeoutIsJustSlow) {
  MotionRig rig(Wire::pty);
  auto slow = wire(MotionFaultKind::slow_reply, 3, turntable_status, 1);
  slow.delay_ms = 100;
  rig.sim.set_fault_plan({{slow}});
  EXPECT_FALSE(rig.client->status(Axis::turntable).homed);
}

TEST(MotionFaults, ExceptionReplyIsReportedAndNotRetried) {
  MotionRig rig(Wire::tcp);
  arm(rig);
  const auto before = rig.sim.command_count(Axis::turntable);
  auto busy = wire(MotionFaultKind::exception, 16, turntable_status - 7, 1);
  busy.code = 6;
  rig.sim.set_fault_plan({{busy}});
  expect_fault([&] { rig.client->move_absolute(Axis::turntable, 90.0); }, DeviceFault::refused,
               "refused the turntable move to 90.00°: device busy (exception 6)");
  EXPECT_EQ(rig.sim.command_count(Axis::turntable), before + 1);  // the client's stop only
  expect_safe(rig);
  expect_recovered(rig);
}

TEST(MotionFaults, RtuCrcErrorOnAReadIsRetried) {
  MotionRig rig(Wire::pty);
  rig.sim.set_fault_plan({{wire(MotionFaultKind::crc_error, 3, turntable_status, 1)}});
  EXPECT_FALSE(rig.client->status(Axis::turntable).homed);
}

TEST(MotionFaults, RtuCrcErrorsBeyondTheRetriesAreReported) {
  MotionRig rig(Wire::pty);
  arm(rig);
  rig.sim.set_fault_plan({{wire(MotionFaultKind::crc_error, 3, turntable_status, 3)}});
  expect_fault(
      [&] { rig.client->status(Axis::turntable); }, DeviceFault::corrupt,
      "the reply to the turntable status failed its CRC check (3 attempts): check the RS-485 wiring");
  expect_safe(rig);
  expect_recovered(rig);
}

TEST(MotionFaults, RtuCrcErrorOnAMoveReplyIsRecognisedAsApplied) {
  MotionRig rig(Wire::pty);
  arm(rig);
  const auto before = rig.sim.command_count(Axis::turntable);
  rig.sim.set_fault_plan({{wire(MotionFaultKind::crc_error, 16, turntable_status - 7, 1)}});
  rig.client->move_absolute(Axis::turntable, 45.0);
  EXPECT_EQ(rig.sim.actual_counts(Axis::turntable), 6400);
  EXPECT_EQ(rig.sim.command_count(Axis::turntable), before + 1);
}

TEST(MotionFaults, DisconnectIsReportedAndTheClientReconnects) {
  MotionRig rig(Wire::tcp);
  arm(rig);
  rig.client->rotate_continuous(90.0);
  auto cut = wire(MotionFaultKind::disconnect, 3, turntable_status, 1);
  cut.duration_ms = 1500;
  rig.sim.set_fault_plan({{cut}});
  expect_fault([&] { rig.client->status(Axis::turntable); }, DeviceFault::unreachable,
               "that the controller is powered");
  // The client could not stop it (nothing reaches the controller while the line is down); the
  // controller's watchdog does.
  expect_machine_safe(rig);
  ASSERT_TRUE(eventually([&] {
    try {
      rig.client->status(Axis::turntable);
      return true;
    } catch (const DeviceError&) {
      return false;
    }
  }));
  EXPECT_TRUE(rig.client->machine_state().watchdog_tripped);
  expect_recovered(rig);
}

TEST(MotionFaults, StallIsReported) {
  MotionRig rig(Wire::tcp);
  arm(rig);
  rig.sim.set_fault_plan({{machine(MotionFaultKind::stall, motion::Axis::turntable, 500.0)}});
  expect_fault([&] { rig.client->move_absolute(Axis::turntable, 180.0); }, DeviceFault::motion,
               "on the way to 180.00°: check the belt and that nothing blocks the turntable");
  expect_safe(rig);
  EXPECT_FALSE(rig.client->status(Axis::turntable).homed);
  expect_recovered(rig);
}

TEST(MotionFaults, CarriageLimitHitIsReported) {
  MotionRig rig(Wire::pty);
  arm(rig);
  rig.client->home(Axis::carriage);
  rig.client->set_laser(true);
  rig.sim.set_fault_plan({{machine(MotionFaultKind::limit_hit, motion::Axis::carriage, 500.0)}});
  expect_fault([&] { rig.client->move_absolute(Axis::carriage, 300.0); }, DeviceFault::motion,
               "carriage hit its end limit at ");
  expect_safe(rig);
  EXPECT_TRUE(rig.client->status(Axis::carriage).at_end_limit);
  rig.client->reset();
  rig.client->move_absolute(Axis::carriage, 5.0);
  EXPECT_EQ(rig.sim.actual_counts(Axis::carriage), 2000);
  expect_recovered(rig);
}

TEST(MotionFaults, EstopDuringAMoveIsReported) {
  MotionRig rig(Wire::tcp);
  arm(rig);
  rig.sim.set_fault_plan({{machine(MotionFaultKind::estop, std::nullopt, 300.0)}});
  expect_fault([&] { rig.client->move_absolute(Axis::turntable, 270.0); }, DeviceFault::safety,
               "e-stop pressed during the turntable move: axes stopped, laser off; release the e-stop");
  expect_safe(rig);
  expect_fault([&] { rig.client->reset(); }, DeviceFault::safety,
               "machine reset refused: the e-stop is pressed");
  rig.sim.release_estop();
  expect_recovered(rig);
}

TEST(MotionFaults, DoorOpenedDuringAMoveIsReportedAndReleasedByThePlan) {
  MotionRig rig(Wire::pty);
  arm(rig);
  auto door = machine(MotionFaultKind::door_open, motion::Axis::turntable, 300.0);
  door.release_after_ms = 4000.0;
  rig.sim.set_fault_plan({{door}});
  expect_fault([&] { rig.client->move_absolute(Axis::turntable, 270.0); }, DeviceFault::safety,
               "door opened during the turntable move: axes stopped, laser off; close the door");
  expect_safe(rig);
  ASSERT_TRUE(eventually([&] { return !rig.client->machine_state().door_open; }));
  expect_recovered(rig);
}

TEST(MotionFaults, WatchdogExpiryIsReported) {
  MotionRig rig(Wire::tcp);
  arm(rig);
  rig.sim.set_fault_plan({{machine(MotionFaultKind::watchdog_expiry, std::nullopt, 100.0)}});
  expect_fault(
      [&] { rig.client->move_absolute(Axis::turntable, 3600.0); }, DeviceFault::safety,
      "watchdog expired during the turntable move: the controller stopped the axes and dropped the laser "
      "permit because the host's heartbeat did not arrive within 1.00 s");
  expect_safe(rig);
  expect_recovered(rig);
}

// The wait for a stop is bounded by the controller's own stop ramp (its stop_deceleration register and
// the speed last commanded), not by a fixed time: a controller at a fiftieth of real time, stopping a
// 1000 deg/s rotation whose ramp takes 71 ms of its time, is given up on after 0.6 s (a fixed 5 s bound
// would have waited all of it), and the client asked for the stop first.
TEST(MotionFaults, AStopThatDoesNotComeToRestIsBoundedByTheStopRamp) {
  MotionRig rig(Wire::tcp, 0.02);
  EXPECT_EQ(rig.client->machine().stop_deceleration_counts, 2000000);
  rig.client->rotate_continuous(1000.0, 28000.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));  // 40 ms of machine time: at speed
  const auto start = std::chrono::steady_clock::now();
  expect_fault([&] { rig.client->stop(); }, DeviceFault::motion,
               "turntable did not come to rest within 0.6 s after stop (its stop ramp takes 0.07 s): press "
               "the e-stop");
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
  std::uint16_t command = 0;
  ASSERT_EQ(rig.sim.read_registers(70, 1, &command), 0);
  EXPECT_EQ(command, static_cast<std::uint16_t>(motion::Command::stop));
}

TEST(MotionFaults, MoveThatDoesNotArriveInTimeIsBounded) {
  // A controller far slower than its profile (1/1000 of real time), so the client's bound runs out first.
  MotionRig rig(Wire::tcp, 0.001);
  expect_fault([&] { rig.client->home(Axis::turntable); }, DeviceFault::motion,
               "turntable did not reach its home switch within 5.0 s: stall suspected; check the belt");
  // The client asked for a stop (the ramp-down itself runs in slow machine time) and the laser is off.
  std::uint16_t command = 0;
  ASSERT_EQ(rig.sim.read_registers(70, 1, &command), 0);
  EXPECT_EQ(command, static_cast<std::uint16_t>(motion::Command::stop));
  EXPECT_FALSE(rig.sim.laser_permit());
  expect_client_sent_the_safe_stop(rig);
}

}  // namespace
}  // namespace scanmesh::test
