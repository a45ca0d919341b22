#pragma once
// One figure as an Embree scene: what the ideal sampler and the camera renderer trace rays against.
#include <embree3/rtcore.h>

#include <memory>

#include "scanmesh/sim/figure.hpp"

namespace scanmesh::sim {

class EmbreeScene {
 public:
  /// Builds the scene (robust, high quality). `what` names the user in errors ("ideal scan").
  /// Throws Error when Embree fails.
  EmbreeScene(const FigureMesh& figure, const char* what);
  RTCScene get() const noexcept { return scene_.get(); }
  /// Throws Error naming `what` and the step if the device recorded an error.
  void check(const char* step) const;

 private:
  struct DeviceDeleter {
    void operator()(RTCDevice d) const { rtcReleaseDevice(d); }
  };
  struct SceneDeleter {
    void operator()(RTCScene s) const { rtcReleaseScene(s); }
  };
  const char* what_;
  std::unique_ptr<RTCDeviceTy, DeviceDeleter> device_;
  std::unique_ptr<RTCSceneTy, SceneDeleter> scene_;
};

}  // namespace scanmesh::sim
