#include "scanmesh/drivers/device_config.hpp"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <string>

#include "scanmesh/base/error.hpp"

namespace scanmesh::drivers {
namespace {

std::string error_of(const std::string& text) {
  try {
    parse_device_config(text, "scanner.toml");
  } catch (const FileError& e) {
    return e.what();
  }
  return "no error";
}

TEST(DeviceConfig, DefaultIsTheSimulator) {
  const DeviceConfig c = default_device_config();
  EXPECT_EQ(c.motion.uri, "sim://");
  EXPECT_EQ(c.head.uri, "sim://");
  const DeviceConfig empty = parse_device_config("", "scanner.toml");
  EXPECT_EQ(empty.motion.uri, "sim://");
  EXPECT_EQ(empty.motion.response_timeout_ms, 200);
  EXPECT_EQ(empty.motion.watchdog_ms, 1000);
  // The defaults keep their own rule: the watchdog outlasts a lost heartbeat behind a timed-out request.
  EXPECT_LE(worst_heartbeat_gap_ms(empty.motion.heartbeat_ms, empty.motion.response_timeout_ms),
            empty.motion.watchdog_ms);
  EXPECT_EQ(empty.head.timeout_ms, 1000);
}

TEST(DeviceConfig, ReadsEveryKey) {
  const DeviceConfig c = parse_device_config(R"(
# the workshop scanner
[motion]
uri = "modbus-rtu:///dev/ttyUSB0?baud=115200&parity=E&unit=1"
response_timeout_ms = 250
read_retries = 0
heartbeat_ms = 100
watchdog_ms = 1500

[head]
uri = "usb://1209:5ca9?serial=H-0042"
timeout_ms = 2000
)",
                                             "scanner.toml");
  EXPECT_EQ(c.motion.uri, "modbus-rtu:///dev/ttyUSB0?baud=115200&parity=E&unit=1");
  EXPECT_EQ(c.motion.response_timeout_ms, 250);
  EXPECT_EQ(c.motion.read_retries, 0);
  EXPECT_EQ(c.motion.heartbeat_ms, 100);
  EXPECT_EQ(c.motion.watchdog_ms, 1500);
  EXPECT_EQ(c.head.uri, "usb://1209:5ca9?serial=H-0042");
  EXPECT_EQ(c.head.timeout_ms, 2000);
}

TEST(DeviceConfig, WritesWhatItReads) {
  DeviceConfig c;
  c.motion.uri = "modbus-tcp://127.0.0.1:1502?unit=1";
  c.motion.heartbeat_ms = 333;
  c.motion.watchdog_ms = 4321;
  c.head.uri = "tcp://127.0.0.1:7600";
  c.head.timeout_ms = 42;
  const DeviceConfig back = parse_device_config(device_config_toml(c), "round-trip.toml");
  EXPECT_EQ(back.motion.uri, c.motion.uri);
  EXPECT_EQ(back.motion.heartbeat_ms, 333);
  EXPECT_EQ(back.motion.watchdog_ms, 4321);
  EXPECT_EQ(back.motion.response_timeout_ms, c.motion.response_timeout_ms);
  EXPECT_EQ(back.motion.read_retries, c.motion.read_retries);
  EXPECT_EQ(back.head.uri, c.head.uri);
  EXPECT_EQ(back.head.timeout_ms, 42);
}

TEST(DeviceConfig, BadInputNamesTheFileLineAndKey) {
  EXPECT_EQ(error_of("[motion]\nuri = \"sim://\"\nheartbeat = 5\n"),
            "scanner.toml: line 3: unknown key 'motion.heartbeat' (known: uri, response_timeout_ms, "
            "read_retries, heartbeat_ms, watchdog_ms)");
  EXPECT_EQ(
      error_of("[motion]\nheartbeat_ms = 400\nwatchdog_ms = 1000\n"),
      "scanner.toml: line 3: 'motion.watchdog_ms' is 1000 ms, but with 'motion.heartbeat_ms' 400 and "
      "'motion.response_timeout_ms' 200 the controller can wait up to 1200 ms for a heartbeat (one lost, "
      "the next behind a request that times out): raise watchdog_ms to at least 1200 or shorten the "
      "other two");
  // Without watchdog_ms, the key that made it too short is named.
  EXPECT_EQ(
      error_of("[motion]\nresponse_timeout_ms = 500\n")
          .rfind(
              "scanner.toml: line 2: 'motion.watchdog_ms' is 1000 ms, but with 'motion.heartbeat_ms' 250 and "
              "'motion.response_timeout_ms' 500 the controller can wait up to 1500 ms",
              0),
      0U);
  EXPECT_EQ(error_of("[motion]\nuri = \"modbus-tcp://10.0.0.5?unit=1&timeout_ms=5000\"\n"),
            "scanner.toml: line 2: 'motion.uri' sets timeout_ms; in a configuration the response timeout is "
            "'motion.response_timeout_ms'");
  EXPECT_EQ(error_of("[motion]\nwatchdog_ms = 20\n"),
            "scanner.toml: line 2: 'motion.watchdog_ms' is 20, outside 50..10000");
  EXPECT_EQ(error_of("[camera]\n"), "scanner.toml: line 1: unknown key 'camera' (known: motion, head)");
  EXPECT_EQ(error_of("[head]\ntimeout_ms = \"fast\"\n"),
            "scanner.toml: line 2: 'head.timeout_ms' must be an integer");
  EXPECT_EQ(error_of("[head]\ntimeout_ms = 0\n"),
            "scanner.toml: line 2: 'head.timeout_ms' is 0, outside 10..60000");
  EXPECT_EQ(error_of("[motion]\nread_retries = 11\n"),
            "scanner.toml: line 2: 'motion.read_retries' is 11, outside 0..10");
  EXPECT_EQ(error_of("[motion]\nuri = \"tcp://127.0.0.1:1502\"\n"),
            "scanner.toml: line 2: 'motion.uri' is \"tcp://127.0.0.1:1502\": expected one of modbus-tcp://, "
            "modbus-rtu://, sim://");
  EXPECT_EQ(error_of("[head]\nuri = \"modbus-tcp://x\"\n"),
            "scanner.toml: line 2: 'head.uri' is \"modbus-tcp://x\": expected one of usb://, tcp://, sim://");
  EXPECT_EQ(error_of("[motion]\nuri = \"modbus-tcp://127.0.0.1:99999?unit=1\"\n")
                .rfind("scanner.toml: line 2: 'motion.uri': ", 0),
            0U);
  EXPECT_EQ(error_of("[head]\nuri = \"usb://12:34\"\n").rfind("scanner.toml: line 2: 'head.uri': ", 0), 0U);
  EXPECT_EQ(error_of("[head]\nuri = \"sim://x\"\n"),
            "scanner.toml: line 2: 'head.uri' is \"sim://x\": sim:// takes nothing after it");
  EXPECT_EQ(error_of("motion = 3\n"), "scanner.toml: line 1: 'motion' must be a table ([motion])");
  const std::string syntax = error_of("[motion\n");
  EXPECT_EQ(syntax.rfind("scanner.toml: line 1: ", 0), 0U) << syntax;
  EXPECT_EQ(error_of(std::string(kMaxDeviceConfigBytes + 1, '#')),
            fmt::format("scanner.toml: the configuration is {} bytes, more than the {} allowed",
                        kMaxDeviceConfigBytes + 1, kMaxDeviceConfigBytes));
}

TEST(DeviceConfig, MissingFileIsAFileError) {
  EXPECT_THROW(load_device_config("/nonexistent/scanner.toml"), FileError);
}

TEST(DeviceConfig, ADeviceFileIsRefusedRatherThanReadAsTheDefault) {
  // /dev/zero reads as an empty file, which is a valid configuration selecting the simulator: a scanner
  // run on the simulator by mistake. It is refused instead.
  try {
    load_device_config("/dev/zero");
    ADD_FAILURE() << "/dev/zero was read as a configuration";
  } catch (const FileError& e) {
    EXPECT_EQ(std::string(e.what()),
              "/dev/zero: is not a regular file (a device, pipe or socket cannot be read as one)");
  }
}

TEST(DeviceConfig, AKeyGivenTwiceIsRefused) {
  EXPECT_EQ(error_of("[motion]\nheartbeat_ms = 100\nheartbeat_ms = 200\n").substr(0, 21),
            "scanner.toml: line 3:");
}

}  // namespace
}  // namespace scanmesh::drivers
