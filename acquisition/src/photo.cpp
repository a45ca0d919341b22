#include "scanmesh/acquisition/photo.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>

#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::acquisition {

namespace {

struct Size {
  long long width = 0, height = 0;
};

std::uint32_t be(std::span<const std::uint8_t> b, std::size_t at, int bytes) {
  std::uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | b[at + std::size_t(i)];
  return v;
}

/// The image size from a PNG's IHDR or a JPEG's start-of-frame, so that a hostile header cannot make the
/// decoder allocate what the file's size does not justify. None when the file is neither.
std::optional<Size> header_size(std::span<const std::uint8_t> b) {
  static constexpr std::uint8_t png[8] = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};
  if (b.size() >= 24 && std::equal(png, png + 8, b.begin())) return Size{be(b, 16, 4), be(b, 20, 4)};
  if (b.size() < 4 || b[0] != 0xff || b[1] != 0xd8) return std::nullopt;
  std::size_t at = 2;
  while (at + 4 <= b.size()) {
    if (b[at] != 0xff) return std::nullopt;
    const std::uint8_t marker = b[at + 1];
    if (marker == 0xff) {  // fill byte
      ++at;
      continue;
    }
    const std::size_t length = be(b, at + 2, 2);
    const bool start_of_frame =
        marker >= 0xc0 && marker <= 0xcf && marker != 0xc4 && marker != 0xc8 && marker != 0xcc;
    if (start_of_frame) {
      if (at + 9 > b.size()) return std::nullopt;
      return Size{be(b, at + 7, 2), be(b, at + 5, 2)};
    }
    if (length < 2) return std::nullopt;
    at += 2 + length;
  }
  return std::nullopt;
}

}  // namespace

Image load_photo(const std::filesystem::path& path) {
  // A 64-megapixel JPEG is far smaller than this; a larger file is not a photo of this kind.
  return decode_photo(read_file_bytes(path, 256ULL << 20), path);
}

Image decode_photo(std::span<const std::uint8_t> bytes, const std::filesystem::path& path) {
  if (bytes.size() > (256ULL << 20)) throw FileError(path, "is larger than 256 MiB: not a photo");
  const std::optional<Size> size = header_size(bytes);
  if (!size) throw FileError(path, "not a PNG or JPEG photo");
  if (size->width <= 0 || size->height <= 0)
    throw FileError(path, fmt::format("its header gives an empty size {} x {}", size->width, size->height));
  // Each side first: two sides of up to 2^32 - 1 each would overflow their product.
  if (size->width > max_photo_pixels || size->height > max_photo_pixels ||
      size->width * size->height > max_photo_pixels)
    throw FileError(path, fmt::format("{} x {} pixels is more than the {} megapixels a photo may have",
                                      size->width, size->height, max_photo_pixels >> 20));
  cv::Mat decoded;
  try {
    const cv::Mat encoded(1, int(bytes.size()), CV_8UC1, const_cast<std::uint8_t*>(bytes.data()));
    decoded = cv::imdecode(encoded, cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) {
    throw FileError(path, fmt::format("cannot be decoded ({})", e.msg));
  }
  if (decoded.empty() || decoded.type() != CV_8UC3) throw FileError(path, "cannot be decoded as an image");
  Image image(decoded.cols, decoded.rows);
  for (int y = 0; y < decoded.rows; ++y) {
    const auto* row = decoded.ptr<cv::Vec3b>(y);
    for (int x = 0; x < decoded.cols; ++x) image.at(x, y) = {row[x][2], row[x][1], row[x][0]};
  }
  return image;
}

std::vector<std::filesystem::path> list_photos(const std::filesystem::path& dir, std::size_t max_files) {
  std::error_code ec;
  if (!std::filesystem::exists(dir, ec)) throw FileError(dir, "does not exist");
  if (!std::filesystem::is_directory(dir, ec)) throw FileError(dir, "is not a folder");
  std::vector<std::filesystem::path> photos;
  std::filesystem::directory_iterator it(dir, ec);
  if (ec) throw FileError(dir, fmt::format("cannot be listed: {}", ec.message()));
  for (const auto& entry : it) {
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg") continue;
    // Hidden files are not photos: a desktop's metadata ("._left01.jpg") or an editor's leftovers.
    if (entry.path().filename().string().starts_with('.')) continue;
    if (!entry.is_regular_file(ec)) continue;
    photos.push_back(entry.path());
    if (photos.size() > max_files)
      throw FileError(dir,
                      fmt::format("holds more than {} photos; calibrate from a folder of fewer", max_files));
  }
  std::sort(photos.begin(), photos.end());
  return photos;
}

}  // namespace scanmesh::acquisition
