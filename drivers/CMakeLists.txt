# scanmesh_drivers: Modbus motion controller and sensor-head clients (DESIGN.md section 2).
# Declared now to fix the dependency order; the protocol clients arrive with the driver work.
add_library(scanmesh_drivers INTERFACE)
