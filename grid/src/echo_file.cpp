#include "scanmesh/grid/echo_file.hpp"

#include <fmt/format.h>
#include <charconv>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh {
namespace {

constexpr std::string_view kMagicLine = "Cyberware Digitizer Data";
constexpr std::size_t kMaxHeaderBytes = 64 * 1024;
constexpr std::int16_t kVoid = std::int16_t(-32768);
constexpr int kMaxCount = ScanGrid::kMaxSize;

struct EchoHeader {
  std::map<std::string, std::string> values;  // KEY=VALUE lines
  std::vector<std::string> flags;             // bare words (SMOOTHED, FILLED, ...)
  std::size_t data_offset = 0;
};

EchoHeader parse_header(std::span<const std::uint8_t> bytes, const std::filesystem::path& src) {
  EchoHeader h;
  std::size_t pos = 0;
  int line_no = 0;
  auto next_line = [&]() -> std::string_view {
    const std::size_t limit = std::min(bytes.size(), kMaxHeaderBytes);
    std::size_t end = pos;
    while (end < limit && bytes[end] != '\n') ++end;
    if (end >= limit) {
      if (limit == kMaxHeaderBytes)
        throw FileError(src, fmt::format("header has no DATA= line in its first {} bytes", kMaxHeaderBytes));
      throw FileError(
          src, fmt::format("truncated header: line {} has no end and no DATA= line follows", line_no + 1));
    }
    std::string_view line(reinterpret_cast<const char*>(bytes.data()) + pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    return line;
  };
  if (next_line() != kMagicLine)
    throw FileError(src, "not an Echo file: the first line is not \"Cyberware Digitizer Data\"");
  for (;;) {
    const std::string_view line = next_line();
    for (char c : line) {
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) {
        throw FileError(src, fmt::format("header line {} holds a non-printable byte", line_no));
      }
    }
    if (line == "DATA=") break;
    if (line.empty()) continue;
    const auto eq = line.find('=');
    if (eq == std::string_view::npos) {
      h.flags.emplace_back(line);
      continue;
    }
    std::string key(line.substr(0, eq));
    if (key.empty()) throw FileError(src, fmt::format("header line {} has an empty key", line_no));
    if (h.values.count(key) != 0)
      throw FileError(src, fmt::format("header line {}: key {} given twice", line_no, key));
    h.values.emplace(std::move(key), std::string(line.substr(eq + 1)));
  }
  h.data_offset = pos;
  return h;
}

long long header_int(const EchoHeader& h, const std::string& key, const std::filesystem::path& src,
                     std::optional<long long> fallback = std::nullopt) {
  auto it = h.values.find(key);
  if (it == h.values.end()) {
    if (fallback) return *fallback;
    throw FileError(src, fmt::format("header lacks the required key {}", key));
  }
  long long v = 0;
  const char* b = it->second.data();
  const char* e = b + it->second.size();
  while (b < e && *b == ' ') ++b;
  auto [p, ec] = std::from_chars(b, e, v);
  while (p < e && *p == ' ') ++p;
  if (ec != std::errc() || p != e)
    throw FileError(src, fmt::format("header {}={} is not an integer", key, it->second));
  return v;
}

}  // namespace

ScanGrid decode_echo(std::span<const std::uint8_t> bytes, const std::filesystem::path& src) {
  const EchoHeader h = parse_header(bytes, src);
  if (auto it = h.values.find("SPACE"); it != h.values.end() && it->second != "CYLINDRICAL") {
    throw FileError(src, fmt::format("SPACE={} is not supported (only CYLINDRICAL)", it->second));
  }
  const long long nlg = header_int(h, "NLG", src), nlt = header_int(h, "NLT", src);
  if (nlg < 3 || nlg > kMaxCount)
    throw FileError(src, fmt::format("NLG={} is outside 3..{}", nlg, kMaxCount));
  if (nlt < 2 || nlt > kMaxCount)
    throw FileError(src, fmt::format("NLT={} is outside 2..{}", nlt, kMaxCount));
  const long long lgincr = header_int(h, "LGINCR", src), ltincr = header_int(h, "LTINCR", src);
  if (lgincr <= 0) throw FileError(src, fmt::format("LGINCR={} must be positive (urad)", lgincr));
  if (ltincr <= 0 || ltincr > 100'000'000)
    throw FileError(src, fmt::format("LTINCR={} must be in 1..100000000 (um)", ltincr));
  const double turn = double(nlg) * double(lgincr) * 1e-6;
  if (std::abs(turn - 2 * std::numbers::pi) > 0.01 * 2 * std::numbers::pi) {
    throw FileError(
        src, fmt::format("NLG x LGINCR covers {:.1f} degrees; scanmesh grids cover one full revolution",
                         turn * 180 / std::numbers::pi));
  }
  const long long rshift = header_int(h, "RSHIFT", src, 0);
  if (rshift < 0 || rshift > 15) throw FileError(src, fmt::format("RSHIFT={} is outside 0..15", rshift));
  const long long lgmin = header_int(h, "LGMIN", src, 0), lgmax = header_int(h, "LGMAX", src, nlg - 1);
  const long long ltmin = header_int(h, "LTMIN", src, 0), ltmax = header_int(h, "LTMAX", src, nlt - 1);
  if (lgmin < 0 || lgmin > lgmax || lgmax >= nlg)
    throw FileError(src, fmt::format("LGMIN={} LGMAX={} is not a window of 0..{}", lgmin, lgmax, nlg - 1));
  if (ltmin < 0 || ltmin > ltmax || ltmax >= nlt)
    throw FileError(src, fmt::format("LTMIN={} LTMAX={} is not a window of 0..{}", ltmin, ltmax, nlt - 1));

  const std::size_t need = std::size_t(nlg) * std::size_t(nlt) * 2;
  const std::size_t have = bytes.size() - h.data_offset;
  if (have < need)
    throw FileError(src, fmt::format("truncated: NLG x NLT = {} x {} needs {} data bytes, the file has {}",
                                     nlg, nlt, need, have));
  if (have > need)
    throw FileError(src, fmt::format("{} unexpected bytes after the {} data bytes", have - need, need));

  GridMetadata m;
  m.angle_step_rad = 2 * std::numbers::pi / double(nlg);
  m.height_step_mm = double(ltincr) * 1e-3;
  auto name = h.values.find("NAME");
  m.device_id = name != h.values.end() ? name->second : "cyberware-echo";
  if (auto it = h.values.find("DATE"); it != h.values.end()) m.capture_time = it->second;
  ScanGrid g(int(nlg), int(nlt), m);
  const std::uint8_t* data = bytes.data() + h.data_offset;
  for (long long lg = 0; lg < nlg; ++lg) {
    for (long long lt = 0; lt < nlt; ++lt) {
      const std::size_t k = std::size_t(lg * nlt + lt) * 2;
      const auto value = std::int16_t(std::uint16_t(data[k]) << 8 | data[k + 1]);
      if (value == kVoid || lg < lgmin || lg > lgmax || lt < ltmin || lt > ltmax) continue;
      if (value < 0) {
        throw FileError(src,
                        fmt::format("negative radius value {} at longitude {}, latitude {}", value, lg, lt));
      }
      g.set_radius(int(lg), int(lt), float(double(std::int64_t(value) << rshift) * 1e-3));
    }
  }
  return g;
}

EchoExport encode_echo(const ScanGrid& g) {
  EchoExport out;
  const auto [rmin, rmax] = g.radius_range();
  const double max_um = std::isnan(rmax) ? 0.0 : double(rmax) * 1000.0;
  int shift = 0;
  while (shift < 15 && std::llround(max_um / double(1 << shift)) > 32767) ++shift;
  if (std::llround(max_um / double(1 << shift)) > 32767) {
    throw ArgumentError(fmt::format("radius {} mm is beyond what Echo can hold (about 1073 mm)", rmax));
  }
  const double q_um = double(1 << shift);
  const auto& m = g.metadata();
  const long long ltincr = std::llround(m.height_step_mm * 1000.0);
  if (ltincr < 1)
    throw ArgumentError(fmt::format("height step {} mm is below Echo's 1 um resolution", m.height_step_mm));

  if (ltincr > 100'000'000) {
    throw ArgumentError(fmt::format("height step {} mm is beyond what Echo holds (100 m)", m.height_step_mm));
  }
  // Header values are one printable ASCII line each.
  bool altered = false;
  auto printable = [&altered](const std::string& text) {
    std::string t = text;
    for (char& c : t) {
      if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) {
        c = '_';
        altered = true;
      }
    }
    return t;
  };
  const std::string name = printable(m.device_id.empty() ? "scanmesh" : m.device_id);
  const std::string date = printable(m.capture_time);

  std::string header = std::string(kMagicLine) + "\n";
  header += fmt::format("NAME={}\n", name);
  if (!date.empty()) header += fmt::format("DATE={}\n", date);
  header += "SPACE=CYLINDRICAL\n";
  header += fmt::format("NLG={}\nNLT={}\n", g.n_angle(), g.n_height());
  header += fmt::format("LGMIN=0\nLGMAX={}\nLTMIN=0\nLTMAX={}\n", g.n_angle() - 1, g.n_height() - 1);
  header += fmt::format("LGINCR={}\nLTINCR={}\n", std::llround(m.angle_step_rad * 1e6), ltincr);
  header += fmt::format("RSHIFT={}\n", shift);
  if (!std::isnan(rmin)) {  // in um, as stored (quantized)
    auto stored = [&](float r) { return std::llround(double(r) * 1000.0 / q_um) << shift; };
    header += fmt::format("RMIN={}\nRMAX={}\n", stored(rmin), stored(rmax));
  }
  header += "DATA=\n";
  out.bytes.assign(header.begin(), header.end());
  out.bytes.reserve(header.size() + g.cell_count() * 2);

  double worst_um = 0.0;
  bool any_texture = false;
  for (int lg = 0; lg < g.n_angle(); ++lg) {
    for (int lt = 0; lt < g.n_height(); ++lt) {
      std::int16_t v = kVoid;
      if (g.valid(lg, lt)) {
        const double r_um = double(g.radius(lg, lt)) * 1000.0;
        const long long q = std::llround(r_um / q_um);
        v = std::int16_t(q);
        worst_um = std::max(worst_um, std::abs(double(q) * q_um - r_um));
      }
      out.bytes.push_back(std::uint8_t(std::uint16_t(v) >> 8));
      out.bytes.push_back(std::uint8_t(std::uint16_t(v) & 0xff));
      const Rgb8 t = g.texture(lg, lt);
      any_texture = any_texture || t.r != 0 || t.g != 0 || t.b != 0;
    }
  }
  if (any_texture)
    out.losses.push_back("texture: Echo range files hold no colour; the texture is not exported");
  if (worst_um > 0.0)
    out.losses.push_back(fmt::format("radius precision: rounded to {} um steps (largest change {:.1f} um)",
                                     1 << shift, worst_um));
  if (std::abs(double(ltincr) * 1e-3 - m.height_step_mm) > 1e-9) {
    out.losses.push_back(fmt::format("height step: {} mm rounded to {} um", m.height_step_mm, ltincr));
  }
  if (m.angle_origin_rad != 0.0)
    out.losses.push_back(fmt::format("angle origin {} rad: Echo has none; 0 on import", m.angle_origin_rad));
  if (m.height_origin_mm != 0.0)
    out.losses.push_back(fmt::format("height origin {} mm: Echo has none; 0 on import", m.height_origin_mm));
  if (!m.calibration_id.empty()) out.losses.push_back("calibration identity: Echo has no field for it");
  if (!m.notes.empty()) out.losses.push_back("notes: Echo has no field for them");
  if (altered)
    out.losses.push_back("device id or capture time: characters other than printable ASCII became '_'");
  return out;
}

std::vector<std::string> save_echo(const ScanGrid& grid, const std::filesystem::path& path) {
  EchoExport e;
  try {
    e = encode_echo(grid);
  } catch (const ArgumentError& error) {
    throw FileError(path, std::string("cannot be written as Echo: ") + error.what());
  }
  atomic_write_file(path, e.bytes);
  return std::move(e.losses);
}

ScanGrid load_echo(const std::filesystem::path& path) {
  const std::uint64_t max = kMaxHeaderBytes + std::uint64_t(kMaxCount) * kMaxCount * 2;
  return decode_echo(read_file_bytes(path, max), path);
}

}  // namespace scanmesh
