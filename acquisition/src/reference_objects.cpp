#include "scanmesh/acquisition/reference_objects.hpp"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "scanmesh/base/error.hpp"

namespace scanmesh::acquisition {

const std::vector<ReferenceObject>& reference_objects() {
  static const std::vector<ReferenceObject> objects{
      {"calibration-cylinder",
       "the reference cylinder (radius 60 mm, 200 mm tall), upright on the turntable's centre",
       ReferenceObject::Shape::cylinder, 60.0, 5.0, 195.0},
      {"calibration-sphere", "the reference sphere (radius 50 mm) on its post, on the turntable's centre",
       ReferenceObject::Shape::sphere, 50.0, 120.0 - 35.0, 120.0 + 35.0},
  };
  return objects;
}

const ReferenceObject& reference_object(const std::string& name) {
  std::string known;
  for (const ReferenceObject& o : reference_objects()) {
    if (o.name == name) return o;
    known += (known.empty() ? "" : ", ") + o.name;
  }
  throw ArgumentError(fmt::format("unknown reference object '{}'; the appliance's are {}", name, known));
}

ReferenceFit fit_reference(const ScanGrid& grid, const ReferenceObject& object,
                           const std::vector<std::uint8_t>* filled) {
  std::vector<Eigen::Vector3d> points;
  for (int v = 0; v < grid.n_height(); ++v) {
    const double z = grid.height_at(v);
    if (z < object.z_low_mm || z > object.z_high_mm) continue;
    for (int u = 0; u < grid.n_angle(); ++u) {
      if (!grid.valid(u, v)) continue;
      if (filled && grid.index(u, v) < filled->size() && (*filled)[grid.index(u, v)] != 0) continue;
      const double r = grid.radius(u, v), a = grid.angle_at(u);
      points.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
  }
  if (points.size() < 100)
    throw ArgumentError(
        fmt::format("only {} cells of the scan lie on {} between {:.0f} and {:.0f} mm: it is not "
                    "on the turntable's centre, or the scan saw nothing",
                    points.size(), object.name, object.z_low_mm, object.z_high_mm));
  // The algebraic (Kasa) fit: |p|^2 = 2 c.p + k is linear in the centre c and k = R^2 - |c|^2, solved by
  // least squares; a cylinder's axis is the turntable's (the grid's z), so only x and y enter it.
  const bool sphere = object.shape == ReferenceObject::Shape::sphere;
  const int dims = sphere ? 3 : 2;
  Eigen::MatrixXd a(Eigen::Index(points.size()), dims + 1);
  Eigen::VectorXd b(Eigen::Index(points.size()));
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d& p = points[i];
    for (int d = 0; d < dims; ++d) a(Eigen::Index(i), d) = 2 * p[d];
    a(Eigen::Index(i), dims) = 1;
    b(Eigen::Index(i)) = p.head(dims).squaredNorm();
  }
  const Eigen::VectorXd x = a.colPivHouseholderQr().solve(b);
  ReferenceFit fit;
  fit.cells = points.size();
  fit.centre_x_mm = x[0];
  fit.centre_y_mm = x[1];
  fit.centre_z_mm = sphere ? x[2] : 0;
  const Eigen::Vector3d centre(fit.centre_x_mm, fit.centre_y_mm, fit.centre_z_mm);
  fit.fitted_radius_mm = std::sqrt(std::max(0.0, x[dims] + centre.head(dims).squaredNorm()));
  double sum = 0;
  for (const Eigen::Vector3d& p : points) {
    const double e = (p - centre).head(dims).norm() - object.radius_mm;
    sum += e * e;
    fit.max_mm = std::max(fit.max_mm, std::abs(e));
  }
  fit.rms_mm = std::sqrt(sum / double(points.size()));
  return fit;
}

}  // namespace scanmesh::acquisition
