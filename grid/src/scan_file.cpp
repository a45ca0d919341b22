#include "scanmesh/grid/scan_file.hpp"

#include <fmt/format.h>
#include <array>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/byte_io.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/base/section_file.hpp"

namespace scanmesh {
namespace {

constexpr FileSignature kMagic = {0x89, 'S', 'C', 'A', 'N', 0x0D, 0x0A, 0x1A};
constexpr std::uint32_t kMaxHeaderBytes = 1u << 20;
// The largest file a valid header can describe: 16384^2 cells * 8 bytes plus headroom.
constexpr std::uint64_t kMaxFileBytes =
    std::uint64_t(ScanGrid::kMaxSize) * ScanGrid::kMaxSize * 8 + (2u << 20);

nlohmann::json header_json(const ScanGrid& g) {
  const auto& m = g.metadata();
  return {{"n_angle", g.n_angle()},
          {"n_height", g.n_height()},
          {"angle_origin_rad", m.angle_origin_rad},
          {"angle_step_rad", m.angle_step_rad},
          {"height_origin_mm", m.height_origin_mm},
          {"height_step_mm", m.height_step_mm},
          {"units", m.units},
          {"device_id", m.device_id},
          {"calibration_id", m.calibration_id},
          {"capture_time", m.capture_time},
          {"notes", m.notes}};
}

// `available` is what the file holds after the header: a grid is only allocated once the file is known to be
// large enough to fill it.
ScanGrid grid_from_header(const nlohmann::json& h, std::size_t available, const std::filesystem::path& src) {
  static const std::array<const char*, 11> known = {
      "n_angle",        "n_height", "angle_origin_rad", "angle_step_rad", "height_origin_mm",
      "height_step_mm", "units",    "device_id",        "calibration_id", "capture_time",
      "notes"};
  if (!h.is_object()) throw FileError(src, "header is not a JSON object");
  for (auto it = h.begin(); it != h.end(); ++it) {
    const std::string& key = it.key();
    if (std::find_if(known.begin(), known.end(), [&](const char* k) { return key == k; }) == known.end()) {
      throw FileError(src, fmt::format("header has unknown key \"{}\"", key));
    }
  }
  auto integer = [&](const char* key, int lo) {
    if (!h.contains(key) || !h[key].is_number_integer())
      throw FileError(src, fmt::format("header key \"{}\" must be an integer", key));
    const auto v = h[key].get<std::int64_t>();
    if (v < lo || v > ScanGrid::kMaxSize)
      throw FileError(src, fmt::format("header {} = {} is outside {}..{}", key, v, lo, ScanGrid::kMaxSize));
    return int(v);
  };
  auto number = [&](const char* key) {
    if (!h.contains(key) || !h[key].is_number())
      throw FileError(src, fmt::format("header key \"{}\" must be a number", key));
    return h[key].get<double>();
  };
  auto text = [&](const char* key) {
    if (!h.contains(key) || !h[key].is_string())
      throw FileError(src, fmt::format("header key \"{}\" must be a string", key));
    return h[key].get<std::string>();
  };
  GridMetadata m;
  m.angle_origin_rad = number("angle_origin_rad");
  m.angle_step_rad = number("angle_step_rad");
  m.height_origin_mm = number("height_origin_mm");
  m.height_step_mm = number("height_step_mm");
  m.units = text("units");
  m.device_id = text("device_id");
  m.calibration_id = text("calibration_id");
  m.capture_time = text("capture_time");
  m.notes = text("notes");
  if (m.units != "mm")
    throw FileError(src, fmt::format("header units \"{}\" are not supported (only \"mm\")", m.units));
  if (!(m.angle_step_rad > 0.0)) throw FileError(src, "header angle_step_rad must be positive");
  const int na = integer("n_angle", 3), nh = integer("n_height", 2);
  // RADI (4 bytes a cell), MASK (1), TEXR (3), each section with 16 bytes of framing, and END.
  const std::uint64_t need = std::uint64_t(na) * std::uint64_t(nh) * 8 + 4 * 16;
  if (need > available) {
    throw FileError(
        src, fmt::format("truncated: a {} x {} grid needs {} bytes after the header, the file has {}", na, nh,
                         need, available));
  }
  try {
    return ScanGrid(na, nh, m);
  } catch (const ArgumentError& e) {
    throw FileError(src, std::string("inconsistent header: ") + e.what());
  }
}

}  // namespace

std::vector<std::uint8_t> encode_scan(const ScanGrid& g) {
  const std::string header = header_json(g).dump();
  const std::size_t n = g.cell_count();
  SectionWriter out(kMagic, kScanFormatVersion, header, n * 8);
  std::vector<std::uint8_t> buf(n * 4);
  const auto radii = g.radii();
  const auto mask = g.mask();
  for (std::size_t i = 0; i < n; ++i) {
    detail::put_f32le(&buf[i * 4], mask[i] ? radii[i] : std::numeric_limits<float>::quiet_NaN());
  }
  out.add("RADI", buf);
  out.add("MASK", {mask.data(), mask.size()});
  const auto tex = g.texels();
  buf.resize(n * 3);
  for (std::size_t i = 0; i < n; ++i) {
    buf[3 * i] = tex[i].r;
    buf[3 * i + 1] = tex[i].g;
    buf[3 * i + 2] = tex[i].b;
  }
  out.add("TEXR", buf);
  return out.finish();
}

ScanGrid decode_scan(std::span<const std::uint8_t> bytes, const std::filesystem::path& src) {
  SectionReader in(bytes, src);
  const std::uint32_t versions[] = {kScanFormatVersion};
  in.open(kMagic, "a .scan file", versions);
  const std::string_view hbytes = in.header(kMaxHeaderBytes);
  nlohmann::json h = nlohmann::json::parse(hbytes.begin(), hbytes.end(), nullptr, false);
  if (h.is_discarded()) throw FileError(src, "header is not valid JSON");
  ScanGrid g = grid_from_header(h, in.remaining(), src);
  const std::size_t n = g.cell_count();

  bool seen_radi = false, seen_mask = false, seen_texr = false;
  const std::uint8_t* radi = nullptr;
  std::size_t next_required = 0;
  for (;;) {
    const FileSection section = in.next_section();
    const std::string& tag = section.tag;
    const std::size_t at = section.offset;
    const std::uint64_t len = section.data.size();
    const std::uint8_t* data = section.data.data();
    auto expect = [&](bool& seen, std::uint64_t size) {
      if (seen) throw FileError(src, fmt::format("section \"{}\" appears twice", tag));
      if (len != size)
        throw FileError(src, fmt::format("section \"{}\" holds {} bytes; the header's {} x {} grid needs {}",
                                         tag, len, g.n_angle(), g.n_height(), size));
      seen = true;
    };
    static const std::array<std::string_view, 4> kOrder = {"RADI", "MASK", "TEXR", "END "};
    const bool optional = section.optional();
    if (!optional && next_required < kOrder.size() && tag != kOrder[next_required] &&
        std::find(kOrder.begin(), kOrder.end(), tag) != kOrder.end()) {
      throw FileError(src, fmt::format("section \"{}\" at offset {} is out of order (expected \"{}\")", tag,
                                       at, kOrder[next_required]));
    }
    if (!optional) ++next_required;
    if (tag == "END ") break;
    if (tag == "RADI") {
      expect(seen_radi, std::uint64_t(n) * 4);
      radi = data;
    } else if (tag == "MASK") {
      expect(seen_mask, n);
      for (std::size_t i = 0; i < n; ++i) {
        if (data[i] > 1)
          throw FileError(src, fmt::format("mask value {} at cell {} is neither 0 nor 1", data[i], i));
      }
      // Applied with the radii below, once both are known.
      if (radi == nullptr) {
        // MASK before RADI is not the order this format writes.
        throw FileError(src, "section \"MASK\" comes before \"RADI\"");
      }
      for (std::size_t i = 0; i < n; ++i) {
        const int iu = int(i % std::size_t(g.n_angle())), iv = int(i / std::size_t(g.n_angle()));
        if (data[i] == 0) continue;
        const float r = detail::get_f32le(radi + 4 * i);
        if (!std::isfinite(r) || r < 0.0f) {
          throw FileError(
              src, fmt::format(
                       "cell ({}, {}) is marked valid but its radius {} is not a finite, non-negative number",
                       iu, iv, r));
        }
        g.set_radius(iu, iv, r);
      }
    } else if (tag == "TEXR") {
      expect(seen_texr, std::uint64_t(n) * 3);
      auto tex = g.texels();
      for (std::size_t i = 0; i < n; ++i) tex[i] = Rgb8{data[3 * i], data[3 * i + 1], data[3 * i + 2]};
    } else if (optional) {
      continue;  // optional section from a later writer: skipped
    } else {
      throw FileError(src, fmt::format("unknown required section \"{}\" at offset {}", tag, at));
    }
  }
  if (!seen_radi || !seen_mask || !seen_texr) {
    throw FileError(src, fmt::format("incomplete: missing section{}{}{}", seen_radi ? "" : " RADI",
                                     seen_mask ? "" : " MASK", seen_texr ? "" : " TEXR"));
  }
  in.expect_end();
  return g;
}

void save_scan(const ScanGrid& grid, const std::filesystem::path& path) {
  atomic_write_file(path, encode_scan(grid));
}

ScanGrid load_scan(const std::filesystem::path& path) {
  return decode_scan(read_file_bytes(path, kMaxFileBytes), path);
}

}  // namespace scanmesh
