scanmesh_test(ui_tests
  SOURCES cli_test.cpp device_cli_test.cpp
  DEPS scanmesh_ui nlohmann_json::nlohmann_json TinyGLTF::TinyGLTF fmt::fmt)
