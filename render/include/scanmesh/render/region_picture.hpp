#pragma once
// Pictures of a decomposition, for the operator.
#include "scanmesh/base/image.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::render {

using meshing::RegionMap;

/// The texture (or grey where there is none) at `scale` pixels per cell, each region tinted in its own
/// colour, void regions hatched, segments drawn dark with endpoints marked, and each region's id written
/// at a cell near its centre. Highest row at the top, as in every grid picture.
Image region_picture(const ScanGrid* grid, const RegionMap& map, int scale = 2);

}  // namespace scanmesh::render
