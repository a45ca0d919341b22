#pragma once
// The two sensor-head transports, internal to the drivers module (SensorHead reaches them through
// open_head_transport).
#include <memory>

#include "scanmesh/drivers/head_client.hpp"

namespace scanmesh::drivers {

std::unique_ptr<HeadTransport> open_head_tcp(const HeadEndpoint& endpoint, HeadDeadline deadline);
std::unique_ptr<HeadTransport> open_head_usb(const HeadEndpoint& endpoint, HeadDeadline deadline);

/// Milliseconds left until `deadline`, at least 1 (0 means "no timeout" to libusb and poll waits forever
/// on a negative value).
int head_ms_left(HeadDeadline deadline) noexcept;

}  // namespace scanmesh::drivers
