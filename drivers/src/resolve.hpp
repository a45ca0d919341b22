#pragma once
// Host-name resolution with a deadline, for the drivers' TCP links (internal to the drivers module).
#include <netinet/in.h>

#include <chrono>
#include <cstdint>
#include <string>

namespace scanmesh::drivers {

/// The IPv4 address of `host` (a dotted address or a name), with `port`, resolved within `timeout`.
/// Throws DeviceError(unreachable) "cannot resolve host 'H' (reason)" or "... within N ms (the name
/// server does not answer; use the head's address instead)". `who` prefixes the message, e.g.
/// "sensor head at tcp://h:7600".
sockaddr_in resolve_ipv4(const std::string& host, std::uint16_t port, std::chrono::milliseconds timeout,
                         const std::string& who);

}  // namespace scanmesh::drivers
