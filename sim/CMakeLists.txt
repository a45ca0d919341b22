# scanmesh_sim: the simulated scanner. Figures to scan and the ideal cylindrical sampler; the motion
# controller (physics, fault plan, Modbus TCP / RTU-on-pty server). Never depends on scanmesh_drivers.
find_package(Threads REQUIRED)
scanmesh_library(scanmesh_sim
  SOURCES
    src/figure.cpp
    src/head_figure.cpp
    src/marching_tetrahedra.cpp
    src/mesh_loader.cpp
    src/stl_loader.cpp
    src/ideal_sampler.cpp
    src/embree_scene.cpp
    src/head_lines.cpp
    src/head_sim.cpp
    src/motion_sim.cpp
    src/motion_fault_plan.cpp
    src/modbus_server.cpp
    src/scanner_sim.cpp
    src/camera_sensor.cpp
    src/optics.cpp
    src/figure_camera.cpp
    src/appliance_scene.cpp
  PUBLIC_DEPS scanmesh_grid scanmesh_protocol
  PRIVATE_DEPS embree fmt::fmt nlohmann_json::nlohmann_json PkgConfig::LIBMODBUS Threads::Threads)

# The sensor head behind umockdev for the libusb client's tests: its own library so that only the USB tests
# and bench link GLib and umockdev.
find_package(PkgConfig REQUIRED)
pkg_check_modules(UMOCKDEV REQUIRED IMPORTED_TARGET umockdev-1.0)
scanmesh_library(scanmesh_sim_head_usb
  SOURCES src/head_usb_sim.cpp
  PUBLIC_DEPS scanmesh_sim
  PRIVATE_DEPS PkgConfig::UMOCKDEV fmt::fmt)
