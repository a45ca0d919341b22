cmake_minimum_required(VERSION 3.25)
project(scanmesh VERSION 0.1.0 LANGUAGES CXX)

# Project options. Every option is prefixed SCANMESH_ so that a cache typo is visible.
option(SCANMESH_WERROR "Treat compiler warnings as errors" OFF)
option(SCANMESH_BUILD_TESTS "Build the test suite" ON)
option(SCANMESH_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(SCANMESH_BUILD_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
option(SCANMESH_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(ScanmeshTargets)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(fmt REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(embree 3 REQUIRED)
find_package(CLI11 REQUIRED)

# Modules, lowest first: each may use only those listed before it (docs/architecture.md).
add_subdirectory(grid)
add_subdirectory(meshing)
add_subdirectory(drivers)
add_subdirectory(sim)
add_subdirectory(acquisition)
add_subdirectory(ui)

if(SCANMESH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SCANMESH_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(SCANMESH_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
