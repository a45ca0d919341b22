#pragma once
// Where the motion controller is reached: a Modbus TCP address or an RTU serial line, named by URI
// (docs/protocol.md, "Device URIs"):
//   modbus-tcp://HOST[:PORT][?unit=N&timeout_ms=N]                       (port 502 by default)
//   modbus-rtu://DEVICE_PATH[?baud=N&parity=N|E|O&data_bits=7|8&stop_bits=1|2&mode=rs232|rs485&unit=N
//                            &timeout_ms=N]
#include <cstdint>
#include <string>
#include <string_view>

namespace scanmesh::drivers {

struct ModbusEndpoint {
  enum class Transport : std::uint8_t { tcp, rtu };
  Transport transport = Transport::tcp;
  std::string host = "127.0.0.1";  ///< tcp
  int port = 502;                  ///< tcp
  std::string device;              ///< rtu: serial device path
  int baud = 115200;               ///< rtu: one of standard_baud_rates
  char parity = 'E';               ///< rtu: 'N', 'E' or 'O'
  int data_bits = 8;               ///< rtu
  int stop_bits = 1;               ///< rtu
  bool rs485 = false;              ///< rtu: drive the line in RS-485 mode (the kernel's TIOCSRS485)
  int unit = 1;                    ///< Modbus unit (slave) id, 1..247
  int timeout_ms = 200;            ///< response timeout per request, 10..10000

  bool operator==(const ModbusEndpoint&) const = default;
};

/// The serial speeds a Linux serial port can be set to. Any other is refused: libmodbus would silently
/// run the line at 9600 instead.
inline constexpr int standard_baud_rates[] = {1200,    2400,    4800,    9600,    19200,   38400,   57600,
                                              115200,  230400,  460800,  500000,  576000,  921600,  1000000,
                                              1152000, 1500000, 2000000, 2500000, 3000000, 3500000, 4000000};

/// Parses a device URI. Throws scanmesh::ArgumentError naming the URI and the offending part, e.g.
/// `device URI "modbus-rtu:///dev/ttyUSB0?baud=fast": baud "fast" is not a number`.
ModbusEndpoint parse_modbus_uri(std::string_view uri);
/// The canonical URI of an endpoint (every parameter spelled out); parse_modbus_uri(to_uri(e)) == e.
std::string to_uri(const ModbusEndpoint& endpoint);

}  // namespace scanmesh::drivers
