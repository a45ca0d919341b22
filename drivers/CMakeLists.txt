# scanmesh_protocol: the protocol definitions the drivers and the simulator share (register map, request
# codes, frame layout) and the device error category -- nothing else, so the simulator never sees a
# driver's code paths (DESIGN.md section 2).
add_library(scanmesh_protocol
  protocol/src/device_error.cpp)
target_include_directories(scanmesh_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/protocol/include)
target_link_libraries(scanmesh_protocol PUBLIC scanmesh_grid)
scanmesh_target_defaults(scanmesh_protocol)

# scanmesh_drivers: Modbus motion controller and sensor-head clients (DESIGN.md section 2) and the device
# configuration that names their transports.
find_package(tomlplusplus 3 REQUIRED)
scanmesh_library(scanmesh_drivers
  SOURCES
    src/device_config.cpp
  PUBLIC_DEPS scanmesh_protocol
  PRIVATE_DEPS tomlplusplus::tomlplusplus fmt::fmt)
