#pragma once
// The reference objects the appliance ships with, and how a scan of one measures the calibration
// (`scanmesh calibrate validate`): the object's surface fitted where the scan measured it, its centre free
// (the operator stands it by hand), its size the certified one.
#include <cstdint>
#include <string>
#include <vector>

#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh::acquisition {

struct ReferenceObject {
  enum class Shape : std::uint8_t { cylinder, sphere };
  std::string name;         ///< "calibration-cylinder", as the simulator names the same object
  std::string description;  ///< what the operator is told to stand on the turntable
  Shape shape = Shape::cylinder;
  double radius_mm = 0;  ///< certified
  /// The heights measured: a cylinder's body without its rims; a sphere's band within 45 degrees of its
  /// equator (nearer the poles the sheet grazes it, and the scan's error there is the grazing angle's).
  double z_low_mm = 0, z_high_mm = 0;
};

/// The appliance's two: the cylinder (radius 60 mm, 200 mm tall) and the sphere (radius 50 mm on its
/// post, centre 120 mm above the turntable).
const std::vector<ReferenceObject>& reference_objects();
/// The one named `name`; ArgumentError listing the names for another.
const ReferenceObject& reference_object(const std::string& name);

struct ReferenceFit {
  std::size_t cells = 0;        ///< measured cells in the band
  double fitted_radius_mm = 0;  ///< the radius of the best-fitting surface, centre free
  double centre_x_mm = 0, centre_y_mm = 0, centre_z_mm = 0;  ///< the fitted centre (z: the sphere's)
  /// Each cell's distance from the fitted centre (axis) less the certified radius.
  double rms_mm = 0, max_mm = 0;
};

/// Fits `object` to the cells of `grid` in its band that were measured (valid, and not marked in
/// `filled` when given: one byte per cell, as GridReport::filled). Throws ArgumentError when fewer than
/// 100 cells are there to fit (the object is not where it should be, or the scan saw nothing).
ReferenceFit fit_reference(const ScanGrid& grid, const ReferenceObject& object,
                           const std::vector<std::uint8_t>* filled = nullptr);

}  // namespace scanmesh::acquisition
