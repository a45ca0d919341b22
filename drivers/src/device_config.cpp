#include "scanmesh/drivers/device_config.hpp"

#include <fmt/format.h>

#include <toml++/toml.h>
#include <algorithm>
#include <array>
#include <initializer_list>
#include <sstream>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/drivers/motion_endpoint.hpp"

namespace scanmesh::drivers {
namespace {

std::string where(const toml::source_region& r) {
  return r.begin.line > 0 ? fmt::format("line {}: ", r.begin.line) : std::string();
}

[[noreturn]] void fail(const std::filesystem::path& source, const toml::node& at, const std::string& what) {
  throw FileError(source, where(at.source()) + what);
}

void reject_unknown(const toml::table& table, std::initializer_list<std::string_view> known,
                    const std::string& prefix, const std::filesystem::path& source) {
  for (const auto& [key, node] : table) {
    if (std::find(known.begin(), known.end(), key.str()) == known.end()) {
      std::string list;
      for (const auto k : known) list += fmt::format("{}{}", list.empty() ? "" : ", ", k);
      fail(source, node, fmt::format("unknown key '{}{}' (known: {})", prefix, key.str(), list));
    }
  }
}

int integer(const toml::table& table, std::string_view key, const std::string& name, int lo, int hi,
            int fallback, const std::filesystem::path& source) {
  const toml::node* node = table.get(key);
  if (node == nullptr) return fallback;
  const auto value = node->value_exact<std::int64_t>();
  if (!value) fail(source, *node, fmt::format("'{}' must be an integer", name));
  if (*value < lo || *value > hi) {
    fail(source, *node, fmt::format("'{}' is {}, outside {}..{}", name, *value, lo, hi));
  }
  return int(*value);
}

std::string uri(const toml::table& table, const std::string& name,
                std::initializer_list<std::string_view> schemes, const std::string& fallback,
                const std::filesystem::path& source) {
  const toml::node* node = table.get("uri");
  if (node == nullptr) return fallback;
  const auto value = node->value_exact<std::string>();
  if (!value) fail(source, *node, fmt::format("'{}' must be a string", name));
  const std::size_t colon = value->find("://");
  const std::string scheme = colon == std::string::npos ? std::string() : value->substr(0, colon);
  if (std::find(schemes.begin(), schemes.end(), scheme) == schemes.end()) {
    std::string list;
    for (const auto s : schemes) list += fmt::format("{}{}://", list.empty() ? "" : ", ", s);
    fail(source, *node, fmt::format("'{}' is \"{}\": expected one of {}", name, *value, list));
  }
  // The transport's own parser checks the rest, so a bad port or baud rate is reported with the line.
  try {
    if (scheme == "modbus-tcp" || scheme == "modbus-rtu") parse_modbus_uri(*value);
    if (scheme == "usb" || scheme == "tcp") parse_head_uri(*value);
    if (scheme == "sim" && *value != "sim://") {
      fail(source, *node, fmt::format("'{}' is \"{}\": sim:// takes nothing after it", name, *value));
    }
  } catch (const ArgumentError& e) {
    fail(source, *node, fmt::format("'{}': {}", name, e.what()));
  }
  return *value;
}

const toml::table* section(const toml::table& root, std::string_view name,
                           const std::filesystem::path& source) {
  const toml::node* node = root.get(name);
  if (node == nullptr) return nullptr;
  if (!node->is_table()) fail(source, *node, fmt::format("'{}' must be a table ([{}])", name, name));
  return node->as_table();
}

}  // namespace

DeviceConfig default_device_config() { return {}; }

DeviceConfig parse_device_config(std::string_view text, const std::filesystem::path& source) {
  if (text.size() > kMaxDeviceConfigBytes) {
    throw FileError(source, fmt::format("the configuration is {} bytes, more than the {} allowed",
                                        text.size(), kMaxDeviceConfigBytes));
  }
  toml::table root;
  try {
    root = toml::parse(text, source.string());
  } catch (const toml::parse_error& e) {
    throw FileError(source, fmt::format("line {}: {}", e.source().begin.line, e.description()));
  }
  reject_unknown(root, {"motion", "head"}, "", source);
  DeviceConfig config;
  if (const toml::table* m = section(root, "motion", source)) {
    reject_unknown(*m, {"uri", "response_timeout_ms", "read_retries", "heartbeat_ms", "watchdog_ms"},
                   "motion.", source);
    MotionSettings& s = config.motion;
    s.uri = uri(*m, "motion.uri", {"modbus-tcp", "modbus-rtu", "sim"}, s.uri, source);
    if (s.uri.find("?timeout_ms=") != std::string::npos || s.uri.find("&timeout_ms=") != std::string::npos) {
      // Two places for one setting, one of them silently losing: the key is the one checked against the
      // watchdog, so the URI may not carry it here.
      throw FileError(source, fmt::format("line {}: 'motion.uri' sets timeout_ms; in a configuration the "
                                          "response timeout is 'motion.response_timeout_ms'",
                                          m->get("uri")->source().begin.line));
    }
    s.response_timeout_ms = integer(*m, "response_timeout_ms", "motion.response_timeout_ms", 10, 10000,
                                    s.response_timeout_ms, source);
    s.read_retries = integer(*m, "read_retries", "motion.read_retries", 0, 10, s.read_retries, source);
    s.heartbeat_ms = integer(*m, "heartbeat_ms", "motion.heartbeat_ms", 20, 10000, s.heartbeat_ms, source);
    s.watchdog_ms = integer(*m, "watchdog_ms", "motion.watchdog_ms", 50, 10000, s.watchdog_ms, source);
    const int gap = worst_heartbeat_gap_ms(s.heartbeat_ms, s.response_timeout_ms);
    if (s.watchdog_ms < gap) {
      const toml::node* at = m->get("watchdog_ms");
      if (at == nullptr) at = m->get("heartbeat_ms");
      if (at == nullptr) at = m->get("response_timeout_ms");
      fail(source, at != nullptr ? *at : static_cast<const toml::node&>(*m),
           fmt::format(
               "'motion.watchdog_ms' is {} ms, but with 'motion.heartbeat_ms' {} and "
               "'motion.response_timeout_ms' {} the controller can wait up to {} ms for a heartbeat "
               "(one lost, the next behind a request that times out): raise watchdog_ms to at least {} "
               "or shorten the other two",
               s.watchdog_ms, s.heartbeat_ms, s.response_timeout_ms, gap, gap));
    }
  }
  if (const toml::table* h = section(root, "head", source)) {
    reject_unknown(*h, {"uri", "timeout_ms"}, "head.", source);
    HeadSettings& s = config.head;
    s.uri = uri(*h, "head.uri", {"usb", "tcp", "sim"}, s.uri, source);
    s.timeout_ms = integer(*h, "timeout_ms", "head.timeout_ms", 10, 60000, s.timeout_ms, source);
  }
  return config;
}

DeviceConfig load_device_config(const std::filesystem::path& path) {
  return parse_device_config(read_file_text(path, kMaxDeviceConfigBytes), path);
}

std::string device_config_toml(const DeviceConfig& c) {
  toml::table root{
      {"motion", toml::table{{"uri", c.motion.uri},
                             {"response_timeout_ms", c.motion.response_timeout_ms},
                             {"read_retries", c.motion.read_retries},
                             {"heartbeat_ms", c.motion.heartbeat_ms},
                             {"watchdog_ms", c.motion.watchdog_ms}}},
      {"head", toml::table{{"uri", c.head.uri}, {"timeout_ms", c.head.timeout_ms}}},
  };
  std::ostringstream out;
  out << "# scanmesh device configuration (docs/devices.md)\n" << root << "\n";
  return out.str();
}

}  // namespace scanmesh::drivers
