// getaddrinfo() has no timeout: with an unreachable name server it blocks for the resolver's own
// timeouts and retries (10 s and more), and laser-off paths that reconnect would wait behind it. glibc's
// asynchronous getaddrinfo_a() with gai_suspend() bounds the wait; no Debian library offers a bounded
// lookup with less machinery (c-ares would add a dependency for this one call).
#include "resolve.hpp"

#include <arpa/inet.h>
#include <netdb.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <memory>

#include "scanmesh/protocol/device_error.hpp"

namespace scanmesh::drivers {

namespace {

/// One lookup's state. getaddrinfo_a() writes into it from its own thread until the lookup ends, so a
/// lookup that could not be cancelled keeps it alive (leaked) rather than letting it be written after
/// free.
struct Lookup {
  std::string host;
  addrinfo hints{};
  gaicb request{};
  gaicb* list[1] = {&request};
};

}  // namespace

sockaddr_in resolve_ipv4(const std::string& host, std::uint16_t port, std::chrono::milliseconds timeout,
                         const std::string& who) {
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(port);
  if (::inet_pton(AF_INET, host.c_str(), &address.sin_addr) == 1) return address;

  auto lookup = std::make_unique<Lookup>();
  lookup->host = host;
  lookup->hints.ai_family = AF_INET;
  lookup->hints.ai_socktype = SOCK_STREAM;
  lookup->request.ar_name = lookup->host.c_str();
  lookup->request.ar_request = &lookup->hints;
  if (const int rc = ::getaddrinfo_a(GAI_NOWAIT, lookup->list, 1, nullptr); rc != 0) {
    throw DeviceError(DeviceFault::unreachable,
                      fmt::format("{}: cannot resolve host '{}' ({})", who, host, ::gai_strerror(rc)));
  }
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int rc = EAI_INPROGRESS;
  for (;;) {
    rc = ::gai_error(&lookup->request);
    if (rc != EAI_INPROGRESS) break;
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::steady_clock::duration::zero()) break;
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(left).count();
    const timespec wait{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
    const gaicb* const pending[1] = {&lookup->request};
    ::gai_suspend(pending, 1, &wait);  // returns on completion, timeout or a signal; the loop re-checks
  }
  if (rc == EAI_INPROGRESS) {
    if (::gai_cancel(&lookup->request) == EAI_NOTCANCELED) {
      (void)lookup.release();  // still being written by the resolver's thread: see Lookup
    } else if (lookup->request.ar_result != nullptr) {
      ::freeaddrinfo(lookup->request.ar_result);
    }
    throw DeviceError(DeviceFault::unreachable,
                      fmt::format("{}: cannot resolve host '{}' within {} ms (the name server does not "
                                  "answer; give the address instead of the name)",
                                  who, host, timeout.count()));
  }
  if (rc != 0) {
    throw DeviceError(DeviceFault::unreachable,
                      fmt::format("{}: cannot resolve host '{}' ({})", who, host, ::gai_strerror(rc)));
  }
  addrinfo* found = lookup->request.ar_result;
  for (const addrinfo* a = found; a != nullptr; a = a->ai_next) {
    if (a->ai_family == AF_INET && a->ai_addrlen >= sizeof address) {
      std::memcpy(&address.sin_addr, &reinterpret_cast<const sockaddr_in*>(a->ai_addr)->sin_addr,
                  sizeof address.sin_addr);
      ::freeaddrinfo(found);
      return address;
    }
  }
  ::freeaddrinfo(found);
  throw DeviceError(DeviceFault::unreachable, fmt::format("{}: host '{}' has no IPv4 address", who, host));
}

}  // namespace scanmesh::drivers
