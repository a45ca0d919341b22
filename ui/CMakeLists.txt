# scanmesh_ui: the `scanmesh` command line (and, later, the web server). A verb parses its options, calls
# one operation of app/ and prints the result: no operation logic lives here.
scanmesh_library(scanmesh_ui
  SOURCES
    src/cli.cpp
    src/progress_view.cpp
    src/print.cpp
    src/grid_commands.cpp
    src/sim_commands.cpp
    src/region_commands.cpp
    src/mesh_commands.cpp
    src/export_command.cpp
    src/report_command.cpp
    src/demo_command.cpp
    src/device_commands.cpp
    src/acquisition_commands.cpp
  PUBLIC_DEPS scanmesh_app
  PRIVATE_DEPS CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)

add_executable(scanmesh src/main.cpp)
target_link_libraries(scanmesh PRIVATE scanmesh_ui)
scanmesh_target_defaults(scanmesh)
