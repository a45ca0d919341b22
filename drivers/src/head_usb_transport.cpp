// The sensor head over USB (libusb): vendor control requests on interface 0, frames from bulk IN 0x81,
// reassembled across bulk transfers by HeadStreamParser. Every libusb call gets a finite timeout.
#include <libusb.h>

#include <fmt/format.h>

#include <array>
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
        buffer_(bulk_transfer_size) {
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

  std::optional<HeadStreamEvent> next_event(HeadDeadline deadline) override {
    if (!handle_) lost("not open");
    bool stall_cleared = false;
    for (;;) {
      if (auto e = parser_.next()) return e;
      if (HeadClock::now() >= deadline) return std::nullopt;
      int actual = 0;
      const int rc = libusb_bulk_transfer(handle_, head::usb_bulk_in_endpoint, buffer_.data(),
                                          static_cast<int>(buffer_.size()), &actual,
                                          static_cast<unsigned>(head_ms_left(deadline)));
      if (actual > 0) parser_.feed(std::span(buffer_.data(), static_cast<std::size_t>(actual)));
      if (rc == 0 || rc == LIBUSB_ERROR_TIMEOUT) continue;
      if (rc == LIBUSB_ERROR_PIPE && !stall_cleared) {
        // The endpoint halted: clear it and read on once. A frame cut by the stall is dropped by the
        // parser's resync and reported by the counters; a second stall in one wait is a fault.
        stall_cleared = true;
        if (libusb_clear_halt(handle_, head::usb_bulk_in_endpoint) == 0) continue;
      }
      fail_transfer(rc, "frame read");
    }
  }

  void discard_stream() override { parser_.reset(); }

  void reopen(HeadDeadline deadline) override {
    close();
    open(deadline);
  }

  void close() noexcept override {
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

  HeadEndpoint endpoint_;
  std::string uri_;
  libusb_context* context_ = nullptr;
  libusb_device_handle* handle_ = nullptr;  ///< owned; closed by close()
  HeadStreamParser parser_{false};
  std::vector<std::uint8_t> buffer_;
};

}  // namespace

std::unique_ptr<HeadTransport> open_head_usb(const HeadEndpoint& endpoint, HeadDeadline deadline) {
  return std::make_unique<HeadUsbTransport>(endpoint, deadline);
}

}  // namespace scanmesh::drivers
