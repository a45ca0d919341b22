#include "scanmesh/acquisition/intrinsics.hpp"
#include "board_corners.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "scanmesh/base/error.hpp"

namespace scanmesh::acquisition {

namespace {

cv::Mat grey_of(const Image& image) {
  cv::Mat grey(image.height, image.width, CV_8UC1);
  for (int y = 0; y < image.height; ++y) {
    auto* row = grey.ptr<std::uint8_t>(y);
    for (int x = 0; x < image.width; ++x) {
      const Rgb8 p = image.at(x, y);
      row[x] = static_cast<std::uint8_t>((p.r * 77 + p.g * 150 + p.b * 29) >> 8);
    }
  }
  return grey;
}

cv::Mat bgr_of(const Image& image) {
  cv::Mat bgr(image.height, image.width, CV_8UC3);
  for (int y = 0; y < image.height; ++y) {
    auto* row = bgr.ptr<cv::Vec3b>(y);
    for (int x = 0; x < image.width; ++x) {
      const Rgb8 p = image.at(x, y);
      row[x] = {p.b, p.g, p.r};
    }
  }
  return bgr;
}

/// Why the detector found no board in a view, told by the view's light: what an operator can change.
std::string diagnose_missing_board(const cv::Mat& grey, const ChessboardPattern& pattern) {
  cv::Scalar mean, stddev;
  cv::meanStdDev(grey, mean, stddev);
  const double saturated = double(cv::countNonZero(grey >= 250)) / double(grey.total());
  cv::Mat laplacian;
  cv::Laplacian(grey, laplacian, CV_32F);
  cv::Scalar lap_mean, lap_std;
  cv::meanStdDev(laplacian, lap_mean, lap_std);
  if (mean[0] < 45)
    return fmt::format("too dark (mean level {:.0f} of 255): raise the exposure or light the board", mean[0]);
  if (saturated > 0.2)
    return fmt::format("too bright ({:.0f} % of pixels saturated): lower the exposure", 100 * saturated);
  if (stddev[0] < 20)
    return fmt::format("low contrast (spread {:.0f} grey levels): light the board evenly, without glare",
                       stddev[0]);
  if (lap_std[0] < 4) return "blurred: hold the board still and check the focus";
  return fmt::format(
      "no {} x {} board found: show the whole board, flat, with a margin around it, and "
      "check that {} x {} counts its inner corners",
      pattern.cols, pattern.rows, pattern.cols, pattern.rows);
}

/// The share of the image that the boards' outlines covered, on a grid of 8 x 8 cells.
double coverage_of(const std::vector<std::vector<cv::Point2f>>& boards, cv::Size size) {
  constexpr int cells = 8;
  cv::Mat mask = cv::Mat::zeros(cells * 8, cells * 8, CV_8UC1);
  const double sx = mask.cols / double(size.width), sy = mask.rows / double(size.height);
  for (const auto& corners : boards) {
    std::vector<cv::Point> scaled, hull;
    for (const auto& c : corners) scaled.emplace_back(int(c.x * sx), int(c.y * sy));
    cv::convexHull(scaled, hull);
    cv::fillConvexPoly(mask, hull, 255);
  }
  int covered = 0;
  for (int cy = 0; cy < cells; ++cy)
    for (int cx = 0; cx < cells; ++cx)
      if (cv::countNonZero(mask(cv::Rect(cx * 8, cy * 8, 8, 8))) > 16) ++covered;
  return covered / double(cells * cells);
}

}  // namespace

ChessboardPattern ChessboardPattern::parse(std::string_view text, double square_mm) {
  ChessboardPattern p;
  const auto x = text.find('x');
  const auto number = [&](std::string_view part, int& out) {
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), out);
    return ec == std::errc{} && end == part.data() + part.size();
  };
  if (x == std::string_view::npos || !number(text.substr(0, x), p.cols) ||
      !number(text.substr(x + 1), p.rows))
    throw ArgumentError(fmt::format("pattern \"{}\" is not COLSxROWS (inner corners, e.g. 9x6)", text));
  // OpenCV's detector needs at least 3 corners each way.
  if (p.cols < 3 || p.rows < 3 || p.cols > 64 || p.rows > 64)
    throw ArgumentError(fmt::format("pattern \"{}\": each count of inner corners must be 3..64", text));
  if (!(square_mm >= 0.5) || !std::isfinite(square_mm) || square_mm > 1000)
    throw ArgumentError(fmt::format("square size {} mm: it must be 0.5 to 1000", square_mm));
  p.square_mm = square_mm;
  return p;
}

std::string_view to_string(Verdict verdict) {
  switch (verdict) {
    case Verdict::good:
      return "good";
    case Verdict::marginal:
      return "marginal";
    case Verdict::failed:
      return "failed";
  }
  return "?";
}

IntrinsicsReport calibrate_intrinsics(std::span<const NamedPhoto> photos, const ChessboardPattern& pattern,
                                      Progress* progress) {
  if (photos.empty()) throw ArgumentError("no photos to calibrate from");
  const cv::Size size(photos.front().image.width, photos.front().image.height);
  for (const NamedPhoto& photo : photos)
    if (photo.image.width != size.width || photo.image.height != size.height)
      throw ArgumentError(
          fmt::format("{} is {} x {}, but {} is {} x {}: calibrate one camera setting at a time", photo.name,
                      photo.image.width, photo.image.height, photos.front().name, size.width, size.height));
  IntrinsicsReport report;
  report.pattern = pattern;
  report.camera.width = size.width;
  report.camera.height = size.height;

  std::vector<cv::Point3f> board;
  for (int r = 0; r < pattern.rows; ++r)
    for (int c = 0; c < pattern.cols; ++c)
      board.emplace_back(float(c * pattern.square_mm), float(r * pattern.square_mm), 0.f);

  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<std::size_t> used_index;
  std::vector<std::string> problems_seen;
  for (std::size_t i = 0; i < photos.size(); ++i) {
    if (progress != nullptr)
      progress->advance(double(i) / double(photos.size()), fmt::format("corners in {}", photos[i].name));
    ViewReport view;
    view.name = photos[i].name;
    const cv::Mat grey = grey_of(photos[i].image);
    std::vector<cv::Point2f> corners;
    bool found = cv::findChessboardCornersSB(grey, {pattern.cols, pattern.rows}, corners,
                                             cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY);
    if (!found)
      found = cv::findChessboardCornersSB(
          grey, {pattern.cols, pattern.rows}, corners,
          cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
    if (found && corners.size() == board.size()) {
      detail::refine_corners(grey, corners, pattern.cols);
      view.used = true;
      for (const auto& c : corners) view.corners.push_back({c.x, c.y});
      image_points.push_back(std::move(corners));
      used_index.push_back(i);
    } else {
      view.problem = diagnose_missing_board(grey, pattern);
      problems_seen.push_back(view.problem);
    }
    report.views.push_back(std::move(view));
  }
  report.views_used = int(image_points.size());
  report.coverage = coverage_of(image_points, size);
  const int total = int(photos.size());

  if (report.views_used < 3) {
    report.verdict = Verdict::failed;
    std::string why = problems_seen.empty()
                          ? std::string("take 10 to 20 photos of the board at different tilts and positions")
                          : problems_seen.front();
    report.reasons.push_back(fmt::format("corners found in {} of {} views (at least 3 are needed): {}",
                                         report.views_used, total, why));
    return report;
  }

  std::vector<std::vector<cv::Point3f>> object_points(image_points.size(), board);
  cv::Mat k, dist, std_intrinsics, std_extrinsics, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  if (progress != nullptr) progress->advance(0.95, "calibrating");
  try {
    report.rms_px = cv::calibrateCamera(object_points, image_points, size, k, dist, rvecs, tvecs,
                                        std_intrinsics, std_extrinsics, per_view);
  } catch (const cv::Exception& e) {
    report.verdict = Verdict::failed;
    (void)e;  // OpenCV's own text names its internals, not what the operator can change
    report.reasons.push_back(
        "the calibration did not converge: take views at more different tilts and positions");
    return report;
  }
  report.camera.fx = k.at<double>(0, 0);
  report.camera.fy = k.at<double>(1, 1);
  report.camera.cx = k.at<double>(0, 2);
  report.camera.cy = k.at<double>(1, 2);
  for (int j = 0; j < 5 && j < int(dist.total()); ++j)
    report.camera.distortion[std::size_t(j)] = dist.at<double>(j);
  for (int j = 0; j < 4; ++j) report.std_px[std::size_t(j)] = std_intrinsics.at<double>(j);
  std::vector<double> view_rms;
  for (std::size_t u = 0; u < used_index.size(); ++u) {
    report.views[used_index[u]].rms_px = per_view.at<double>(int(u));
    view_rms.push_back(per_view.at<double>(int(u)));
  }

  // The verdict. Thresholds: a sharp board in focus calibrates to a few tenths of a pixel; above 1 px the
  // views disagree, which is a wrong pattern description or a bent board far more often than a lens.
  report.verdict = Verdict::good;
  const auto marginal = [&](std::string reason) {
    if (report.verdict == Verdict::good) report.verdict = Verdict::marginal;
    report.reasons.push_back(std::move(reason));
  };
  if (report.rms_px > 1.0) {
    report.verdict = Verdict::failed;
    report.reasons.push_back(fmt::format(
        "the views disagree by {:.2f} px rms: check that {} x {} counts the inner corners and the square "
        "is {} mm, and that the board is flat",
        report.rms_px, pattern.cols, pattern.rows, pattern.square_mm));
  } else if (report.rms_px > 0.5) {
    marginal(
        fmt::format("reprojection error {:.2f} px rms (good is 0.5 or less): keep the board flat and "
                    "still, in focus",
                    report.rms_px));
  }
  std::vector<double> sorted = view_rms;
  std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2), sorted.end());
  const double median = sorted[sorted.size() / 2];
  for (std::size_t u = 0; u < used_index.size(); ++u) {
    if (view_rms[u] > std::max(3 * median, 0.5)) {
      ViewReport& v = report.views[used_index[u]];
      v.problem = fmt::format("off by {:.2f} px, {:.1f} times the median view: retake or remove it",
                              view_rms[u], view_rms[u] / median);
      marginal(fmt::format("{} is {}", v.name, v.problem));
    }
  }
  if (report.views_used < 10)
    marginal(fmt::format("only {} usable views: take 10 to 20 at different tilts and positions",
                         report.views_used));
  if (report.views_used < total)
    marginal(fmt::format("{} of {} views had no board found ({})", total - report.views_used, total,
                         problems_seen.front()));
  if (report.coverage < 0.5)
    marginal(
        fmt::format("the boards reached {:.0f} % of the image: show them near the edges and corners "
                    "too, where the distortion is largest",
                    100 * report.coverage));
  const double focal_uncertainty = report.std_px[0] / report.camera.fx;
  if (focal_uncertainty > 0.005)
    marginal(
        fmt::format("the focal length is uncertain by {:.1f} %: tilt the board more between views "
                    "(up to 45 degrees)",
                    100 * focal_uncertainty));
  if (progress != nullptr) progress->advance(1.0, "calibrated");
  return report;
}

Image intrinsics_picture(std::span<const NamedPhoto> photos, const IntrinsicsReport& report) {
  if (photos.size() != report.views.size())
    throw ArgumentError("intrinsics_picture: the report is not of these photos");
  constexpr int thumb_w = 320, columns = 4;
  const int w0 = std::max(photos.empty() ? 1 : photos.front().image.width, 1);
  const int thumb_h =
      std::max(1, int(std::lround(thumb_w * double(photos.empty() ? 1 : photos.front().image.height) / w0)));
  const int rows = int((photos.size() + columns - 1) / columns);
  const int strip = 64;
  cv::Mat sheet(rows * (thumb_h + 4) + strip, columns * (thumb_w + 4), CV_8UC3, cv::Scalar(32, 32, 32));
  for (std::size_t i = 0; i < photos.size(); ++i) {
    const ViewReport& view = report.views[i];
    cv::Mat bgr = bgr_of(photos[i].image);
    if (view.used) {
      std::vector<cv::Point2f> corners;
      for (const auto& c : view.corners) corners.emplace_back(c[0], c[1]);
      cv::drawChessboardCorners(bgr, {report.pattern.cols, report.pattern.rows}, corners, true);
    }
    cv::Mat thumb;
    cv::resize(bgr, thumb, {thumb_w, thumb_h}, 0, 0, cv::INTER_AREA);
    if (!view.used) {
      cv::line(thumb, {0, 0}, {thumb_w - 1, thumb_h - 1}, {40, 40, 230}, 3);
      cv::line(thumb, {thumb_w - 1, 0}, {0, thumb_h - 1}, {40, 40, 230}, 3);
    }
    const std::string label = view.used ? fmt::format("{}  {:.2f} px", view.name, view.rms_px)
                                        : fmt::format("{}  not used", view.name);
    const cv::Scalar colour = !view.used             ? cv::Scalar(60, 60, 255)
                              : view.problem.empty() ? cv::Scalar(80, 255, 80)
                                                     : cv::Scalar(0, 200, 255);
    cv::rectangle(thumb, {0, 0}, {thumb_w, 20}, {0, 0, 0}, cv::FILLED);
    cv::putText(thumb, label, {4, 15}, cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
    const int col = int(i % columns), row = int(i / columns);
    thumb.copyTo(sheet(cv::Rect(col * (thumb_w + 4) + 2, row * (thumb_h + 4) + 2, thumb_w, thumb_h)));
  }
  const int y0 = rows * (thumb_h + 4);
  const cv::Scalar verdict_colour = report.verdict == Verdict::good       ? cv::Scalar(80, 255, 80)
                                    : report.verdict == Verdict::marginal ? cv::Scalar(0, 200, 255)
                                                                          : cv::Scalar(60, 60, 255);
  cv::putText(sheet,
              fmt::format("intrinsics {}: {} of {} views, rms {:.3f} px", to_string(report.verdict),
                          report.views_used, report.views.size(), report.rms_px),
              {8, y0 + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6, verdict_colour, 1, cv::LINE_AA);
  if (report.verdict != Verdict::failed)
    cv::putText(sheet,
                fmt::format("fx {:.1f}  fy {:.1f}  cx {:.1f}  cy {:.1f}  k1 {:.3f}  k2 {:.3f}",
                            report.camera.fx, report.camera.fy, report.camera.cx, report.camera.cy,
                            report.camera.distortion[0], report.camera.distortion[1]),
                {8, y0 + 48}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {220, 220, 220}, 1, cv::LINE_AA);
  Image out(sheet.cols, sheet.rows);
  for (int y = 0; y < sheet.rows; ++y) {
    const auto* row = sheet.ptr<cv::Vec3b>(y);
    for (int x = 0; x < sheet.cols; ++x) out.at(x, y) = {row[x][2], row[x][1], row[x][0]};
  }
  return out;
}

}  // namespace scanmesh::acquisition
