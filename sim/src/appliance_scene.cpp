#include "scanmesh/sim/appliance_scene.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "scanmesh/base/error.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/figure_camera.hpp"

namespace scanmesh::sim {

ApplianceScene::ApplianceScene(std::string figure, HeadOptics optics, std::int32_t per_rev,
                               std::int32_t per_mm, std::uint64_t seed)
    : figure_(std::move(figure)),
      optics_(std::move(optics)),
      per_rev_(std::max(per_rev, 1)),
      per_mm_(std::max(per_mm, 1)),
      seed_(seed) {}

ApplianceScene::~ApplianceScene() = default;

void ApplianceScene::show_figure() {
  std::lock_guard lock(mutex_);
  shown_ = std::monostate{};
}

void ApplianceScene::show_reference(const std::string& figure) {
  if (figure != "calibration-cylinder" && figure != "calibration-sphere")
    throw ArgumentError(
        fmt::format("'{}' is not one of the appliance's reference objects "
                    "(calibration-cylinder, calibration-sphere)",
                    figure));
  std::lock_guard lock(mutex_);
  shown_ = Reference{figure};
}

FrameSource& ApplianceScene::source_of(const std::string& figure) {
  std::lock_guard lock(sources_mutex_);
  for (auto& [name, source] : sources_)
    if (name == figure) return *source;
  sources_.emplace_back(figure, std::make_unique<FigureFrameSource>(
                                    std::make_shared<const FigureCamera>(make_figure(figure), optics_),
                                    per_rev_, per_mm_, seed_));
  return *sources_.back().second;
}

void ApplianceScene::show_standing_board(const TurntableBoard& board) {
  std::lock_guard lock(mutex_);
  shown_ = board;
}

void ApplianceScene::show_held_board(const ChessboardTarget& board, const BoardPose& pose) {
  std::lock_guard lock(mutex_);
  shown_ = Held{board, pose};
}

std::vector<std::uint8_t> ApplianceScene::expose(const FrameRequest& r) {
  Shown shown;
  {
    std::lock_guard lock(mutex_);
    shown = shown_;
  }
  if (std::holds_alternative<std::monostate>(shown)) return source_of(figure_).expose(r);
  if (const auto* reference = std::get_if<Reference>(&shown)) return source_of(reference->figure).expose(r);
  const double turntable = r.turntable_counts * 2 * std::numbers::pi / per_rev_;
  const double carriage = double(r.carriage_counts) / per_mm_;
  const double exposure = (r.exposure_us == 0 ? 2000.0 : r.exposure_us) / 2000.0;
  // The board's white paper returns the sheet brighter than the figure's clay.
  SheetLight sheet = sheet_in_camera(optics_);
  sheet.peak_e = 12000;
  const std::uint64_t seed = seed_ ^
                             (std::uint64_t(std::uint32_t(r.turntable_counts)) * 0x9e3779b97f4a7c15ULL) ^
                             (std::uint64_t(std::uint32_t(r.carriage_counts)) << 32) ^
                             (std::uint64_t(r.frame_counter) << 48) ^ std::uint64_t(r.laser_on);
  std::vector<std::uint8_t> pixels;
  if (const auto* standing = std::get_if<TurntableBoard>(&shown))
    pixels = render_chessboard(optics_.camera, standing->board,
                               board_on_turntable(optics_, *standing, turntable, carriage), SensorModel{},
                               r.gain_db10 / 10.0, seed, r.laser_on ? &sheet : nullptr, exposure);
  else {
    const Held& held = std::get<Held>(shown);
    pixels = render_chessboard(optics_.camera, held.board, held.pose, SensorModel{}, r.gain_db10 / 10.0, seed,
                               r.laser_on ? &sheet : nullptr, exposure);
  }
  // The boards are black and white: in colour each pixel's grey in R, G and B alike.
  const int channels = r.colour ? 3 : 1;
  if (r.width == optics_.camera.width && r.height == optics_.camera.height && channels == 1) return pixels;
  return frame_at_size(pixels, optics_.camera.width, optics_.camera.height, 1, r.width, r.height, channels);
}

}  // namespace scanmesh::sim
