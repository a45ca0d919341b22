#pragma once
// The simulated sensor head on USB: a umockdev testbed holding the head's device node
// (/dev/bus/usb/001/002, VID:PID and descriptors of docs/protocol.md) and an ioctl handler that answers the
// kernel's usbdevfs interface (capabilities, claim/release, control and bulk URBs: submit, reap, discard)
// from a HeadDevice, so the real libusb client runs against it unchanged. The process must run under
// `umockdev-wrapper` (LD_PRELOAD), and the sim must exist before libusb is initialised.
#include <memory>

#include "scanmesh/sim/head_sim.hpp"

namespace scanmesh::sim {

class HeadUsbSim {
 public:
  explicit HeadUsbSim(HeadSimConfig config);
  ~HeadUsbSim();  ///< removes the testbed; close libusb handles to it first
  HeadUsbSim(const HeadUsbSim&) = delete;
  HeadUsbSim& operator=(const HeadUsbSim&) = delete;

  /// Whether this process runs under umockdev's preload library (else libusb would see the real bus).
  static bool available();

  HeadDevice& device() noexcept;
  /// Cable pulled: every URB in flight and every new one fails with ENODEV; the laser goes off.
  void unplug();
  /// Cable back: the device answers again (the host must reopen it).
  void replug();
  /// The next bulk IN transfer fails with `error` instead of carrying bytes: EPIPE (an endpoint stall) or
  /// EIO (a transfer error). The device itself is unchanged and keeps streaming. (EOVERFLOW is not
  /// offered: Debian 12's libusb reports a multi-URB transfer that overflowed while its other URBs are
  /// still queued, and then reaps them into the freed transfer.)
  void fail_next_bulk(int error);
  /// CLEAR_HALT requests the host has sent since the sim started.
  int clear_halts() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace scanmesh::sim
