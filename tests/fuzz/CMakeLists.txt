# libFuzzer targets, one per loader. Built with clang (preset "asan"); scripts/test runs each for a bounded
# time from its seed corpus in tests/fuzz/corpus/<name>/.
function(scanmesh_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endfunction()

# The libraries under test get coverage instrumentation too. In the sanitizer build (preset "asan") the
# same libraries also serve the unit tests, which then run without the fuzzer's runtime: the coverage hooks
# fall back to the sanitizer runtime's own. Edge counters only, without fuzzer-no-link's comparison
# tracing, which calls out on every comparison and would slow the unit tests' numeric code; the fuzz
# targets' own code keeps it. The sanitizers themselves come from scanmesh_target_defaults there (CMake
# drops a repeated option, so repeating them here would undo meshing's -fno-sanitize=vptr).
foreach(lib scanmesh_base scanmesh_grid scanmesh_meshing scanmesh_export scanmesh_sim scanmesh_protocol
            scanmesh_drivers scanmesh_acquisition)
  target_compile_options(${lib} PRIVATE -fsanitize-coverage=inline-8bit-counters,pc-table)
  if(NOT SCANMESH_SANITIZE)
    target_compile_options(${lib} PRIVATE -fsanitize=address,undefined)
  endif()
endforeach()
if(NOT SCANMESH_SANITIZE)
  # As in the sanitizer build: CGAL's arrangement iterators fail UBSan's vptr check inside CGAL's headers.
  target_compile_options(scanmesh_meshing PRIVATE -fno-sanitize=vptr)
endif()

scanmesh_fuzzer(fuzz_scan_file SOURCES fuzz_scan_file.cpp DEPS scanmesh_grid)
scanmesh_fuzzer(fuzz_echo_file SOURCES fuzz_echo_file.cpp DEPS scanmesh_grid)
scanmesh_fuzzer(fuzz_line_set SOURCES fuzz_line_set.cpp DEPS scanmesh_grid)
scanmesh_fuzzer(fuzz_png SOURCES fuzz_png.cpp DEPS scanmesh_base)
scanmesh_fuzzer(fuzz_obj SOURCES fuzz_obj.cpp DEPS scanmesh_sim)
scanmesh_fuzzer(fuzz_ply SOURCES fuzz_ply.cpp DEPS scanmesh_sim)
scanmesh_fuzzer(fuzz_stl SOURCES fuzz_stl.cpp DEPS scanmesh_sim)
scanmesh_fuzzer(fuzz_regions SOURCES fuzz_regions.cpp DEPS scanmesh_meshing fmt::fmt)
target_include_directories(fuzz_regions PRIVATE ${PROJECT_SOURCE_DIR}/tests)
scanmesh_fuzzer(fuzz_mesh_job SOURCES fuzz_mesh_job.cpp DEPS scanmesh_export)
scanmesh_fuzzer(fuzz_mesh_document SOURCES fuzz_mesh_document.cpp DEPS scanmesh_export nlohmann_json::nlohmann_json)
scanmesh_fuzzer(fuzz_mesh_state SOURCES fuzz_mesh_state.cpp DEPS scanmesh_export)
scanmesh_fuzzer(fuzz_device_config SOURCES fuzz_device_config.cpp DEPS scanmesh_drivers)

# The sensor head's URI and frame-stream parsers.
scanmesh_fuzzer(fuzz_head_uri SOURCES fuzz_head_uri.cpp DEPS scanmesh_drivers)
scanmesh_fuzzer(fuzz_head_frame SOURCES fuzz_head_frame.cpp DEPS scanmesh_drivers)
scanmesh_fuzzer(fuzz_fault_plan SOURCES fuzz_fault_plan.cpp DEPS scanmesh_sim)
scanmesh_fuzzer(fuzz_device_uri SOURCES fuzz_device_uri.cpp DEPS scanmesh_drivers)
# The whole path from lines through regions to the mesh, on small grids.
scanmesh_fuzzer(fuzz_mesh_lines SOURCES fuzz_mesh_lines.cpp DEPS scanmesh_meshing fmt::fmt)
target_include_directories(fuzz_mesh_lines PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# The head client's TCP transport loop against a peer that sends the input.
scanmesh_fuzzer(fuzz_head_tcp SOURCES fuzz_head_tcp.cpp DEPS scanmesh_drivers)
# The calibration file and the photo decoder of the acquisition stages.
scanmesh_fuzzer(fuzz_calibration_file SOURCES fuzz_calibration_file.cpp DEPS scanmesh_acquisition)
scanmesh_fuzzer(fuzz_photo SOURCES fuzz_photo.cpp DEPS scanmesh_acquisition)
