// The simulated motion controller through its register interface, without a wire: profiles, exceptions,
// safety latches and the fault plan's JSON form.
#include "scanmesh/sim/motion_sim.hpp"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/motion_fault_plan.hpp"

namespace scanmesh::sim {
namespace {

using motion::Axis;
namespace ex = motion::exception_code;

std::uint16_t read1(MotionSim& sim, std::uint16_t address) {
  std::uint16_t v = 0;
  EXPECT_EQ(sim.read_registers(address, 1, &v), 0);
  return v;
}

bool wait_until(const std::function<bool()>& condition) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (std::chrono::steady_clock::now() < deadline) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return condition();
}

TEST(MotionSim, AnswersTheIdentityAndRejectsBadAddresses) {
  MotionSim sim({20.0, 1});
  std::uint16_t id[4] = {};
  ASSERT_EQ(sim.read_registers(0, 4, id), 0);
  EXPECT_EQ(id[0], motion::vendor_id);
  EXPECT_EQ(id[3], motion::protocol_version);
  std::uint16_t v = 1;
  EXPECT_EQ(sim.read_registers(40, 1, &v), ex::illegal_address);    // unmapped
  EXPECT_EQ(sim.read_registers(100, 20, id), ex::illegal_address);  // past the map
  EXPECT_EQ(sim.write_registers(0, 1, &v), ex::illegal_address);    // read-only
  EXPECT_EQ(sim.write_registers(65, 1, &v), ex::illegal_address);   // half of the turntable target
  v = 20;
  EXPECT_EQ(sim.write_registers(22, 1, &v), ex::illegal_value);  // watchdog below 50 ms
  v = 3;
  EXPECT_EQ(sim.write_registers(102, 1, &v), ex::illegal_value);  // rotate on the carriage
  v = 9;
  EXPECT_EQ(sim.write_registers(70, 1, &v), ex::illegal_value);  // unknown command
  v = 2;
  EXPECT_EQ(sim.write_registers(70, 1, &v), ex::device_failure);  // nothing moves before a heartbeat
  ASSERT_EQ(sim.write_registers(21, 1, &v), 0);
  EXPECT_EQ(sim.write_registers(70, 1, &v), ex::illegal_value);  // move at speed 0
}

TEST(MotionSim, HomesThenMovesExactlyToTheTarget) {
  MotionSim sim({50.0, 3});
  std::uint16_t v = 1, timeout = 10000;
  ASSERT_EQ(sim.write_registers(22, 1, &timeout), 0);
  ASSERT_EQ(sim.write_registers(21, 1, &v), 0);   // a heartbeat: nothing moves unwatched
  ASSERT_EQ(sim.write_registers(102, 1, &v), 0);  // home the carriage
  EXPECT_EQ(sim.write_registers(102, 1, &v), ex::busy);
  ASSERT_TRUE(wait_until([&] { return !sim.axis_moving(Axis::carriage); }));
  EXPECT_EQ(sim.actual_counts(Axis::carriage), 0);
  std::uint16_t block[7] = {};
  motion::encode_i32(123457, block);
  motion::encode_i32(40000, block + 2);
  motion::encode32(100000, block + 4);
  block[6] = 2;
  ASSERT_EQ(sim.write_registers(96, 7, block), 0);
  EXPECT_TRUE(read1(sim, 103) & motion::status_bit::moving);
  ASSERT_TRUE(wait_until([&] { return !sim.axis_moving(Axis::carriage); }));
  EXPECT_EQ(sim.actual_counts(Axis::carriage), 123457);
  EXPECT_TRUE(read1(sim, 103) & motion::status_bit::in_position);
  motion::encode_i32(170000, block);  // beyond the travel
  EXPECT_EQ(sim.write_registers(96, 7, block), ex::illegal_value);
}

// The position compare in hardware: at a steady 12800 counts/s (90 °/s) the pulses a profile apart come
// every 7.8125 ms of machine time to the microsecond, though the control cycle is 1 ms, and each latches
// the compare position itself.
TEST(MotionSim, TriggerPulsesFireAtTheExactCrossingAndLatchTheEncoder) {
  MotionSim sim({20.0, 5});
  std::uint16_t v = 1, timeout = 10000;
  ASSERT_EQ(sim.write_registers(22, 1, &timeout), 0);
  ASSERT_EQ(sim.write_registers(21, 1, &v), 0);
  std::uint16_t profile[6] = {};
  motion::encode_i32(0, profile);
  motion::encode_i32(12800, profile + 2);
  motion::encode32(4000000, profile + 4);
  ASSERT_EQ(sim.write_registers(64, 6, profile), 0);
  const std::int32_t start = sim.actual_counts(Axis::turntable) + 1000;  // past the 2 ms ramp
  std::uint16_t trigger[6] = {};
  motion::encode_i32(start, trigger);
  motion::encode_i32(100, trigger + 2);
  motion::encode32(40, trigger + 4);
  ASSERT_EQ(sim.write_registers(24, 6, trigger), 0);
  const std::uint16_t rotate = 3;
  ASSERT_EQ(sim.write_registers(70, 1, &rotate), 0);
  ASSERT_TRUE(wait_until([&] { return sim.trigger_counter() == 40; }));
  const auto latches = sim.take_trigger_latches();
  ASSERT_EQ(latches.size(), 40U);
  for (std::size_t k = 0; k < latches.size(); ++k) {
    EXPECT_EQ(latches[k].number, k + 1);
    EXPECT_EQ(latches[k].turntable_counts, start + std::int32_t(k) * 100);
    if (k > 0) {
      EXPECT_NEAR(latches[k].machine_ms - latches[k - 1].machine_ms, 7.8125, 1e-3) << k;
    }
  }
  EXPECT_TRUE(sim.take_trigger_latches().empty());
}

// The home switch closes within +-20 counts of a different point each time, the index mark is exact:
// homing from anywhere, again and again, puts encoder zero on the same physical angle to the count (a zero
// at the switch edge would wander by up to 0.28 degrees).
TEST(MotionSim, HomingFindsTheIndexSoZeroIsTheSameAngleEveryTime) {
  MotionSim sim({50.0, 11});
  std::uint16_t v = 1, timeout = 10000;
  ASSERT_EQ(sim.write_registers(22, 1, &timeout), 0);
  ASSERT_EQ(sim.write_registers(21, 1, &v), 0);
  const double rev = motion::turntable_counts_per_rev;
  std::mt19937 rng(3);
  std::uniform_int_distribution<std::int32_t> anywhere(-60000, 60000);
  double earliest = 0, latest = -1e9;
  for (int round = 0; round < 8; ++round) {
    const std::uint16_t home = 1;
    ASSERT_EQ(sim.write_registers(70, 1, &home), 0);
    ASSERT_TRUE(wait_until([&] { return !sim.axis_moving(Axis::turntable); }));
    ASSERT_EQ(sim.actual_counts(Axis::turntable), 0) << round;
    const double angle = std::fmod(std::fmod(sim.physical_counts(Axis::turntable), rev) + rev, rev);
    EXPECT_LT(std::min(angle, rev - angle), 1.0) << "round " << round << ": zero at " << angle;
    const double edge = sim.last_switch_edge();
    EXPECT_GE(edge, -70.0);
    EXPECT_LE(edge, -30.0);
    earliest = std::min(earliest, edge);
    latest = std::max(latest, edge);
    // Somewhere else before the next homing, the last time right beside the index (on the switch).
    std::uint16_t block[7] = {};
    motion::encode_i32(round == 6 ? -30 : anywhere(rng), block);
    motion::encode_i32(200000, block + 2);
    motion::encode32(2000000, block + 4);
    block[6] = 2;
    ASSERT_EQ(sim.write_registers(64, 7, block), 0);
    ASSERT_TRUE(wait_until([&] { return !sim.axis_moving(Axis::turntable); }));
  }
  EXPECT_GT(latest - earliest, 10.0) << "the switch edge should wander between homings";
}

TEST(MotionSim, EstopLatchesUntilReleasedAndReset) {
  MotionSim sim({20.0, 1});
  std::uint16_t beat = 1, on = 1, reset = 1, home = 1;
  ASSERT_EQ(sim.write_registers(21, 1, &beat), 0);
  ASSERT_EQ(sim.write_registers(20, 1, &on), 0);
  EXPECT_TRUE(sim.laser_permit());
  sim.press_estop();
  EXPECT_FALSE(sim.laser_permit());
  EXPECT_EQ(sim.write_registers(70, 1, &home), ex::device_failure);
  EXPECT_EQ(sim.write_registers(23, 1, &reset), ex::device_failure);
  sim.release_estop();
  EXPECT_EQ(read1(sim, 16), 1);  // still latched
  ASSERT_EQ(sim.write_registers(23, 1, &reset), 0);
  EXPECT_EQ(read1(sim, 16), 0);
  EXPECT_FALSE(sim.laser_permit());  // the request was cleared by the e-stop
  EXPECT_EQ(sim.write_registers(70, 1, &home), 0);
}

TEST(MotionSim, WatchdogTripsWithoutHeartbeat) {
  MotionSim sim({100.0, 1});
  std::uint16_t timeout = 100, beat = 1, on = 1;
  ASSERT_EQ(sim.write_registers(22, 1, &timeout), 0);
  ASSERT_EQ(sim.write_registers(21, 1, &beat), 0);
  ASSERT_EQ(sim.write_registers(20, 1, &on), 0);
  ASSERT_TRUE(wait_until([&] { return read1(sim, 18) == 1; }));
  EXPECT_FALSE(sim.laser_permit());
}

TEST(MotionSim, NothingMovesOrLasesUnwatched) {
  MotionSim sim({20.0, 1});
  std::uint16_t home = 1, on = 1, beat = 1;
  EXPECT_EQ(sim.write_registers(70, 1, &home), ex::device_failure);
  EXPECT_EQ(sim.write_registers(20, 1, &on), ex::device_failure);
  EXPECT_FALSE(sim.axis_moving(Axis::turntable));
  ASSERT_EQ(sim.write_registers(21, 1, &beat), 0);
  EXPECT_EQ(sim.write_registers(70, 1, &home), 0);
  EXPECT_TRUE(sim.axis_moving(Axis::turntable));
}

TEST(MotionSim, AReleaseStopsTheAxesClearsTheLaserAndDisarmsTheWatchdog) {
  MotionSim sim({20.0, 1});
  std::uint16_t timeout = 200, beat = 1, on = 1, home = 1, release = 2;
  ASSERT_EQ(sim.write_registers(22, 1, &timeout), 0);
  ASSERT_EQ(sim.write_registers(21, 1, &beat), 0);
  ASSERT_EQ(sim.write_registers(20, 1, &on), 0);
  ASSERT_EQ(sim.write_registers(70, 1, &home), 0);
  ASSERT_TRUE(sim.laser_permit());
  ASSERT_TRUE(sim.axis_moving(Axis::turntable));
  ASSERT_EQ(sim.write_registers(23, 1, &release), 0);
  EXPECT_EQ(read1(sim, 20), 0);  // the laser request
  EXPECT_FALSE(sim.laser_permit());
  ASSERT_TRUE(wait_until([&] { return !sim.axis_moving(Axis::turntable); }));
  // Three watchdog periods later it has not tripped: no one is watching, and nothing runs.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_EQ(read1(sim, 18), 0);
  EXPECT_EQ(read1(sim, motion::axis_register(Axis::turntable, motion::axis_offset::fault)), 0);  // no fault
  // The next session arms it again before anything moves.
  EXPECT_EQ(sim.write_registers(70, 1, &home), ex::device_failure);
  ASSERT_EQ(sim.write_registers(21, 1, &beat), 0);
  EXPECT_EQ(sim.write_registers(70, 1, &home), 0);
  std::uint16_t unknown = 3;
  EXPECT_EQ(sim.write_registers(23, 1, &unknown), ex::illegal_value);
}

TEST(MotionSim, ControlBelongsToTheMasterThatArmedTheWatchdog) {
  MotionSim sim({20.0, 1});
  const MotionSim::Master first = 1, second = 2;
  std::uint16_t beat = 1, on = 1, off = 0, home = 1, stop = 4, release = 2, reset = 1, timeout = 500;
  const auto control = [&](MotionSim::Master m) {
    std::uint16_t v = 9;
    EXPECT_EQ(sim.read_registers(34, 1, &v, m), 0);
    return v;
  };
  EXPECT_EQ(control(first), 0);
  ASSERT_EQ(sim.write_registers(21, 1, &beat, first), 0);
  EXPECT_EQ(control(first), 1);
  EXPECT_EQ(control(second), 2);
  ASSERT_EQ(sim.write_registers(20, 1, &on, first), 0);
  ASSERT_EQ(sim.write_registers(70, 1, &home, first), 0);
  // The other master: nothing that commands, its heartbeat and a release included ...
  EXPECT_EQ(sim.write_registers(21, 1, &beat, second), ex::busy);
  EXPECT_EQ(sim.write_registers(22, 1, &timeout, second), ex::busy);
  EXPECT_EQ(sim.write_registers(20, 1, &on, second), ex::busy);
  EXPECT_EQ(sim.write_registers(102, 1, &home, second), ex::busy);
  EXPECT_EQ(sim.write_registers(23, 1, &release, second), ex::busy);
  EXPECT_EQ(sim.write_registers(23, 1, &reset, second), ex::busy);
  EXPECT_TRUE(sim.laser_permit());
  // ... but what makes the machine safer.
  EXPECT_EQ(sim.write_registers(20, 1, &off, second), 0);
  EXPECT_FALSE(sim.laser_permit());
  EXPECT_EQ(sim.write_registers(70, 1, &stop, second), 0);
  ASSERT_TRUE(wait_until([&] { return !sim.axis_moving(Axis::turntable); }));
  // Control ends with the holder's release, and the next master to arm takes it.
  ASSERT_EQ(sim.write_registers(23, 1, &release, first), 0);
  EXPECT_EQ(control(first), 0);
  EXPECT_EQ(control(second), 0);
  ASSERT_EQ(sim.write_registers(21, 1, &beat, second), 0);
  EXPECT_EQ(control(second), 1);
  EXPECT_EQ(sim.write_registers(70, 1, &home, first), ex::busy);
}

TEST(MotionSim, AStallOrAnEndLimitClearsTheLaserRequest) {
  // docs/protocol.md: the host's laser request is "cleared by any fault", not only by the safety inputs.
  for (const char* kind : {"stall", "limit_hit"}) {
    SCOPED_TRACE(kind);
    MotionSim sim({20.0, 1});
    const Axis axis = std::string_view(kind) == "stall" ? Axis::turntable : Axis::carriage;
    sim.set_fault_plan(parse_motion_fault_plan(
        fmt::format(R"({{"faults": [{{"kind": "{}", "axis": "{}", "after_move_ms": 20}}]}})", kind,
                    axis == Axis::turntable ? "turntable" : "carriage"),
        "plan.json"));
    std::uint16_t beat = 1, on = 1, home = 1;
    ASSERT_EQ(sim.write_registers(21, 1, &beat), 0);
    ASSERT_EQ(sim.write_registers(20, 1, &on), 0);
    ASSERT_TRUE(sim.laser_permit());
    ASSERT_EQ(sim.write_registers(motion::axis_register(axis, motion::axis_offset::command), 1, &home), 0);
    ASSERT_TRUE(
        wait_until([&] { return read1(sim, motion::axis_register(axis, motion::axis_offset::fault)) != 0; }));
    EXPECT_EQ(read1(sim, 20), 0);  // the request itself, not only the permit
    EXPECT_FALSE(sim.laser_permit());
  }
}

TEST(MotionSim, TheWatchdogCountsWallTimeWhateverTheTimeScale) {
  // 100 machine seconds per wall second: a 300 ms watchdog is 30 s of machine time.
  MotionSim sim({100.0, 1});
  std::uint16_t timeout = 300, beat = 1;
  ASSERT_EQ(sim.write_registers(22, 1, &timeout), 0);
  ASSERT_EQ(sim.write_registers(21, 1, &beat), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // 10 s of machine time
  EXPECT_EQ(read1(sim, 18), 0);
  ASSERT_TRUE(wait_until([&] { return read1(sim, 18) == 1; }));
}

TEST(FaultPlan, ParsesEveryKind) {
  const auto plan = parse_motion_fault_plan(R"({"faults": [
    {"kind": "no_reply", "address": 71, "function": 3, "skip": 1, "times": 2},
    {"kind": "exception", "function": 16, "code": 6},
    {"kind": "slow_reply", "delay_ms": 300},
    {"kind": "crc_error"},
    {"kind": "disconnect", "duration_ms": 2000},
    {"kind": "stall", "axis": "turntable", "after_move_ms": 200},
    {"kind": "limit_hit", "axis": "carriage", "after_move_ms": 200.5},
    {"kind": "estop", "after_move_ms": 200, "release_after_ms": 500},
    {"kind": "door_open", "axis": "turntable", "after_move_ms": 0},
    {"kind": "watchdog_expiry", "after_move_ms": 100}]})",
                                            "plan.json");
  ASSERT_EQ(plan.faults.size(), 10U);
  EXPECT_EQ(plan.faults[0].address, 71);
  EXPECT_EQ(plan.faults[0].function, 3);
  EXPECT_EQ(plan.faults[0].skip, 1);
  EXPECT_EQ(plan.faults[0].times, 2);
  EXPECT_EQ(plan.faults[1].code, 6);
  EXPECT_EQ(plan.faults[2].delay_ms, 300);
  EXPECT_EQ(plan.faults[3].times, 1);
  EXPECT_EQ(plan.faults[4].duration_ms, 2000);
  EXPECT_EQ(plan.faults[5].axis, Axis::turntable);
  EXPECT_DOUBLE_EQ(plan.faults[6].after_move_ms, 200.5);
  EXPECT_EQ(plan.faults[7].release_after_ms, 500.0);
  EXPECT_EQ(plan.faults[9].kind, MotionFaultKind::watchdog_expiry);
}

void expect_error(const char* json, const std::string& message) {
  try {
    parse_motion_fault_plan(json, "plan.json");
    ADD_FAILURE() << json << " parsed";
  } catch (const Error& e) {
    EXPECT_EQ(e.what(), message);
  }
}

TEST(FaultPlan, RejectsWithErrorsNamingTheKey) {
  expect_error(R"({"faults": [], "seed": 1})", R"(plan.json: unknown key "seed")");
  expect_error(R"({})", R"(plan.json: missing key "faults")");
  expect_error(R"([])", R"(plan.json: the plan must be a JSON object)");
  expect_error(R"({"faults": {}})", R"(plan.json: key "faults" must be an array)");
  expect_error(R"({"faults": [3]})", R"(plan.json: faults[0]: must be an object)");
  expect_error(R"({"faults": [{"kind": "stal"}]})", R"(plan.json: faults[0]: unknown kind "stal")");
  expect_error(R"({"faults": [{"axis": "turntable"}]})", R"(plan.json: faults[0]: missing key "kind")");
  expect_error(R"({"faults": [{"kind": "stall", "axs": "turntable", "after_move_ms": 1}]})",
               R"(plan.json: faults[0] (stall): missing key "axis")");
  expect_error(R"({"faults": [{"kind": "stall", "axis": "turntable", "after_move_ms": 1, "axs": 1}]})",
               R"(plan.json: faults[0] (stall): unknown key "axs")");
  expect_error(R"({"faults": [{"kind": "crc_error", "delay_ms": 5}]})",
               R"(plan.json: faults[0] (crc_error): unknown key "delay_ms")");
  expect_error(R"({"faults": [{"kind": "exception", "code": 5}]})",
               R"(plan.json: faults[0] (exception): key "code" = 5 must be 1, 2, 3, 4 or 6)");
  expect_error(R"({"faults": [{"kind": "no_reply", "function": 4}]})",
               R"(plan.json: faults[0] (no_reply): key "function" = 4 must be 3, 6 or 16)");
  expect_error(R"({"faults": [{"kind": "no_reply", "times": 0}]})",
               R"(plan.json: faults[0] (no_reply): key "times" = 0 is outside 1..1000000)");
  expect_error(R"({"faults": [{"kind": "slow_reply", "delay_ms": "5"}]})",
               R"(plan.json: faults[0] (slow_reply): key "delay_ms" must be an integer)");
  expect_error(R"({"faults": [{"kind": "limit_hit", "axis": "turntable", "after_move_ms": 1}]})",
               R"(plan.json: faults[0] (limit_hit): key "axis": the turntable has no end limit)");
  expect_error(R"({"faults": [{"kind": "estop"}]})",
               R"(plan.json: faults[0] (estop): missing key "after_move_ms")");
  expect_error(R"({"faults": [{"kind": "estop", "after_move_ms": 1, "duration_ms": 5}]})",
               R"(plan.json: faults[0] (estop): unknown key "duration_ms")");
  EXPECT_THROW(parse_motion_fault_plan("{", "plan.json"), Error);
  // The last of two equal keys would silently win.
  expect_error(
      R"({"faults": [{"kind": "stall", "axis": "turntable", "axis": "carriage", "after_move_ms": 1}]})",
      R"(plan.json: key "axis" given twice in one object)");
  expect_error(R"({"faults": [], "faults": []})", R"(plan.json: key "faults" given twice in one object)");
  // Equal keys in different objects are not the same key.
  EXPECT_NO_THROW(parse_motion_fault_plan(
      R"({"faults": [{"kind": "no_reply", "times": 1}, {"kind": "no_reply", "times": 2}]})", "plan.json"));
  const std::string huge = R"({"faults": [)" + std::string(max_fault_plan_bytes, ' ') + "]}";
  expect_error(huge.c_str(), fmt::format("plan.json: the plan is {} bytes, more than the {} allowed",
                                         huge.size(), max_fault_plan_bytes));
}

TEST(FaultPlan, OnlyARegularFileIsLoaded) {
  try {
    load_motion_fault_plan("/dev/zero");
    ADD_FAILURE() << "/dev/zero loaded";
  } catch (const FileError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/dev/zero: is not a regular file (a device, pipe or socket cannot be read as one)");
  }
}

}  // namespace
}  // namespace scanmesh::sim
