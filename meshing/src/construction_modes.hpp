#pragma once
// The construction modes (docs/meshing.md, "Construction modes"): what differs between meshing in index
// space (2d, the paper's method), on the surface (rotative) and on the surface with a metric chart (the
// default), behind one interface the front calls. Internal to the module, and free of CGAL: a mode knows
// nodes and the surface, never the CDT.
#include <memory>
#include <vector>

#include "mesher_state.hpp"

namespace scanmesh::meshing {

class Construction {
 public:
  Construction(const Construction&) = delete;
  Construction& operator=(const Construction&) = delete;
  virtual ~Construction() = default;

  /// The public mode this construction implements (the metric mode is a rotative one).
  virtual ConstructionMode mode() const noexcept = 0;

  /// The apex R of the ideal triangle on A->B with side `side_mm`, built in this mode's space and put on
  /// the surface. False when there is none on the surface.
  virtual bool ideal(const LocalNode& a, const LocalNode& b, double side_mm, LocalNode& out) const = 0;

  /// The node on the surface at a point `p` of this mode's space (see space()); its size is its mean 3D
  /// distance to A and B. False when the point maps off the surface.
  virtual bool node_at(const Vec3& p, const LocalNode& a, const LocalNode& b, LocalNode& out) const = 0;

  /// A node in the space this mode measures in: 3D for the surface modes, index space (z = 0) unwrapped
  /// next to `ref` for 2d. The Figure 5 rule and S_c are decided there.
  virtual Vec3 space(const LocalNode& p, const LocalNode& ref) const = 0;

  /// Whether the triangle a-b-x, already counter-clockwise in unwrapped index space, has a shape this mode
  /// accepts: gamma >= min_gamma in its space, and for the surface modes facing out of the surface.
  virtual bool shaped(const LocalNode& a, const LocalNode& b, const LocalNode& x, double min_gamma) const = 0;

  /// Whether R's survival is the Delaunay test on the surface (3D circumspheres) rather than the chart's
  /// own conflict zone.
  virtual bool survival_on_surface() const noexcept = 0;

  /// Whether the region's chart takes v to the surface's arc length down each column (ArcGrid).
  virtual bool arc_chart() const { return false; }
  /// The chart's scale of v against u for a region (Chart::stretch): 1 keeps index space.
  virtual double chart_stretch(const RegionMap& map, const Region& reg,
                               const std::vector<LocalNode>& boundary) const;

  /// The construction the front tries where this one builds no acceptable R (the planar R behind an
  /// occluded step, for the surface modes); nullptr when there is none.
  virtual const Construction* fallback() const noexcept { return nullptr; }

 protected:
  explicit Construction(const Surface& surface) : surface_(&surface), period_(surface.period_u()) {}
  const Surface& surface() const noexcept { return *surface_; }
  double period() const noexcept { return period_; }

 private:
  const Surface* surface_;
  double period_;
};

/// The construction a region is meshed with: 2d for ConstructionMode::planar; for rotative, the metric
/// mode when `metric_chart` is set, else the plain rotative one. `rotative` holds the rotative
/// construction's options for this region (its centre tolerance is the region's error bound).
std::unique_ptr<Construction> make_construction(ConstructionMode mode, bool metric_chart,
                                                const Surface& surface, const RotativeOptions& rotative);

}  // namespace scanmesh::meshing
