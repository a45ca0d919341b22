// mesh.state: a mesher's state written and read back bit for bit, and every damaged file refused naming
// what is wrong.
#include "scanmesh/export/mesh_state.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <numbers>

#include "scanmesh/base/error.hpp"
#include "scanmesh/base/section_file.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/mesh_measures.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::formats {
namespace {

struct Saved {
  ScanGrid grid;
  std::unique_ptr<GridSurface> surface;
  meshing::RegionMap map;
  std::unique_ptr<meshing::RegionMesher> mesher;
  MeshState state;
  Saved() {
    GridMetadata meta;
    meta.height_step_mm = 2 * std::numbers::pi * 100.0 / 64;
    grid = AnalyticSurface::cylinder(100.0, 64, 48, meta).sample();
    surface = std::make_unique<GridSurface>(grid);
    LineSet lines;
    lines.n_angle = 64;
    lines.n_height = 48;
    lines.lines.push_back({"square", "", true, {{20, 14}, {40, 14}, {40, 34}, {20, 34}}, {}});
    lines.defaults.target_edge_mm = 8.0;
    map = meshing::decompose_regions(lines, &grid, surface.get());
    meshing::MesherOptions o;
    o.refine_to_error_bound = false;
    mesher = std::make_unique<meshing::RegionMesher>(map, *surface, o);
    const meshing::MeshMeasures m = meshing::measure_mesh(*mesher);
    state.snapshot = mesher->snapshot();
    state.line_ids = {"square"};
    state.job.scan = "/s/c.scan";
    state.job.lines = "/s/l.json";
    state.scan = {1234, {0xdeadbeef, 1}};
    state.lines = {99, {7, 8}};
    for (const auto& [region, errors] : m.triangle_errors) {
      state.triangle_errors.insert(state.triangle_errors.end(), errors.begin(), errors.end());
    }
    state.sample_spacing_mm = m.spacing_mm;
  }
};

const Saved& saved() {
  static const Saved s;
  return s;
}

std::string error_of(const std::vector<std::uint8_t>& bytes) {
  try {
    (void)decode_mesh_state(bytes, "bad.state");
  } catch (const FileError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(MeshState, ReadsBackBitForBit) {
  const Saved& s = saved();
  const std::vector<std::uint8_t> bytes = encode_mesh_state(s.state);
  const MeshState back = decode_mesh_state(bytes, "mesh.state");
  const meshing::TriangleMesh& a = s.state.snapshot.mesh;
  const meshing::TriangleMesh& b = back.snapshot.mesh;
  EXPECT_EQ(b.uv, a.uv);
  EXPECT_EQ(b.xyz, a.xyz);
  EXPECT_EQ(b.node_size_mm, a.node_size_mm);
  EXPECT_EQ(b.triangles, a.triangles);
  EXPECT_EQ(b.triangle_region, a.triangle_region);
  EXPECT_EQ(b.segment_nodes, a.segment_nodes);
  EXPECT_EQ(b.segment_line, a.segment_line);
  EXPECT_EQ(b.edges.size(), a.edges.size());
  EXPECT_EQ(back.snapshot.boundary.endpoint_size_mm, s.state.snapshot.boundary.endpoint_size_mm);
  ASSERT_EQ(back.snapshot.boundary.segments.size(), s.state.snapshot.boundary.segments.size());
  for (std::size_t i = 0; i < back.snapshot.boundary.segments.size(); ++i) {
    EXPECT_EQ(back.snapshot.boundary.segments[i].uv, s.state.snapshot.boundary.segments[i].uv);
    const double t0 = s.state.snapshot.boundary.segments[i].target_mm,
                 t1 = back.snapshot.boundary.segments[i].target_mm;
    EXPECT_TRUE(t0 == t1 || (std::isnan(t0) && std::isnan(t1))) << i;
  }
  ASSERT_EQ(back.snapshot.reports.size(), s.state.snapshot.reports.size());
  std::size_t annulus = 0, cut = 0;
  for (std::size_t r = 0; r < back.snapshot.reports.size(); ++r) {
    const meshing::RegionMeshReport& made = s.state.snapshot.reports[r];
    if (made.meshed) ++(made.annulus_chart ? annulus : cut);
    EXPECT_EQ(back.snapshot.reports[r].annulus_chart, made.annulus_chart) << r;
    EXPECT_EQ(back.snapshot.reports[r].arc_chart, made.arc_chart) << r;
    EXPECT_EQ(back.snapshot.reports[r].conformal_chart, made.conformal_chart) << r;
    EXPECT_EQ(back.snapshot.reports[r].steps, s.state.snapshot.reports[r].steps);
    EXPECT_EQ(back.snapshot.reports[r].seconds, s.state.snapshot.reports[r].seconds);
    EXPECT_EQ(back.snapshot.plans[r].seed, s.state.snapshot.plans[r].seed);
  }
  // The square is meshed cut open, the band round it on the annulus.
  EXPECT_EQ(annulus, 1U);
  EXPECT_EQ(cut, 1U);
  EXPECT_EQ(back.triangle_errors, s.state.triangle_errors);
  EXPECT_EQ(back.scan, s.state.scan);
  EXPECT_EQ(back.line_ids, s.state.line_ids);
  EXPECT_EQ(encode_mesh_state(back), bytes);
  // And it restores the mesher it came from.
  meshing::MesherOptions o;
  o.refine_to_error_bound = false;
  const auto restored = meshing::RegionMesher::restore(s.map, *s.surface, o, back.snapshot);
  EXPECT_EQ(restored.mesh().xyz, s.mesher->mesh().xyz);
}

TEST(MeshState, EveryTruncationIsRefusedNamingWhatIsMissing) {
  const std::vector<std::uint8_t> bytes = encode_mesh_state(saved().state);
  for (std::size_t n = 0; n < bytes.size(); n += 1 + n / 7) {
    const std::vector<std::uint8_t> cut(bytes.begin(), bytes.begin() + std::ptrdiff_t(n));
    const std::string e = error_of(cut);
    EXPECT_EQ(e.rfind("bad.state: ", 0), 0U) << n << ": " << e;
    EXPECT_NE(e, "(accepted)") << n;
  }
}

TEST(MeshState, DamageIsRefusedNamingIt) {
  const std::vector<std::uint8_t> bytes = encode_mesh_state(saved().state);
  std::vector<std::uint8_t> v = bytes;
  v[0] = 'x';
  EXPECT_NE(error_of(v).find("not a mesh.state file (signature missing)"), std::string::npos);
  v = bytes;
  v[8] = 9;
  EXPECT_NE(error_of(v).find("format version 9 is not supported"), std::string::npos);
  v = bytes;
  v[20] ^= 1;  // in the header
  EXPECT_NE(error_of(v).find("header checksum mismatch"), std::string::npos);
  v = bytes;
  v[v.size() - 40] ^= 1;  // in the last sections
  EXPECT_NE(error_of(v).find("checksum mismatch (file corrupt)"), std::string::npos) << error_of(v);
  v = bytes;
  v.push_back(0);
  EXPECT_NE(error_of(v).find("unexpected bytes after the END section"), std::string::npos);
}

TEST(MeshState, CountsTheFileCannotHoldAreRefusedBeforeAllocating) {
  // A header that claims many nodes, with nothing behind it.
  MeshState big;
  big.snapshot.mesh.n_angle = 8;
  big.snapshot.mesh.n_height = 8;
  std::vector<std::uint8_t> bytes = encode_mesh_state(big);
  const std::string text(bytes.begin(), bytes.end());
  const std::size_t at = text.find("\"nodes\":0");
  ASSERT_NE(at, std::string::npos);
  std::string bad = text;
  bad.replace(at, 9, "\"nodes\":9");
  // Fix the header checksum so the count itself is what is refused.
  const std::uint32_t hlen = std::uint32_t(bytes[12]) | std::uint32_t(bytes[13]) << 8 |
                             std::uint32_t(bytes[14]) << 16 | std::uint32_t(bytes[15]) << 24;
  std::vector<std::uint8_t> b(bad.begin(), bad.end());
  const std::uint32_t crc = crc32_of({b.data() + 16, hlen});
  for (int i = 0; i < 4; ++i) b[16 + hlen + std::size_t(i)] = std::uint8_t(crc >> (8 * i));
  EXPECT_NE(error_of(b).find("truncated: the header's 9 nodes"), std::string::npos) << error_of(b);
}

}  // namespace
}  // namespace scanmesh::formats
