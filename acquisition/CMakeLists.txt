# scanmesh_acquisition: frames -> calibrated points -> ScanGrid (DESIGN.md section 5): peak extraction, the
# calibration stages, photos from disk. OpenCV appears in its .cpp files only, so that nothing including an
# acquisition header pays OpenCV's compile time. It uses drivers and grid, never a socket directly.
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d)
scanmesh_library(scanmesh_acquisition
  SOURCES
    src/peaks.cpp
    src/photo.cpp
    src/intrinsics.cpp
    src/calibration_file.cpp
    src/triangulation.cpp
    src/geometry_calibration.cpp
    src/scan_grid_builder.cpp
    src/scan_journal.cpp
    src/reference_objects.cpp
  PUBLIC_DEPS scanmesh_drivers scanmesh_grid scanmesh_base
  PRIVATE_DEPS scanmesh_render opencv_core opencv_imgproc opencv_imgcodecs opencv_calib3d fmt::fmt
               nlohmann_json::nlohmann_json)
target_include_directories(scanmesh_acquisition SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
