#include "embree_scene.hpp"

#include <fmt/format.h>

#include "scanmesh/base/error.hpp"

namespace scanmesh::sim {
namespace {

const char* embree_error_name(RTCError e) {
  switch (e) {
    case RTC_ERROR_NONE:
      return "no error";
    case RTC_ERROR_UNKNOWN:
      return "unknown error";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION:
      return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "unsupported CPU";
    case RTC_ERROR_CANCELLED:
      return "cancelled";
  }
  return "unrecognised error";
}

}  // namespace

void EmbreeScene::check(const char* step) const {
  const RTCError e = rtcGetDeviceError(device_.get());
  if (e != RTC_ERROR_NONE)
    throw Error(fmt::format("{}: Embree failed to {}: {}", what_, step, embree_error_name(e)));
}

EmbreeScene::EmbreeScene(const FigureMesh& figure, const char* what) : what_(what) {
  device_.reset(rtcNewDevice("threads=2"));
  if (!device_)
    throw Error(fmt::format("{}: Embree device creation failed: {}", what,
                            embree_error_name(rtcGetDeviceError(nullptr))));
  scene_.reset(rtcNewScene(device_.get()));
  check("create a scene");
  rtcSetSceneFlags(scene_.get(), RTC_SCENE_FLAG_ROBUST);  // no leaks between neighbouring triangles
  rtcSetSceneBuildQuality(scene_.get(), RTC_BUILD_QUALITY_HIGH);
  RTCGeometry geometry = rtcNewGeometry(device_.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
  check("create the triangle geometry");
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), figure.vertices.size()));
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), figure.triangles.size()));
  if (!vertices || !indices) {
    rtcReleaseGeometry(geometry);
    check("allocate the mesh buffers");
    throw Error(fmt::format("{}: Embree could not allocate the mesh buffers", what));
  }
  for (std::size_t i = 0; i < figure.vertices.size(); ++i)
    for (int c = 0; c < 3; ++c) vertices[3 * i + c] = figure.vertices[i][c];
  for (std::size_t t = 0; t < figure.triangles.size(); ++t)
    for (int c = 0; c < 3; ++c) indices[3 * t + c] = figure.triangles[t][c];
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(scene_.get(), geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(scene_.get());
  check("build the scene");
}

}  // namespace scanmesh::sim
