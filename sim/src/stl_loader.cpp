// STL (ASCII and binary) for figure meshes. Debian's mesh libraries that read STL (Assimp, VTK) would be a
// large dependency for a triangle soup of 50-byte records; this parser shares the OBJ and PLY loaders'
// limits and errors (file, line or byte offset, problem) and welds the soup into an indexed mesh.
#include <fmt/format.h>

#include <array>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string_view>
#include <unordered_map>
#include <utility>
#include <vector>

#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/figure.hpp"

namespace scanmesh::sim {
namespace {

constexpr std::size_t kHeaderBytes = 80, kRecordBytes = 50;

// Welds corners that are bit-identical, as STL writers repeat them.
class Welder {
 public:
  Welder(FigureMesh& mesh, std::filesystem::path source) : mesh_(mesh), source_(std::move(source)) {}
  std::uint32_t add(const Eigen::Vector3f& p) {
    const Key k{std::bit_cast<std::uint32_t>(p.x() == 0.0f ? 0.0f : p.x()),
                std::bit_cast<std::uint32_t>(p.y() == 0.0f ? 0.0f : p.y()),
                std::bit_cast<std::uint32_t>(p.z() == 0.0f ? 0.0f : p.z())};
    auto [it, fresh] = index_.try_emplace(k, std::uint32_t(mesh_.vertices.size()));
    if (fresh) {
      if (mesh_.vertices.size() == kMaxMeshVertices)
        throw FileError(source_, fmt::format("more than {} distinct vertices", kMaxMeshVertices));
      mesh_.vertices.push_back(p);
    }
    return it->second;
  }
  void triangle(const std::array<Eigen::Vector3f, 3>& c) {
    const std::array<std::uint32_t, 3> t{add(c[0]), add(c[1]), add(c[2])};
    // A triangle with two equal corners has no area and hides nothing from the sampler's rays.
    if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) mesh_.triangles.push_back(t);
  }

 private:
  using Key = std::array<std::uint32_t, 3>;
  struct Hash {
    std::size_t operator()(const Key& k) const {
      std::uint64_t h = 1469598103934665603ULL;
      for (std::uint32_t x : k) h = (h ^ x) * 1099511628211ULL;
      return std::size_t(h);
    }
  };
  FigureMesh& mesh_;
  std::filesystem::path source_;
  std::unordered_map<Key, std::uint32_t, Hash> index_;
};

float read_float_le(const std::uint8_t* p) {
  std::uint32_t u = 0;
  for (int i = 3; i >= 0; --i) u = (u << 8U) | p[i];
  return std::bit_cast<float>(u);
}

FigureMesh parse_binary(std::span<const std::uint8_t> bytes, const std::filesystem::path& source,
                        std::uint32_t count) {
  FigureMesh mesh;
  Welder weld(mesh, source);
  for (std::uint32_t t = 0; t < count; ++t) {
    const std::size_t at = kHeaderBytes + 4 + std::size_t(t) * kRecordBytes;
    std::array<Eigen::Vector3f, 3> c;
    for (int k = 0; k < 3; ++k) {
      const std::uint8_t* p = bytes.data() + at + 12 + 12 * std::size_t(k);  // after the normal
      c[std::size_t(k)] = Eigen::Vector3f(read_float_le(p), read_float_le(p + 4), read_float_le(p + 8));
      if (!c[std::size_t(k)].allFinite()) {
        throw FileError(source, fmt::format("triangle {} (byte {}): corner {} is not a finite number", t,
                                            at + 12 + 12 * std::size_t(k), k + 1));
      }
    }
    weld.triangle(c);
  }
  return mesh;
}

FigureMesh parse_ascii(std::string_view text, const std::filesystem::path& source) {
  FigureMesh mesh;
  Welder weld(mesh, source);
  std::size_t line_no = 0, pos = 0;
  std::array<Eigen::Vector3f, 3> corners;
  int corner = 0;
  bool started = false, in_facet = false, ended = false;
  auto fail = [&](const std::string& what) {
    throw FileError(source, fmt::format("line {}: {}", line_no, what));
  };
  while (pos < text.size()) {
    const std::size_t eol = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_no;
    std::vector<std::string_view> words;
    for (std::size_t i = 0; i < line.size();) {
      while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      const std::size_t j = i;
      while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
      if (i > j) words.push_back(line.substr(j, i - j));
      if (words.size() > 8) fail("too many words on one line");
    }
    if (words.empty()) continue;
    if (ended) fail(fmt::format("'{}' after endsolid", words[0]));
    const std::string_view w = words[0];
    if (!started) {
      if (w != "solid") fail("an ASCII STL file starts with 'solid'");
      started = true;
    } else if (w == "solid") {
      fail("a second 'solid'");
    } else if (w == "facet") {
      if (in_facet) fail("'facet' inside a facet");
      in_facet = true;
      corner = 0;
    } else if (w == "outer" || w == "endloop") {
      if (!in_facet) fail(fmt::format("'{}' outside a facet", w));
    } else if (w == "vertex") {
      if (!in_facet) fail("'vertex' outside a facet");
      if (corner == 3) fail("a facet with more than 3 vertices");
      if (words.size() != 4) fail("'vertex' takes three numbers");
      Eigen::Vector3f p;
      for (int k = 0; k < 3; ++k) {
        const std::string_view s = words[std::size_t(k) + 1];
        float x = 0;
        const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
        if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(x))
          fail(fmt::format("'{}' is not a finite number", s));
        p[k] = x;
      }
      corners[std::size_t(corner++)] = p;
    } else if (w == "endfacet") {
      if (!in_facet) fail("'endfacet' outside a facet");
      if (corner != 3) fail(fmt::format("a facet with {} vertices; STL facets have 3", corner));
      weld.triangle(corners);
      in_facet = false;
      if (mesh.triangles.size() > kMaxMeshTriangles)
        fail(fmt::format("more than {} triangles", kMaxMeshTriangles));
    } else if (w == "endsolid") {
      if (in_facet) fail("'endsolid' inside a facet");
      ended = true;
    } else {
      fail(fmt::format("unknown statement '{}'", w));
    }
  }
  if (in_facet) throw FileError(source, "the file ends inside a facet");
  if (!ended) throw FileError(source, "the file ends before 'endsolid'");
  return mesh;
}

}  // namespace

FigureMesh parse_stl(std::span<const std::uint8_t> bytes, const std::filesystem::path& source) {
  // Binary when the size is exactly that of the triangle count in the header, whatever the header says
  // (many binary writers begin it with "solid" too).
  if (bytes.size() >= kHeaderBytes + 4) {
    const std::uint8_t* c = bytes.data() + kHeaderBytes;
    const std::uint32_t count = std::uint32_t(c[0]) | (std::uint32_t(c[1]) << 8U) |
                                (std::uint32_t(c[2]) << 16U) | (std::uint32_t(c[3]) << 24U);
    if (bytes.size() == kHeaderBytes + 4 + std::size_t(count) * kRecordBytes) {
      if (count > kMaxMeshTriangles)
        throw FileError(source, fmt::format("{} triangles, more than the {} a figure may have", count,
                                            kMaxMeshTriangles));
      FigureMesh mesh = parse_binary(bytes, source, count);
      if (mesh.triangles.empty()) throw FileError(source, "no triangle with an area");
      return mesh;
    }
  }
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::size_t first = 0;
  while (first < text.size() && std::isspace(static_cast<unsigned char>(text[first]))) ++first;
  if (text.substr(first, 5) != "solid") {
    throw FileError(
        source, bytes.size() >= kHeaderBytes + 4
                    ? "neither ASCII STL (it does not start with 'solid') nor binary STL (its size is not "
                      "84 bytes plus 50 per triangle of its count)"
                    : "too short for binary STL and not ASCII STL (it does not start with 'solid')");
  }
  FigureMesh mesh = parse_ascii(text, source);
  if (mesh.triangles.empty()) throw FileError(source, "no triangle with an area");
  return mesh;
}

}  // namespace scanmesh::sim
