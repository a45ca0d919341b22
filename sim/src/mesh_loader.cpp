// OBJ and PLY loading for figures. Both parsers read from memory, check every count against the bytes that
// are left before allocating, and report every problem as a FileError naming the place it was found.
#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>

#include <fmt/format.h>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/image.hpp"
#include "scanmesh/sim/figure.hpp"

namespace scanmesh::sim {
namespace {

constexpr std::uintmax_t kMaxFileBytes = 4ull << 30;
constexpr std::size_t kMaxPolygonVertices = 1u << 20;
constexpr Rgb8 kUncoloured{200, 200, 200};  // a vertex without colour in a mesh that has some

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// Whitespace-separated tokens of one line.
std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_space(line[i])) ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

std::optional<double> to_double(std::string_view s) {
  double value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || end != s.data() + s.size()) return std::nullopt;
  return value;
}

std::optional<long long> to_integer(std::string_view s) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  long long value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec != std::errc() || end != s.data() + s.size() || s.empty()) return std::nullopt;
  return value;
}

std::uint8_t unit_to_byte(double x) { return std::uint8_t(std::lround(std::clamp(x, 0.0, 1.0) * 255.0)); }

std::vector<std::uint8_t> read_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw FileError(path, ec ? "cannot read: " + ec.message() : "cannot read: not a regular file");
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw FileError(path, "cannot read: " + ec.message());
  if (size > kMaxFileBytes)
    throw FileError(path, fmt::format("file of {} bytes is larger than the 4 GiB limit", size));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, "cannot open for reading");
  std::vector<std::uint8_t> bytes(size);
  in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(size));
  if (std::size_t(in.gcount()) != size) throw FileError(path, "read failed before the end of the file");
  return bytes;
}

// ---------------------------------------------------------------------------------------------------------
// OBJ

struct Material {
  std::filesystem::path texture;  // empty: none
};

// Materials of an MTL file; only map_Kd matters to a figure.
std::map<std::string, Material> parse_mtl(const std::filesystem::path& path) {
  const auto bytes = read_file(path);
  const std::string_view text(reinterpret_cast<const char*>(bytes.data()), bytes.size());
  std::map<std::string, Material> materials;
  Material* current = nullptr;
  std::size_t line_no = 0, pos = 0;
  while (pos <= text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (const auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    const auto tok = split(line);
    if (tok.empty()) continue;
    if (tok[0] == "newmtl") {
      if (tok.size() < 2) throw FileError(path, fmt::format("line {}: newmtl without a name", line_no));
      current = &materials[std::string(tok[1])];
    } else if (tok[0] == "map_Kd") {
      if (!current) throw FileError(path, fmt::format("line {}: map_Kd before any newmtl", line_no));
      if (tok.size() < 2) throw FileError(path, fmt::format("line {}: map_Kd without a file name", line_no));
      current->texture = path.parent_path() / std::string(tok.back());  // options (-s, -o ...) come first
    }
  }
  return materials;
}

class ObjParser {
 public:
  ObjParser(const std::filesystem::path& source, const std::filesystem::path& base_dir)
      : source_(source), base_dir_(base_dir) {}

  FigureMesh parse(std::string_view text) {
    std::size_t pos = 0;
    while (pos < text.size()) {
      const std::size_t end = std::min(text.find('\n', pos), text.size());
      std::string_view line = text.substr(pos, end - pos);
      pos = end + 1;
      ++line_no_;
      if (const auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
      statement(split(line));
    }
    return finish();
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    throw FileError(source_, fmt::format("line {}: {}", line_no_, problem));
  }

  double number(std::string_view token, const char* what) const {
    const auto value = to_double(token);
    if (!value) fail(fmt::format("{} '{}' is not a number", what, token));
    if (!std::isfinite(*value)) fail(fmt::format("{} '{}' is not finite", what, token));
    return *value;
  }

  // A 1-based (or negative, relative) index into a list of `count` elements.
  std::uint32_t index(std::string_view token, std::size_t count, const char* what) const {
    const auto i = to_integer(token);
    if (!i) fail(fmt::format("{} index '{}' is not an integer", what, token));
    const long long n = static_cast<long long>(count);
    long long resolved = *i > 0 ? *i - 1 : n + *i;
    if (*i == 0 || resolved < 0 || resolved >= n) {
      fail(fmt::format("{} index {} is out of range (there are {} so far)", what, *i, count));
    }
    return std::uint32_t(resolved);
  }

  void statement(const std::vector<std::string_view>& tok) {
    if (tok.empty()) return;
    const std::string_view kind = tok[0];
    if (kind == "v") {
      if (tok.size() != 4 && tok.size() != 5 && tok.size() != 7) {
        fail(fmt::format("'v' needs x y z, x y z w or x y z r g b, got {} values", tok.size() - 1));
      }
      if (vertices_.size() >= kMaxMeshVertices) fail(fmt::format("more than {} vertices", kMaxMeshVertices));
      vertices_.emplace_back(float(number(tok[1], "coordinate")), float(number(tok[2], "coordinate")),
                             float(number(tok[3], "coordinate")));
      if (!vertices_.back().allFinite()) fail("coordinate does not fit a float");
      if (tok.size() == 5) number(tok[4], "weight");
      if (tok.size() == 7) {
        colors_.resize(vertices_.size() - 1, kUncoloured);
        colors_.push_back({unit_to_byte(number(tok[4], "colour")), unit_to_byte(number(tok[5], "colour")),
                           unit_to_byte(number(tok[6], "colour"))});
      } else if (!colors_.empty()) {
        colors_.resize(vertices_.size(), kUncoloured);
      }
    } else if (kind == "vt") {
      if (tok.size() < 2 || tok.size() > 4) fail("'vt' needs u [v [w]]");
      if (uvs_.size() >= kMaxMeshVertices)
        fail(fmt::format("more than {} texture coordinates", kMaxMeshVertices));
      const double u = number(tok[1], "texture coordinate");
      const double v = tok.size() > 2 ? number(tok[2], "texture coordinate") : 0.0;
      if (tok.size() > 3) number(tok[3], "texture coordinate");
      uvs_.emplace_back(float(u), float(v));
    } else if (kind == "vn") {
      if (tok.size() != 4) fail("'vn' needs x y z");
      for (int i = 1; i < 4; ++i) number(tok[i], "normal");
      if (++normal_count_ > kMaxMeshVertices) fail(fmt::format("more than {} normals", kMaxMeshVertices));
    } else if (kind == "f") {
      face(tok);
    } else if (kind == "mtllib") {
      if (tok.size() < 2) fail("'mtllib' without a file name");
      for (std::size_t i = 1; i < tok.size(); ++i) {
        try {
          for (auto& [name, m] : parse_mtl(base_dir_ / std::string(tok[i]))) materials_[name] = m;
        } catch (const FileError& e) {
          fail(fmt::format("material library '{}': {}", tok[i], e.what()));
        }
      }
    } else if (kind == "usemtl") {
      if (tok.size() < 2) fail("'usemtl' without a name");
      const auto it = materials_.find(std::string(tok[1]));
      if (it == materials_.end()) fail(fmt::format("material '{}' is not defined by any mtllib", tok[1]));
      use_texture(it->second.texture);
    } else if (kind == "o" || kind == "g" || kind == "s" || kind == "l" || kind == "p" || kind == "vp" ||
               kind == "cstype" || kind == "deg" || kind == "curv" || kind == "curv2" || kind == "surf" ||
               kind == "parm" || kind == "end" || kind == "mg" || kind == "lod" || kind == "usemap" ||
               kind == "maplib" || kind == "shadow_obj" || kind == "trace_obj" || kind == "bevel" ||
               kind == "c_interp" || kind == "d_interp") {
      // Grouping, smoothing, lines, points and free-form geometry do not change the figure.
    } else {
      fail(fmt::format("unknown statement '{}'", kind.substr(0, 32)));
    }
  }

  void use_texture(const std::filesystem::path& texture) {
    current_textured_ = !texture.empty();
    if (texture.empty()) return;
    if (texture_path_.empty()) {
      std::string ext = texture.extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(),
                     [](unsigned char c) { return char(std::tolower(c)); });
      if (ext != ".png") {
        fail(fmt::format("texture '{}': only PNG textures are supported (convert it to PNG)",
                         texture.string()));
      }
      try {
        texture_ = read_png(texture);
      } catch (const FileError& e) {
        fail(fmt::format("texture: {}", e.what()));
      }
      texture_path_ = texture;
    } else if (texture != texture_path_) {
      fail(fmt::format("a second texture '{}': a figure has one texture image", texture.string()));
    }
  }

  void face(const std::vector<std::string_view>& tok) {
    const std::size_t n = tok.size() - 1;
    if (n < 3) fail(fmt::format("a face needs at least 3 vertices, got {}", n));
    if (n > kMaxPolygonVertices) fail("a face with too many vertices");
    if (triangles_.size() + (n - 2) > kMaxMeshTriangles)
      fail(fmt::format("more than {} triangles", kMaxMeshTriangles));
    std::vector<std::uint32_t> v(n);
    std::vector<std::optional<std::uint32_t>> vt(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::string_view ref = tok[i + 1];
      const auto s1 = ref.find('/');
      v[i] = index(ref.substr(0, s1), vertices_.size(), "vertex");
      if (s1 == std::string_view::npos) continue;
      const std::string_view rest = ref.substr(s1 + 1);
      const auto s2 = rest.find('/');
      const std::string_view t = rest.substr(0, s2);
      if (!t.empty()) vt[i] = index(t, uvs_.size(), "texture coordinate");
      if (s2 != std::string_view::npos) {
        const std::string_view nrm = rest.substr(s2 + 1);
        if (nrm.empty() || nrm.find('/') != std::string_view::npos)
          fail(fmt::format("malformed vertex reference '{}'", ref));
        index(nrm, normal_count_, "normal");
      } else if (t.empty()) {
        fail(fmt::format("malformed vertex reference '{}'", ref));
      }
    }
    if (current_textured_) {
      for (const auto& t : vt) {
        if (!t) fail("a face of a textured material has a vertex without texture coordinates");
      }
    }
    for (std::size_t i = 1; i + 1 < n; ++i) {
      triangles_.push_back({v[0], v[i], v[i + 1]});
      textured_.push_back(current_textured_);
      if (current_textured_) {
        corner_uvs_.push_back(uvs_[*vt[0]]);
        corner_uvs_.push_back(uvs_[*vt[i]]);
        corner_uvs_.push_back(uvs_[*vt[i + 1]]);
      }
    }
  }

  FigureMesh finish() {
    FigureMesh mesh;
    mesh.name = source_.stem().string();
    const bool all = std::all_of(textured_.begin(), textured_.end(), [](bool b) { return b; });
    const bool none = std::none_of(textured_.begin(), textured_.end(), [](bool b) { return b; });
    if (!all && !none) {
      throw FileError(
          source_, "some faces use the texture and some do not; a figure is textured all over or not at all");
    }
    if (!none) {
      mesh.corner_uvs = std::move(corner_uvs_);
      mesh.texture = std::move(texture_);
    }
    if (!colors_.empty()) colors_.resize(vertices_.size(), kUncoloured);
    mesh.vertices = std::move(vertices_);
    mesh.triangles = std::move(triangles_);
    mesh.vertex_colors = std::move(colors_);
    return mesh;
  }

  std::filesystem::path source_, base_dir_;
  std::size_t line_no_ = 0;
  std::vector<Eigen::Vector3f> vertices_;
  std::vector<Rgb8> colors_;
  std::vector<Eigen::Vector2f> uvs_;
  std::size_t normal_count_ = 0;
  std::vector<std::array<std::uint32_t, 3>> triangles_;
  std::vector<bool> textured_;
  std::vector<Eigen::Vector2f> corner_uvs_;
  std::map<std::string, Material> materials_;
  bool current_textured_ = false;
  std::filesystem::path texture_path_;
  Image texture_;
};

// ---------------------------------------------------------------------------------------------------------
// PLY

enum class PlyType { Int8, Uint8, Int16, Uint16, Int32, Uint32, Float32, Float64 };

std::optional<PlyType> ply_type(std::string_view name) {
  if (name == "char" || name == "int8") return PlyType::Int8;
  if (name == "uchar" || name == "uint8") return PlyType::Uint8;
  if (name == "short" || name == "int16") return PlyType::Int16;
  if (name == "ushort" || name == "uint16") return PlyType::Uint16;
  if (name == "int" || name == "int32") return PlyType::Int32;
  if (name == "uint" || name == "uint32") return PlyType::Uint32;
  if (name == "float" || name == "float32") return PlyType::Float32;
  if (name == "double" || name == "float64") return PlyType::Float64;
  return std::nullopt;
}

std::size_t type_size(PlyType t) {
  switch (t) {
    case PlyType::Int8:
    case PlyType::Uint8:
      return 1;
    case PlyType::Int16:
    case PlyType::Uint16:
      return 2;
    case PlyType::Int32:
    case PlyType::Uint32:
    case PlyType::Float32:
      return 4;
    case PlyType::Float64:
      return 8;
  }
  return 1;
}

bool is_integer(PlyType t) { return t != PlyType::Float32 && t != PlyType::Float64; }

struct PlyProperty {
  std::string name;
  bool is_list = false;
  PlyType count_type = PlyType::Uint8;
  PlyType type = PlyType::Float32;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  std::size_t min_binary_size() const {
    std::size_t s = 0;
    for (const auto& p : properties) s += p.is_list ? type_size(p.count_type) : type_size(p.type);
    return s;
  }
};

enum class PlyFormat { Ascii, BinaryLE, BinaryBE };

class PlyParser {
 public:
  PlyParser(std::span<const std::uint8_t> bytes, const std::filesystem::path& source)
      : bytes_(bytes), source_(source) {}

  FigureMesh parse() {
    header();
    FigureMesh mesh;
    mesh.name = source_.stem().string();
    std::uint64_t vertex_count = 0;
    for (const auto& e : elements_) {
      if (e.name == "vertex") vertex_count = e.count;
    }
    for (const auto& e : elements_) {
      if (e.name == "vertex") {
        read_vertices(e, mesh);
      } else if (e.name == "face") {
        read_faces(e, mesh, vertex_count);
      } else {
        for (std::uint64_t i = 0; i < e.count; ++i) {
          element_ = &e;
          item_ = i;
          for (const auto& p : e.properties) skip_property(p);
        }
      }
    }
    if (format_ != PlyFormat::Ascii && pos_ != bytes_.size()) {
      throw FileError(source_,
                      fmt::format("{} bytes after the last element (offset {})", bytes_.size() - pos_, pos_));
    }
    if (format_ == PlyFormat::Ascii) {
      skip_space();
      if (pos_ != bytes_.size()) fail("more values than the header declares");
    }
    return mesh;
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    if (element_) {
      if (format_ == PlyFormat::Ascii) {
        throw FileError(source_,
                        fmt::format("element '{}' {} (line {}): {}", element_->name, item_, line_, problem));
      }
      throw FileError(
          source_, fmt::format("element '{}' {} (byte offset {}): {}", element_->name, item_, pos_, problem));
    }
    throw FileError(source_, fmt::format("header line {}: {}", line_, problem));
  }

  void header() {
    std::size_t p = 0;
    const auto next_line = [&]() -> std::optional<std::string_view> {
      if (p >= bytes_.size()) return std::nullopt;
      const auto* begin = reinterpret_cast<const char*>(bytes_.data()) + p;
      const auto* nl = static_cast<const char*>(std::memchr(begin, '\n', bytes_.size() - p));
      if (!nl) return std::nullopt;
      std::string_view line(begin, std::size_t(nl - begin));
      p += line.size() + 1;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      ++line_;
      return line;
    };
    auto first = next_line();
    if (!first || *first != "ply") fail("not a PLY file (it must start with a line 'ply')");
    bool have_format = false;
    while (true) {
      if (p > 1u << 20) fail("header longer than 1 MiB");
      const auto line = next_line();
      if (!line) fail("the header has no end_header line");
      const auto tok = split(*line);
      if (tok.empty()) continue;
      if (tok[0] == "end_header") break;
      if (tok[0] == "comment" || tok[0] == "obj_info") continue;
      if (tok[0] == "format") {
        if (tok.size() != 3) fail("format line needs a format and a version");
        if (tok[1] == "ascii") {
          format_ = PlyFormat::Ascii;
        } else if (tok[1] == "binary_little_endian") {
          format_ = PlyFormat::BinaryLE;
        } else if (tok[1] == "binary_big_endian") {
          format_ = PlyFormat::BinaryBE;
        } else {
          fail(fmt::format("unknown format '{}' (ascii, binary_little_endian or binary_big_endian)",
                           tok[1].substr(0, 40)));
        }
        if (tok[2] != "1.0") fail(fmt::format("unsupported version '{}' (only 1.0)", tok[2].substr(0, 40)));
        have_format = true;
      } else if (tok[0] == "element") {
        if (tok.size() != 3) fail("element line needs a name and a count");
        const auto count = to_integer(tok[2]);
        if (!count || *count < 0)
          fail(fmt::format("element count '{}' is not a non-negative integer", tok[2].substr(0, 40)));
        for (const auto& e : elements_) {
          if (e.name == tok[1]) fail(fmt::format("element '{}' declared twice", tok[1]));
        }
        elements_.push_back({std::string(tok[1]), std::uint64_t(*count), {}});
      } else if (tok[0] == "property") {
        if (elements_.empty()) fail("property before any element");
        PlyProperty prop;
        if (tok.size() == 5 && tok[1] == "list") {
          const auto ct = ply_type(tok[2]), it = ply_type(tok[3]);
          if (!ct || !it)
            fail(fmt::format("unknown list types '{} {}'", tok[2].substr(0, 20), tok[3].substr(0, 20)));
          if (!is_integer(*ct)) fail("a list count must have an integer type");
          prop = {std::string(tok[4]), true, *ct, *it};
        } else if (tok.size() == 3) {
          const auto t = ply_type(tok[1]);
          if (!t) fail(fmt::format("unknown property type '{}'", tok[1].substr(0, 40)));
          prop = {std::string(tok[2]), false, PlyType::Uint8, *t};
        } else {
          fail("malformed property line");
        }
        elements_.back().properties.push_back(std::move(prop));
      } else {
        fail(fmt::format("unknown header line '{}'", line->substr(0, 40)));
      }
    }
    if (!have_format) fail("the header has no format line");
    pos_ = p;
    // Every element needs at least its fixed bytes (binary) or one character and a separator per value
    // (ascii): a count the rest of the file cannot hold is an error before anything is allocated.
    std::uint64_t need = 0;
    const std::uint64_t left = bytes_.size() - pos_;
    for (const auto& e : elements_) {
      const std::uint64_t each = format_ == PlyFormat::Ascii
                                     ? 2 * std::max<std::size_t>(e.properties.size(), 1)
                                     : std::max<std::size_t>(e.min_binary_size(), 1);
      if (e.count > (left + 1) / each || (need += e.count * each) > left + 1) {
        fail(fmt::format("element '{}' count {} is larger than the file can hold ({} bytes after the header)",
                         e.name, e.count, left));
      }
    }
  }

  // --- values

  void need_bytes(std::size_t n) {
    if (bytes_.size() - pos_ < n)
      fail(fmt::format("the file ends early (truncated): {} more bytes needed", n));
  }

  double binary_value(PlyType t) {
    const std::size_t n = type_size(t);
    need_bytes(n);
    std::uint8_t b[8];
    std::memcpy(b, bytes_.data() + pos_, n);
    pos_ += n;
    const bool swap = (format_ == PlyFormat::BinaryBE) != (std::endian::native == std::endian::big);
    if (swap) std::reverse(b, b + n);
    switch (t) {
      case PlyType::Int8:
        return double(std::int8_t(b[0]));
      case PlyType::Uint8:
        return double(b[0]);
      case PlyType::Int16: {
        std::int16_t v;
        std::memcpy(&v, b, 2);
        return v;
      }
      case PlyType::Uint16: {
        std::uint16_t v;
        std::memcpy(&v, b, 2);
        return v;
      }
      case PlyType::Int32: {
        std::int32_t v;
        std::memcpy(&v, b, 4);
        return v;
      }
      case PlyType::Uint32: {
        std::uint32_t v;
        std::memcpy(&v, b, 4);
        return v;
      }
      case PlyType::Float32: {
        float v;
        std::memcpy(&v, b, 4);
        return v;
      }
      case PlyType::Float64: {
        double v;
        std::memcpy(&v, b, 8);
        return v;
      }
    }
    return 0;
  }

  void skip_space() {
    while (pos_ < bytes_.size() && (is_space(char(bytes_[pos_])) || bytes_[pos_] == '\n')) {
      if (bytes_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }

  double ascii_value(PlyType t) {
    skip_space();
    const std::size_t start = pos_;
    while (pos_ < bytes_.size() && !is_space(char(bytes_[pos_])) && bytes_[pos_] != '\n') ++pos_;
    if (pos_ == start) fail("the file ends early (truncated): a value is missing");
    const std::string_view token(reinterpret_cast<const char*>(bytes_.data()) + start, pos_ - start);
    if (is_integer(t)) {
      const auto v = to_integer(token);
      if (!v) fail(fmt::format("'{}' is not an integer", token.substr(0, 40)));
      return double(*v);
    }
    const auto v = to_double(token);
    if (!v) fail(fmt::format("'{}' is not a number", token.substr(0, 40)));
    return *v;
  }

  double value(PlyType t) { return format_ == PlyFormat::Ascii ? ascii_value(t) : binary_value(t); }

  std::uint64_t list_count(const PlyProperty& p) {
    const double c = value(p.count_type);
    if (c < 0) fail(fmt::format("list '{}' has a negative count", p.name));
    const auto n = std::uint64_t(c);
    if (format_ != PlyFormat::Ascii && n > (bytes_.size() - pos_) / type_size(p.type)) {
      fail(fmt::format("list '{}' of {} values runs past the end of the file (truncated)", p.name, n));
    }
    if (format_ == PlyFormat::Ascii && n > bytes_.size() - pos_) {
      fail(fmt::format("list '{}' of {} values is longer than the rest of the file", p.name, n));
    }
    return n;
  }

  void skip_property(const PlyProperty& p) {
    if (!p.is_list) {
      value(p.type);
      return;
    }
    const std::uint64_t n = list_count(p);
    if (format_ != PlyFormat::Ascii) {
      pos_ += std::size_t(n) * type_size(p.type);
    } else {
      for (std::uint64_t i = 0; i < n; ++i) value(p.type);
    }
  }

  // --- elements

  void read_vertices(const PlyElement& e, FigureMesh& mesh) {
    element_ = &e;
    if (e.count > kMaxMeshVertices)
      fail(fmt::format("{} vertices, more than the limit of {}", e.count, kMaxMeshVertices));
    int xyz[3] = {-1, -1, -1}, rgb[3] = {-1, -1, -1};
    bool rgb_unit = false;
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const auto& p = e.properties[i];
      const int slot = p.name == "x" ? 0 : p.name == "y" ? 1 : p.name == "z" ? 2 : -1;
      const int cslot = (p.name == "red" || p.name == "r")     ? 0
                        : (p.name == "green" || p.name == "g") ? 1
                        : (p.name == "blue" || p.name == "b")  ? 2
                                                               : -1;
      if ((slot >= 0 || cslot >= 0) && p.is_list)
        fail(fmt::format("vertex property '{}' must not be a list", p.name));
      if (slot >= 0) xyz[slot] = int(i);
      if (cslot >= 0) {
        rgb[cslot] = int(i);
        rgb_unit = !is_integer(p.type);
      }
    }
    if (xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0) fail("vertex element needs properties x, y and z");
    const bool has_color = rgb[0] >= 0 && rgb[1] >= 0 && rgb[2] >= 0;
    mesh.vertices.reserve(std::size_t(e.count));
    if (has_color) mesh.vertex_colors.reserve(std::size_t(e.count));
    std::vector<double> values(e.properties.size());
    for (std::uint64_t i = 0; i < e.count; ++i) {
      item_ = i;
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        if (e.properties[k].is_list) {
          skip_property(e.properties[k]);
        } else {
          values[k] = value(e.properties[k].type);
        }
      }
      const Eigen::Vector3f v{static_cast<float>(values[xyz[0]]), static_cast<float>(values[xyz[1]]),
                              static_cast<float>(values[xyz[2]])};
      if (!v.allFinite()) fail("coordinate is not finite (NaN or infinity)");
      mesh.vertices.push_back(v);
      if (has_color) {
        Rgb8 c;
        std::uint8_t* out[3] = {&c.r, &c.g, &c.b};
        for (int k = 0; k < 3; ++k) {
          const double x = values[rgb[k]];
          if (!std::isfinite(x)) fail("colour is not finite");
          *out[k] = rgb_unit ? unit_to_byte(x) : std::uint8_t(std::clamp(x, 0.0, 255.0));
        }
        mesh.vertex_colors.push_back(c);
      }
    }
  }

  void read_faces(const PlyElement& e, FigureMesh& mesh, std::uint64_t vertex_count) {
    element_ = &e;
    if (e.count > kMaxMeshTriangles)
      fail(fmt::format("{} faces, more than the limit of {}", e.count, kMaxMeshTriangles));
    int list = -1;
    for (std::size_t i = 0; i < e.properties.size(); ++i) {
      const auto& p = e.properties[i];
      if (p.name == "vertex_indices" || p.name == "vertex_index") {
        if (!p.is_list) fail(fmt::format("face property '{}' must be a list", p.name));
        if (!is_integer(p.type)) fail(fmt::format("face property '{}' must have an integer type", p.name));
        list = int(i);
      }
    }
    if (list < 0) fail("face element needs a list property vertex_indices");
    mesh.triangles.reserve(std::size_t(e.count));
    std::vector<std::uint32_t> poly;
    for (std::uint64_t i = 0; i < e.count; ++i) {
      item_ = i;
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const auto& p = e.properties[k];
        if (int(k) != list) {
          skip_property(p);
          continue;
        }
        const std::uint64_t n = list_count(p);
        if (n < 3) fail(fmt::format("a face needs at least 3 vertices, got {}", n));
        if (n > kMaxPolygonVertices) fail(fmt::format("a face of {} vertices is too large", n));
        poly.clear();
        for (std::uint64_t j = 0; j < n; ++j) {
          const double idx = value(p.type);
          if (idx < 0 || idx >= double(vertex_count)) {
            fail(fmt::format("vertex index {} is out of range (there are {} vertices)", idx, vertex_count));
          }
          poly.push_back(std::uint32_t(idx));
        }
        if (mesh.triangles.size() + (n - 2) > kMaxMeshTriangles) {
          fail(fmt::format("more than {} triangles", kMaxMeshTriangles));
        }
        for (std::size_t j = 1; j + 1 < poly.size(); ++j)
          mesh.triangles.push_back({poly[0], poly[j], poly[j + 1]});
      }
    }
  }

  std::span<const std::uint8_t> bytes_;
  std::filesystem::path source_;
  PlyFormat format_ = PlyFormat::Ascii;
  std::vector<PlyElement> elements_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
  const PlyElement* element_ = nullptr;
  std::uint64_t item_ = 0;
};

}  // namespace

FigureMesh parse_obj(std::string_view text, const std::filesystem::path& source,
                     const std::filesystem::path& base_dir) {
  return ObjParser(source, base_dir).parse(text);
}

FigureMesh parse_ply(std::span<const std::uint8_t> bytes, const std::filesystem::path& source) {
  return PlyParser(bytes, source).parse();
}

FigureMesh load_figure_mesh(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  const auto bytes = read_file(path);
  const bool looks_like_ply =
      bytes.size() >= 4 && std::memcmp(bytes.data(), "ply", 3) == 0 && (bytes[3] == '\n' || bytes[3] == '\r');
  if (ext == ".stl") return parse_stl(bytes, path);
  if (ext == ".ply" || (ext != ".obj" && looks_like_ply)) return parse_ply(bytes, path);
  if (ext == ".obj") {
    return parse_obj(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), path,
                     path.parent_path());
  }
  throw FileError(path, "unknown mesh format: expected a .obj, .ply or .stl file");
}

}  // namespace scanmesh::sim
