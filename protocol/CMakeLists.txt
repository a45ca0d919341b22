# scanmesh_protocol: the protocol definitions the drivers and the simulator share (register map, request
# codes, frame layout) and the device error category -- nothing else, so the simulator never sees a
# driver's code paths (DESIGN.md section 2).
add_library(scanmesh_protocol
  src/device_error.cpp
  src/head_protocol.cpp)
target_include_directories(scanmesh_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# libdeflate's CRC-32 (the zlib / IEEE one) uses the CPU's carry-less multiply: about three times zlib's
# speed, which a frame stream at camera rate needs (bench/head_bench.cpp).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)
target_link_libraries(scanmesh_protocol PUBLIC scanmesh_base PRIVATE PkgConfig::LIBDEFLATE)
scanmesh_target_defaults(scanmesh_protocol)

