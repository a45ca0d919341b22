find_package(GTest REQUIRED)
include(GoogleTest)

# scanmesh_test(name SOURCES ... DEPS ...): one gtest executable, its cases registered with ctest.
function(scanmesh_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE SCANMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  scanmesh_target_defaults(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

scanmesh_test(grid_tests
  SOURCES
    grid/scan_grid_test.cpp
    grid/surface_test.cpp
    grid/scan_file_test.cpp
    grid/echo_file_test.cpp
    grid/line_set_test.cpp
    grid/image_test.cpp
  DEPS scanmesh_grid ZLIB::ZLIB)

scanmesh_test(sim_tests
  SOURCES
    sim/head_figure_test.cpp
    sim/mesh_loader_test.cpp
    sim/ideal_sampler_test.cpp
    sim/head_lines_test.cpp
  DEPS scanmesh_sim)

scanmesh_test(meshing_tests
  SOURCES
    meshing/regions_test.cpp
    meshing/head_regions_test.cpp
  DEPS scanmesh_meshing scanmesh_sim)

add_subdirectory(ui)
