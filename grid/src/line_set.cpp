#include "scanmesh/grid/line_set.hpp"

#include <fmt/format.h>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "scanmesh/grid/atomic_file.hpp"
#include "scanmesh/grid/error.hpp"

namespace scanmesh {
namespace {

using nlohmann::json;
constexpr std::string_view kFormatName = "scanmesh-lines";

// Raises a FileError naming the source and the JSON location.
[[noreturn]] void fail(const std::filesystem::path& src, const std::string& where,
                       const std::string& problem) {
  throw FileError(src, where.empty() ? problem : where + ": " + problem);
}

void reject_unknown_keys(const json& obj, std::initializer_list<std::string_view> known,
                         const std::filesystem::path& src, const std::string& where) {
  for (const auto& [key, value] : obj.items()) {
    bool ok = false;
    for (auto k : known) ok = ok || key == k;
    if (!ok) fail(src, where, fmt::format("unknown key \"{}\"", key));
  }
}

const json& member(const json& obj, const char* key, const std::filesystem::path& src,
                   const std::string& where) {
  auto it = obj.find(key);
  if (it == obj.end()) fail(src, where, fmt::format("missing key \"{}\"", key));
  return *it;
}

bool valid_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-')) return false;
  }
  return true;
}

}  // namespace

const AnimationLine* LineSet::find(std::string_view id) const noexcept {
  for (const auto& l : lines) {
    if (l.id == id) return &l;
  }
  return nullptr;
}

LineSet parse_line_set(std::string_view text, const std::filesystem::path& src) {
  if (text.size() > LineSet::kMaxFileBytes)
    fail(src, "", fmt::format("larger than the {} byte limit for line sets", LineSet::kMaxFileBytes));
  json doc;
  try {
    doc = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    fail(src, "", fmt::format("not valid JSON (byte {}): {}", e.byte, e.what()));
  }
  if (!doc.is_object()) fail(src, "", "the top level must be a JSON object");
  reject_unknown_keys(doc, {"format", "version", "grid", "lines"}, src, "");
  const json& format = member(doc, "format", src, "");
  if (!format.is_string() || format.get<std::string>() != kFormatName)
    fail(src, "format", fmt::format("must be \"{}\"", kFormatName));
  const json& version = member(doc, "version", src, "");
  if (!version.is_number_integer()) fail(src, "version", "must be an integer");
  if (version.get<std::int64_t>() != LineSet::kFormatVersion) {
    fail(src, "version",
         fmt::format("{} is not supported (this build reads version {})", version.dump(),
                     LineSet::kFormatVersion));
  }
  LineSet set;
  const json& grid = member(doc, "grid", src, "");
  if (!grid.is_object()) fail(src, "grid", "must be an object");
  reject_unknown_keys(grid, {"n_angle", "n_height"}, src, "grid");
  auto size = [&](const char* key, int lo) {
    const json& v = member(grid, key, src, "grid");
    if (!v.is_number_integer() || v.get<std::int64_t>() < lo || v.get<std::int64_t>() > ScanGrid::kMaxSize) {
      fail(src, fmt::format("grid.{}", key),
           fmt::format("must be an integer in {}..{}", lo, ScanGrid::kMaxSize));
    }
    return int(v.get<std::int64_t>());
  };
  set.n_angle = size("n_angle", 3);
  set.n_height = size("n_height", 2);

  const json& lines = member(doc, "lines", src, "");
  if (!lines.is_array()) fail(src, "lines", "must be an array");
  if (lines.size() > LineSet::kMaxLines)
    fail(src, "lines", fmt::format("{} lines exceed the limit of {}", lines.size(), LineSet::kMaxLines));
  std::set<std::string> ids;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string where = fmt::format("lines[{}]", i);
    const json& l = lines[i];
    if (!l.is_object()) fail(src, where, "must be an object");
    reject_unknown_keys(l, {"id", "name", "closed", "points"}, src, where);
    AnimationLine line;
    const json& id = member(l, "id", src, where);
    if (!id.is_string() || !valid_id(id.get<std::string>())) {
      fail(src, where + ".id", "must be 1..64 characters of letters, digits, '_', '.' or '-'");
    }
    line.id = id.get<std::string>();
    if (!ids.insert(line.id).second)
      fail(src, where + ".id", fmt::format("\"{}\" is used by an earlier line", line.id));
    if (auto it = l.find("name"); it != l.end()) {
      if (!it->is_string()) fail(src, where + ".name", "must be a string");
      line.name = it->get<std::string>();
    }
    if (auto it = l.find("closed"); it != l.end()) {
      if (!it->is_boolean()) fail(src, where + ".closed", "must be true or false");
      line.closed = it->get<bool>();
    }
    const json& pts = member(l, "points", src, where);
    if (!pts.is_array()) fail(src, where + ".points", "must be an array of [u, v] pairs");
    if (pts.size() > LineSet::kMaxPointsPerLine) {
      fail(src, where + ".points",
           fmt::format("{} points exceed the limit of {}", pts.size(), LineSet::kMaxPointsPerLine));
    }
    const std::size_t min_points = line.closed ? 3 : 2;
    if (pts.size() < min_points) {
      fail(src, where + ".points",
           fmt::format("{} line needs at least {} points, has {}", line.closed ? "a closed" : "an open",
                       min_points, pts.size()));
    }
    line.points.reserve(pts.size());
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const std::string pw = fmt::format("{}.points[{}]", where, k);
      const json& p = pts[k];
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
        fail(src, pw, "must be a pair of numbers [u, v]");
      const double u = p[0].get<double>(), v = p[1].get<double>();
      if (!std::isfinite(u) || u < -set.n_angle || u > 2.0 * set.n_angle) {
        fail(src, pw,
             fmt::format("u = {} is outside [{}, {}] (angle index, unwrapped by at most one turn)", u,
                         -set.n_angle, 2 * set.n_angle));
      }
      if (!std::isfinite(v) || v < 0.0 || v > set.n_height - 1) {
        fail(src, pw, fmt::format("v = {} is outside the grid's height range [0, {}]", v, set.n_height - 1));
      }
      line.points.emplace_back(u, v);
    }
    set.lines.push_back(std::move(line));
  }
  return set;
}

std::string format_line_set(const LineSet& set) {
  json lines = json::array();
  for (const auto& l : set.lines) {
    json pts = json::array();
    for (const auto& p : l.points) pts.push_back({p.x(), p.y()});
    lines.push_back({{"id", l.id}, {"name", l.name}, {"closed", l.closed}, {"points", std::move(pts)}});
  }
  json doc = {{"format", kFormatName},
              {"version", LineSet::kFormatVersion},
              {"grid", {{"n_angle", set.n_angle}, {"n_height", set.n_height}}},
              {"lines", std::move(lines)}};
  return doc.dump(1) + "\n";
}

LineSet load_line_set(const std::filesystem::path& path) {
  return parse_line_set(read_file_text(path, LineSet::kMaxFileBytes), path);
}

void save_line_set(const LineSet& set, const std::filesystem::path& path) {
  atomic_write_file(path, format_line_set(set));
}

}  // namespace scanmesh
