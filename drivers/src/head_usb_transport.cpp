// The sensor head over USB (libusb): vendor control requests on interface 0, frames from bulk IN 0x81,
// reassembled across bulk transfers by HeadStreamParser. Every libusb call gets a finite timeout.
#include <libusb.h>

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <vector>

#include "head_transports.hpp"

namespace scanmesh::drivers {

namespace {

constexpr std::size_t bulk_transfer_size = 64 * 1024;

class HeadUsbTransport final : public HeadTransport {
 public:
  HeadUsbTransport(const HeadEndpoint& e, HeadDeadline deadline)
      : endpoint_(e),
        uri_(e.serial.empty()
                 ? fmt::format("usb://{:04X}:{:04X}", e.vendor_id, e.product_id)
                 : fmt::format("usb://{:04X}:{:04X}?serial={}", e.vendor_id, e.product_id, e.serial)),
        transfers_() {
    if (const int rc = libusb_init(&context_); rc != 0) {
      throw DeviceError(DeviceFault::unreachable, fmt::format("sensor head at {}: libusb cannot start ({})",
                                                              uri_, libusb_error_name(rc)));
    }
    try {
      open(deadline);
    } catch (...) {
      libusb_exit(context_);
      throw;
    }
  }
  ~HeadUsbTransport() override {
    close();
    libusb_exit(context_);
  }
  HeadUsbTransport(const HeadUsbTransport&) = delete;
  HeadUsbTransport& operator=(const HeadUsbTransport&) = delete;

  std::vector<std::uint8_t> control(head::Request code, std::span<const std::uint8_t> data,
                                    HeadDeadline deadline) override {
    const auto* info = head::find_request(static_cast<std::uint8_t>(code));
    const std::string_view name = info ? info->name : "?";
    if (!handle_) lost(fmt::format("not open; cannot send {}", name));
    const bool in = info && info->direction == head::Direction::in;
    std::vector<std::uint8_t> bytes(in ? info->length : data.size());
    if (!in) std::copy(data.begin(), data.end(), bytes.begin());
    const int rc = libusb_control_transfer(
        handle_, in ? head::usb_request_type_in : head::usb_request_type_out, static_cast<std::uint8_t>(code),
        0, head::usb_interface, bytes.data(), static_cast<std::uint16_t>(bytes.size()),
        static_cast<unsigned>(head_ms_left(deadline)));
    if (rc >= 0) {
      bytes.resize(static_cast<std::size_t>(rc));
      return in ? bytes : std::vector<std::uint8_t>{};
    }
    if (rc == LIBUSB_ERROR_PIPE) {
      // A stall: the head refused; GET_STATUS says why.
      std::string why = "request stalled";
      std::array<std::uint8_t, head::status_length> status{};
      const int s = libusb_control_transfer(
          handle_, head::usb_request_type_in, static_cast<std::uint8_t>(head::Request::get_status), 0,
          head::usb_interface, status.data(), status.size(), static_cast<unsigned>(head_ms_left(deadline)));
      if (s == static_cast<int>(status.size())) why = head::to_string(head::decode_status(status).last_error);
      throw DeviceError(DeviceFault::refused,
                        fmt::format("sensor head at {} refused {}: {}", uri_, name, why));
    }
    fail_transfer(rc, name);
  }

  // Frames stream through `endpoint_.transfers` bulk IN transfers kept queued: while the host parses
  // what one brought, the others are already on the bus, so the stream does not stop between transfers as
  // it does with one synchronous transfer at a time. Completions arrive in submission order (one endpoint),
  // are fed to the parser in that order from libusb's event handling, and each transfer is submitted again
  // at once. libusb's sync API would serialise them; its async API is used directly, the waits bounded by
  // libusb_handle_events_timeout_completed.
  std::optional<HeadStreamEvent> next_event(HeadDeadline deadline) override {
    if (!handle_) lost("not open");
    bool stall_cleared = false;
    for (;;) {
      if (auto e = parser_.next()) return e;
      if (failure_ != 0) {
        const int rc = failure_;
        failure_ = 0;
        if (rc == LIBUSB_ERROR_PIPE && !stall_cleared) {
          // The endpoint halted: clear it and read on once. A frame cut by the stall is dropped by the
          // parser's resync and reported by the counters; a second stall in one wait is a fault.
          stall_cleared = true;
          cancel_transfers();
          if (libusb_clear_halt(handle_, head::usb_bulk_in_endpoint) == 0) continue;
        }
        cancel_transfers();
        fail_transfer(rc, "frame read");
      }
      if (HeadClock::now() >= deadline) return std::nullopt;
      submit_transfers();
      if (failure_ != 0) continue;
      const int ms = head_ms_left(deadline);
      timeval wait{ms / 1000, (ms % 1000) * 1000};
      int done = 0;
      const int rc = libusb_handle_events_timeout_completed(context_, &wait, &done);
      if (rc != 0 && rc != LIBUSB_ERROR_INTERRUPTED && rc != LIBUSB_ERROR_TIMEOUT)
        fail_transfer(rc, "frame read");
    }
  }

  void discard_stream() override {
    cancel_transfers();
    parser_.reset();
  }

  void reopen(HeadDeadline deadline) override {
    close();
    open(deadline);
  }

  void close() noexcept override {
    cancel_transfers();
    // One the bus never gave back is left allocated (and its buffer with it): freeing it would let libusb
    // write into freed memory should it complete after all.
    bool all_back = true;
    for (Transfer& t : transfers_) {
      if (t.in_flight) {
        all_back = false;
      } else {
        libusb_free_transfer(t.transfer);
        t.transfer = nullptr;
      }
    }
    if (all_back) {
      transfers_.clear();
    } else {
      abandoned_.push_back(std::move(transfers_));
      transfers_.clear();
    }
    order_.clear();
    failure_ = 0;
    if (handle_) {
      libusb_release_interface(handle_, head::usb_interface);
      libusb_close(handle_);
    }
    handle_ = nullptr;
    parser_.reset();
  }

  const std::string& uri() const noexcept override { return uri_; }

 private:
  [[noreturn]] void lost(std::string_view what) {
    throw DeviceError(
        DeviceFault::unreachable,
        fmt::format("sensor head at {}: {} (check the USB cable and the head's power, then reconnect)", uri_,
                    what));
  }

  [[noreturn]] void fail_transfer(int rc, std::string_view what) {
    if (rc == LIBUSB_ERROR_TIMEOUT) {
      throw DeviceError(
          DeviceFault::timeout,
          fmt::format("sensor head at {} did not answer {} within the timeout (head busy or hung; "
                      "power-cycle it)",
                      uri_, what));
    }
    if (rc == LIBUSB_ERROR_NO_DEVICE) {
      close();
      lost(fmt::format("disconnected during {}", what));
    }
    // Anything else (a stall that does not clear, a transfer error, babble) leaves the device on the
    // bus: it is not a lost link, so the caller still switches the laser off and stops the stream.
    const char* hint = rc == LIBUSB_ERROR_OVERFLOW ? "the head sent more than the transfer holds"
                       : rc == LIBUSB_ERROR_PIPE   ? "the endpoint stalled again after it was cleared"
                       : rc == LIBUSB_ERROR_IO     ? "a transfer error on the bus"
                                                   : "an unexpected USB error";
    throw DeviceError(DeviceFault::protocol,
                      fmt::format("sensor head at {}: {} failed: {} ({}; check the USB cable and hub)", uri_,
                                  what, libusb_error_name(rc), hint));
  }

  void open(HeadDeadline deadline) {
    libusb_device** list = nullptr;
    const ssize_t count = libusb_get_device_list(context_, &list);
    int matching = 0;
    std::string last_problem;
    for (ssize_t i = 0; i < count && !handle_; ++i) {
      libusb_device_descriptor d{};
      if (libusb_get_device_descriptor(list[i], &d) != 0) continue;
      if (d.idVendor != endpoint_.vendor_id || d.idProduct != endpoint_.product_id) continue;
      ++matching;
      libusb_device_handle* h = nullptr;
      if (const int rc = libusb_open(list[i], &h); rc != 0) {
        last_problem =
            fmt::format("cannot open it ({}; check the udev rule's permissions)", libusb_error_name(rc));
        continue;
      }
      if (!endpoint_.serial.empty()) {
        std::array<unsigned char, 64> serial{};
        const int n = d.iSerialNumber == 0
                          ? -1
                          : libusb_get_string_descriptor_ascii(h, d.iSerialNumber, serial.data(),
                                                               static_cast<int>(serial.size()));
        if (n < 0 || std::string(reinterpret_cast<const char*>(serial.data()), static_cast<std::size_t>(n)) !=
                         endpoint_.serial) {
          libusb_close(h);
          last_problem = "none with that serial";
          continue;
        }
      }
      if (const int rc = libusb_claim_interface(h, head::usb_interface); rc != 0) {
        libusb_close(h);
        last_problem =
            fmt::format("its interface is in use ({}; close the other program)", libusb_error_name(rc));
        continue;
      }
      handle_ = h;
    }
    if (count > 0) libusb_free_device_list(list, 1);
    (void)deadline;  // enumeration and open are local operations; transfers carry their own timeouts
    if (!handle_) {
      lost(matching == 0 ? std::string("no such device on the bus")
                         : fmt::format("{} device(s) with that id, {}", matching, last_problem));
    }
  }

  struct Transfer {
    HeadUsbTransport* owner = nullptr;
    libusb_transfer* transfer = nullptr;  ///< owned; freed by close()
    std::vector<std::uint8_t> buffer;
    bool in_flight = false;
  };

  /// Allocates the transfers once, then submits every one that is not on the bus.
  void submit_transfers() {
    if (transfers_.empty()) {
      transfers_.resize(static_cast<std::size_t>(endpoint_.transfers));
      for (Transfer& t : transfers_) {
        t.owner = this;
        t.buffer.resize(bulk_transfer_size);
        t.transfer = libusb_alloc_transfer(0);
        if (t.transfer == nullptr) fail_transfer(LIBUSB_ERROR_NO_MEM, "frame read");
      }
    }
    // In order, so the bus fills them in the order they are fed to the parser.
    for (Transfer& t : transfers_) {
      if (t.in_flight || failure_ != 0) continue;
      libusb_fill_bulk_transfer(t.transfer, handle_, head::usb_bulk_in_endpoint, t.buffer.data(),
                                static_cast<int>(t.buffer.size()), &HeadUsbTransport::completed, &t, 0);
      if (const int rc = libusb_submit_transfer(t.transfer); rc != 0) {
        failure_ = rc;
        return;
      }
      t.in_flight = true;
      order_.push_back(&t);
    }
  }

  /// libusb's callback, from inside its event handling: the data in submission order, the first failure
  /// kept for next_event to report. Every byte a transfer brought is fed, also behind a failure and from a
  /// cancelled one: it left the head, so dropping it would lose frames a cleared stall need not lose
  /// (discard_stream resets the parser after its cancellations).
  static void LIBUSB_CALL completed(libusb_transfer* transfer) {
    auto* t = static_cast<Transfer*>(transfer->user_data);
    t->in_flight = false;
    t->owner->on_completed(*t);
  }
  void on_completed(Transfer& t) {
    std::erase(order_, &t);
    const libusb_transfer& x = *t.transfer;
    if (x.actual_length > 0)
      parser_.feed(std::span(t.buffer.data(), static_cast<std::size_t>(x.actual_length)));
    if (x.status == LIBUSB_TRANSFER_COMPLETED || x.status == LIBUSB_TRANSFER_CANCELLED || cancelling_ ||
        failure_ != 0)
      return;
    failure_ = x.status == LIBUSB_TRANSFER_STALL       ? LIBUSB_ERROR_PIPE
               : x.status == LIBUSB_TRANSFER_NO_DEVICE ? LIBUSB_ERROR_NO_DEVICE
               : x.status == LIBUSB_TRANSFER_OVERFLOW  ? LIBUSB_ERROR_OVERFLOW
               : x.status == LIBUSB_TRANSFER_TIMED_OUT ? LIBUSB_ERROR_TIMEOUT
                                                       : LIBUSB_ERROR_IO;
  }

  /// Cancels what is on the bus and waits for the cancellations, at most 500 ms (a device gone from the
  /// bus completes them with NO_DEVICE at once).
  void cancel_transfers() noexcept {
    cancelling_ = true;
    for (Transfer& t : transfers_)
      if (t.in_flight && libusb_cancel_transfer(t.transfer) != 0) t.in_flight = false;
    const auto until = HeadClock::now() + std::chrono::milliseconds(500);
    while (!order_.empty() && HeadClock::now() < until) {
      timeval wait{0, 50000};
      int done = 0;
      libusb_handle_events_timeout_completed(context_, &wait, &done);
    }
    // A transfer the bus never gave back cannot be freed safely: it stays allocated, not resubmitted.
    cancelling_ = false;
  }

  HeadEndpoint endpoint_;
  std::string uri_;
  libusb_context* context_ = nullptr;
  libusb_device_handle* handle_ = nullptr;  ///< owned; closed by close()
  HeadStreamParser parser_{false};
  std::vector<Transfer> transfers_;  ///< allocated at the first frame wait; fixed addresses after
  std::vector<std::vector<Transfer>> abandoned_;  ///< transfers the bus kept past close (see close)
  std::vector<Transfer*> order_;                  ///< on the bus, in submission order
  int failure_ = 0;                               ///< a libusb error code from a completion, for next_event
  bool cancelling_ = false;
};

}  // namespace

std::unique_ptr<HeadTransport> open_head_usb(const HeadEndpoint& endpoint, HeadDeadline deadline) {
  return std::make_unique<HeadUsbTransport>(endpoint, deadline);
}

}  // namespace scanmesh::drivers
