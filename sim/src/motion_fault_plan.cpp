#include "scanmesh/sim/motion_fault_plan.hpp"

#include <fmt/format.h>

#include <array>
#include <nlohmann/json.hpp>
#include <set>
#include <utility>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/json_fields.hpp"

namespace scanmesh::sim {
namespace {

using Json = nlohmann::json;

constexpr std::array<std::pair<MotionFaultKind, const char*>, 10> kind_names{{
    {MotionFaultKind::no_reply, "no_reply"},
    {MotionFaultKind::exception, "exception"},
    {MotionFaultKind::slow_reply, "slow_reply"},
    {MotionFaultKind::crc_error, "crc_error"},
    {MotionFaultKind::disconnect, "disconnect"},
    {MotionFaultKind::stall, "stall"},
    {MotionFaultKind::limit_hit, "limit_hit"},
    {MotionFaultKind::estop, "estop"},
    {MotionFaultKind::door_open, "door_open"},
    {MotionFaultKind::watchdog_expiry, "watchdog_expiry"},
}};

class Reader {
 public:
  Reader(const Json& object, std::string where) : object_(object), where_(std::move(where)) {}

  [[noreturn]] void fail(const std::string& problem) const {
    throw Error(fmt::format("{}: {}", where_, problem));
  }

  const Json* get(const char* key) {
    used_.insert(key);
    const auto it = object_.find(key);
    return it == object_.end() ? nullptr : &*it;
  }
  long long integer(const char* key, long long low, long long high, long long fallback, bool required) {
    const Json* value = get(key);
    if (value == nullptr) {
      if (required) fail(fmt::format("missing key \"{}\"", key));
      return fallback;
    }
    if (!value->is_number_integer()) fail(fmt::format("key \"{}\" must be an integer", key));
    const long long v = value->is_number_unsigned() && value->get<unsigned long long>() > 1ULL << 62U
                            ? high + 1
                            : value->get<long long>();
    if (v < low || v > high) fail(fmt::format("key \"{}\" = {} is outside {}..{}", key, v, low, high));
    return v;
  }
  std::optional<double> number(const char* key, double low, double high) {
    const Json* value = get(key);
    if (value == nullptr) return std::nullopt;
    if (!value->is_number()) fail(fmt::format("key \"{}\" must be a number", key));
    const double v = value->get<double>();
    if (!(v >= low && v <= high)) fail(fmt::format("key \"{}\" = {} is outside {}..{}", key, v, low, high));
    return v;
  }
  std::string string(const char* key) {
    const Json* value = get(key);
    if (value == nullptr) fail(fmt::format("missing key \"{}\"", key));
    if (!value->is_string()) fail(fmt::format("key \"{}\" must be a string", key));
    return value->get<std::string>();
  }
  /// Every key of the object must have been read by now.
  void check_unknown() const {
    for (const auto& [key, value] : object_.items())
      if (used_.count(key) == 0) fail(fmt::format("unknown key \"{}\"", key));
  }

 private:
  const Json& object_;
  std::string where_;
  std::set<std::string, std::less<>> used_;
};

MotionFault parse_fault(const Json& object, const std::string& where_index) {
  if (!object.is_object()) throw Error(fmt::format("{}: must be an object", where_index));
  Reader kind_reader(object, where_index);
  const std::string kind_name = kind_reader.string("kind");
  MotionFault fault;
  bool known = false;
  for (const auto& [kind, name] : kind_names)
    if (kind_name == name) {
      fault.kind = kind;
      known = true;
    }
  if (!known) kind_reader.fail(fmt::format("unknown kind \"{}\"", kind_name));

  Reader r(object, fmt::format("{} ({})", where_index, kind_name));
  r.get("kind");
  if (fault.is_wire()) {
    if (r.get("address") != nullptr)
      fault.address = static_cast<std::uint16_t>(r.integer("address", 0, 65535, 0, true));
    if (r.get("function") != nullptr) {
      const auto function = r.integer("function", 0, 255, 0, true);
      if (function != 3 && function != 6 && function != 16)
        r.fail(fmt::format("key \"function\" = {} must be 3, 6 or 16", function));
      fault.function = static_cast<std::uint8_t>(function);
    }
    fault.skip = static_cast<int>(r.integer("skip", 0, 1000000, 0, false));
    fault.times = static_cast<int>(r.integer("times", 1, 1000000, 1, false));
    if (fault.kind == MotionFaultKind::exception) {
      const auto code = r.integer("code", 1, 255, 0, true);
      if (code != 1 && code != 2 && code != 3 && code != 4 && code != 6)
        r.fail(fmt::format("key \"code\" = {} must be 1, 2, 3, 4 or 6", code));
      fault.code = static_cast<std::uint8_t>(code);
    }
    if (fault.kind == MotionFaultKind::slow_reply)
      fault.delay_ms = static_cast<int>(r.integer("delay_ms", 1, 60000, 0, true));
    if (fault.kind == MotionFaultKind::disconnect)
      fault.duration_ms = static_cast<int>(r.integer("duration_ms", 1, 60000, 0, true));
  } else {
    if (r.get("axis") != nullptr) {
      const std::string axis = r.string("axis");
      if (axis == "turntable")
        fault.axis = motion::Axis::turntable;
      else if (axis == "carriage")
        fault.axis = motion::Axis::carriage;
      else
        r.fail(fmt::format("key \"axis\" = \"{}\" must be \"turntable\" or \"carriage\"", axis));
    }
    const bool needs_axis = fault.kind == MotionFaultKind::stall || fault.kind == MotionFaultKind::limit_hit;
    if (needs_axis && !fault.axis) r.fail("missing key \"axis\"");
    if (fault.kind == MotionFaultKind::limit_hit && fault.axis == motion::Axis::turntable)
      r.fail("key \"axis\": the turntable has no end limit");
    const auto after = r.number("after_move_ms", 0.0, 3.6e6);
    if (!after) r.fail("missing key \"after_move_ms\"");
    fault.after_move_ms = *after;
    if (fault.kind == MotionFaultKind::estop || fault.kind == MotionFaultKind::door_open)
      fault.release_after_ms = r.number("release_after_ms", 0.0, 3.6e6);
  }
  r.check_unknown();
  return fault;
}

}  // namespace

const char* to_string(MotionFaultKind kind) noexcept {
  for (const auto& [k, name] : kind_names)
    if (k == kind) return name;
  return "unknown";
}

MotionFaultPlan parse_motion_fault_plan(std::string_view json, const std::string& source) {
  if (json.size() > max_fault_plan_bytes) {
    throw Error(fmt::format("{}: the plan is {} bytes, more than the {} allowed", source, json.size(),
                            max_fault_plan_bytes));
  }
  // A plan must be an object; an array or a number gets the plan's own words rather than the generic ones.
  const auto first = json.find_first_not_of(" \t\r\n");
  if (first != std::string_view::npos && json[first] != '{')
    throw Error(fmt::format("{}: the plan must be a JSON object", source));
  const Json root = json_fields::parse_object(json, source);
  Reader top(root, source);
  const Json* faults = top.get("faults");
  if (faults == nullptr) top.fail("missing key \"faults\"");
  if (!faults->is_array()) top.fail("key \"faults\" must be an array");
  top.check_unknown();
  MotionFaultPlan plan;
  for (std::size_t i = 0; i < faults->size(); ++i)
    plan.faults.push_back(parse_fault((*faults)[i], fmt::format("{}: faults[{}]", source, i)));
  return plan;
}

MotionFaultPlan load_motion_fault_plan(const std::filesystem::path& path) {
  return parse_motion_fault_plan(read_file_text(path, max_fault_plan_bytes), path.string());
}

}  // namespace scanmesh::sim
