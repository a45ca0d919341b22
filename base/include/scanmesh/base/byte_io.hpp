#pragma once
// Little- and big-endian byte access for the binary formats, with bounds checked by the caller's cursor.
#include <bit>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

namespace scanmesh::detail {

inline void put_u32le(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(std::uint8_t(v >> (8 * i)));
}
inline void put_u64le(std::vector<std::uint8_t>& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(std::uint8_t(v >> (8 * i)));
}
inline std::uint32_t get_u32le(const std::uint8_t* p) {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 |
         std::uint32_t(p[3]) << 24;
}
inline std::uint64_t get_u64le(const std::uint8_t* p) {
  return std::uint64_t(get_u32le(p)) | std::uint64_t(get_u32le(p + 4)) << 32;
}
inline float get_f32le(const std::uint8_t* p) { return std::bit_cast<float>(get_u32le(p)); }
inline void put_f32le(std::uint8_t* p, float f) {
  const auto v = std::bit_cast<std::uint32_t>(f);
  for (int i = 0; i < 4; ++i) p[i] = std::uint8_t(v >> (8 * i));
}
inline void put_f64le(std::vector<std::uint8_t>& out, double d) {
  put_u64le(out, std::bit_cast<std::uint64_t>(d));
}
inline double get_f64le(const std::uint8_t* p) { return std::bit_cast<double>(get_u64le(p)); }
inline void put_i32le(std::vector<std::uint8_t>& out, std::int32_t v) { put_u32le(out, std::uint32_t(v)); }
inline std::int32_t get_i32le(const std::uint8_t* p) { return std::int32_t(get_u32le(p)); }

}  // namespace scanmesh::detail
