#include "scanmesh/drivers/motion_endpoint.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <iterator>
#include <set>

#include "scanmesh/base/error.hpp"

namespace scanmesh::drivers {
namespace {

[[noreturn]] void fail(std::string_view uri, const std::string& problem) {
  throw ArgumentError(fmt::format("device URI \"{}\": {}", uri, problem));
}

int parse_int(std::string_view uri, std::string_view key, std::string_view text, int low, int high) {
  int value = 0;
  const auto* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec == std::errc::invalid_argument || ptr != end)
    fail(uri, fmt::format("{} \"{}\" is not a number", key, text));
  if (ec == std::errc::result_out_of_range || value < low || value > high)
    fail(uri, fmt::format("{} {} is outside {}..{}", key, text, low, high));
  return value;
}

bool printable(std::string_view text) {
  for (const char c : text)
    if (static_cast<unsigned char>(c) <= 0x20 || static_cast<unsigned char>(c) >= 0x7F) return false;
  return true;
}

}  // namespace

ModbusEndpoint parse_modbus_uri(std::string_view uri) {
  if (!printable(uri)) fail(uri, "contains spaces or control characters");
  ModbusEndpoint e;
  std::string_view rest;
  if (uri.substr(0, 13) == "modbus-tcp://") {
    e.transport = ModbusEndpoint::Transport::tcp;
    rest = uri.substr(13);
  } else if (uri.substr(0, 13) == "modbus-rtu://") {
    e.transport = ModbusEndpoint::Transport::rtu;
    rest = uri.substr(13);
  } else {
    const auto colon = uri.find("://");
    fail(uri, colon == std::string_view::npos
                  ? std::string("no scheme (expected modbus-tcp:// or modbus-rtu://)")
                  : fmt::format("unknown scheme \"{}\" (expected modbus-tcp or modbus-rtu)",
                                uri.substr(0, colon)));
  }
  const auto question = rest.find('?');
  const std::string_view location = rest.substr(0, question);
  std::string_view query =
      question == std::string_view::npos ? std::string_view() : rest.substr(question + 1);
  const bool tcp = e.transport == ModbusEndpoint::Transport::tcp;
  if (tcp) {
    if (location.find('/') != std::string_view::npos) fail(uri, "a modbus-tcp URI has no path");
    const auto colon = location.rfind(':');
    e.host = std::string(location.substr(0, colon));
    if (e.host.empty()) fail(uri, "missing host");
    if (colon != std::string_view::npos)
      e.port = parse_int(uri, "port", location.substr(colon + 1), 1, 65535);
  } else {
    if (location.empty() || location[0] != '/')
      fail(uri, "missing device path (modbus-rtu:///dev/ttyUSB0: three slashes)");
    if (location.size() == 1 || location.back() == '/')
      fail(uri, fmt::format("device path \"{}\" names no device", location));
    e.device = std::string(location);
  }
  std::set<std::string, std::less<>> seen;
  while (!query.empty()) {
    const auto amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view() : query.substr(amp + 1);
    const auto eq = item.find('=');
    if (eq == std::string_view::npos || eq == 0)
      fail(uri, fmt::format("parameter \"{}\" is not key=value", item));
    const std::string_view key = item.substr(0, eq);
    const std::string_view value = item.substr(eq + 1);
    if (!seen.insert(std::string(key)).second) fail(uri, fmt::format("parameter \"{}\" given twice", key));
    if (key == "unit") {
      e.unit = parse_int(uri, key, value, 1, 247);
    } else if (key == "timeout_ms") {
      e.timeout_ms = parse_int(uri, key, value, 10, 10000);
    } else if (!tcp && key == "baud") {
      e.baud = parse_int(uri, key, value, 1200, 4000000);
      if (std::find(std::begin(standard_baud_rates), std::end(standard_baud_rates), e.baud) ==
          std::end(standard_baud_rates))
        fail(uri, fmt::format("baud {} is not a standard serial speed (1200, 2400, 4800, 9600, 19200, 38400, "
                              "57600, 115200, 230400, 460800, 500000, 576000, 921600, 1000000 … 4000000)",
                              e.baud));
    } else if (!tcp && key == "mode") {
      if (value != "rs232" && value != "rs485")
        fail(uri, fmt::format("mode \"{}\" must be rs232 or rs485", value));
      e.rs485 = value == "rs485";
    } else if (!tcp && key == "parity") {
      if (value != "N" && value != "E" && value != "O")
        fail(uri, fmt::format("parity \"{}\" must be N, E or O", value));
      e.parity = value[0];
    } else if (!tcp && key == "data_bits") {
      e.data_bits = parse_int(uri, key, value, 7, 8);
    } else if (!tcp && key == "stop_bits") {
      e.stop_bits = parse_int(uri, key, value, 1, 2);
    } else {
      fail(uri, fmt::format(
                    "unknown parameter \"{}\" for {} (known: {})", key, tcp ? "modbus-tcp" : "modbus-rtu",
                    tcp ? "unit, timeout_ms" : "baud, parity, data_bits, stop_bits, mode, unit, timeout_ms"));
    }
  }
  return e;
}

std::string to_uri(const ModbusEndpoint& e) {
  if (e.transport == ModbusEndpoint::Transport::tcp)
    return fmt::format("modbus-tcp://{}:{}?unit={}&timeout_ms={}", e.host, e.port, e.unit, e.timeout_ms);
  return fmt::format(
      "modbus-rtu://{}?baud={}&parity={}&data_bits={}&stop_bits={}&mode={}&unit={}&timeout_ms={}", e.device,
      e.baud, e.parity, e.data_bits, e.stop_bits, e.rs485 ? "rs485" : "rs232", e.unit, e.timeout_ms);
}

}  // namespace scanmesh::drivers
