#pragma once
// Small grids built in code for the format tests.
#include <random>
#include <string>

#include "base/test_files.hpp"
#include "scanmesh/grid/scan_grid.hpp"

namespace scanmesh::testing {

/// A grid with varied radii, a void patch, texture everywhere and full metadata; fixed seed.
inline ScanGrid varied_grid(int n_angle = 64, int n_height = 48) {
  GridMetadata m;
  m.angle_origin_rad = 0.125;
  m.height_origin_mm = 12.5;
  m.height_step_mm = 0.75;
  m.device_id = "sim:test";
  m.calibration_id = "cal-2026-12-01";
  m.capture_time = "2026-12-14T04:37:00Z";
  m.notes = "format test grid";
  ScanGrid g(n_angle, n_height, m);
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> r(40.0f, 140.0f);
  for (int iv = 0; iv < n_height; ++iv) {
    for (int iu = 0; iu < n_angle; ++iu) {
      const bool hole = iu > 10 && iu < 20 && iv > 5 && iv < 12;
      if (!hole) g.set_radius(iu, iv, r(rng));
      g.set_texture(iu, iv, Rgb8{std::uint8_t(iu * 4), std::uint8_t(iv * 5), std::uint8_t(iu ^ iv)});
    }
  }
  return g;
}

}  // namespace scanmesh::testing
