#pragma once
// What stands before the simulated appliance's camera: the figure on the turntable (scans), the
// calibration board standing on the turntable (the geometry stages), or the board held before the camera
// by the operator (the camera stage). The calibration asks the operator to change it; the simulator's
// operator does it at once. Each exposure is rendered where the encoders were latched for it.
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <variant>
#include <vector>

#include "scanmesh/sim/frame_source.hpp"
#include "scanmesh/sim/optics.hpp"

namespace scanmesh::sim {

class ApplianceScene : public FrameSource {
 public:
  /// `figure` by make_figure's name (its ray-tracing scene built at its first exposure); noise from
  /// (seed, pose) as FigureFrameSource's.
  ApplianceScene(std::string figure, HeadOptics optics, std::int32_t turntable_counts_per_rev,
                 std::int32_t carriage_counts_per_mm, std::uint64_t seed);
  ~ApplianceScene() override;

  /// The figure back on the turntable.
  void show_figure();
  /// A reference object standing on the turntable in the figure's place (`calibrate validate`), by
  /// make_figure's name: "calibration-cylinder" or "calibration-sphere". Throws ArgumentError for another.
  void show_reference(const std::string& figure);
  /// The calibration board standing on the turntable.
  void show_standing_board(const TurntableBoard& board);
  /// The calibration board held still before the camera at `pose` (the camera's frame).
  void show_held_board(const ChessboardTarget& board, const BoardPose& pose);

  std::vector<std::uint8_t> expose(const FrameRequest& request) override;

  /// The head's optics: what the simulated operator aims the held board with. Never for acquisition code.
  const HeadOptics& optics() const noexcept { return optics_; }

 private:
  struct Held {
    ChessboardTarget board;
    BoardPose pose;
  };
  std::string figure_;
  HeadOptics optics_;
  std::int32_t per_rev_, per_mm_;
  std::uint64_t seed_;
  struct Reference {
    std::string figure;
  };
  using Shown = std::variant<std::monostate, TurntableBoard, Held, Reference>;  // monostate: the figure
  /// The frame source of `figure`, built at its first exposure and kept.
  FrameSource& source_of(const std::string& figure);
  std::mutex sources_mutex_;  // guards sources_ (held while one is built)
  std::vector<std::pair<std::string, std::unique_ptr<FrameSource>>> sources_;
  mutable std::mutex mutex_;  // guards shown_
  Shown shown_;
};

}  // namespace scanmesh::sim
