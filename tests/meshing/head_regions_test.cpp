// The head's default animation lines decomposed on an ideal scan of the head: the regions they were
// designed to enclose, with nothing for the operator to fix.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/regions.hpp"
#include "scanmesh/sim/head_lines.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace scanmesh::meshing {
namespace {

// Every region the head's lines make, with its role; the void above the crown comes on top.
const std::map<std::string, RegionRole> kDesigned = {
    {"mouth", RegionRole::hole},          {"eye-left", RegionRole::hole},
    {"eye-right", RegionRole::hole},      {"nose", RegionRole::mesh},
    {"chin", RegionRole::mesh},           {"forehead", RegionRole::mesh},
    {"cheek-left", RegionRole::mesh},     {"cheek-right", RegionRole::mesh},
    {"upper-lip-left", RegionRole::mesh}, {"upper-lip-right", RegionRole::mesh},
    {"lower-lip-left", RegionRole::mesh}, {"lower-lip-right", RegionRole::mesh},
    {"jaw-left", RegionRole::mesh},       {"jaw-right", RegionRole::mesh},
    {"ear-left", RegionRole::mesh},       {"ear-right", RegionRole::mesh},
    {"throat", RegionRole::mesh},         {"back", RegionRole::mesh},
    {"crown", RegionRole::mesh},          {"neck", RegionRole::mesh}};

struct Decomposed {
  ScanGrid scan;
  LineSet lines;
  GridSurface surface;
  RegionMap map;

  explicit Decomposed(const sim::IdealScanOptions& options = {})
      : scan(sim::ideal_scan(sim::make_head_figure(), options)),
        lines(sim::head_default_lines({}, scan.metadata(), scan.n_angle(), scan.n_height())),
        surface(scan),
        map(decompose_regions(lines, &scan, &surface)) {}

  const Region& region(const std::string& name) const {
    const Region* r = map.find_region(name);
    if (r == nullptr) throw std::runtime_error("no region " + name);
    return *r;
  }
  // Mean scanned radius (mm) and mean u over the valid cells of a region.
  double mean_radius(const std::string& name) const { return mean_over(name, true); }
  double mean_u(const std::string& name) const { return mean_over(name, false); }

 private:
  double mean_over(const std::string& name, bool radius) const {
    const int id = region(name).id;
    double sum = 0;
    std::size_t n = 0;
    for (int v = 0; v < scan.n_height(); ++v) {
      for (int u = 0; u < scan.n_angle(); ++u) {
        if (map.region_at_cell(u, v) != id || !scan.valid(u, v)) continue;
        sum += radius ? double(scan.radius(u, v)) : double(u);
        ++n;
      }
    }
    if (n == 0) throw std::runtime_error("region " + name + " has no valid cell");
    return sum / double(n);
  }
};

class HeadRegions : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { head_ = new Decomposed(); }
  static void TearDownTestSuite() { delete head_; }
  static const Decomposed& head() { return *head_; }
  static const RegionMap& map() { return head_->map; }
  static inline Decomposed* head_ = nullptr;
};

std::string all_diagnostics(const RegionMap& m) {
  std::string s;
  for (const auto& d : m.diagnostics) s += "\n  " + d.message + " [" + to_string(d.code) + "]";
  return s;
}

TEST_F(HeadRegions, AreTheDesignedOnes) {
  ASSERT_EQ(map().regions.size(), kDesigned.size() + 1);
  std::size_t voids = 0;
  std::set<std::string> names;
  for (const Region& r : map().regions) {
    if (r.is_void) {
      ++voids;
      EXPECT_FALSE(r.label.has_value());
      continue;
    }
    names.insert(r.name);
    const auto it = kDesigned.find(r.name);
    ASSERT_NE(it, kDesigned.end()) << "unexpected region " << r.name;
    EXPECT_EQ(r.role, it->second) << r.name;
  }
  EXPECT_EQ(voids, 1u);
  EXPECT_EQ(names.size(), kDesigned.size());
  // The void is the cap above the crown: it reaches the top row and nothing below the crown line.
  const auto void_it =
      std::find_if(map().regions.begin(), map().regions.end(), [](const Region& r) { return r.is_void; });
  for (int u = 0; u < map().n_angle; u += 16) {
    EXPECT_EQ(map().region_at_cell(u, map().n_height - 1), void_it->id);
    EXPECT_NE(map().region_at_cell(u, map().n_height / 2), void_it->id);
  }
}

TEST_F(HeadRegions, NeedNothingFixed) { EXPECT_TRUE(map().diagnostics.empty()) << all_diagnostics(map()); }

TEST_F(HeadRegions, EachLabelLandsInItsOwnRegion) {
  const LineSet& lines = head().lines;
  ASSERT_EQ(lines.regions.size(), kDesigned.size());
  std::set<int> used;
  for (const Region& r : map().regions) {
    if (r.is_void) continue;
    ASSERT_TRUE(r.label.has_value()) << r.name;
    EXPECT_TRUE(used.insert(*r.label).second) << r.name;
    const RegionSettings& s = lines.regions[std::size_t(*r.label)];
    EXPECT_EQ(s.name, r.name);
    EXPECT_EQ(map().region_at_cell(int(std::lround(s.label.x())), int(std::lround(s.label.y()))), r.id)
        << r.name;
    if (s.target_edge_mm) {
      EXPECT_EQ(r.target_edge_mm, *s.target_edge_mm) << r.name;
    }
  }
  EXPECT_EQ(used.size(), lines.regions.size());
}

TEST_F(HeadRegions, DensityFollowsImportance) {
  for (const char* fine :
       {"nose", "upper-lip-left", "upper-lip-right", "lower-lip-left", "lower-lip-right"}) {
    EXPECT_LE(head().region(fine).target_edge_mm, 3.0) << fine;
    EXPECT_LT(head().region(fine).max_error_mm, head().lines.defaults.max_error_mm) << fine;
  }
  for (const char* coarse : {"back", "crown", "neck"}) {
    EXPECT_GE(head().region(coarse).target_edge_mm, 8.0) << coarse;
  }
  EXPECT_EQ(head().region("forehead").target_edge_mm, head().lines.defaults.target_edge_mm);
}

// Names of the regions across a region's boundary segments.
std::set<std::string> neighbours(const RegionMap& m, const std::string& name) {
  const int id = m.find_region(name)->id;
  std::set<std::string> out;
  for (const Segment& s : m.segments) {
    if (s.internal()) continue;
    if (s.left_region == id && s.right_region >= 0) out.insert(m.regions[std::size_t(s.right_region)].name);
    if (s.right_region == id && s.left_region >= 0) out.insert(m.regions[std::size_t(s.left_region)].name);
  }
  return out;
}

TEST_F(HeadRegions, BorderTheRegionsAroundThem) {
  const auto n = [&](const char* name) { return neighbours(map(), name); };
  using Names = std::set<std::string>;
  EXPECT_EQ(n("nose"), (Names{"cheek-left", "cheek-right", "upper-lip-left", "upper-lip-right"}));
  EXPECT_EQ(n("mouth"), (Names{"upper-lip-left", "upper-lip-right", "lower-lip-left", "lower-lip-right"}));
  EXPECT_EQ(n("upper-lip-right"),
            (Names{"nose", "mouth", "upper-lip-left", "cheek-right", "lower-lip-right"}));
  EXPECT_EQ(n("chin"), (Names{"lower-lip-left", "lower-lip-right", "jaw-left", "jaw-right", "throat"}));
  EXPECT_EQ(n("eye-left"), (Names{"cheek-left"}));
  EXPECT_EQ(n("eye-right"), (Names{"cheek-right"}));
  EXPECT_EQ(n("forehead"), (Names{"crown", "cheek-left", "cheek-right", "ear-left", "ear-right"}));
  EXPECT_EQ(n("cheek-left"),
            (Names{"forehead", "eye-left", "nose", "cheek-right", "upper-lip-left", "jaw-left", "ear-left"}));
  EXPECT_EQ(n("ear-right"), (Names{"forehead", "cheek-right", "jaw-right", "throat", "back"}));
  EXPECT_EQ(n("jaw-left"), (Names{"cheek-left", "lower-lip-left", "chin", "throat", "ear-left"}));
  EXPECT_EQ(n("throat"), (Names{"chin", "jaw-left", "jaw-right", "ear-left", "ear-right", "back", "neck"}));
  EXPECT_EQ(n("back"), (Names{"crown", "ear-left", "ear-right", "throat", "neck"}));
  const Names crown = n("crown");
  EXPECT_EQ(crown.size(), 3u);  // and the void above
  EXPECT_TRUE(crown.count("forehead") && crown.count("back"));
  EXPECT_EQ(n("neck"), (Names{"throat", "back"}));
  // Crown and neck are bands round the cylinder.
  for (const char* band : {"crown", "neck"}) {
    const Region& r = head().region(band);
    EXPECT_TRUE(std::any_of(r.boundaries.begin(), r.boundaries.end(), [](const BoundaryCycle& c) {
      return c.kind == BoundaryCycle::Kind::wrap;
    })) << band;
  }
}

TEST_F(HeadRegions, NoseStandsOutOfTheCheeks) {
  const double nose = head().mean_radius("nose");
  EXPECT_GT(nose, head().mean_radius("cheek-left") + 5.0);
  EXPECT_GT(nose, head().mean_radius("cheek-right") + 5.0);
}

TEST_F(HeadRegions, HolesSitOverTheMouthAndTheEyes) {
  double lips = 0;
  for (const char* r : {"upper-lip-left", "upper-lip-right", "lower-lip-left", "lower-lip-right"})
    lips += head().mean_radius(r) / 4.0;
  EXPECT_LT(head().mean_radius("mouth"), lips);  // the opening goes in
  EXPECT_LT(head().mean_radius("eye-left"), head().mean_radius("cheek-left"));
  EXPECT_LT(head().mean_radius("eye-right"), head().mean_radius("cheek-right"));
  // The painted mouth and eyes lie in the holes: dark red in the mouth, white and black in the eyes.
  const ScanGrid& g = head().scan;
  std::map<int, int> dark_red, sclera, pupil;
  for (int v = 0; v < g.n_height(); ++v) {
    for (int u = 0; u < g.n_angle(); ++u) {
      const Rgb8 c = g.texture(u, v);
      const int r = map().region_at_cell(u, v);
      dark_red[r] += c.r < 120 && c.r >= 2 * c.g && c.r > 30;
      sclera[r] += c.r > 235 && c.g > 235;
      pupil[r] += c.r < 30 && c.g < 30 && c.b < 30;
    }
  }
  const int mouth = head().region("mouth").id, in_mouth = dark_red[mouth];
  EXPECT_GT(in_mouth, 500);
  for (const auto& [r, n] : dark_red) {
    if (r != mouth) {
      EXPECT_LT(n, in_mouth / 20) << "mouth colour in " << map().regions[std::size_t(r)].name;
    }
  }
  for (const char* eye : {"eye-left", "eye-right"}) {
    const int id = head().region(eye).id;
    EXPECT_GT(sclera[id], 100) << eye;
    EXPECT_GT(pupil[id], 20) << eye;
  }
  for (const auto& [r, n] : sclera) {
    if (r != head().region("eye-left").id && r != head().region("eye-right").id) {
      EXPECT_EQ(n, 0) << "white of an eye in " << map().regions[std::size_t(r)].name;
    }
  }
  // Left is the character's left: the larger angle.
  const double front = g.u_at(std::numbers::pi);
  for (const char* left : {"eye-left", "cheek-left", "ear-left", "jaw-left", "upper-lip-left"})
    EXPECT_GT(head().mean_u(left), front) << left;
  for (const char* right : {"eye-right", "cheek-right", "ear-right", "jaw-right", "upper-lip-right"})
    EXPECT_LT(head().mean_u(right), front) << right;
}

TEST_F(HeadRegions, AreRealAreasThatAddUpToTheSurface) {
  double sum = 0;
  for (const Region& r : map().regions) {
    sum += r.area_mm2;
    if (r.is_void) continue;
    const double h = r.target_edge_mm;
    EXPECT_GT(r.area_mm2, 4.0 * std::sqrt(3.0) / 4.0 * h * h) << r.name;
    EXPECT_GT(r.cells, 0u) << r.name;
  }
  // The surface area of the valid cells, summed cell by cell: every cell belongs to exactly one region.
  double surface = 0;
  std::size_t valid = 0, unmeasured = 0, unassigned = 0;
  const ScanGrid& g = head().scan;
  for (int v = 0; v < g.n_height(); ++v) {
    for (int u = 0; u < g.n_angle(); ++u) {
      unassigned += map().region_at_cell(u, v) < 0;
      if (!g.valid(u, v)) continue;
      ++valid;
      const auto p = head().surface.evaluate(u, v);
      if (!p) {
        ++unmeasured;
        continue;
      }
      surface += std::sqrt(std::max(0.0, p->E * p->G - p->F * p->F));
    }
  }
  EXPECT_EQ(unassigned, 0u);
  EXPECT_LE(unmeasured, std::size_t(g.n_angle())) << "valid cells the surface cannot evaluate, of " << valid;
  // Regions measure area from differences of the samples (one-sided at a void's edge); the interpolated
  // surface's area element agrees to O(h^2): within 0.15 % over the whole head, most of it on the steep
  // rows at the crown's void.
  EXPECT_NEAR(sum, surface, 1.5e-3 * surface);
  EXPECT_GT(surface, 1e5);  // mm^2: a head, not a speck
}

TEST_F(HeadRegions, DecomposeTheSameWayEveryTime) {
  const RegionMap again = decompose_regions(head().lines, &head().scan, &head().surface);
  EXPECT_EQ(again.cell_region, map().cell_region);
  ASSERT_EQ(again.regions.size(), map().regions.size());
  for (std::size_t i = 0; i < again.regions.size(); ++i) {
    EXPECT_EQ(again.regions[i].name, map().regions[i].name);
    EXPECT_EQ(again.regions[i].area_mm2, map().regions[i].area_mm2);
  }
  EXPECT_EQ(again.segments.size(), map().segments.size());
}

TEST_F(HeadRegions, AreTheSameWithTheFaceAcrossTheAngleSeam) {
  // The angle origin at pi puts the seam down the middle of the face; lines there run past n_angle.
  sim::IdealScanOptions options;
  options.angle_origin_rad = std::numbers::pi;
  const Decomposed turned(options);
  EXPECT_TRUE(turned.map.diagnostics.empty()) << all_diagnostics(turned.map);
  ASSERT_EQ(turned.map.regions.size(), kDesigned.size() + 1);
  for (const auto& [name, role] : kDesigned) {
    const Region* r = turned.map.find_region(name);
    ASSERT_NE(r, nullptr) << name;
    EXPECT_EQ(r->role, role) << name;
    EXPECT_NEAR(r->area_mm2, head().region(name).area_mm2, 0.02 * head().region(name).area_mm2) << name;
  }
}

}  // namespace
}  // namespace scanmesh::meshing
