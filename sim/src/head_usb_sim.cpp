#include "scanmesh/sim/head_usb_sim.hpp"

#include <linux/ioctl.h>
#include <linux/usbdevice_fs.h>
#include <umockdev.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <mutex>
#include <stdexcept>
#include <string>

namespace scanmesh::sim {

namespace {

constexpr const char* devnode = "/dev/bus/usb/001/002";
constexpr std::uint8_t string_manufacturer = 1;
constexpr std::uint8_t string_product = 2;
constexpr std::uint8_t string_serial = 3;

/// Device, configuration, interface and bulk-IN endpoint descriptors, as the kernel exposes them in sysfs.
std::string descriptors_hex() {
  const auto lo = [](unsigned v) { return static_cast<std::uint8_t>(v & 0xFF); };
  const auto hi = [](unsigned v) { return static_cast<std::uint8_t>(v >> 8); };
  const std::uint8_t bytes[] = {
      // device: USB 2.0, class per interface, EP0 64 bytes, VID, PID, bcdDevice 1.02, strings 1/2/3, 1 config
      18, 1, 0x00, 0x02, 0, 0, 0, 64, lo(head::usb_vendor_id), hi(head::usb_vendor_id),
      lo(head::usb_product_id), hi(head::usb_product_id), 0x02, 0x01, string_manufacturer, string_product,
      string_serial, 1,
      // configuration 1: total 25 bytes, 1 interface, bus powered, 500 mA
      9, 2, 25, 0, 1, 1, 0, 0x80, 250,
      // interface 0: vendor specific, one endpoint
      9, 4, head::usb_interface, 0, 1, 0xFF, 0, 0, 0,
      // endpoint 0x81: bulk, 512 bytes
      7, 5, head::usb_bulk_in_endpoint, 2, lo(head::usb_bulk_max_packet), hi(head::usb_bulk_max_packet), 0};
  std::string hex;
  for (const std::uint8_t b : bytes) hex += fmt::format("{:02x}", b);
  return hex;
}

struct Unref {
  void operator()(UMockdevIoctlData* d) const { umockdev_ioctl_data_unref(d); }
};
using DataRef = std::unique_ptr<UMockdevIoctlData, Unref>;

}  // namespace

struct HeadUsbSim::Impl {
  explicit Impl(HeadSimConfig config) : device(std::move(config)) {}

  HeadDevice device;
  UMockdevTestbed* testbed = nullptr;
  UMockdevIoctlBase* handler = nullptr;
  std::mutex mutex;  // the handler runs on umockdev's thread
  bool unplugged = false;
  std::deque<DataRef> bulk_in;    ///< bulk IN URBs waiting for frame bytes, oldest first
  std::deque<DataRef> completed;  ///< URBs ready to reap (control, discarded)
  std::deque<int> bulk_faults;    ///< errno values the next bulk IN URBs fail with
  int clear_halts = 0;

  static gboolean on_ioctl(UMockdevIoctlBase*, UMockdevIoctlClient* client, gpointer self) {
    return static_cast<Impl*>(self)->handle(client) ? TRUE : FALSE;
  }

  /// A control transfer; fills the data stage of IN requests. Returns the URB status (0 or -errno) and the
  /// data length.
  int control(std::uint8_t* buffer, int length, int& actual) {
    const std::uint8_t type = buffer[0];
    const std::uint8_t request = buffer[1];
    const std::uint16_t value = head::load_u16(buffer + 2);
    const std::uint16_t w_length = head::load_u16(buffer + 6);
    std::uint8_t* data = buffer + 8;
    const int room = std::min<int>(w_length, length - 8);
    actual = 0;
    if (type == 0x80 && request == 6 && (value >> 8) == 3) {  // GET_DESCRIPTOR(string)
      std::vector<std::uint8_t> d;
      const unsigned index = value & 0xFF;
      if (index == 0) {
        d = {4, 3, 0x09, 0x04};  // en-US
      } else {
        const std::string text = index == string_manufacturer ? "scanmesh"
                                 : index == string_product    ? "scanmesh SH-1 sensor head (sim)"
                                 : index == string_serial     ? device.config().serial
                                                              : "";
        if (text.empty()) return -EPIPE;
        d.push_back(static_cast<std::uint8_t>(2 + 2 * text.size()));
        d.push_back(3);
        for (const char c : text) d.insert(d.end(), {static_cast<std::uint8_t>(c), 0});
      }
      actual = std::min<int>(room, static_cast<int>(d.size()));
      std::memcpy(data, d.data(), static_cast<std::size_t>(actual));
      return 0;
    }
    if ((type == head::usb_request_type_in || type == head::usb_request_type_out) &&
        head::load_u16(buffer + 4) == head::usb_interface) {
      std::vector<std::uint8_t> reply;
      const std::span<const std::uint8_t> out(data,
                                              type == head::usb_request_type_out ? std::size_t(room) : 0);
      if (device.control(request, out, reply) != head::Status::ok)
        return -EPIPE;  // stall; GET_STATUS says why
      if (type == head::usb_request_type_in) {
        actual = std::min<int>(room, static_cast<int>(reply.size()));
        std::memcpy(data, reply.data(), static_cast<std::size_t>(actual));
      }
      return 0;
    }
    return -EPIPE;
  }

  bool reap(UMockdevIoctlClient* client, UMockdevIoctlData* arg, DataRef urb_data) {
    DataRef urb_ptr(umockdev_ioctl_data_resolve(arg, 0, sizeof(gpointer), nullptr));
    umockdev_ioctl_data_set_ptr(urb_ptr.get(), 0, urb_data.get());
    umockdev_ioctl_client_complete(client, 0, 0);
    return true;
  }

  bool handle(UMockdevIoctlClient* client) {
    const gulong request = umockdev_ioctl_client_get_request(client);
    UMockdevIoctlData* arg = umockdev_ioctl_client_get_arg(client);
    std::lock_guard lock(mutex);
    switch (request) {
      case USBDEVFS_GET_CAPABILITIES: {
        DataRef d(umockdev_ioctl_data_resolve(arg, 0, sizeof(guint32), nullptr));
        const guint32 caps = USBDEVFS_CAP_BULK_CONTINUATION | USBDEVFS_CAP_NO_PACKET_SIZE_LIM |
                             USBDEVFS_CAP_REAP_AFTER_DISCONNECT | USBDEVFS_CAP_ZERO_PACKET;
        std::memcpy(d->data, &caps, sizeof caps);
        umockdev_ioctl_client_complete(client, 0, 0);
        return true;
      }
      case USBDEVFS_CLAIMINTERFACE:
      case USBDEVFS_RELEASEINTERFACE:
      case USBDEVFS_CLEAR_HALT:
        ++clear_halts;
        umockdev_ioctl_client_complete(client, unplugged ? -1 : 0, unplugged ? ENODEV : 0);
        return true;
      case USBDEVFS_RESET:
      case USBDEVFS_RESETEP:
        umockdev_ioctl_client_complete(client, unplugged ? -1 : 0, unplugged ? ENODEV : 0);
        return true;
      case USBDEVFS_SUBMITURB: {
        if (unplugged) {
          umockdev_ioctl_client_complete(client, -1, ENODEV);
          return true;
        }
        DataRef urb_data(umockdev_ioctl_data_resolve(arg, 0, sizeof(usbdevfs_urb), nullptr));
        auto* urb = reinterpret_cast<usbdevfs_urb*>(urb_data->data);
        DataRef buffer(umockdev_ioctl_data_resolve(urb_data.get(), offsetof(usbdevfs_urb, buffer),
                                                   static_cast<gsize>(urb->buffer_length), nullptr));
        if (urb->type == USBDEVFS_URB_TYPE_CONTROL && urb->buffer_length >= 8) {
          int actual = 0;
          urb->status = control(buffer->data, urb->buffer_length, actual);
          urb->actual_length = actual;
          completed.push_back(std::move(urb_data));
        } else if (urb->type == USBDEVFS_URB_TYPE_BULK && urb->endpoint == head::usb_bulk_in_endpoint) {
          bulk_in.push_back(std::move(urb_data));
        } else {
          umockdev_ioctl_client_complete(client, -1, EINVAL);
          return true;
        }
        umockdev_ioctl_client_complete(client, 0, 0);
        return true;
      }
      case USBDEVFS_REAPURB:
      case USBDEVFS_REAPURBNDELAY: {
        if (!completed.empty()) {
          DataRef d = std::move(completed.front());
          completed.pop_front();
          return reap(client, arg, std::move(d));
        }
        if (!bulk_in.empty()) {
          auto* urb = reinterpret_cast<usbdevfs_urb*>(bulk_in.front()->data);
          if (unplugged) {
            urb->status = -ENODEV;
            urb->actual_length = 0;
          } else if (!bulk_faults.empty()) {
            urb->status = -bulk_faults.front();
            urb->actual_length = 0;
            bulk_faults.pop_front();
            // As the kernel does: the rest of the failed transfer (URBs queued behind it that continue
            // it) is cancelled with EREMOTEIO, up to the first URB that starts a new transfer.
            for (auto it = bulk_in.begin() + 1; it != bulk_in.end();) {
              auto* next = reinterpret_cast<usbdevfs_urb*>((*it)->data);
              if ((next->flags & USBDEVFS_URB_BULK_CONTINUATION) == 0) break;
              next->status = -EREMOTEIO;
              next->actual_length = 0;
              completed.push_back(std::move(*it));
              it = bulk_in.erase(it);
            }
          } else {
            std::chrono::microseconds retry{};
            const auto bytes = device.take_stream(static_cast<std::size_t>(urb->buffer_length), retry);
            if (device.take_disconnect()) {
              unplug_locked();
              urb->status = -ENODEV;
              urb->actual_length = 0;
            } else if (bytes.empty()) {
              umockdev_ioctl_client_complete(client, -1, EAGAIN);
              return true;
            } else {
              std::memcpy(urb->buffer, bytes.data(), bytes.size());
              urb->actual_length = static_cast<int>(bytes.size());
              urb->status = 0;
            }
          }
          DataRef d = std::move(bulk_in.front());
          bulk_in.pop_front();
          return reap(client, arg, std::move(d));
        }
        umockdev_ioctl_client_complete(client, -1, unplugged ? ENODEV : EAGAIN);
        return true;
      }
      case USBDEVFS_DISCARDURB: {
        const auto address = reinterpret_cast<gulong>(*reinterpret_cast<void**>(arg->data));
        for (auto it = bulk_in.begin(); it != bulk_in.end(); ++it) {
          if ((*it)->client_addr != address) continue;
          reinterpret_cast<usbdevfs_urb*>((*it)->data)->status = -ENOENT;
          reinterpret_cast<usbdevfs_urb*>((*it)->data)->actual_length = 0;
          completed.push_back(std::move(*it));
          bulk_in.erase(it);
          umockdev_ioctl_client_complete(client, 0, 0);
          return true;
        }
        umockdev_ioctl_client_complete(client, -1, EINVAL);
        return true;
      }
      default:
        return false;
    }
  }

  void unplug_locked() {
    unplugged = true;
    device.link_lost();
  }
};

HeadUsbSim::HeadUsbSim(HeadSimConfig config) : impl_(std::make_unique<Impl>(std::move(config))) {
  impl_->testbed = umockdev_testbed_new();
  impl_->handler = umockdev_ioctl_base_new();
  g_signal_connect_after(impl_->handler, "handle-ioctl", G_CALLBACK(&Impl::on_ioctl), impl_.get());
  // The handler first, so the node answers as soon as the device appears.
  if (!umockdev_testbed_attach_ioctl(impl_->testbed, devnode, impl_->handler, nullptr)) {
    throw std::runtime_error("head USB simulator: cannot attach the ioctl handler to /dev/bus/usb/001/002");
  }
  const std::string description = fmt::format(
      "P: /devices/pci0000:00/usb1/1-1\n"
      "N: bus/usb/001/002\n"
      "E: SUBSYSTEM=usb\n"
      "E: DEVTYPE=usb_device\n"
      "E: DRIVER=usb\n"
      "E: DEVNAME=/dev/bus/usb/001/002\n"
      "E: BUSNUM=001\n"
      "E: DEVNUM=002\n"
      "A: busnum=1\\n\n"
      "A: devnum=2\\n\n"
      "A: speed=480\\n\n"
      "A: bConfigurationValue=1\\n\n"
      "A: idVendor={:04x}\\n\n"
      "A: idProduct={:04x}\\n\n"
      "A: serial={}\\n\n"
      "H: descriptors={}\n",
      head::usb_vendor_id, head::usb_product_id, impl_->device.config().serial, descriptors_hex());
  GError* error = nullptr;
  if (!umockdev_testbed_add_from_string(impl_->testbed, description.c_str(), &error)) {
    const std::string why = error ? error->message : "unknown error";
    if (error) g_error_free(error);
    throw std::runtime_error(fmt::format("head USB simulator: cannot add the device: {}", why));
  }
}

HeadUsbSim::~HeadUsbSim() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->bulk_in.clear();
    impl_->completed.clear();
  }
  g_clear_object(&impl_->handler);
  g_clear_object(&impl_->testbed);
}

bool HeadUsbSim::available() {
  // umockdev_in_mock_environment() only turns true once a testbed exists; the preload library is what
  // must be there before it.
  const char* preload = std::getenv("LD_PRELOAD");
  return preload != nullptr && std::strstr(preload, "libumockdev-preload") != nullptr;
}

HeadDevice& HeadUsbSim::device() noexcept { return impl_->device; }

void HeadUsbSim::unplug() {
  std::lock_guard lock(impl_->mutex);
  impl_->unplug_locked();
}

void HeadUsbSim::fail_next_bulk(int error) {
  std::lock_guard lock(impl_->mutex);
  impl_->bulk_faults.push_back(error);
}

int HeadUsbSim::clear_halts() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->clear_halts;
}

void HeadUsbSim::replug() {
  std::lock_guard lock(impl_->mutex);
  impl_->unplugged = false;
}

}  // namespace scanmesh::sim
