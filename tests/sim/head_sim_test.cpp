// The simulated sensor head on its own: deterministic frames, trigger counting, the laser interlock and the
// fault plan, seen through the device's stream (no client).
#include <gtest/gtest.h>

#include <limits>

#include "scanmesh/sim/figure_camera.hpp"
#include "scanmesh/sim/head_sim.hpp"

namespace {

using namespace scanmesh;

std::vector<std::uint8_t> take_frame(sim::HeadDevice& d) {
  std::chrono::microseconds retry{};
  return d.take_stream(std::numeric_limits<std::size_t>::max(), retry);
}

void command(sim::HeadDevice& d, head::Request r, std::vector<std::uint8_t> data = {}) {
  std::vector<std::uint8_t> reply;
  ASSERT_EQ(d.control(static_cast<std::uint8_t>(r), data, reply), head::Status::ok);
}

TEST(HeadSim, FramesAreAFunctionOfSeedAndCounter) {
  EXPECT_EQ(sim::HeadDevice::render(5, 3, 32, 16, true), sim::HeadDevice::render(5, 3, 32, 16, true));
  EXPECT_NE(sim::HeadDevice::render(5, 3, 32, 16, true), sim::HeadDevice::render(6, 3, 32, 16, true));
  EXPECT_NE(sim::HeadDevice::render(5, 3, 32, 16, true), sim::HeadDevice::render(5, 3, 32, 16, false));
}

TEST(HeadSim, ExternalTriggerExposesOneFramePerPulse) {
  sim::HeadSimConfig c;
  c.width = 16;
  c.height = 8;
  sim::HeadDevice d(c);
  command(d, head::Request::set_trigger_mode, {1});
  command(d, head::Request::start_stream);
  EXPECT_TRUE(take_frame(d).empty());
  d.trigger();
  d.trigger();
  for (std::uint32_t i = 0; i < 2; ++i) {
    const auto bytes = take_frame(d);
    head::FrameHeader h;
    ASSERT_EQ(head::decode_frame_header(bytes, h), head::HeaderProblem::none);
    EXPECT_EQ(h.frame_counter, i);
    EXPECT_EQ(h.trigger_counter, i + 1);  // latched at exposure: the pulse that made the frame
  }
  EXPECT_TRUE(take_frame(d).empty());
  EXPECT_EQ(d.status().triggers_seen, 2u);
}

// A frame source that records what the head asked of it and paints the request into the image.
class RecordingSource : public sim::FrameSource {
 public:
  std::vector<sim::FrameRequest> requests;
  std::vector<std::uint8_t> expose(const sim::FrameRequest& r) override {
    requests.push_back(r);
    std::vector<std::uint8_t> image(std::size_t(r.width) * r.height, std::uint8_t(r.frame_counter * 10));
    image[0] = r.laser_on ? 255 : 0;
    image[1] = std::uint8_t(r.trigger_counter);
    return image;
  }
};

TEST(HeadSim, FramesComeFromTheConfiguredSource) {
  auto source = std::make_shared<RecordingSource>();
  sim::HeadSimConfig c;
  c.width = 4;
  c.height = 2;
  c.frames = source;
  sim::HeadDevice d(c);
  command(d, head::Request::set_trigger_mode, {1});
  command(d, head::Request::set_laser, {1});
  command(d, head::Request::start_stream);
  d.trigger();
  d.trigger();
  for (std::uint32_t i = 0; i < 2; ++i) {
    const auto bytes = take_frame(d);
    head::FrameHeader h;
    ASSERT_EQ(head::decode_frame_header(bytes, h), head::HeaderProblem::none);
    const std::vector<std::uint8_t> pixels(bytes.begin() + head::frame_header_length, bytes.end());
    ASSERT_EQ(pixels.size(), 8U);
    EXPECT_EQ(pixels[0], 255);                   // the laser was on for the exposure
    EXPECT_EQ(pixels[1], i + 1);                 // the pulse that exposed it
    EXPECT_EQ(pixels[2], std::uint8_t(i * 10));  // frame counter i
  }
  ASSERT_EQ(source->requests.size(), 2U);
  EXPECT_EQ(source->requests[1].frame_counter, 1U);
  EXPECT_EQ(source->requests[1].width, 4);
  // Without one the head uses the synthetic source of its seed.
  sim::HeadSimConfig plain;
  plain.width = 32;
  plain.height = 16;
  plain.seed = 5;
  sim::HeadDevice synthetic(plain);
  command(synthetic, head::Request::start_stream);
  const auto bytes = take_frame(synthetic);
  const std::vector<std::uint8_t> pixels(bytes.begin() + head::frame_header_length, bytes.end());
  EXPECT_EQ(pixels, sim::SyntheticFrameSource::render(5, 0, 32, 16, false));
}

TEST(HeadSim, LaserEmitsOnlyWhilePermittedAndGoesOffWhenTheLinkIsLost) {
  bool permitted = false;
  sim::HeadSimConfig c;
  c.laser_permitted = [&] { return permitted; };
  sim::HeadDevice d(c);
  command(d, head::Request::set_laser, {1});
  EXPECT_FALSE(d.laser_emitting());
  permitted = true;
  EXPECT_TRUE(d.laser_emitting());
  d.link_lost();
  EXPECT_FALSE(d.laser_emitting());
}

TEST(HeadSim, RejectsBadRequests) {
  sim::HeadDevice d(sim::HeadSimConfig{});
  std::vector<std::uint8_t> reply;
  EXPECT_EQ(d.control(0x7F, {}, reply), head::Status::unknown_request);
  const std::vector<std::uint8_t> two{1, 0};
  EXPECT_EQ(d.control(static_cast<std::uint8_t>(head::Request::set_laser), two, reply),
            head::Status::bad_length);
  const std::vector<std::uint8_t> tiny{1, 0, 0, 0};
  EXPECT_EQ(d.control(static_cast<std::uint8_t>(head::Request::set_exposure), tiny, reply),
            head::Status::out_of_range);
  EXPECT_EQ(d.status().last_error, head::Status::out_of_range);
}

// A request of another size or pixel format than the camera's: the nearest pixel of the camera's frame,
// a grey level in all three channels of a colour frame.
TEST(FrameAtSize, BinsToTheNearestPixelAndSpreadsGreyOverTheChannels) {
  const std::vector<std::uint8_t> grey = {10, 11, 12, 13,  //
                                          20, 21, 22, 23};
  EXPECT_EQ(scanmesh::sim::frame_at_size(grey, 4, 2, 1, 2, 1, 1), (std::vector<std::uint8_t>{10, 12}));
  EXPECT_EQ(scanmesh::sim::frame_at_size(grey, 4, 2, 1, 2, 2, 3),
            (std::vector<std::uint8_t>{10, 10, 10, 12, 12, 12, 20, 20, 20, 22, 22, 22}));
  const std::vector<std::uint8_t> colour = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};  // 2 x 2, R G B
  EXPECT_EQ(scanmesh::sim::frame_at_size(colour, 2, 2, 3, 2, 2, 3), colour);
  EXPECT_EQ(scanmesh::sim::frame_at_size(colour, 2, 2, 3, 1, 1, 3), (std::vector<std::uint8_t>{1, 2, 3}));
}

}  // namespace
