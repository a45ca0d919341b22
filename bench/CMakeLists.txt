# Benchmarks: each measures a product path against a named reference in the same run and prints ratios.
# Run them with scripts/bench (not part of scripts/test: tests never assert times).
find_package(benchmark REQUIRED)

add_library(scanmesh_bench_main STATIC bench_main.cpp)
target_link_libraries(scanmesh_bench_main PUBLIC benchmark::benchmark fmt::fmt)
scanmesh_target_defaults(scanmesh_bench_main)

function(scanmesh_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} scanmesh_bench_main)
  scanmesh_target_defaults(${name})
endfunction()

scanmesh_bench(bench_grid SOURCES grid_bench.cpp DEPS scanmesh_grid)
scanmesh_bench(bench_sim SOURCES sim_bench.cpp DEPS scanmesh_sim embree)
scanmesh_bench(bench_meshing SOURCES meshing_bench.cpp mesher_bench.cpp DEPS scanmesh_meshing scanmesh_sim CGAL::CGAL)

# The side-by-side comparison with gmsh and CGAL on the same region boundaries (issue 5 item 4): one run of
# each method, its own table and PASS / MISS lines, so no Google Benchmark harness. Debian's libgmsh-dev
# ships no CMake config.
find_path(SCANMESH_GMSH_INCLUDE_DIR gmsh.h REQUIRED)
find_library(SCANMESH_GMSH_LIBRARY gmsh REQUIRED)
add_executable(bench_compare compare_bench.cpp compare_peers.cpp compare_gmsh.cpp compare_mesh2.cpp
                             compare_grid_peers.cpp)
target_include_directories(bench_compare SYSTEM PRIVATE ${SCANMESH_GMSH_INCLUDE_DIR})
target_link_libraries(bench_compare PRIVATE scanmesh_meshing scanmesh_sim CGAL::CGAL Eigen3::Eigen fmt::fmt
                                            ${SCANMESH_GMSH_LIBRARY})
scanmesh_target_defaults(bench_compare)
# GCC 12 reports Eigen's 4x4 quadrics inside CGAL's Garland-Heckbert policies as maybe uninitialized once
# they are inlined (a false positive in library code); the rest of the bench keeps the warning.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(compare_grid_peers.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()

# Sensor-head frame throughput over TCP and the umockdev libusb path (run under umockdev-wrapper).
scanmesh_bench(bench_head SOURCES head_bench.cpp DEPS scanmesh_drivers scanmesh_sim_head_usb ZLIB::ZLIB)
# Modbus round trips to the simulated motion controller, client against a raw libmodbus loop (issue 6).
scanmesh_bench(bench_motion SOURCES motion_bench.cpp DEPS scanmesh_drivers scanmesh_sim PkgConfig::LIBMODBUS)
# Peak extraction against a plain per-row argmax + centre-of-mass loop (issue 13).
scanmesh_bench(bench_acquisition SOURCES peaks_bench.cpp DEPS scanmesh_acquisition scanmesh_sim)
# The full scan on the simulated appliance against its renderer alone, and at time scale 1 against the
# camera's frame rate (issue 13). A standalone run, like bench_compare; the scan tests' true geometry.
add_executable(bench_scan scan_bench.cpp)
target_include_directories(bench_scan PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_scan PRIVATE scanmesh_app fmt::fmt)
scanmesh_target_defaults(bench_scan)
