# libmodbus (Debian libmodbus-dev ships a pkg-config file, no CMake config). GLOBAL: the simulator's
# Modbus server links it too.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus>=3.1.6)

# scanmesh_protocol: the protocol definitions the drivers and the simulator share (register map, request
# codes, frame layout) and the device error category -- nothing else, so the simulator never sees a
# driver's code paths (DESIGN.md section 2).
add_library(scanmesh_protocol
  protocol/src/device_error.cpp
  protocol/src/head_protocol.cpp)
target_include_directories(scanmesh_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/protocol/include)
target_link_libraries(scanmesh_protocol PUBLIC scanmesh_grid PRIVATE ZLIB::ZLIB)
scanmesh_target_defaults(scanmesh_protocol)

# scanmesh_drivers: Modbus motion controller and sensor-head clients (DESIGN.md section 2) and the device
# configuration that names their transports.
pkg_check_modules(LIBUSB REQUIRED IMPORTED_TARGET libusb-1.0)
find_package(tomlplusplus 3 REQUIRED)
scanmesh_library(scanmesh_drivers
  SOURCES
    src/device_config.cpp
    src/motion_endpoint.cpp
    src/motion_controller.cpp
    src/head_stream.cpp
    src/head_client.cpp
    src/head_tcp_transport.cpp
    src/head_usb_transport.cpp
  PUBLIC_DEPS scanmesh_protocol
  PRIVATE_DEPS PkgConfig::LIBMODBUS PkgConfig::LIBUSB tomlplusplus::tomlplusplus fmt::fmt)
