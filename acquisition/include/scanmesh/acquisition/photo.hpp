#pragma once
// Photographs from disk (PNG or JPEG, decoded by OpenCV): the images an operator brings to `peaks` and to
// the intrinsics calibration.
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "scanmesh/base/image.hpp"

namespace scanmesh::acquisition {

/// The largest photo accepted: 64 megapixels (a 9000 x 7000 camera), checked in the file's header before
/// any pixel is decoded.
inline constexpr long long max_photo_pixels = 64LL << 20;

/// Decodes a PNG or JPEG photo (grey or colour) into RGB. Throws FileError naming the file and what is
/// wrong with it: missing, too large, not PNG or JPEG, or not decodable.
Image load_photo(const std::filesystem::path& path);
/// The same from the file's bytes (an upload); `source` names it in errors.
Image decode_photo(std::span<const std::uint8_t> bytes, const std::filesystem::path& source);

/// The PNG and JPEG files directly in `dir`, in name order. Throws FileError when `dir` is not a readable
/// folder or holds more than `max_files` photos.
std::vector<std::filesystem::path> list_photos(const std::filesystem::path& dir, std::size_t max_files = 500);

}  // namespace scanmesh::acquisition
