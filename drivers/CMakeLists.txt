# libmodbus (Debian libmodbus-dev ships a pkg-config file, no CMake config). GLOBAL: the simulator's
# Modbus server links it too.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBMODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus>=3.1.6)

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
    src/resolve.cpp
    src/head_tcp_transport.cpp
    src/head_usb_transport.cpp
  PUBLIC_DEPS scanmesh_protocol
  PRIVATE_DEPS PkgConfig::LIBMODBUS PkgConfig::LIBUSB tomlplusplus::tomlplusplus fmt::fmt)
