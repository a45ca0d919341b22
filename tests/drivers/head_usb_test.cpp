// The libusb sensor-head client against the simulated head behind umockdev: the real libusb talks to the
// head's usbdevfs node, whose ioctls the simulator answers. Runs under umockdev-wrapper (ctest does that);
// skips, saying why, without it.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <cerrno>
#include <memory>

#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/protocol/motion_registers.hpp"
#include "scanmesh/sim/figure_camera.hpp"
#include "scanmesh/sim/head_usb_sim.hpp"

namespace {

using namespace scanmesh;
using namespace std::chrono_literals;
using drivers::SensorHead;

constexpr const char* uri = "usb://1209:5CA9";

class HeadUsb : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!sim::HeadUsbSim::available()) {
      GTEST_SKIP()
          << "not running under umockdev-wrapper (install umockdev; ctest runs this binary through it)";
    }
  }

  void start(sim::HeadFaultPlan faults = {}, std::uint16_t width = 64, std::uint16_t height = 48) {
    sim::HeadSimConfig c;
    c.seed = 11;
    c.width = width;
    c.height = height;
    c.faults = std::move(faults);
    usb_ = std::make_unique<sim::HeadUsbSim>(c);
  }

  static drivers::SensorHeadOptions options() {
    drivers::SensorHeadOptions o;
    o.control_timeout = 2000ms;
    o.frame_timeout = 2000ms;
    return o;
  }

  template <typename F>
  static DeviceError expect_device_error(F&& f) {
    try {
      f();
    } catch (const DeviceError& e) {
      return e;
    }
    ADD_FAILURE() << "no DeviceError thrown";
    return DeviceError(DeviceFault::protocol, "none");
  }

  static void expect_streaming_works(SensorHead& head) {
    head.set_laser(true);
    head.start_streaming();
    const auto a = head.next_frame();
    const auto b = head.next_frame();
    EXPECT_EQ(b.header.frame_counter, a.header.frame_counter + 1);
    EXPECT_TRUE(b.header.laser_on);
    head.stop_streaming();
  }

  /// A bulk IN transfer fails with `error`: the client reports it naming `name` and leaves the laser off.
  void expect_laser_off_after_bulk_error(int error, const char* name);

  std::unique_ptr<sim::HeadUsbSim> usb_;  // declared first: destroyed after the client
};

TEST_F(HeadUsb, OpensByIdAndSerialAndReadsIdentity) {
  start();
  auto head = SensorHead::open("usb://1209:5ca9?serial=SMH-SIM-0001", options());
  const auto id = head.identity();
  EXPECT_EQ(id.serial, "SMH-SIM-0001");
  EXPECT_EQ(id.model, "scanmesh SH-1 sim");
  head.set_exposure(800us);
  EXPECT_EQ(head.status().exposure_us, 800u);
}

TEST_F(HeadUsb, WrongSerialIsUnreachable) {
  start();
  const auto e = expect_device_error([] { SensorHead::open("usb://1209:5CA9?serial=OTHER", options()); });
  EXPECT_EQ(e.fault(), DeviceFault::unreachable);
  EXPECT_EQ(std::string(e.what()),
            "sensor head at usb://1209:5CA9?serial=OTHER: 1 device(s) with that id, none with that serial "
            "(check the "
            "USB cable and the head's power, then reconnect)");
}

TEST_F(HeadUsb, NoDeviceIsUnreachable) {
  start();
  const auto e = expect_device_error([] { SensorHead::open("usb://1209:0001", options()); });
  EXPECT_EQ(e.fault(), DeviceFault::unreachable);
  EXPECT_EQ(
      std::string(e.what()),
      "sensor head at usb://1209:0001: no such device on the bus (check the USB cable and the head's power, "
      "then reconnect)");
}

TEST_F(HeadUsb, StallIsReportedWithTheHeadsReason) {
  start();
  auto transport = drivers::open_head_transport(drivers::parse_head_uri(uri), drivers::HeadClock::now() + 2s);
  const std::uint8_t bad = 9;
  const auto e = expect_device_error([&] {
    transport->control(head::Request::set_trigger_mode, std::span(&bad, 1), drivers::HeadClock::now() + 2s);
  });
  EXPECT_EQ(e.fault(), DeviceFault::refused);
  EXPECT_EQ(std::string(e.what()),
            "sensor head at usb://1209:5CA9 refused SET_TRIGGER_MODE: value out of range");
}

TEST_F(HeadUsb, FramesSpanningSeveralBulkTransfersAreReassembled) {
  start({}, 320, 240);  // 76.8 kB frames, bulk transfers of 64 kB
  auto head = SensorHead::open(uri, options());
  head.set_trigger_mode(head::TriggerMode::external);
  head.set_laser(true);
  head.start_streaming();
  for (std::uint32_t i = 0; i < 3; ++i) {
    usb_->device().trigger();
    const auto f = head.next_frame();
    EXPECT_EQ(f.header.frame_counter, i);
    EXPECT_EQ(f.header.trigger_counter, i + 1);
    EXPECT_EQ(f.pixels, sim::HeadDevice::render(11, i, 320, 240, true));
  }
  head.close();
  EXPECT_FALSE(usb_->device().laser_emitting());
}

// The appliance's head renders the figure on the turntable: a colour texture frame and a grey laser
// frame of the head figure, at full size, arrive through libusb byte for byte as the renderer made them
// for the pose their pulse latched.
TEST_F(HeadUsb, RenderedFramesOfTheFigureArriveWholeInColourAndInGrey) {
  const sim::HeadOptics optics = sim::HeadOptics::cls20();
  auto camera = std::make_shared<const sim::FigureCamera>(sim::make_figure("head"), optics);
  auto source = std::make_shared<sim::FigureFrameSource>(camera, motion::turntable_counts_per_rev,
                                                         motion::carriage_counts_per_mm, 5);
  sim::HeadSimConfig c;
  c.width = std::uint16_t(optics.camera.width);
  c.height = std::uint16_t(optics.camera.height);
  c.frames = source;
  usb_ = std::make_unique<sim::HeadUsbSim>(c);
  auto o = options();
  o.frame_timeout = 20000ms;  // the first frame builds the figure's ray-tracing scene
  auto head = SensorHead::open(uri, o);
  head.set_trigger_mode(head::TriggerMode::external);
  head.set_exposure(10000us);
  ASSERT_TRUE(head.set_pixel_format(head::pixel_format_rgb8));
  head.start_streaming();
  // A quarter turn, the carriage at 100 mm: the head figure's face in view.
  const sim::TriggerPulse pose{motion::turntable_counts_per_rev / 4, 100 * motion::carriage_counts_per_mm,
                               -1};
  usb_->device().trigger(pose);
  const auto colour = head.next_frame();
  ASSERT_EQ(colour.header.pixel_format, head::pixel_format_rgb8);
  EXPECT_EQ(colour.header.turntable_counts, pose.turntable_counts);
  EXPECT_EQ(colour.pixels, source->expose({0, 1, false, c.width, c.height, pose.turntable_counts,
                                           pose.carriage_counts, 10000, 0, true}));
  // The skin is warm: red well above blue where the figure is.
  std::size_t warm = 0;
  for (std::size_t i = 0; i + 2 < colour.pixels.size(); i += 3)
    warm += colour.pixels[i] > colour.pixels[i + 2] + 25;
  EXPECT_GT(warm, colour.pixels.size() / 3 / 20) << "the figure's colours reach the frame";
  head.stop_streaming();

  ASSERT_TRUE(head.set_pixel_format(head::pixel_format_grey8));
  head.set_exposure(2000us);
  head.set_laser(true);
  head.start_streaming();
  usb_->device().trigger(pose);
  const auto grey = head.next_frame();
  ASSERT_EQ(grey.header.pixel_format, head::pixel_format_grey8);
  EXPECT_TRUE(grey.header.laser_on);
  EXPECT_EQ(grey.pixels, source->expose({1, 2, true, c.width, c.height, pose.turntable_counts,
                                         pose.carriage_counts, 2000, 0, false}));
  head.close();
  EXPECT_FALSE(usb_->device().laser_emitting());
}

TEST_F(HeadUsb, DroppedFrame) {
  sim::HeadFaultPlan plan;
  plan.drop_frames = {1};
  start(plan);
  auto head = SensorHead::open(uri, options());
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::protocol);
  EXPECT_EQ(
      std::string(e.what()),
      "sensor head at usb://1209:5CA9: 1 frame(s) dropped (frame 2 followed frame 0); laser switched off and "
      "streaming stopped (lower the frame rate or check the link)");
  EXPECT_FALSE(usb_->device().laser_emitting());
  expect_streaming_works(head);
}

TEST_F(HeadUsb, CorruptFrameThenResync) {
  sim::HeadFaultPlan plan;
  plan.corrupt_frames = {1};
  start(plan);
  auto head = SensorHead::open(uri, options());
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::corrupt);
  EXPECT_TRUE(
      std::string(e.what()).starts_with("sensor head at usb://1209:5CA9: frame 1 failed its CRC check"))
      << e.what();
  EXPECT_FALSE(usb_->device().laser_emitting());
  expect_streaming_works(head);
}

TEST_F(HeadUsb, OutOfOrderFrame) {
  sim::HeadFaultPlan plan;
  plan.late_frames = {1};
  start(plan);
  auto head = SensorHead::open(uri, options());
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::protocol);
  EXPECT_EQ(
      std::string(e.what()),
      "sensor head at usb://1209:5CA9: frame 1 arrived after frame 2 (out of order); laser switched off and "
      "streaming stopped");
  EXPECT_FALSE(usb_->device().laser_emitting());
  expect_streaming_works(head);
}

TEST_F(HeadUsb, SlowFrameTimesOut) {
  sim::HeadFaultPlan plan;
  plan.slow_frames = {1};
  plan.slow_delay = 60s;
  start(plan);
  auto o = options();
  o.frame_timeout = 100ms;
  auto head = SensorHead::open(uri, o);
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::timeout);
  EXPECT_EQ(
      std::string(e.what()),
      "sensor head at usb://1209:5CA9: no frame within 100 ms (waiting for frame 1); laser switched off and "
      "streaming stopped (check the trigger wiring from the motion controller and the exposure)");
  EXPECT_FALSE(usb_->device().laser_emitting());
  expect_streaming_works(head);
}

TEST_F(HeadUsb, DisconnectWhileStreamingThenReplug) {
  sim::HeadFaultPlan plan;
  plan.disconnect_at_frame = 2;
  start(plan);
  auto head = SensorHead::open(uri, options());
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::unreachable);
  EXPECT_EQ(
      std::string(e.what()),
      "sensor head at usb://1209:5CA9: disconnected during frame read (check the USB cable and the head's "
      "power, then reconnect)");
  EXPECT_FALSE(usb_->device().laser_emitting());
  EXPECT_EQ(expect_device_error([&] { head.set_laser(true); }).fault(), DeviceFault::unreachable);
  usb_->replug();
  head.reconnect();
  expect_streaming_works(head);
}

TEST_F(HeadUsb, UnplugDuringControlRequest) {
  start();
  auto head = SensorHead::open(uri, options());
  head.set_laser(true);
  usb_->unplug();
  const auto e = expect_device_error([&] { head.status(); });
  EXPECT_EQ(e.fault(), DeviceFault::unreachable);
  EXPECT_EQ(
      std::string(e.what()),
      "sensor head at usb://1209:5CA9: disconnected during GET_STATUS (check the USB cable and the head's "
      "power, then reconnect)");
  EXPECT_FALSE(usb_->device().laser_emitting());
  usb_->replug();
  head.reconnect();
  expect_streaming_works(head);
}

TEST_F(HeadUsb, AStalledFrameEndpointIsClearedAndTheStreamGoesOn) {
  start();
  auto head = SensorHead::open(uri, options());
  head.set_laser(true);
  head.start_streaming();
  auto last = head.next_frame();
  const int halts_before = usb_->clear_halts();  // opening the device clears its endpoints once
  usb_->fail_next_bulk(EPIPE);
  // Transfers queued before the stall still deliver their frames; the stalled one is cleared and the
  // stream goes on without a frame lost.
  for (int i = 0; i < 8; ++i) {
    const auto f = head.next_frame();
    EXPECT_EQ(f.header.frame_counter, last.header.frame_counter + 1);
    EXPECT_TRUE(f.header.laser_on);
    last = f;
  }
  EXPECT_EQ(usb_->clear_halts(), halts_before + 1);
  // An endpoint that stalls again once cleared (every transfer queued on it before and after the clear
  // fails) is not cleared a second time in one wait: it is reported, and the laser goes off.
  for (int i = 0; i < 2 * drivers::parse_head_uri(uri).transfers + 1; ++i) usb_->fail_next_bulk(EPIPE);
  const auto e = expect_device_error([&] {
    for (int i = 0; i < 8; ++i) head.next_frame();
  });
  EXPECT_EQ(e.fault(), DeviceFault::protocol) << e.what();
  EXPECT_FALSE(usb_->device().laser_emitting());
}

void HeadUsb::expect_laser_off_after_bulk_error(int error, const char* name) {
  start();
  auto head = SensorHead::open(uri, options());
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  const int halts_before = usb_->clear_halts();
  usb_->fail_next_bulk(error);
  // The frames of transfers queued before the failing one come first.
  const auto e = expect_device_error([&] {
    for (int i = 0; i < 8; ++i) head.next_frame();
  });
  // Not a lost link: the device is still on the bus, so the client could and did switch it off. The
  // head's own link-loss rule plays no part, so what the device shows is what the client sent.
  EXPECT_EQ(e.fault(), DeviceFault::protocol) << e.what();
  EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  const auto status = usb_->device().status();
  EXPECT_EQ(status.flags & head::DeviceStatus::laser_requested, 0U);
  EXPECT_EQ(status.flags & head::DeviceStatus::streaming, 0U);
  EXPECT_EQ(usb_->clear_halts(), halts_before);
  expect_streaming_works(head);  // and the link still works
}

TEST_F(HeadUsb, ATransferErrorSwitchesTheLaserOffOverTheStillLiveLink) {
  expect_laser_off_after_bulk_error(EIO, "LIBUSB_ERROR_IO");
}

}  // namespace
