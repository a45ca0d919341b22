#pragma once
// Camera intrinsics from views of a chessboard (DESIGN §5), with OpenCV's corner detector and
// calibration: the focal lengths, principal point and Brown distortion, the residual in pixels, and a
// verdict that says in the operator's terms whether the stage worked and, if not, what to do.
#include <array>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "scanmesh/base/image.hpp"
#include "scanmesh/base/progress.hpp"

namespace scanmesh::acquisition {

/// A printed chessboard, counted by its inner corners (where four squares meet).
struct ChessboardPattern {
  int cols = 9, rows = 6;
  double square_mm = 25;
  /// "COLSxROWS" (e.g. "9x6", each 3..64) and the square size in mm (0.5 to 1000). Throws ArgumentError
  /// naming what is wrong.
  static ChessboardPattern parse(std::string_view cols_x_rows, double square_mm);
};

/// The pinhole camera with Brown distortion, in pixels of a width x height image.
struct CameraIntrinsics {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 5> distortion{};  ///< k1, k2, p1, p2, k3 (OpenCV's order)
};

/// A stage's verdict: `good` to go on, `marginal` usable but worth redoing (the reasons say how),
/// `failed` not usable (the reasons say why and what to do).
enum class Verdict : std::uint8_t { good, marginal, failed };
std::string_view to_string(Verdict verdict);

/// One photo of the set.
struct ViewReport {
  std::string name;
  bool used = false;  ///< its corners were found and entered the calibration
  double rms_px = std::numeric_limits<double>::quiet_NaN();  ///< its reprojection error, when used
  std::string problem;  ///< why it was not used, or why it stands out, in operator terms
  std::vector<std::array<float, 2>> corners;  ///< the detected inner corners, row by row
};

struct IntrinsicsReport {
  ChessboardPattern pattern;
  CameraIntrinsics camera;                                   ///< meaningful unless failed
  double rms_px = std::numeric_limits<double>::quiet_NaN();  ///< over all used corners
  std::array<double, 4> std_px{};  ///< the estimate's standard deviations of fx, fy, cx, cy
  double coverage = 0;             ///< share of the image (8 x 8 cells) the boards' corners reached
  std::vector<ViewReport> views;
  int views_used = 0;
  Verdict verdict = Verdict::failed;
  std::vector<std::string> reasons;  ///< why the verdict is not `good`, each with what to do
};

struct NamedPhoto {
  std::string name;
  Image image;
};

/// Finds the pattern in every photo (findChessboardCornersSB), calibrates (calibrateCamera) from those
/// where it was found and judges the result. The photos must all have one size. Throws ArgumentError for
/// an empty set or photos of different sizes (naming the first that differs); a set that cannot be
/// calibrated is a report with the `failed` verdict, not an exception. Reports per photo to `progress`.
IntrinsicsReport calibrate_intrinsics(std::span<const NamedPhoto> photos, const ChessboardPattern& pattern,
                                      Progress* progress = nullptr);

/// A contact sheet: each photo with its detected corners and its error, the unused ones marked with
/// their problem, and a strip with the result.
Image intrinsics_picture(std::span<const NamedPhoto> photos, const IntrinsicsReport& report);

}  // namespace scanmesh::acquisition
