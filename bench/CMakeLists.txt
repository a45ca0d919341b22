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
