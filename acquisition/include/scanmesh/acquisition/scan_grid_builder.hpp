#pragma once
// From what a scan captured to the 512 x 512 cylindrical grid (DESIGN §2, §5): the carriage passes a
// figure needs, the profiles resampled onto the grid's rows and columns, the texture taken from the
// laser-off views, small voids filled and large ones reported.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "scanmesh/acquisition/triangulation.hpp"
#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh::acquisition {

/// What a scan captures: one turn with the laser per carriage pass, a profile at each of the grid's
/// columns, and one turn without it for the texture.
struct ScanPlan {
  int n_angle = ScanGrid::kDefaultSize;
  int n_height = ScanGrid::kDefaultSize;
  double height_origin_mm = 0;  ///< z of the grid's row 0, above the turntable
  double height_step_mm = 0.5;
  std::vector<double> carriage_mm;   ///< one pass per carriage height
  int texture_views = 16;            ///< laser-off frames per pass, evenly around the turn
  std::uint32_t exposure_us = 2000;  ///< the profiles': the stripe bright, the room dim
  /// The texture views': the room's light is all they have, so five times the profiles'.
  std::uint32_t texture_exposure_us = 10000;
  double gain_db = 0;
  double top_mm() const noexcept { return height_origin_mm + (n_height - 1) * height_step_mm; }
};

/// The heights the camera sees at carriage 0 at every radius of the working volume (20 .. `max_radius_mm`
/// from the axis, on the half plane the camera faces), less a 2 % margin at each end: a pass at carriage c
/// sees [low + c, high + c] whatever the figure's radius there. The band narrows as the radius grows (the
/// sheet comes nearer the camera): 120 mm, the figures the appliance is built for, takes two passes for
/// the grid's 256 mm.
struct ViewBand {
  double low_mm = 0, high_mm = 0;
};
ViewBand view_band(const ScannerGeometry& geometry, double max_radius_mm = 120);

/// The plan's passes: as few carriage heights as cover the grid's rows with the camera's band, spread
/// evenly, within the carriage's travel. Throws ArgumentError when the rows cannot be covered.
ScanPlan plan_passes(ScanPlan plan, const ScannerGeometry& geometry, double carriage_travel_mm);

/// One profile as captured: the pass, the column it was triggered at, where the axes were latched.
struct CapturedProfile {
  int pass = 0, index = 0;
  double turntable_rad = 0, carriage_mm = 0;
  std::vector<ProfilePoint> points;
};

/// One laser-off frame for the texture, kept at half resolution: colour from a colour head, grey from a
/// monochrome one.
struct TextureView {
  int pass = 0, index = 0;
  double turntable_rad = 0, carriage_mm = 0;
  int width = 0, height = 0;  ///< of `pixels`: the camera's, halved
  int channels = 1;           ///< 1 grey, 3 R, G, B per pixel
  std::vector<std::uint8_t> pixels;
};
/// The half-resolution frame of a full camera frame of `channels` interleaved channels (2 x 2 means).
TextureView texture_view(std::span<const std::uint8_t> frame, int width, int height, int channels = 1);

struct GridReport {
  std::size_t valid_cells = 0, void_cells = 0;
  std::size_t filled_cells = 0;      ///< small or narrow voids filled from their neighbours
  std::vector<std::uint8_t> filled;  ///< per cell (the grid's order): 1 where filled, not measured
  std::size_t large_voids = 0;   ///< void regions left (larger than the fill limit, or at the grid's edge)
  std::size_t largest_void = 0;  ///< cells of the largest
  std::size_t profiles = 0, points = 0;
  std::vector<std::string> notes;  ///< for the operator: where the large voids are
};

struct GridOptions {
  int fill_limit_cells = 64;  ///< void regions up to this size inside the surface are filled
  /// So are narrower ones of any size, every cell within this many cells of the surface (occlusion
  /// slivers along flanks and edges, which would otherwise cut the operator's regions into pieces).
  int fill_depth_cells = 3;
  /// Neighbouring points of a profile further apart than this, or neighbouring columns whose radii differ
  /// by more, are not joined: an edge lies between them.
  double max_gap_mm = 2.0;
};

/// Resamples the profiles onto the plan's grid (radius in mm, void where nothing was seen), textures it
/// from `views` through the calibrated camera, and fills small voids. Deterministic.
ScanGrid build_scan_grid(const ScanPlan& plan, const ScannerGeometry& geometry,
                         std::span<const CapturedProfile> profiles, std::span<const TextureView> views,
                         const GridOptions& options = {}, GridReport* report = nullptr);

}  // namespace scanmesh::acquisition
