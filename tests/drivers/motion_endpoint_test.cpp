// Device URIs of the motion controller: parsing, defaults, exact errors, canonical form.
#include "scanmesh/drivers/motion_endpoint.hpp"

#include <gtest/gtest.h>

#include "scanmesh/base/error.hpp"

namespace scanmesh::drivers {
namespace {

TEST(ModbusUri, ParsesTcp) {
  const auto e = parse_modbus_uri("modbus-tcp://127.0.0.1:1502?unit=3");
  EXPECT_EQ(e.transport, ModbusEndpoint::Transport::tcp);
  EXPECT_EQ(e.host, "127.0.0.1");
  EXPECT_EQ(e.port, 1502);
  EXPECT_EQ(e.unit, 3);
  EXPECT_EQ(parse_modbus_uri("modbus-tcp://scanner.local").port, 502);
}

TEST(ModbusUri, ParsesRtu) {
  const auto e = parse_modbus_uri("modbus-rtu:///dev/ttyUSB0?baud=115200&parity=E&unit=1");
  EXPECT_EQ(e.transport, ModbusEndpoint::Transport::rtu);
  EXPECT_EQ(e.device, "/dev/ttyUSB0");
  EXPECT_EQ(e.baud, 115200);
  EXPECT_EQ(e.parity, 'E');
  EXPECT_EQ(e.unit, 1);
  const auto o =
      parse_modbus_uri("modbus-rtu:///dev/ttyS1?baud=9600&parity=N&data_bits=7&stop_bits=2&timeout_ms=500");
  EXPECT_EQ(o.baud, 9600);
  EXPECT_EQ(o.parity, 'N');
  EXPECT_EQ(o.data_bits, 7);
  EXPECT_EQ(o.stop_bits, 2);
  EXPECT_EQ(o.timeout_ms, 500);
}

TEST(ModbusUri, CanonicalFormRoundTrips) {
  for (const char* uri : {"modbus-tcp://127.0.0.1:1502?unit=1", "modbus-rtu:///dev/pts/4?parity=O",
                          "modbus-rtu:///dev/pts/4?mode=rs485&baud=9600"}) {
    const auto e = parse_modbus_uri(uri);
    EXPECT_EQ(parse_modbus_uri(to_uri(e)), e) << uri;
  }
  EXPECT_EQ(to_uri(parse_modbus_uri("modbus-tcp://h")), "modbus-tcp://h:502?unit=1&timeout_ms=200");
}

void expect_error(const char* uri, const std::string& message) {
  try {
    parse_modbus_uri(uri);
    ADD_FAILURE() << uri << " parsed";
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.what(), message);
  }
}

TEST(ModbusUri, RejectsWithExactErrors) {
  expect_error("usb://1234:5678",
               R"(device URI "usb://1234:5678": unknown scheme "usb" (expected modbus-tcp or modbus-rtu))");
  expect_error("127.0.0.1:502",
               R"(device URI "127.0.0.1:502": no scheme (expected modbus-tcp:// or modbus-rtu://))");
  expect_error("modbus-tcp://:502", R"(device URI "modbus-tcp://:502": missing host)");
  expect_error("modbus-tcp://h:0", R"(device URI "modbus-tcp://h:0": port 0 is outside 1..65535)");
  expect_error("modbus-tcp://h:50x", R"(device URI "modbus-tcp://h:50x": port "50x" is not a number)");
  expect_error("modbus-tcp://h?unit=300",
               R"(device URI "modbus-tcp://h?unit=300": unit 300 is outside 1..247)");
  expect_error(
      "modbus-tcp://h?baud=9600",
      R"(device URI "modbus-tcp://h?baud=9600": unknown parameter "baud" for modbus-tcp (known: unit, timeout_ms))");
  expect_error(
      "modbus-rtu://dev/ttyUSB0",
      R"(device URI "modbus-rtu://dev/ttyUSB0": missing device path (modbus-rtu:///dev/ttyUSB0: three slashes))");
  expect_error("modbus-rtu:///dev/ttyUSB0?baud=fast",
               R"(device URI "modbus-rtu:///dev/ttyUSB0?baud=fast": baud "fast" is not a number)");
  // libmodbus would run any speed it has no constant for at 9600 without a word.
  expect_error(
      "modbus-rtu:///dev/ttyUSB0?baud=115201",
      "device URI \"modbus-rtu:///dev/ttyUSB0?baud=115201\": baud 115201 is not a standard serial speed "
      "(1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, "
      "1000000 … 4000000)");
  expect_error("modbus-rtu:///dev/ttyUSB0?mode=rs422",
               R"(device URI "modbus-rtu:///dev/ttyUSB0?mode=rs422": mode "rs422" must be rs232 or rs485)");
  EXPECT_TRUE(parse_modbus_uri("modbus-rtu:///dev/ttyUSB0?mode=rs485").rs485);
  EXPECT_FALSE(parse_modbus_uri("modbus-rtu:///dev/ttyUSB0").rs485);
  expect_error("modbus-rtu:///dev/ttyUSB0?parity=X",
               R"(device URI "modbus-rtu:///dev/ttyUSB0?parity=X": parity "X" must be N, E or O)");
  expect_error("modbus-rtu:///dev/ttyUSB0?unit=1&unit=2",
               R"(device URI "modbus-rtu:///dev/ttyUSB0?unit=1&unit=2": parameter "unit" given twice)");
  expect_error(
      "modbus-rtu:///dev/ttyUSB0?bd=1",
      R"(device URI "modbus-rtu:///dev/ttyUSB0?bd=1": unknown parameter "bd" for modbus-rtu (known: baud, parity, data_bits, stop_bits, mode, unit, timeout_ms))");
  expect_error("modbus-rtu:///dev/ttyUSB0?unit",
               R"(device URI "modbus-rtu:///dev/ttyUSB0?unit": parameter "unit" is not key=value)");
}

}  // namespace
}  // namespace scanmesh::drivers
