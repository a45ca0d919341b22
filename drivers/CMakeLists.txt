# libmodbus (Debian libmodbus-dev ships a pkg-config file, no CMake config). GLOBAL: the simulator's
# Modbus server links it too.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus>=3.1.6)

# scanmesh_protocol: the protocol definitions the drivers and the simulator share (register map, request
# codes, frame layout) and the device error category -- nothing else, so the simulator never sees a
# driver's code paths (DESIGN.md section 2).
add_library(scanmesh_protocol
  protocol/src/device_error.cpp)
target_include_directories(scanmesh_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/protocol/include)
target_link_libraries(scanmesh_protocol PUBLIC scanmesh_grid)
scanmesh_target_defaults(scanmesh_protocol)

# scanmesh_drivers: Modbus motion controller and sensor-head clients (DESIGN.md section 2).
scanmesh_library(scanmesh_drivers
  SOURCES
    src/motion_endpoint.cpp
    src/motion_controller.cpp
  PUBLIC_DEPS scanmesh_protocol
  PRIVATE_DEPS PkgConfig::LIBMODBUS fmt::fmt)
