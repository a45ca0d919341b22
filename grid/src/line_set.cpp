#include "scanmesh/grid/line_set.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/json_fields.hpp"

namespace scanmesh {
namespace {

using nlohmann::json;
constexpr std::string_view kFormatName = "scanmesh-lines";

using json_fields::fail;
using json_fields::member;
using json_fields::reject_unknown_keys;

bool valid_id(const std::string& id) {
  if (id.empty() || id.size() > 64) return false;
  for (char c : id) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-')) return false;
  }
  return true;
}

// Grid coordinates [u, v] within the documented range.
Vec2 parse_point(const json& p, const LineSet& set, const std::filesystem::path& src,
                 const std::string& where) {
  if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) {
    fail(src, where, "must be a pair of numbers [u, v]");
  }
  const double u = p[0].get<double>(), v = p[1].get<double>();
  if (!std::isfinite(u) || u < -set.n_angle || u > 2.0 * set.n_angle) {
    fail(src, where,
         fmt::format("u = {} is outside [{}, {}] (angle index, unwrapped by at most one turn)", u,
                     -set.n_angle, 2 * set.n_angle));
  }
  if (!std::isfinite(v) || v < 0.0 || v > set.n_height - 1) {
    fail(src, where, fmt::format("v = {} is outside the grid's height range [0, {}]", v, set.n_height - 1));
  }
  return {u, v};
}

std::vector<Vec2> parse_points(const json& pts, std::size_t min_points, const char* what, const LineSet& set,
                               const std::filesystem::path& src, const std::string& where) {
  if (!pts.is_array()) fail(src, where, "must be an array of [u, v] pairs");
  if (pts.size() > LineSet::kMaxPointsPerLine) {
    fail(src, where, fmt::format("{} points exceed the limit of {}", pts.size(), LineSet::kMaxPointsPerLine));
  }
  if (pts.size() < min_points)
    fail(src, where, fmt::format("{} needs at least {} points, has {}", what, min_points, pts.size()));
  std::vector<Vec2> out;
  out.reserve(pts.size());
  for (std::size_t k = 0; k < pts.size(); ++k)
    out.push_back(parse_point(pts[k], set, src, fmt::format("{}[{}]", where, k)));
  return out;
}

double positive(const json& v, const std::filesystem::path& src, const std::string& where) {
  if (!v.is_number() || !(v.get<double>() > 0.0) || !std::isfinite(v.get<double>())) {
    fail(src, where, "must be a positive number (mm)");
  }
  return v.get<double>();
}

// A target edge within kFinestEdge_mm .. kCoarsestEdge_mm: outside them sizes, counts and reports stop
// meaning anything (a 1e300 mm edge printed as a 300-digit number and took 19 s of refinement to say so).

double edge_length(const json& v, const std::filesystem::path& src, const std::string& where) {
  const double e = positive(v, src, where);
  if (e < kFinestEdge_mm || e > kCoarsestEdge_mm) {
    fail(src, where,
         fmt::format("must be from {:g} to {:g} mm, got {:g}", kFinestEdge_mm, kCoarsestEdge_mm, e));
  }
  return e;
}

RegionRole parse_role(const json& v, const std::filesystem::path& src, const std::string& where) {
  if (v.is_string()) {
    for (RegionRole r : {RegionRole::mesh, RegionRole::hole, RegionRole::interface}) {
      if (v.get<std::string>() == to_string(r)) return r;
    }
  }
  fail(src, where, fmt::format("{} is not a role (\"mesh\", \"hole\" or \"interface\")", v.dump()));
}

std::uint64_t parse_seed(const json& v, const std::filesystem::path& src, const std::string& where) {
  if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<std::int64_t>() >= 0)) {
    fail(src, where, "must be a non-negative integer");
  }
  return v.get<std::uint64_t>();
}

// `budget` is how many points the set may still take; the line's points are counted against it.
AnimationLine parse_line(const json& l, const LineSet& set, int version, std::size_t& budget,
                         const std::filesystem::path& src, const std::string& where) {
  if (!l.is_object()) fail(src, where, "must be an object");
  if (version >= 2) {
    reject_unknown_keys(l, {"id", "name", "closed", "points", "bspline"}, src, where);
  } else {
    reject_unknown_keys(l, {"id", "name", "closed", "points"}, src, where);
  }
  AnimationLine line;
  const json& id = member(l, "id", src, where);
  if (!id.is_string() || !valid_id(id.get<std::string>())) {
    fail(src, where + ".id", "must be 1..64 characters of letters, digits, '_', '.' or '-'");
  }
  line.id = id.get<std::string>();
  if (auto it = l.find("name"); it != l.end()) {
    if (!it->is_string()) fail(src, where + ".name", "must be a string");
    line.name = it->get<std::string>();
  }
  if (auto it = l.find("closed"); it != l.end()) {
    if (!it->is_boolean()) fail(src, where + ".closed", "must be true or false");
    line.closed = it->get<bool>();
  }
  const bool has_points = l.contains("points"), has_spline = l.contains("bspline");
  if (has_points == has_spline)
    fail(src, where, "needs exactly one of \"points\" (a polyline) and \"bspline\"");
  if (has_points) {
    line.points = parse_points(l["points"], line.closed ? 3 : 2,
                               line.closed ? "a closed line" : "an open line", set, src, where + ".points");
    if (line.points.size() > budget) {
      fail(src, where,
           fmt::format("the line set holds more than {} points in all", LineSet::kMaxTotalPoints));
    }
    budget -= line.points.size();
    return line;
  }
  const json& b = l["bspline"];
  const std::string bw = where + ".bspline";
  if (!b.is_object()) fail(src, bw, "must be an object with \"control_points\"");
  reject_unknown_keys(b, {"degree", "control_points"}, src, bw);
  if (auto it = b.find("degree"); it != b.end() && !(it->is_number_integer() && it->get<int>() == 3)) {
    fail(src, bw + ".degree", "only cubic B-splines (degree 3) are supported");
  }
  line.control_points =
      parse_points(member(b, "control_points", src, bw), line.closed ? 3 : 4,
                   line.closed ? "a closed B-spline" : "an open B-spline", set, src, bw + ".control_points");
  try {
    line.points =
        sample_bspline(line.control_points, line.closed, 0.5, std::min(budget, LineSet::kMaxPointsPerLine));
  } catch (const ArgumentError& e) {
    fail(src, bw, e.what());
  }
  for (const Vec2& p : line.points) {
    if (p.y() < 0.0 || p.y() > set.n_height - 1) fail(src, bw, "the curve leaves the grid's height range");
  }
  budget -= line.points.size();
  return line;
}

RegionSettings parse_region(const json& r, const LineSet& set, const std::filesystem::path& src,
                            const std::string& where) {
  if (!r.is_object()) fail(src, where, "must be an object");
  reject_unknown_keys(r, {"label", "name", "target_edge_mm", "max_error_mm", "role", "seed"}, src, where);
  RegionSettings s;
  s.label = parse_point(member(r, "label", src, where), set, src, where + ".label");
  if (auto it = r.find("name"); it != r.end()) {
    if (!it->is_string()) fail(src, where + ".name", "must be a string");
    s.name = it->get<std::string>();
  }
  if (auto it = r.find("target_edge_mm"); it != r.end())
    s.target_edge_mm = edge_length(*it, src, where + ".target_edge_mm");
  if (auto it = r.find("max_error_mm"); it != r.end())
    s.max_error_mm = positive(*it, src, where + ".max_error_mm");
  if (auto it = r.find("role"); it != r.end()) s.role = parse_role(*it, src, where + ".role");
  if (auto it = r.find("seed"); it != r.end()) s.seed = parse_seed(*it, src, where + ".seed");
  return s;
}

}  // namespace

const char* to_string(RegionRole role) noexcept {
  switch (role) {
    case RegionRole::mesh:
      return "mesh";
    case RegionRole::hole:
      return "hole";
    case RegionRole::interface:
      return "interface";
  }
  return "mesh";
}

std::vector<Vec2> sample_bspline(const std::vector<Vec2>& cp, bool closed, double max_step,
                                 std::size_t max_points) {
  const std::size_t n = cp.size();
  if (closed ? n < 3 : n < 4) {
    throw ArgumentError(fmt::format("a {} cubic B-spline needs at least {} control points, has {}",
                                    closed ? "closed" : "open", closed ? 3 : 4, n));
  }
  if (!(max_step > 0.0)) throw ArgumentError("B-spline sample step must be positive");
  // Knots: periodic uniform for closed curves; clamped uniform (end knots repeated 4 times) for open ones.
  const std::size_t spans = closed ? n : n - 3;
  auto knot = [&](long i) -> double {
    if (closed) return double(i - 2);  // so that span s starts at the sample nearest control point s
    return double(std::clamp<long>(i - 3, 0, long(spans)));
  };
  auto control = [&](long i) -> const Vec2& { return cp[std::size_t(((i % long(n)) + long(n)) % long(n))]; };
  // de Boor evaluation at t in span s (knots [s, s+1] in the curve's own parameter).
  auto eval = [&](std::size_t s, double t) {
    const long k = closed ? long(s) + 2 : long(s) + 3;
    Vec2 d[4];
    for (int j = 0; j < 4; ++j) d[j] = control(k - 3 + j);
    for (int r = 1; r <= 3; ++r) {
      for (int j = 3; j >= r; --j) {
        const long i = k - 3 + j;
        const double lo = knot(i), hi = knot(i + 4 - r);
        const double a = hi > lo ? (t - lo) / (hi - lo) : 0.0;
        d[j] = (1.0 - a) * d[j - 1] + a * d[j];
      }
    }
    return d[3];
  };
  // Samples per span: the curve's speed in a span is at most 3 x its longest control leg divided by the
  // smallest knot gap (1 here), so this many equal parameter steps keep consecutive samples within max_step.
  std::vector<int> steps(spans);
  double total = 1.0;
  for (std::size_t s = 0; s < spans; ++s) {
    const long k = closed ? long(s) + 2 : long(s) + 3;
    double leg = 0.0;
    for (int j = 0; j < 3; ++j) leg = std::max(leg, (control(k - 2 + j) - control(k - 3 + j)).norm());
    const double n_steps = std::max(4.0, std::ceil(3.0 * leg / max_step));
    total += n_steps;
    if (!(total <= double(max_points))) {
      throw ArgumentError(
          fmt::format("the B-spline would sample to more than {} points; use fewer or closer control points",
                      max_points));
    }
    steps[s] = int(n_steps);
  }
  std::vector<Vec2> out;
  out.reserve(std::size_t(total));
  for (std::size_t s = 0; s < spans; ++s) {
    const int n_steps = steps[s];
    const double t0 = double(s);
    for (int q = 0; q < n_steps; ++q) out.push_back(eval(s, t0 + double(q) / n_steps));
  }
  if (!closed) out.push_back(cp.back());
  return out;
}
const AnimationLine* LineSet::find(std::string_view id) const noexcept {
  for (const auto& l : lines) {
    if (l.id == id) return &l;
  }
  return nullptr;
}

LineSet parse_line_set(std::string_view text, const std::filesystem::path& src) {
  if (text.size() > LineSet::kMaxFileBytes) {
    fail(src, "", fmt::format("larger than the {} byte limit for line sets", LineSet::kMaxFileBytes));
  }
  const json doc = json_fields::parse_object(text, src);
  const json& format = member(doc, "format", src, "");
  if (!format.is_string() || format.get<std::string>() != kFormatName) {
    fail(src, "format", fmt::format("must be \"{}\"", kFormatName));
  }
  const json& version_json = member(doc, "version", src, "");
  if (!version_json.is_number_integer()) fail(src, "version", "must be an integer");
  const auto version = version_json.get<std::int64_t>();
  if (version < 1 || version > LineSet::kFormatVersion) {
    fail(src, "version",
         fmt::format("{} is not supported (this build reads versions 1 to {})", version,
                     LineSet::kFormatVersion));
  }
  if (version >= 2) {
    reject_unknown_keys(doc, {"format", "version", "grid", "lines", "regions", "defaults"}, src, "");
  } else {
    reject_unknown_keys(doc, {"format", "version", "grid", "lines"}, src, "");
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
  if (lines.size() > LineSet::kMaxLines) {
    fail(src, "lines", fmt::format("{} lines exceed the limit of {}", lines.size(), LineSet::kMaxLines));
  }
  std::set<std::string> ids;
  std::size_t budget = LineSet::kMaxTotalPoints;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const std::string where = fmt::format("lines[{}]", i);
    AnimationLine line = parse_line(lines[i], set, int(version), budget, src, where);
    if (!ids.insert(line.id).second)
      fail(src, where + ".id", fmt::format("\"{}\" is used by an earlier line", line.id));
    set.lines.push_back(std::move(line));
  }
  if (auto it = doc.find("regions"); it != doc.end()) {
    if (!it->is_array()) fail(src, "regions", "must be an array");
    if (it->size() > LineSet::kMaxLines)
      fail(src, "regions", fmt::format("more than {} region settings", LineSet::kMaxLines));
    for (std::size_t i = 0; i < it->size(); ++i)
      set.regions.push_back(parse_region((*it)[i], set, src, fmt::format("regions[{}]", i)));
  }
  if (auto it = doc.find("defaults"); it != doc.end()) {
    if (!it->is_object()) fail(src, "defaults", "must be an object");
    reject_unknown_keys(*it, {"target_edge_mm", "max_error_mm", "role", "seed"}, src, "defaults");
    if (auto f = it->find("target_edge_mm"); f != it->end())
      set.defaults.target_edge_mm = edge_length(*f, src, "defaults.target_edge_mm");
    if (auto f = it->find("max_error_mm"); f != it->end())
      set.defaults.max_error_mm = positive(*f, src, "defaults.max_error_mm");
    if (auto f = it->find("role"); f != it->end()) set.defaults.role = parse_role(*f, src, "defaults.role");
    if (auto f = it->find("seed"); f != it->end()) set.defaults.seed = parse_seed(*f, src, "defaults.seed");
  }
  return set;
}

std::string format_line_set(const LineSet& set) {
  auto points = [](const std::vector<Vec2>& pts) {
    json a = json::array();
    for (const auto& p : pts) a.push_back({p.x(), p.y()});
    return a;
  };
  json lines = json::array();
  for (const auto& l : set.lines) {
    json j = {{"id", l.id}, {"name", l.name}, {"closed", l.closed}};
    if (l.is_bspline()) {
      j["bspline"] = {{"degree", 3}, {"control_points", points(l.control_points)}};
    } else {
      j["points"] = points(l.points);
    }
    lines.push_back(std::move(j));
  }
  json regions = json::array();
  for (const auto& r : set.regions) {
    json j = {{"label", {r.label.x(), r.label.y()}}, {"name", r.name}};
    if (r.target_edge_mm) j["target_edge_mm"] = *r.target_edge_mm;
    if (r.max_error_mm) j["max_error_mm"] = *r.max_error_mm;
    if (r.role) j["role"] = to_string(*r.role);
    if (r.seed) j["seed"] = *r.seed;
    regions.push_back(std::move(j));
  }
  json doc = {{"format", kFormatName},
              {"version", LineSet::kFormatVersion},
              {"grid", {{"n_angle", set.n_angle}, {"n_height", set.n_height}}},
              {"defaults",
               {{"target_edge_mm", set.defaults.target_edge_mm},
                {"max_error_mm", set.defaults.max_error_mm},
                {"role", to_string(set.defaults.role)},
                {"seed", set.defaults.seed}}},
              {"lines", std::move(lines)},
              {"regions", std::move(regions)}};
  return doc.dump(1) + "\n";
}

LineSet load_line_set(const std::filesystem::path& path) {
  return parse_line_set(read_file_text(path, LineSet::kMaxFileBytes), path);
}

void save_line_set(const LineSet& set, const std::filesystem::path& path) {
  atomic_write_file(path, format_line_set(set));
}

void require_drawn_on(const LineSet& lines, const ScanGrid& grid, const std::filesystem::path& lines_file,
                      const std::filesystem::path& scan_file) {
  if (lines.drawn_on(grid)) return;
  throw FileError(lines_file,
                  fmt::format("drawn on a {} x {} grid, but {} is {} x {}", lines.n_angle, lines.n_height,
                              scan_file.string(), grid.n_angle(), grid.n_height()));
}

}  // namespace scanmesh
