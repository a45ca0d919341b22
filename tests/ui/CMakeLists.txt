scanmesh_test(ui_tests
  SOURCES cli_test.cpp device_cli_test.cpp cli_process_test.cpp acquisition_cli_test.cpp
  DEPS scanmesh_ui nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF fmt::fmt)
# The process tests run the real command.
target_compile_definitions(ui_tests PRIVATE SCANMESH_CLI="$<TARGET_FILE:scanmesh>")
add_dependencies(ui_tests scanmesh)
