#include "scanmesh/app/acquisition_operations.hpp"

#include <fmt/format.h>

#include <cstdint>
#include <optional>

#include "output_paths.hpp"
#include "scanmesh/acquisition/photo.hpp"
#include "scanmesh/base/atomic_file.hpp"
#include "scanmesh/base/error.hpp"

namespace scanmesh::app {

namespace {

using detail::same_file;

/// The largest photo calibration takes: corner detection needs several times its size in memory.
constexpr long long max_calibration_pixels = 16LL << 20;

}  // namespace

PeaksResult find_photo_peaks(const PeaksRequest& request) {
  request.options.check();
  if (!request.overlay.empty() && (same_file(request.overlay, request.image) ||
                                   (!request.off.empty() && same_file(request.overlay, request.off))))
    throw ArgumentError(fmt::format("the picture {} would overwrite an input photo: give another -o",
                                    request.overlay.string()));
  const Image photo = acquisition::load_photo(request.image);
  PeaksResult result;
  result.image = request.image;
  result.width = photo.width;
  result.height = photo.height;
  result.estimator = request.options.estimator;
  bool grey = true;
  for (const Rgb8& p : photo.pixels) grey = grey && p.r == p.g && p.g == p.b;
  acquisition::LaserChannel channel = request.channel;
  if (channel == acquisition::LaserChannel::automatic) channel = acquisition::pick_channel(photo);
  result.channel = grey ? "grey" : std::string(acquisition::to_string(channel));
  const std::vector<std::uint8_t> on = acquisition::channel_plane(photo, channel);
  const auto on_view = acquisition::GreyView::of(on, photo.width, photo.height);
  std::vector<std::uint8_t> off;
  if (!request.off.empty()) {
    const Image off_photo = acquisition::load_photo(request.off);
    if (off_photo.width != photo.width || off_photo.height != photo.height)
      throw FileError(request.off,
                      fmt::format("is {} x {}, but the laser-on photo {} is {} x {}", off_photo.width,
                                  off_photo.height, request.image.string(), photo.width, photo.height));
    off = acquisition::channel_plane(off_photo, channel);
    result.off = request.off;
  }
  const auto off_view =
      off.empty() ? acquisition::GreyView{} : acquisition::GreyView::of(off, photo.width, photo.height);
  result.peaks = acquisition::find_peaks(on_view, off.empty() ? nullptr : &off_view, request.options);
  result.counts = acquisition::count_peaks(result.peaks);
  if (!request.overlay.empty()) {
    write_png(acquisition::peaks_overlay(photo, result.peaks), request.overlay);
    result.overlay = request.overlay;
  }
  return result;
}

IntrinsicsResult calibrate_intrinsics_from_photos(const IntrinsicsRequest& request, Progress* progress) {
  const std::vector<std::filesystem::path> files = acquisition::list_photos(request.images);
  if (files.empty()) throw FileError(request.images, "holds no PNG or JPEG photos");
  // What is written goes beside the photos, never over or among them: a file there would be taken for a
  // photo by the next run.
  for (const auto* out : {&request.output, &request.picture}) {
    if (out->empty()) continue;
    const std::filesystem::path target = save_target(*out);  // where a link leads is what is written
    const std::filesystem::path folder =
        target.has_parent_path() ? target.parent_path() : std::filesystem::path(".");
    if (same_file(folder, request.images))
      throw ArgumentError(fmt::format("{} is in the photo folder {}: write the calibration outside it",
                                      out->string(), request.images.string()));
  }
  if (!request.output.empty() && !request.picture.empty() && same_file(request.output, request.picture))
    throw ArgumentError(
        fmt::format("the calibration file and the picture are both {}", request.output.string()));
  std::vector<acquisition::NamedPhoto> photos;
  {
    auto stage = progress != nullptr ? std::optional(progress->stage("read photos", 1, 2)) : std::nullopt;
    for (std::size_t i = 0; i < files.size(); ++i) {
      if (progress != nullptr)
        progress->advance(double(i) / double(files.size()), files[i].filename().string());
      Image image = acquisition::load_photo(files[i]);
      if (std::int64_t(image.width) * image.height > max_calibration_pixels)
        throw FileError(files[i],
                        fmt::format("is {} x {}: calibrate from photos of at most {} megapixels (scale "
                                    "them down; the corners are found as well)",
                                    image.width, image.height, max_calibration_pixels >> 20));
      if (!photos.empty() &&
          (image.width != photos.front().image.width || image.height != photos.front().image.height))
        throw FileError(
            files[i], fmt::format("is {} x {}, but {} is {} x {}: calibrate one camera setting at a time",
                                  image.width, image.height, photos.front().name, photos.front().image.width,
                                  photos.front().image.height));
      photos.push_back({files[i].filename().string(), std::move(image)});
    }
  }
  IntrinsicsResult result;
  result.images = request.images;
  {
    auto stage = progress != nullptr ? std::optional(progress->stage("find corners and calibrate", 2, 2))
                                     : std::nullopt;
    result.report = acquisition::calibrate_intrinsics(photos, request.pattern, progress);
  }
  if (!request.picture.empty()) {
    write_png(acquisition::intrinsics_picture(photos, result.report), request.picture);
    result.picture = request.picture;
  }
  if (result.report.verdict != acquisition::Verdict::failed && !request.output.empty()) {
    acquisition::CalibrationFile file;
    file.created = acquisition::utc_timestamp();
    file.camera = acquisition::camera_calibration(result.report);
    acquisition::save_calibration(file, request.output);
    result.output = request.output;
  }
  return result;
}

}  // namespace scanmesh::app
