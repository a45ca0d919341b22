// `scanmesh device ...` and `scanmesh sim serve`: the operator's commands against the simulated scanner,
// in process (the default configuration) and as a separate server reached through a configuration file.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "grid/test_grids.hpp"
#include "scanmesh/ui/cli.hpp"
#include "ui/cli_run.hpp"

namespace scanmesh::ui {
namespace {

using testing::Result;
using testing::run;

TEST(DeviceCli, StatusOfTheDefaultSimulatedScanner) {
  const Result r = run({"device", "status"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("motion controller  modbus-tcp://127.0.0.1:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("e-stop released, door closed, watchdog ok"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  turntable "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  carriage "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sensor head        tcp://127.0.0.1:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(the simulated scanner, in this process"), std::string::npos) << r.out;
}

// What a script gets wrong: an unset variable as the configuration, a NaN or zero speed or time. Each is
// refused before anything is reached; `stop` on the simulator says it stopped the simulator.
TEST(DeviceCli, UsageMistakesAreRefusedBeforeTheScannerIsReached) {
  const Result empty = run({"device", "--config", "", "stop"});
  EXPECT_EQ(empty.code, kExitUsage);
  EXPECT_NE(empty.err.find("an empty path names no configuration (leave --config out for the simulator)"),
            std::string::npos)
      << empty.err;
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"device", "rotate", "30", "--seconds", "nan"},
        std::vector<std::string>{"device", "laser", "on", "--seconds", "inf"},
        std::vector<std::string>{"device", "move", "turntable", "90", "--speed", "0"},
        std::vector<std::string>{"device", "move", "turntable", "90", "--speed", "nan"},
        std::vector<std::string>{"device", "watch", "--seconds", "-1"}}) {
    const Result r = run(args);
    EXPECT_EQ(r.code, kExitUsage) << args.back() << ": " << r.out << r.err;
    EXPECT_NE(r.err.find("is not a number"), std::string::npos) << r.err;
  }
  const Result stop = run({"device", "stop"});
  EXPECT_EQ(stop.code, kExitOk) << stop.err;
  EXPECT_NE(stop.out.find("(the simulated scanner, in this process"), std::string::npos) << stop.out;
}

TEST(DeviceCli, HomeMoveAndTheirErrors) {
  const Result home = run({"device", "home", "carriage"});
  ASSERT_EQ(home.code, kExitOk) << home.err;
  EXPECT_EQ(home.out.rfind("  carriage ", 0), 0U) << home.out;
  EXPECT_NE(home.out.find(" 0.00 mm "), std::string::npos) << home.out;
  EXPECT_NE(home.out.find(" 0 counts  homed, in position"), std::string::npos) << home.out;
  // Every `device` command is a new connection; a fresh simulated scanner is not homed.
  const Result move = run({"device", "move", "turntable", "90"});
  EXPECT_EQ(move.code, kExitDevice);
  EXPECT_NE(move.err.find("not homed; home it first"), std::string::npos) << move.err;
  const Result axis = run({"device", "move", "spindle", "3"});
  EXPECT_EQ(axis.code, kExitUsage);
  EXPECT_EQ(axis.err, "scanmesh: error: unknown axis \"spindle\": expected turntable or carriage\n");
  const Result laser = run({"device", "laser", "blink"});
  EXPECT_EQ(laser.code, kExitUsage) << laser.err;
}

TEST(DeviceCli, LaserOnlyWhileTheCommandRuns) {
  const Result r = run({"device", "laser", "on"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("laser permit yes, laser ON"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("laser off: the command ended"), std::string::npos) << r.out;
}

TEST(DeviceCli, BadConfigurationNamesTheFileAndLine) {
  const auto dir = scanmesh::testing::temp_dir("device-cli");
  std::filesystem::create_directories(dir);
  const auto path = dir / "scanner.toml";
  std::ofstream(path) << "[motion]\nuri = \"modbus-tcp://127.0.0.1:1502\"\nspeed = 3\n";
  const Result r = run({"device", "--config", path.string(), "status"});
  EXPECT_EQ(r.code, kExitInput);
  EXPECT_EQ(r.err, fmt::format("scanmesh: error: {}: line 3: unknown key 'motion.speed' (known: uri, "
                               "response_timeout_ms, read_retries, heartbeat_ms, watchdog_ms)\n",
                               path.string()));
  std::filesystem::remove_all(dir);
}

// The README's two-terminal session: `sim serve` in one, `device` commands with a configuration in the
// other. The ports come from the process id, so parallel test runs do not collide.
TEST(DeviceCli, ServeAndTalkThroughAConfiguration) {
  const int motion_port = 20000 + int(::getpid() % 20000);
  const int head_port = motion_port + 20001 > 65535 ? motion_port - 1 : motion_port + 20001;
  const auto dir = scanmesh::testing::temp_dir("device-serve");
  std::filesystem::create_directories(dir);
  const auto config = dir / "scanner.toml";
  std::ofstream(config) << fmt::format(
      "[motion]\nuri = \"modbus-tcp://127.0.0.1:{}?unit=1\"\n[head]\nuri = \"tcp://127.0.0.1:{}\"\n",
      motion_port, head_port);
  Result served{};
  std::thread server([&] { served = run({"sim", "serve", "--config", config.string(), "--seconds", "4"}); });
  // The server needs a moment to listen: retry, bounded.
  Result status{};
  for (int attempt = 0; attempt < 40; ++attempt) {
    status = run({"device", "--config", config.string(), "status"});
    if (status.code == kExitOk) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const Result home = run({"device", "--config", config.string(), "home", "turntable"});
  const Result move = run({"device", "--config", config.string(), "move", "turntable", "45"});
  server.join();
  ASSERT_EQ(status.code, kExitOk) << status.err;
  EXPECT_NE(status.out.find(fmt::format("modbus-tcp://127.0.0.1:{}?unit=1", motion_port)), std::string::npos)
      << status.out;
  EXPECT_NE(status.out.find(fmt::format("tcp://127.0.0.1:{}", head_port)), std::string::npos) << status.out;
  EXPECT_EQ(status.out.find("in this process"), std::string::npos) << status.out;
  EXPECT_EQ(home.code, kExitOk) << home.err;
  // The server kept its state between the two commands: homed, so the move is allowed.
  ASSERT_EQ(move.code, kExitOk) << move.err;
  EXPECT_NE(move.out.find(" 45.00° "), std::string::npos) << move.out;
  EXPECT_EQ(served.code, kExitOk) << served.err;
  EXPECT_NE(served.out.find(fmt::format("motion controller  modbus-tcp://127.0.0.1:{}", motion_port)),
            std::string::npos)
      << served.out;
  EXPECT_NE(served.out.find("simulated scanner stopped"), std::string::npos) << served.out;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace scanmesh::ui
