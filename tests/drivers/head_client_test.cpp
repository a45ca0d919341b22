// The sensor-head client against the simulated head over TCP on loopback: requests, frames, and each fault
// of the head's fault plan reported with its fault class and message, laser off afterwards, and streaming
// working again after recovery. Fixed seeds; no assertions on elapsed time.
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <string>

#include "scanmesh/base/error.hpp"
#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/sim/head_sim.hpp"

namespace {

using namespace scanmesh;
using namespace std::chrono_literals;
using drivers::SensorHead;

sim::HeadSimConfig config(sim::HeadFaultPlan faults = {}) {
  sim::HeadSimConfig c;
  c.seed = 42;
  c.faults = std::move(faults);
  return c;
}

drivers::SensorHeadOptions fast() {
  drivers::SensorHeadOptions o;
  o.control_timeout = 2000ms;
  o.frame_timeout = 2000ms;
  return o;
}

/// Runs `f` and returns the DeviceError it throws; fails the test when it throws nothing.
template <typename F>
DeviceError expect_device_error(F&& f) {
  try {
    f();
  } catch (const DeviceError& e) {
    return e;
  }
  ADD_FAILURE() << "no DeviceError thrown";
  return DeviceError(DeviceFault::protocol, "none");
}

void expect_streaming_works(SensorHead& head, int frames = 3) {
  head.set_laser(true);
  head.start_streaming();
  std::uint32_t previous = 0;
  for (int i = 0; i < frames; ++i) {
    const auto f = head.next_frame();
    if (i > 0) {
      EXPECT_EQ(f.header.frame_counter, previous + 1);
    }
    previous = f.header.frame_counter;
    EXPECT_TRUE(f.header.laser_on);
  }
  head.stop_streaming();
  head.set_laser(false);
}

TEST(HeadUri, ParsesUsbAndTcp) {
  auto u = drivers::parse_head_uri("usb://1209:5ca9?serial=SMH-7");
  EXPECT_EQ(u.kind, drivers::HeadEndpoint::Kind::usb);
  EXPECT_EQ(u.vendor_id, 0x1209);
  EXPECT_EQ(u.product_id, 0x5CA9);
  EXPECT_EQ(u.serial, "SMH-7");
  EXPECT_TRUE(drivers::parse_head_uri("usb://1209:5CA9").serial.empty());
  auto t = drivers::parse_head_uri("tcp://127.0.0.1:7600");
  EXPECT_EQ(t.kind, drivers::HeadEndpoint::Kind::tcp);
  EXPECT_EQ(t.host, "127.0.0.1");
  EXPECT_EQ(t.port, 7600);
}

TEST(HeadUri, RejectsWithExactMessages) {
  const auto message = [](const char* uri) {
    try {
      drivers::parse_head_uri(uri);
    } catch (const ArgumentError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(message("serial:///dev/ttyUSB0"),
            "sensor head URI 'serial:///dev/ttyUSB0': expected usb://VID:PID[?serial=S&transfers=N] or "
            "tcp://HOST:PORT");
  EXPECT_EQ(message("usb://1209:5CA"),
            "sensor head URI 'usb://1209:5CA': expected usb://VID:PID with 4 hex digits each, e.g. "
            "usb://1209:5CA9");
  EXPECT_EQ(
      message("usb://1209:5CA9?sn=1"),
      "sensor head URI 'usb://1209:5CA9?sn=1': unknown query key 'sn' (usb:// accepts serial and transfers)");
  EXPECT_EQ(message("usb://1209:5CA9?serial="), "sensor head URI 'usb://1209:5CA9?serial=': empty serial");
  EXPECT_EQ(message("usb://1209:5CA9?transfers=17"),
            "sensor head URI 'usb://1209:5CA9?transfers=17': transfers must be a whole number from 1 to 16");
  EXPECT_EQ(message("usb://1209:5CA9?transfers=2x"),
            "sensor head URI 'usb://1209:5CA9?transfers=2x': transfers must be a whole number from 1 to 16");
  EXPECT_EQ(drivers::parse_head_uri("usb://1209:5CA9?transfers=8&serial=A").transfers, 8);
  EXPECT_EQ(drivers::parse_head_uri("usb://1209:5CA9").transfers, 4);
  EXPECT_EQ(message("tcp://127.0.0.1"), "sensor head URI 'tcp://127.0.0.1': missing port (tcp://HOST:PORT)");
  EXPECT_EQ(message("tcp://:7600"), "sensor head URI 'tcp://:7600': missing host (tcp://HOST:PORT)");
  EXPECT_EQ(message("tcp://127.0.0.1:70000"),
            "sensor head URI 'tcp://127.0.0.1:70000': port must be a number in 1..65535");
  EXPECT_EQ(message("tcp://127.0.0.1:7600?x=1"),
            "sensor head URI 'tcp://127.0.0.1:7600?x=1': tcp:// takes HOST:PORT only, no path or query");
}

TEST(HeadStream, ReassemblesFramesSplitAnywhereAndResyncsAfterGarbage) {
  head::FrameHeader h;
  h.width = 8;
  h.height = 4;
  std::vector<std::uint8_t> stream;
  for (std::uint32_t i = 0; i < 3; ++i) {
    h.frame_counter = i;
    h.laser_on = i == 1;
    const auto pixels = sim::HeadDevice::render(7, i, 8, 4, i == 1);
    const auto f = head::encode_frame(h, pixels);
    stream.insert(stream.end(), f.begin(), f.end());
    if (i == 0) stream.insert(stream.end(), {0x53, 0x4D, 0x01, 0x02, 0x03});  // garbage with a partial magic
  }
  drivers::HeadStreamParser parser(false);
  std::vector<drivers::HeadStreamEvent> events;
  for (std::size_t at = 0; at < stream.size(); at += 7) {
    parser.feed(std::span(stream).subspan(at, std::min<std::size_t>(7, stream.size() - at)));
    while (auto e = parser.next()) events.push_back(std::move(*e));
  }
  ASSERT_EQ(events.size(), 4u);
  EXPECT_EQ(events[0].kind, drivers::HeadStreamEvent::Kind::frame);
  EXPECT_EQ(events[1].kind, drivers::HeadStreamEvent::Kind::corrupt);
  EXPECT_EQ(events[1].problem, "5 bytes without a valid header skipped (resynchronised on the next magic)");
  EXPECT_EQ(events[2].header.frame_counter, 1u);
  EXPECT_TRUE(events[2].header.laser_on);
  EXPECT_EQ(events[3].header.frame_counter, 2u);
  EXPECT_EQ(events[3].payload, sim::HeadDevice::render(7, 2, 8, 4, false));
}

TEST(HeadStream, AColourFrameMustCarryThreeBytesPerPixel) {
  head::FrameHeader h;
  h.width = 4;
  h.height = 2;
  h.pixel_format = head::pixel_format_rgb8;
  const std::vector<std::uint8_t> rgb(4 * 2 * 3, 0x40), short_of_it(4 * 2, 0x40);
  std::vector<std::uint8_t> stream = head::encode_frame(h, rgb);
  const auto wrong = head::encode_frame(h, short_of_it);  // grey-sized payload in a colour header
  stream.insert(stream.end(), wrong.begin(), wrong.end());
  h.frame_counter = 2;
  const auto next = head::encode_frame(h, rgb);  // the parser resynchronises on it
  stream.insert(stream.end(), next.begin(), next.end());
  drivers::HeadStreamParser parser(false);
  parser.feed(stream);
  std::vector<drivers::HeadStreamEvent> events;
  while (auto e = parser.next()) events.push_back(std::move(*e));
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[2].kind, drivers::HeadStreamEvent::Kind::frame);
  EXPECT_EQ(events[2].header.frame_counter, 2u);
  EXPECT_EQ(events[0].kind, drivers::HeadStreamEvent::Kind::frame);
  EXPECT_EQ(events[0].payload, rgb);
  EXPECT_EQ(events[1].kind, drivers::HeadStreamEvent::Kind::corrupt);
  EXPECT_EQ(events[1].problem.substr(0, 90),
            "frame header rejected (width x height x bytes per pixel does not match the payload length)");
}

// Camera-sized frames take the parser's direct path (the payload received into place, its CRC carried on
// piece by piece). Whatever the split, including pieces that end a frame and start the next reply, the
// events are those of the stream fed whole: frames with their pixels, a reply between them, a frame whose
// payload was damaged reported as corrupt, and the frame after it intact.
TEST(HeadStream, LargeFramesInAnySplitParseAsTheWholeStream) {
  std::vector<std::uint8_t> stream;
  const auto append = [&](const std::vector<std::uint8_t>& bytes) {
    stream.insert(stream.end(), bytes.begin(), bytes.end());
  };
  for (std::uint32_t i = 0; i < 4; ++i) {
    head::FrameHeader h;
    h.frame_counter = i;
    h.width = 640;
    h.height = 200;  // 128000 bytes
    auto f = head::encode_frame(h, sim::HeadDevice::render(5, i, 640, 200, i % 2 == 0));
    if (i == 2) f[head::frame_header_length + 70000] ^= 0x40;
    append(f);
    if (i == 0) {
      head::ControlMessage r;
      r.magic = head::reply_magic;
      r.code = 7;
      r.sequence = 3;
      r.payload.assign(head::status_length, 9);
      append(head::encode_message(r));
    }
  }
  const auto parse = [&](std::size_t chunk) {
    drivers::HeadStreamParser parser(true);
    std::vector<drivers::HeadStreamEvent> events;
    for (std::size_t at = 0; at < stream.size(); at += chunk) {
      parser.feed(std::span(stream).subspan(at, std::min(chunk, stream.size() - at)));
      while (auto e = parser.next()) events.push_back(std::move(*e));
      EXPECT_LE(parser.buffered(), std::min(at + chunk, stream.size()));
    }
    return events;
  };
  const auto whole = parse(stream.size());
  ASSERT_EQ(whole.size(), 5U);
  EXPECT_EQ(whole[0].kind, drivers::HeadStreamEvent::Kind::frame);
  EXPECT_EQ(whole[0].payload, sim::HeadDevice::render(5, 0, 640, 200, true));
  EXPECT_EQ(whole[1].kind, drivers::HeadStreamEvent::Kind::reply);
  EXPECT_EQ(whole[1].reply.payload, std::vector<std::uint8_t>(head::status_length, 9));
  EXPECT_EQ(whole[2].header.frame_counter, 1U);
  EXPECT_EQ(whole[3].kind, drivers::HeadStreamEvent::Kind::corrupt);
  EXPECT_NE(whole[3].problem.find("frame 2 failed its CRC check"), std::string::npos) << whole[3].problem;
  EXPECT_EQ(whole[4].payload, sim::HeadDevice::render(5, 3, 640, 200, false));
  for (const std::size_t chunk : {std::size_t{1000}, std::size_t{65536}, std::size_t{128052},
                                  std::size_t{128052 + 12}, std::size_t{262144}, std::size_t{99991}}) {
    const auto split = parse(chunk);
    ASSERT_EQ(split.size(), whole.size()) << "chunk " << chunk;
    for (std::size_t i = 0; i < split.size(); ++i) {
      EXPECT_EQ(split[i].kind, whole[i].kind) << "chunk " << chunk << ", event " << i;
      EXPECT_EQ(split[i].header.frame_counter, whole[i].header.frame_counter);
      EXPECT_EQ(split[i].payload, whole[i].payload) << "chunk " << chunk << ", event " << i;
      EXPECT_EQ(split[i].problem, whole[i].problem);
    }
  }
}

TEST(HeadTcp, IdentityStatusAndSettings) {
  sim::HeadTcpServer server(config());
  auto head = SensorHead::open(server.uri(), fast());
  const auto id = head.identity();
  EXPECT_EQ(id.serial, "SMH-SIM-0001");
  EXPECT_EQ(id.sensor_width, 64);
  EXPECT_EQ(id.sensor_height, 48);
  head.set_exposure(2500us);
  head.set_trigger_mode(head::TriggerMode::external);
  head.set_laser(true);
  const auto s = head.status();
  EXPECT_EQ(s.exposure_us, 2500u);
  EXPECT_TRUE(s.flags & head::DeviceStatus::external_trigger);
  EXPECT_TRUE(s.flags & head::DeviceStatus::laser_emitting);
  EXPECT_THROW(head.set_exposure(5us), ArgumentError);
  head.close();
  EXPECT_FALSE(server.device().laser_emitting());
}

TEST(HeadTcp, ASecondHostIsRefusedAndToldWhoHoldsTheHead) {
  sim::HeadTcpServer server(config());
  auto first = SensorHead::open(server.uri(), fast());
  first.set_laser(true);
  first.start_streaming();
  first.next_frame();
  auto second = SensorHead::open(server.uri(), fast());
  const auto e = expect_device_error([&] { second.identity(); });
  EXPECT_EQ(e.fault(), DeviceFault::in_use);
  const std::string prefix =
      fmt::format("sensor head at {} is in use by the host at 127.0.0.1:", server.uri());
  EXPECT_EQ(std::string(e.what()).substr(0, prefix.size()), prefix) << e.what();
  EXPECT_NE(std::string(e.what()).find("end that session first"), std::string::npos);
  // The first host was not cut off: its stream runs on, laser on, with no frame lost.
  const auto a = first.next_frame();
  const auto b = first.next_frame();
  EXPECT_EQ(b.header.frame_counter, a.header.frame_counter + 1);
  EXPECT_TRUE(server.device().laser_emitting());
  EXPECT_EQ(server.connections(), 1);
  // Once it has gone, the next host gets the head.
  first.close();
  auto third = SensorHead::open(server.uri(), fast());
  EXPECT_EQ(third.identity().serial, "SMH-SIM-0001");
  EXPECT_EQ(server.connections(), 2);
}

TEST(HeadTcp, TriggeredFramesCarryCountersAndDeterministicPixels) {
  sim::HeadTcpServer server(config());
  auto head = SensorHead::open(server.uri(), fast());
  head.set_trigger_mode(head::TriggerMode::external);
  head.set_laser(true);
  head.start_streaming();
  for (std::uint32_t i = 0; i < 5; ++i) {
    server.trigger();
    const auto f = head.next_frame();
    EXPECT_EQ(f.header.frame_counter, i);
    EXPECT_EQ(f.header.trigger_counter, i + 1);
    EXPECT_TRUE(f.header.laser_on);
    EXPECT_EQ(f.pixels, sim::HeadDevice::render(42, i, 64, 48, true));
  }
  EXPECT_EQ(head.counters().frames, 5u);
  head.stop_streaming();
}

TEST(HeadTcp, ColourFramesCarryThreeBytesPerPixelAndAMonochromeHeadRefusesThem) {
  sim::HeadTcpServer server(config());
  auto head = SensorHead::open(server.uri(), fast());
  EXPECT_EQ(head.status().pixel_format, head::pixel_format_grey8);  // at power-up
  ASSERT_TRUE(head.set_pixel_format(head::pixel_format_rgb8));
  EXPECT_EQ(head.status().pixel_format, head::pixel_format_rgb8);
  head.set_trigger_mode(head::TriggerMode::external);
  head.start_streaming();
  server.trigger();
  const auto colour = head.next_frame();
  EXPECT_EQ(colour.header.pixel_format, head::pixel_format_rgb8);
  EXPECT_EQ(colour.header.payload_length, 64u * 48u * 3u);
  // R, G, B in that order: the synthetic source's channels are (g, 255 - g, g / 2) of its grey image.
  const auto grey = sim::HeadDevice::render(42, 0, 64, 48, false);
  EXPECT_EQ(colour.pixels, sim::SyntheticFrameSource::colour_of(grey));
  head.stop_streaming();
  ASSERT_TRUE(head.set_pixel_format(head::pixel_format_grey8));
  head.start_streaming();
  server.trigger();
  const auto back = head.next_frame();
  EXPECT_EQ(back.header.pixel_format, head::pixel_format_grey8);
  EXPECT_EQ(back.pixels, sim::HeadDevice::render(42, 1, 64, 48, false));
  head.stop_streaming();
  EXPECT_THROW(head.set_pixel_format(7), ArgumentError);

  auto c = config();
  c.colour = false;
  sim::HeadTcpServer mono(c);
  auto m = SensorHead::open(mono.uri(), fast());
  EXPECT_FALSE(m.set_pixel_format(head::pixel_format_rgb8));
  EXPECT_EQ(m.status().pixel_format, head::pixel_format_grey8);
  EXPECT_TRUE(m.set_pixel_format(head::pixel_format_grey8));
  m.set_trigger_mode(head::TriggerMode::external);
  m.start_streaming();
  mono.trigger();
  EXPECT_EQ(m.next_frame().header.pixel_format, head::pixel_format_grey8) << "it goes on sending grey";
}

TEST(HeadTcp, FramesReportLaserOffWhileTheInterlockForbidsIt) {
  auto c = config();
  c.laser_permitted = [] { return false; };
  sim::HeadTcpServer server(c);
  auto head = SensorHead::open(server.uri(), fast());
  head.set_laser(true);
  head.start_streaming();
  const auto f = head.next_frame();
  EXPECT_FALSE(f.header.laser_on);
  EXPECT_EQ(f.pixels, sim::HeadDevice::render(42, f.header.frame_counter, 64, 48, false));
  EXPECT_FALSE(head.status().flags & head::DeviceStatus::laser_emitting);
}

TEST(HeadTcp, RefusedRequestIsReportedWithTheHeadsReason) {
  sim::HeadTcpServer server(config());
  // Bypass the client's own range check with a raw transport request (the only host: a second would be
  // refused).
  auto transport =
      drivers::open_head_transport(drivers::parse_head_uri(server.uri()), drivers::HeadClock::now() + 2s);
  const std::uint8_t bad = 7;
  const auto e = expect_device_error([&] {
    transport->control(head::Request::set_laser, std::span(&bad, 1), drivers::HeadClock::now() + 2s);
  });
  EXPECT_EQ(e.fault(), DeviceFault::refused);
  EXPECT_EQ(std::string(e.what()),
            fmt::format("sensor head at {} refused SET_LASER: value out of range", server.uri()));
}

TEST(HeadTcp, UnreachableHeadIsReportedAndBounded) {
  std::uint16_t port = 0;
  {
    sim::HeadTcpServer gone(config());
    port = gone.port();
  }
  const auto uri = fmt::format("tcp://127.0.0.1:{}", port);
  const auto e = expect_device_error([&] { SensorHead::open(uri, fast()); });
  EXPECT_EQ(e.fault(), DeviceFault::unreachable);
  EXPECT_EQ(
      std::string(e.what()),
      fmt::format("sensor head at {}: connect failed: Connection refused (check the network cable and the "
                  "head's power, then reconnect)",
                  uri));
}

TEST(HeadTcpFaults, DroppedFrame) {
  sim::HeadFaultPlan plan;
  plan.drop_frames = {3};
  sim::HeadTcpServer server(config(plan));
  auto head = SensorHead::open(server.uri(), fast());
  head.set_laser(true);
  head.start_streaming();
  for (int i = 0; i < 3; ++i) head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::protocol);
  EXPECT_EQ(
      std::string(e.what()),
      fmt::format("sensor head at {}: 1 frame(s) dropped (frame 4 followed frame 2); laser switched off and "
                  "streaming stopped (lower the frame rate or check the link)",
                  server.uri()));
  EXPECT_EQ(head.counters().dropped, 1u);
  EXPECT_FALSE(server.device().laser_emitting());
  EXPECT_EQ(server.device().status().frames_dropped, 1u);
  expect_streaming_works(head);
}

TEST(HeadTcpFaults, CorruptFrame) {
  sim::HeadFaultPlan plan;
  plan.corrupt_frames = {2};
  sim::HeadTcpServer server(config(plan));
  auto head = SensorHead::open(server.uri(), fast());
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::corrupt);
  const std::string what = e.what();
  EXPECT_TRUE(what.starts_with(
      fmt::format("sensor head at {}: frame 2 failed its CRC check (header says ", server.uri())))
      << what;
  EXPECT_TRUE(
      what.ends_with("); laser switched off and streaming stopped (check the cable, then restart "
                     "streaming)"))
      << what;
  EXPECT_EQ(head.counters().corrupt, 1u);
  EXPECT_FALSE(server.device().laser_emitting());
  expect_streaming_works(head);
}

TEST(HeadTcpFaults, OutOfOrderFrame) {
  sim::HeadFaultPlan plan;
  plan.late_frames = {1};
  sim::HeadTcpServer server(config(plan));
  auto head = SensorHead::open(server.uri(), fast());
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::protocol);
  EXPECT_EQ(
      std::string(e.what()),
      fmt::format("sensor head at {}: frame 1 arrived after frame 2 (out of order); laser switched off and "
                  "streaming stopped",
                  server.uri()));
  EXPECT_EQ(head.counters().out_of_order, 1u);
  EXPECT_FALSE(server.device().laser_emitting());
  expect_streaming_works(head);
}

TEST(HeadTcpFaults, SlowFrameTimesOut) {
  sim::HeadFaultPlan plan;
  plan.slow_frames = {1};
  plan.slow_delay = 60s;  // far beyond the client's bound: the test never waits for it
  sim::HeadTcpServer server(config(plan));
  auto options = fast();
  options.frame_timeout = 100ms;
  auto head = SensorHead::open(server.uri(), options);
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::timeout);
  EXPECT_EQ(
      std::string(e.what()),
      fmt::format("sensor head at {}: no frame within 100 ms (waiting for frame 1); laser switched off and "
                  "streaming stopped (check the trigger wiring from the motion controller and the exposure)",
                  server.uri()));
  EXPECT_FALSE(server.device().laser_emitting());
  EXPECT_FALSE(server.device().status().flags & head::DeviceStatus::streaming);
  expect_streaming_works(head);
}

TEST(HeadTcpFaults, DisconnectThenReconnect) {
  sim::HeadFaultPlan plan;
  plan.disconnect_at_frame = 2;
  sim::HeadTcpServer server(config(plan));
  auto head = SensorHead::open(server.uri(), fast());
  head.set_laser(true);
  head.start_streaming();
  head.next_frame();
  head.next_frame();
  const auto e = expect_device_error([&] { head.next_frame(); });
  EXPECT_EQ(e.fault(), DeviceFault::unreachable);
  EXPECT_EQ(
      std::string(e.what()),
      fmt::format("sensor head at {}: connection closed by the head (check the network cable and the head's "
                  "power, then reconnect)",
                  server.uri()));
  EXPECT_FALSE(server.device().laser_emitting());
  const auto again = expect_device_error([&] { head.set_laser(true); });
  EXPECT_EQ(again.fault(), DeviceFault::unreachable);
  head.reconnect();
  expect_streaming_works(head);
  EXPECT_EQ(server.connections(), 2);
}

}  // namespace
