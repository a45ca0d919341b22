#pragma once
// The ideal cylindrical sampler: what a perfect cylindrical scanner would capture of a figure.
#include <functional>

#include "scanmesh/grid/scan_grid.hpp"
#include "scanmesh/sim/figure.hpp"

namespace scanmesh::sim {

struct IdealScanOptions {
  int n_angle = ScanGrid::kDefaultSize;
  int n_height = ScanGrid::kDefaultSize;
  double angle_origin_rad = 0.0;
  double height_origin_mm = 0.0;  ///< z of row 0
  double height_step_mm = 0.5;    ///< rows cover [origin, origin + (n_height - 1) * step]
  double max_radius_mm = 400.0;   ///< rays start here; a figure reaching beyond it is an error
  std::string device_id = "sim:ideal-sampler";
};

/// Casts, for every cell (u, v), a ray from max_radius_mm towards the axis in the plane z = height(v) at
/// angle theta(u), and stores the outermost hit: radius in mm and the figure's colour there; void where
/// the ray meets nothing. Uses Embree. Deterministic. Throws ArgumentError for bad options or a figure that
/// reaches beyond max_radius_mm.
ScanGrid ideal_scan(const FigureMesh& figure, const IdealScanOptions& options = {});

}  // namespace scanmesh::sim
