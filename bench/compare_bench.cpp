// The region mesher side by side with gmsh and CGAL on the same region boundaries, in one run, measured in
// 3D with the project's own quality measures (DESIGN.md 4.3): the product's default path (refined to each
// region's error bound) and its front alone beside every peer. Prints one table, the ratios per case, and
// the targets as PASS / MISS lines on the median over cases; asserts nothing. Method: docs/meshing.md,
// "Comparison with gmsh and CGAL".
//
// Usage: bench_compare [--repeats N] [--case SUBSTRING]...   (best of N runs per method, default 3)
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "compare_peers.hpp"
#include "scanmesh/grid/surface.hpp"
#include "scanmesh/meshing/mesher.hpp"
#include "scanmesh/meshing/quality.hpp"
#include "scanmesh/sim/figure.hpp"
#include "scanmesh/sim/head_lines.hpp"
#include "scanmesh/sim/ideal_sampler.hpp"

namespace {

using namespace scanmesh;
using bench::PeerResult;
using bench::RegionInput;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// A surface with the map of regions drawn on it. The grid is what the regions' void areas come from.
struct Fixture {
  std::string name;
  std::unique_ptr<Surface> owned_surface;
  std::unique_ptr<ScanGrid> grid;
  const Surface* surface = nullptr;
  meshing::RegionMap map;
};

std::unique_ptr<Fixture> head_fixture() {
  auto f = std::make_unique<Fixture>();
  f->name = "head";
  f->grid = std::make_unique<ScanGrid>(sim::ideal_scan(sim::make_head_figure()));
  const LineSet lines =
      sim::head_default_lines({}, f->grid->metadata(), f->grid->n_angle(), f->grid->n_height());
  f->owned_surface = std::make_unique<GridSurface>(*f->grid);
  f->surface = f->owned_surface.get();
  f->map = meshing::decompose_regions(lines, f->grid.get(), f->surface);
  return f;
}

LineSet box_lines(int n_angle, int n_height, std::vector<Vec2> box, Vec2 inside, const char* name,
                  double edge_mm) {
  LineSet s;
  s.n_angle = n_angle;
  s.n_height = n_height;
  s.lines.push_back({"box", "", true, std::move(box), {}});
  RegionSettings in;
  in.label = inside;
  in.name = name;
  RegionSettings rest;
  rest.label = Vec2(4, n_height / 2.0);
  rest.name = "rest";
  rest.role = RegionRole::hole;
  s.regions = {in, rest};
  s.defaults.target_edge_mm = edge_mm;
  return s;
}

std::unique_ptr<Fixture> analytic_fixture(std::string name, std::unique_ptr<AnalyticSurface> surface,
                                          const LineSet& lines) {
  auto f = std::make_unique<Fixture>();
  f->name = std::move(name);
  f->grid = std::make_unique<ScanGrid>(surface->sample());
  f->owned_surface = std::move(surface);
  f->surface = f->owned_surface.get();
  f->map = meshing::decompose_regions(lines, f->grid.get(), f->surface);
  return f;
}

// A cylinder of radius 100 mm with square cells (2.45 mm), a square region of 128 x 96 cells meshed at
// 4 mm: index space is the cylinder's development, nearly flat -- every method's easy case.
std::unique_ptr<Fixture> cylinder_fixture() {
  constexpr int kA = 256, kH = 128;
  GridMetadata m;
  m.height_step_mm = 2 * std::numbers::pi * 100.0 / kA;
  auto s = std::make_unique<AnalyticSurface>(AnalyticSurface::cylinder(100.0, kA, kH, m));
  return analytic_fixture(
      "cylinder", std::move(s),
      box_lines(kA, kH, {{64, 16}, {192, 16}, {192, 112}, {64, 112}}, {128, 64}, "square", 4.0));
}

// The steep ridge of tests/meshing/mesher_test.cpp: a Gaussian ridge of 40 mm on a 100 mm cylinder, flanks
// up to about 76 degrees to the cylinder, meshed at 4 mm -- where meshing in index space breaks down.
std::unique_ptr<Fixture> ridge_fixture() {
  constexpr int kA = 256, kH = 128;
  GridMetadata m;
  m.height_step_mm = 2 * std::numbers::pi * 100.0 / kA;
  RadialFunction f;
  f.eval = [](double theta, double) -> std::optional<std::array<double, 6>> {
    constexpr double kAmp = 40.0, kSigma = 0.06;
    const double d = std::remainder(theta - std::numbers::pi, 2 * std::numbers::pi);
    const double g = std::exp(-d * d / (2 * kSigma * kSigma));
    const double s2 = kSigma * kSigma;
    return std::array<double, 6>{
        100.0 + kAmp * g, -kAmp * g * d / s2, 0.0, kAmp * g * (d * d / (s2 * s2) - 1.0 / s2), 0.0, 0.0};
  };
  auto s = std::make_unique<AnalyticSurface>(std::move(f), kA, kH, m);
  return analytic_fixture(
      "ridge", std::move(s),
      box_lines(kA, kH, {{98, 20}, {158, 20}, {158, 108}, {98, 108}}, {128, 64}, "ridge", 4.0));
}

// --- the product's mesher -----------------------------------------------------------------------------

struct OurRun {
  meshing::TriangleMesh mesh;  // node sizes as the peers get them (measure_of_ours)
  std::vector<double> region_seconds;
  double total_seconds = 0;
};

// Best of `repeats` meshings of the whole map in one mode: with `refine` the product's default path (what
// `scanmesh mesh` runs: clean-up and refinement to each region's error bound), without it the front and
// clean-up alone, meshing to a size like the peers. Each region's time is its RegionMeshReport::seconds
// (front, clean-up and refinement, from the shared boundary on), the minimum over the repeats.
OurRun run_ours(const Fixture& f, meshing::ConstructionMode mode, bool refine, int repeats) {
  OurRun run;
  meshing::MesherOptions o;
  o.mode = mode;
  o.refine_to_error_bound = refine;
  run.region_seconds.assign(f.map.regions.size(), 1e300);
  run.total_seconds = 1e300;
  for (int k = 0; k < repeats; ++k) {
    const auto t = Clock::now();
    const meshing::RegionMesher m(f.map, *f.surface, o);
    run.total_seconds = std::min(run.total_seconds, since(t));
    for (const auto& r : m.reports()) {
      run.region_seconds[std::size_t(r.region)] =
          std::min(run.region_seconds[std::size_t(r.region)], r.seconds);
    }
    if (k + 1 == repeats) run.mesh = m.mesh();
  }
  // The same rule for the local target h as every peer gets: the boundary initialization's size at
  // boundary nodes, the region's target everywhere else (the rotative construction records shortened
  // sides in node_size_mm; here they count against the region's target like anyone else's).
  for (std::size_t n = 0; n < run.mesh.node_count(); ++n) {
    const auto& o2 = run.mesh.node_origin[n];
    if (o2.kind == meshing::NodeOrigin::Kind::interior) {
      run.mesh.node_size_mm[n] = f.map.regions[std::size_t(o2.id)].target_edge_mm;
    }
  }
  return run;
}

// --- region boundaries as peer input ------------------------------------------------------------------

// The region's boundary loops and internal lines, from the mesher's segment chains, in one chart; nullopt
// with the reason when there is no plain polygon chart.
std::optional<RegionInput> region_input(const Fixture& f, const meshing::TriangleMesh& mesh, int region,
                                        std::string& why) {
  const meshing::Region& reg = f.map.regions[std::size_t(region)];
  const double period = f.map.n_angle;
  RegionInput in;
  in.surface = f.surface;
  in.n_angle = f.map.n_angle;
  in.n_height = f.map.n_height;
  in.region = region;
  in.target_mm = reg.target_edge_mm;
  in.bound_mm = reg.max_error_mm;
  std::vector<int> local(mesh.node_count(), -1);
  // Appends node `g` at u nearest `ref_u`; returns its local index.
  auto add = [&](int g, double ref_u) {
    if (local[std::size_t(g)] < 0) {
      local[std::size_t(g)] = int(in.uv.size());
      in.uv.push_back(mesh.uv_near(g, ref_u));
      in.xyz.push_back(mesh.xyz[std::size_t(g)]);
      in.size_mm.push_back(mesh.node_size_mm[std::size_t(g)]);
    }
    return local[std::size_t(g)];
  };
  double centre_u = 0;
  for (std::size_t c = 0; c < reg.boundaries.size(); ++c) {
    const meshing::BoundaryCycle& cycle = reg.boundaries[c];
    if (cycle.kind == meshing::BoundaryCycle::Kind::wrap) {
      why = "wraps the whole turn (a band): no plain polygon chart";
      return std::nullopt;
    }
    if (c == 0 && cycle.kind != meshing::BoundaryCycle::Kind::outer) {
      why = "has no outer boundary";
      return std::nullopt;
    }
    std::vector<int> nodes;
    for (const meshing::SegmentUse& use : cycle.uses) {
      std::vector<int> chain = mesh.segment_nodes[std::size_t(use.segment)];
      if (chain.size() < 2) {
        why = fmt::format("segment {} has no chain", use.segment);
        return std::nullopt;
      }
      if (!use.forward) std::reverse(chain.begin(), chain.end());
      nodes.insert(nodes.end(), chain.begin(), chain.end() - 1);  // the next use starts at the last node
    }
    // Unwrap along the loop; a loop that comes back a turn away is a band after all.
    std::vector<int> loop;
    double u = c == 0 ? mesh.uv[std::size_t(nodes.front())].x() : centre_u;
    double winding = 0;
    for (std::size_t i = 0; i <= nodes.size(); ++i) {
      const Vec2 p = mesh.uv_near(nodes[i % nodes.size()], u);
      winding += p.x() - u;
      u = p.x();
      if (i == 0) winding = 0;
      if (i < nodes.size()) loop.push_back(add(nodes[i], u));
    }
    if (std::abs(winding) > 0.5 * period) {
      why = "its boundary winds once around the turn: no plain polygon chart";
      return std::nullopt;
    }
    if (c == 0) {
      double sum = 0;
      for (int l : loop) sum += in.uv[std::size_t(l)].x();
      centre_u = sum / double(loop.size());
    }
    in.loops.push_back(std::move(loop));
  }
  for (int s : reg.internal_segments) {
    const auto& chain = mesh.segment_nodes[std::size_t(s)];
    std::vector<int> line;
    double u = centre_u;
    for (int g : chain) {
      u = mesh.uv_near(g, u).x();
      line.push_back(add(g, u));
    }
    in.lines.push_back(std::move(line));
  }
  in.set_up_size_table();
  return in;
}

// --- measuring ----------------------------------------------------------------------------------------

struct Row {
  std::string case_name, method;
  bool ran = false;
  std::string why;  // failure or skip reason
  double seconds = 0;
  meshing::QualitySummary q;
  meshing::ApproximationError err;
  std::string note;
};

Row measure(const std::string& case_name, const std::string& method, const meshing::TriangleMesh& mesh,
            const Surface& surface, int region, double target_mm, double seconds, std::string note) {
  Row r;
  r.case_name = case_name;
  r.method = method;
  r.ran = true;
  r.seconds = seconds;
  r.q = meshing::measure_quality(mesh, region);
  // Sampled at a quarter of the region's target, as the product's reports do.
  r.err = meshing::approximation_error(mesh, surface, region, 0.25 * target_mm);
  r.note = std::move(note);
  return r;
}

// Best of `repeats` runs of a peer: the smallest time, the last run's mesh.
template <typename Run>
Row peer_row(const std::string& case_name, const std::string& method, const RegionInput& in, int repeats,
             Run run) {
  PeerResult best;
  double seconds = 1e300, setup = 1e300;
  for (int k = 0; k < repeats; ++k) {
    PeerResult r = run();
    if (!r.failure.empty()) {
      Row row;
      row.case_name = case_name;
      row.method = method;
      row.why = r.failure;
      return row;
    }
    seconds = std::min(seconds, r.seconds);
    setup = std::min(setup, r.setup_seconds);
    best = std::move(r);
  }
  std::string note = best.note;
  if (setup > 0) note += fmt::format("set-up {:.1f} ms", setup * 1e3);
  while (note.size() >= 2 && note.compare(note.size() - 2, 2, "; ") == 0) note.resize(note.size() - 2);
  return measure(case_name, method, best.mesh, *in.surface, -1, in.target_mm, seconds, note);
}

double rms(const meshing::ApproximationError& e) {
  return std::max(e.mesh_to_surface_rms_mm, e.surface_to_mesh_rms_mm);
}

void print_row(const Row& r) {
  if (!r.ran) {
    fmt::print("{:<21} {:<22} {}\n", r.case_name, r.method, fmt::format("not run: {}", r.why));
    return;
  }
  fmt::print(
      "{:<21} {:<22} {:>9.2f} {:>7} {:>7} {:>6.3f} {:>6.1f}% {:>6.1f} {:>6.1f}% {:>7.3f} {:>7.3f}  {}\n",
      r.case_name, r.method, r.seconds * 1e3, r.q.triangles, r.q.nodes, r.q.gamma_mean,
      100 * r.q.share_gamma_above_0_9, r.q.min_angle_deg, 100 * r.q.edge_conformance, r.err.hausdorff_mm,
      rms(r.err), r.note);
}

const char* kOursDefault = "ours default (refined)";
const char* kOurs = "ours rotative";
const char* kOurs2d = "ours 2d";
const char* kGmshFD = "gmsh Frontal-Delaunay";
const char* kGmshDel = "gmsh Delaunay";
const char* kGmshSurface = "gmsh FD on the surface";
const char* kMesh2 = "CGAL Mesh_2";
const char* kGmshSquare = "gmsh FD, square cells";
const char* kGmshBamg = "gmsh BAMG, metric";
const char* kMesh2Square = "CGAL Mesh_2, sq. cells";
const char* kMesh2Lloyd = "CGAL Mesh_2 + Lloyd";
const char* kIso = "CGAL isotropic remesh";
const char* kDecim = "CGAL GH decimation";

const Row* find(const std::vector<Row>& rows, const std::string& c, const char* method) {
  for (const Row& r : rows) {
    if (r.case_name == c && r.method == method && r.ran) return &r;
  }
  return nullptr;
}

}  // namespace

int main(int argc, char** argv) {
  int repeats = 3;
  std::vector<std::string> only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeats" && i + 1 < argc) {
      repeats = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--case" && i + 1 < argc) {
      only.emplace_back(argv[++i]);
    } else {
      fmt::print(stderr, "usage: bench_compare [--repeats N] [--case SUBSTRING]...\n");
      return 2;
    }
  }
  auto wanted = [&](const std::string& c) {
    if (only.empty()) return true;
    return std::any_of(only.begin(), only.end(),
                       [&](const std::string& s) { return c.find(s) != std::string::npos; });
  };

  std::vector<std::unique_ptr<Fixture>> fixtures;
  fixtures.push_back(head_fixture());
  fixtures.push_back(cylinder_fixture());
  fixtures.push_back(ridge_fixture());

  std::vector<Row> rows;
  std::vector<std::string> cases;
  double head_default_seconds = 0;
  for (const auto& f : fixtures) {
    const OurRun full = run_ours(*f, meshing::ConstructionMode::rotative, true, repeats);
    const OurRun rot = run_ours(*f, meshing::ConstructionMode::rotative, false, repeats);
    const OurRun flat = run_ours(*f, meshing::ConstructionMode::planar, false, repeats);
    fmt::print(
        "{}: whole map meshed in {:.1f} ms by the default path (rotative, refined to the error bounds), "
        "{:.1f} ms by the rotative front alone, {:.1f} ms in 2d (boundary initialization and assembly "
        "included; the table's times are per region, without them)\n",
        f->name, full.total_seconds * 1e3, rot.total_seconds * 1e3, flat.total_seconds * 1e3);
    if (f->name == "head") head_default_seconds = full.total_seconds;
    for (const meshing::Region& reg : f->map.regions) {
      if (!reg.meshed()) continue;
      const std::string c = fmt::format("{}/{}", f->name, reg.name);
      if (!wanted(c)) continue;
      const double h = reg.target_edge_mm;
      const int id = reg.id;
      std::string why;
      const auto in = region_input(*f, rot.mesh, id, why);
      if (!in) {
        fmt::print("{:<21} skipped: {}\n", c, why);
        continue;
      }
      cases.push_back(c);
      rows.push_back(
          measure(c, kOursDefault, full.mesh, *f->surface, id, h, full.region_seconds[std::size_t(id)], ""));
      rows.push_back(
          measure(c, kOurs, rot.mesh, *f->surface, id, h, rot.region_seconds[std::size_t(id)], ""));
      rows.push_back(
          measure(c, kOurs2d, flat.mesh, *f->surface, id, h, flat.region_seconds[std::size_t(id)], ""));
      rows.push_back(peer_row(c, kGmshFD, *in, repeats, [&] { return bench::gmsh_mesh(*in, 6); }));
      rows.push_back(peer_row(c, kGmshDel, *in, repeats, [&] { return bench::gmsh_mesh(*in, 5); }));
      rows.push_back(
          peer_row(c, kGmshSurface, *in, repeats, [&] { return bench::gmsh_surface_mesh(*in, 6); }));
      rows.push_back(
          peer_row(c, kGmshBamg, *in, repeats, [&] { return bench::gmsh_mesh(*in, bench::kBamg); }));
      rows.push_back(peer_row(c, kMesh2, *in, repeats, [&] { return bench::cgal_mesh2(*in, false); }));
      rows.push_back(peer_row(c, kMesh2Lloyd, *in, repeats, [&] { return bench::cgal_mesh2(*in, true); }));
      {
        // gmsh and Mesh_2 again in a chart scaled to square cells (their isotropic size then fits the
        // surface wherever the cells are as oblong as the region's median).
        const bench::ScaledSurface scaled(*f->surface, bench::square_cell_scale(*in));
        const RegionInput sq = bench::scaled_input(*in, scaled);
        const std::string scale_note = fmt::format("v scaled by {:.2f}; ", scaled.scale());
        auto noted = [&](PeerResult r) {
          r.note = scale_note + r.note;
          return r;
        };
        rows.push_back(peer_row(c, kGmshSquare, sq, repeats, [&] { return noted(bench::gmsh_mesh(sq, 6)); }));
        rows.push_back(
            peer_row(c, kMesh2Square, sq, repeats, [&] { return noted(bench::cgal_mesh2(sq, false)); }));
      }
      rows.push_back(peer_row(c, kIso, *in, repeats, [&] { return bench::cgal_isotropic(*in); }));
      const std::size_t vertices = find(rows, c, kOurs)->q.nodes;
      rows.push_back(
          peer_row(c, kDecim, *in, repeats, [&] { return bench::cgal_decimation(*in, vertices); }));
      std::fflush(stdout);
    }
  }

  fmt::print(
      "\nBest of {} runs; time: the method's own algorithm (ours: the region's front and clean-up from the "
      "shared boundary; gmsh: generate(2); Mesh_2: CDT of the boundary + refinement [+ Lloyd]; CGAL grid "
      "peers: the remeshing / collapse call). All measures in 3D on the scan surface.\n",
      repeats);
  fmt::print("{:<21} {:<22} {:>9} {:>7} {:>7} {:>6} {:>7} {:>6} {:>7} {:>7} {:>7}  {}\n", "case", "method",
             "time ms", "tris", "verts", "γ mean", "γ>0.9", "minang", "conform", "Hd max", "RMS mm", "notes");
  for (const Row& r : rows) print_row(r);

  // --- ratios and the issues' targets ---
  fmt::print(
      "\nRatios per case (ours = the rotative front without refinement, as the peers mesh to a size; "
      "default = the product's default path, refined to the error bound)\n");
  fmt::print("{:<21} {:>8} {:>8} {:>9} {:>10} {:>8} {:>9} {:>10} {:>9} {:>9} {:>9}\n", "case", "γ/FD",
             "γ>.9/FD", "speed×FD", "default×FD", "γdef/GS", "γ>.9d/GS", "default×GS", "speed×M2", "Hd/decim",
             "γ>.9/dec");
  int quality_pass = 0, quality_n = 0, decim_pass = 0, decim_n = 0, surface_pass = 0, surface_n = 0;
  std::vector<double> speed_fd, speed_default_fd, speed_m2, speed_default_gs;
  std::vector<std::string> misses;
  for (const std::string& c : cases) {
    const Row* o = find(rows, c, kOurs);
    const Row* full = find(rows, c, kOursDefault);
    const Row* fd = find(rows, c, kGmshFD);
    const Row* gs = find(rows, c, kGmshSurface);
    const Row* m2 = find(rows, c, kMesh2);
    const Row* dec = find(rows, c, kDecim);
    auto ratio = [](double a, double b) { return b > 0 ? fmt::format("{:.2f}", a / b) : std::string("inf"); };
    fmt::print(
        "{:<21} {:>8} {:>8} {:>9} {:>10} {:>8} {:>9} {:>10} {:>9} {:>9} {:>9}\n", c,
        fd ? ratio(o->q.gamma_mean, fd->q.gamma_mean) : "-",
        fd ? ratio(o->q.share_gamma_above_0_9, fd->q.share_gamma_above_0_9) : "-",
        fd ? ratio(fd->seconds, o->seconds) : "-", fd && full ? ratio(fd->seconds, full->seconds) : "-",
        gs && full ? ratio(full->q.gamma_mean, gs->q.gamma_mean) : "-",
        gs && full ? ratio(full->q.share_gamma_above_0_9, gs->q.share_gamma_above_0_9) : "-",
        gs && full ? ratio(gs->seconds, full->seconds) : "-", m2 ? ratio(m2->seconds, o->seconds) : "-",
        dec ? ratio(o->err.hausdorff_mm, dec->err.hausdorff_mm) : "-",
        dec ? ratio(o->q.share_gamma_above_0_9, dec->q.share_gamma_above_0_9) : "-");
    if (fd) {
      ++quality_n;
      if (o->q.gamma_mean >= fd->q.gamma_mean && o->q.share_gamma_above_0_9 >= fd->q.share_gamma_above_0_9) {
        ++quality_pass;
      } else {
        misses.push_back(
            fmt::format("quality below gmsh FD on {} (γ mean {:.3f} vs {:.3f}, γ>0.9 {:.1f}% vs {:.1f}%)", c,
                        o->q.gamma_mean, fd->q.gamma_mean, 100 * o->q.share_gamma_above_0_9,
                        100 * fd->q.share_gamma_above_0_9));
      }
      if (o->seconds > 0) speed_fd.push_back(fd->seconds / o->seconds);
      if (full && full->seconds > 0) speed_default_fd.push_back(fd->seconds / full->seconds);
    }
    if (gs && full) {
      // The product's default path against gmsh meshing the same surface: the target pairs.
      ++surface_n;
      if (full->q.gamma_mean >= gs->q.gamma_mean &&
          full->q.share_gamma_above_0_9 >= gs->q.share_gamma_above_0_9) {
        ++surface_pass;
      } else {
        misses.push_back(fmt::format(
            "default path's quality below gmsh FD on the surface on {} (γ mean {:.3f} vs {:.3f}, γ>0.9 "
            "{:.1f}% vs {:.1f}%)",
            c, full->q.gamma_mean, gs->q.gamma_mean, 100 * full->q.share_gamma_above_0_9,
            100 * gs->q.share_gamma_above_0_9));
      }
      if (full->seconds > 0) speed_default_gs.push_back(gs->seconds / full->seconds);
    }
    if (m2 && o->seconds > 0) speed_m2.push_back(m2->seconds / o->seconds);
    if (dec) {
      ++decim_n;
      const bool hd = o->err.hausdorff_mm <= 1.5 * dec->err.hausdorff_mm;
      const bool share = o->q.share_gamma_above_0_9 >= 3 * dec->q.share_gamma_above_0_9;
      if (hd && share) {
        ++decim_pass;
      } else {
        misses.push_back(fmt::format(
            "vs decimation on {}: Hausdorff {:.3f} vs {:.3f} mm ({:.2f}x), γ>0.9 {:.1f}% vs "
            "{:.1f}% ({:.2f}x)",
            c, o->err.hausdorff_mm, dec->err.hausdorff_mm, o->err.hausdorff_mm / dec->err.hausdorff_mm,
            100 * o->q.share_gamma_above_0_9, 100 * dec->q.share_gamma_above_0_9,
            o->q.share_gamma_above_0_9 / std::max(1e-12, dec->q.share_gamma_above_0_9)));
      }
    }
  }
  // The median over cases: a sum would be the head's nose and ears, whatever the other cases do.
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  auto verdict = [](bool ok) { return ok ? "PASS" : "MISS"; };
  fmt::print("\nTargets (printed, never asserted)\n");
  fmt::print("{}  quality (γ mean and share γ>0.9) >= gmsh Frontal-Delaunay on every case: {} of {} cases\n",
             verdict(quality_n > 0 && quality_pass == quality_n), quality_pass, quality_n);
  fmt::print("{}  front speed >= 10x gmsh Frontal-Delaunay: median {:.1f}x over {} cases\n",
             verdict(median(speed_fd) >= 10), median(speed_fd), speed_fd.size());
  fmt::print(
      "{}  default path speed >= 5x gmsh Frontal-Delaunay in index space: median {:.1f}x over {} cases\n",
      verdict(median(speed_default_fd) >= 5), median(speed_default_fd), speed_default_fd.size());
  fmt::print(
      "{}  default path speed >= 5x gmsh Frontal-Delaunay on the scan surface: median {:.1f}x over {} "
      "cases\n",
      verdict(median(speed_default_gs) >= 5), median(speed_default_gs), speed_default_gs.size());
  fmt::print(
      "{}  default path quality (γ mean and share γ>0.9) >= gmsh FD on the scan surface on every case: {} of "
      "{} cases\n",
      verdict(surface_n > 0 && surface_pass == surface_n), surface_pass, surface_n);
  fmt::print("{}  front speed >= CGAL Mesh_2: median {:.2f}x over {} cases\n", verdict(median(speed_m2) >= 1),
             median(speed_m2), speed_m2.size());
  if (head_default_seconds > 0) {
    fmt::print("{}  the head's default mesh, refinement included, under 300 ms: {:.0f} ms\n",
               verdict(head_default_seconds < 0.3), head_default_seconds * 1e3);
  }
  fmt::print(
      "{}  at equal vertex count: Hausdorff <= 1.5x and share γ>0.9 >= 3x the decimation peer's: {} of {} "
      "cases\n",
      verdict(decim_n > 0 && decim_pass == decim_n), decim_pass, decim_n);
  for (const std::string& m : misses) fmt::print("      {}\n", m);
  return 0;
}
