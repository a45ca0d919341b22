find_package(GTest REQUIRED)
find_package(TinyGLTF REQUIRED)  # the independent glTF reader of the export tests
include(GoogleTest)

# scanmesh_test(name SOURCES ... DEPS ...): one gtest executable, its cases registered with ctest.
function(scanmesh_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;ENVIRONMENT" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE SCANMESH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  scanmesh_target_defaults(${name})
  if(ARG_ENVIRONMENT)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 ENVIRONMENT "${ARG_ENVIRONMENT}")
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
  endif()
endfunction()

scanmesh_test(base_tests
  SOURCES
    base/image_test.cpp
    base/progress_test.cpp
    base/atomic_file_test.cpp
  DEPS scanmesh_base)

scanmesh_test(grid_tests
  SOURCES
    grid/scan_grid_test.cpp
    grid/surface_test.cpp
    grid/scan_file_test.cpp
    grid/echo_file_test.cpp
    grid/line_set_test.cpp
  DEPS scanmesh_grid ZLIB::ZLIB)

scanmesh_test(sim_tests
  SOURCES
    sim/head_figure_test.cpp
    sim/mesh_loader_test.cpp
    sim/ideal_sampler_test.cpp
    sim/head_lines_test.cpp
    sim/motion_sim_test.cpp
  DEPS scanmesh_sim)

scanmesh_test(meshing_tests
  SOURCES
    meshing/regions_test.cpp
    meshing/head_regions_test.cpp
    meshing/boundary_test.cpp
    meshing/construction_test.cpp
    meshing/quality_test.cpp
    meshing/hausdorff_test.cpp
    meshing/mesh_edit_test.cpp
    meshing/mesher_test.cpp
    meshing/front_test.cpp
  DEPS scanmesh_meshing scanmesh_sim fmt::fmt)

# The front is internal to the mesher; its own rules are tested directly.
target_include_directories(meshing_tests PRIVATE ${PROJECT_SOURCE_DIR}/meshing/src)

scanmesh_test(render_tests
  SOURCES
    render/grid_pictures_test.cpp
    render/mesh_picture_test.cpp
    render/mesh_render_test.cpp
  DEPS scanmesh_render scanmesh_sim fmt::fmt)

scanmesh_test(export_tests
  SOURCES
    export/mesh_io_test.cpp
    export/mesh_export_test.cpp
    export/mesh_document_test.cpp
    export/mesh_state_test.cpp
  DEPS scanmesh_export scanmesh_render scanmesh_sim TinyGLTF::TinyGLTF fmt::fmt)

# The protocol definitions against docs/protocol.md.
scanmesh_test(protocol_tests
  SOURCES
    protocol/head_protocol_doc_test.cpp
    protocol/motion_protocol_doc_test.cpp
  DEPS scanmesh_protocol fmt::fmt)

# Property tests with a fixed seed, so a run is repeatable; RC_PARAMS overrides it by hand.
find_package(rapidcheck REQUIRED)
scanmesh_test(meshing_property_tests
  SOURCES
    meshing/regions_property_test.cpp
    meshing/mesher_property_test.cpp
  DEPS scanmesh_meshing rapidcheck fmt::fmt
  ENVIRONMENT "RC_PARAMS=seed=20261214 max_success=150 verbose_progress=0")

# The operations both front-ends stand on, on the in-process simulator and scratch folders.
scanmesh_test(app_tests
  SOURCES
    app/mesh_project_test.cpp
    app/scanner_session_test.cpp
    app/head_golden_test.cpp
    app/scan_test.cpp
    app/calibration_run_test.cpp
  DEPS scanmesh_app nlohmann_json::nlohmann_json fmt::fmt)

add_subdirectory(ui)

# The sensor head: client, stream parser and URI over TCP against the simulated head, and the protocol
# document check.
scanmesh_test(head_tests
  SOURCES
    drivers/head_client_test.cpp
    sim/head_sim_test.cpp
  DEPS scanmesh_drivers scanmesh_sim fmt::fmt)

# The libusb path against the simulated head behind umockdev. umockdev works by LD_PRELOAD, so the binary
# runs through umockdev-wrapper as one ctest test; without umockdev its cases skip and say why.
add_executable(head_usb_tests drivers/head_usb_test.cpp)
target_link_libraries(head_usb_tests PRIVATE scanmesh_drivers scanmesh_sim_head_usb fmt::fmt GTest::gtest
                                             GTest::gtest_main)
scanmesh_target_defaults(head_usb_tests)
find_program(SCANMESH_UMOCKDEV_WRAPPER umockdev-wrapper)
if(SCANMESH_UMOCKDEV_WRAPPER)
  add_test(NAME head_usb_tests COMMAND ${SCANMESH_UMOCKDEV_WRAPPER} $<TARGET_FILE:head_usb_tests>)
else()
  add_test(NAME head_usb_tests COMMAND head_usb_tests)
endif()
# A case that skips (umockdev missing) makes the whole test Skipped, which scripts/test refuses in CI.
set_tests_properties(head_usb_tests PROPERTIES TIMEOUT 300 SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
if(SCANMESH_SANITIZE)
  # umockdev's preload library comes before the ASan runtime in the library list; ASan works regardless.
  set_tests_properties(head_usb_tests PROPERTIES ENVIRONMENT
                       "ASAN_OPTIONS=verify_asan_link_order=0:detect_leaks=1:abort_on_error=1")
endif()

# The device drivers against the in-process simulator over real transports (loopback TCP, a pty pair).
scanmesh_test(drivers_tests
  SOURCES
    drivers/device_config_test.cpp
    drivers/scanner_sim_test.cpp
    drivers/motion_endpoint_test.cpp
    drivers/motion_controller_test.cpp
    drivers/motion_fault_test.cpp
    drivers/motion_mbpoll_test.cpp
    drivers/link_bounds_test.cpp
  DEPS scanmesh_drivers scanmesh_sim fmt::fmt)

# Acquisition: peak extraction against the stripe renderer's ground truth, photos, the calibration stages
# (on the real chessboard photos in ../shared/data too) and the calibration file.
scanmesh_test(acquisition_tests
  SOURCES
    acquisition/peaks_test.cpp
    acquisition/intrinsics_test.cpp
    acquisition/calibration_file_test.cpp
    acquisition/peaks_property_test.cpp
    acquisition/rendered_calibration_test.cpp
    acquisition/rendered_scan_test.cpp
    acquisition/head_frames_test.cpp
    acquisition/scan_journal_test.cpp
  DEPS scanmesh_acquisition scanmesh_sim rapidcheck fmt::fmt
  ENVIRONMENT "RC_PARAMS=seed=20261224 max_success=400 verbose_progress=0")
