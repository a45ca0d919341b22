#pragma once
// The simulated head's true geometry in the terms the calibration stages find it: what tests triangulate
// with when they measure everything but calibration.
#include <string>

#include "scanmesh/acquisition/calibration_file.hpp"
#include "scanmesh/acquisition/triangulation.hpp"
#include "scanmesh/sim/optics.hpp"

namespace scanmesh::acquisition::testing {

inline ScannerGeometry true_geometry(const sim::HeadOptics& o) {
  const sim::CameraModel& c = o.camera;
  ScannerGeometry g;
  g.camera = {c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.distortion};
  g.laser_normal = c.rotation * o.laser_normal;
  g.laser_offset_mm = o.laser_normal.dot(o.laser_origin - c.position);
  g.axis_point = -(c.rotation * c.position);
  g.axis_direction = c.rotation * Eigen::Vector3d::UnitZ();
  g.angle_zero = c.rotation * Eigen::Vector3d::UnitX();
  g.carriage_direction = g.axis_direction;
  return g;
}

/// The calibration file of the simulated CLS-20 head `device` ("MODEL SERIAL", as the head reports it)
/// with its true geometry, made now: what a scan is given when it is the scan alone that is measured.
inline CalibrationFile true_calibration(const std::string& device) {
  CalibrationFile cal;
  cal.device = device;
  cal.created = utc_timestamp();
  const ScannerGeometry g = true_geometry(sim::HeadOptics::cls20());
  cal.camera = CameraCalibration{g.camera, 0.1, 15, {}, Verdict::good};
  cal.geometry = GeometryCalibration{g, 0.05, 0.05, 0.01, Verdict::good};
  return cal;
}

}  // namespace scanmesh::acquisition::testing
