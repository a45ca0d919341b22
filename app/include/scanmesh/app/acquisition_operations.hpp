#pragma once
// The acquisition operations on files, as the CLI verbs and the web server run them: the laser stripe in a
// photo or frame (`peaks`) and the camera's intrinsics from photos of a chessboard. Each takes a request,
// returns a result and prints nothing.
#include <filesystem>
#include <vector>

#include "scanmesh/acquisition/calibration_file.hpp"
#include "scanmesh/acquisition/intrinsics.hpp"
#include "scanmesh/acquisition/peaks.hpp"
#include "scanmesh/base/progress.hpp"

namespace scanmesh::app {

struct PeaksRequest {
  std::filesystem::path image;  ///< a PNG or JPEG photo or frame
  std::filesystem::path off;    ///< the same view with the laser off, subtracted when given
  acquisition::LaserChannel channel = acquisition::LaserChannel::automatic;
  acquisition::PeakOptions options;
  std::filesystem::path overlay;  ///< where the picture of what was found goes; none when empty
};

struct PeaksResult {
  std::filesystem::path image, off, overlay;
  int width = 0, height = 0;
  /// "grey" for a photo without colour, else the channel read ("red" or "green").
  std::string channel;
  std::vector<acquisition::RowPeak> peaks;
  acquisition::PeakCounts counts;
  acquisition::PeakEstimator estimator = acquisition::PeakEstimator::centre_of_mass;
};

/// Finds the stripe in every row. Throws FileError for an unreadable photo or an off photo of another
/// size, ArgumentError for options out of range.
PeaksResult find_photo_peaks(const PeaksRequest& request);

struct IntrinsicsRequest {
  std::filesystem::path images;  ///< a folder of PNG or JPEG photos of the board
  acquisition::ChessboardPattern pattern;
  std::filesystem::path output;   ///< the calibration file written when the verdict is not `failed`
  std::filesystem::path picture;  ///< the contact sheet of detected corners; none when empty
};

struct IntrinsicsResult {
  std::filesystem::path images, output, picture;  ///< output is empty when nothing was written
  acquisition::IntrinsicsReport report;
};

/// Calibrates from the photos in the folder; writes the calibration file (atomically) unless the
/// verdict is `failed`, and the picture in any case. Throws FileError for a folder without photos or an
/// unreadable photo, ArgumentError for photos of different sizes.
IntrinsicsResult calibrate_intrinsics_from_photos(const IntrinsicsRequest& request,
                                                  Progress* progress = nullptr);

}  // namespace scanmesh::app
