// docs/protocol.md and the protocol definition in code (head_protocol.hpp) must agree: the request table
// (code, name, direction, length) and the frame header table (offset, size, field) of the section
// "Sensor head (USB and TCP)".
#include <gtest/gtest.h>

#include <fmt/format.h>

#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "scanmesh/protocol/head_protocol.hpp"

namespace {

using namespace scanmesh;

std::string head_section() {
  std::ifstream in(std::string(SCANMESH_SOURCE_DIR) + "/docs/protocol.md");
  std::stringstream all;
  all << in.rdbuf();
  const std::string text = all.str();
  const auto start = text.find("\n## Sensor head (USB and TCP)");
  if (start == std::string::npos) return {};
  const auto end = text.find("\n## ", start + 5);
  return text.substr(start, end == std::string::npos ? std::string::npos : end - start);
}

std::vector<std::smatch> rows(const std::string& text, const std::regex& re) {
  std::vector<std::smatch> out;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it) {
    out.push_back(*it);
  }
  return out;
}

TEST(HeadProtocolDoc, RequestTableMatchesTheCode) {
  const std::string section = head_section();
  ASSERT_FALSE(section.empty()) << "docs/protocol.md has no section '## Sensor head (USB and TCP)'";
  const std::regex row(R"(\n\| (0x[0-9A-F]{2}) \| ([A-Z_]+) \| (IN|OUT) \| (\d+) \|)");
  const auto found = rows(section, row);
  ASSERT_EQ(found.size(), head::requests.size());
  for (std::size_t i = 0; i < found.size(); ++i) {
    const auto& r = head::requests[i];
    EXPECT_EQ(found[i][1].str(), fmt::format("0x{:02X}", static_cast<unsigned>(r.code)));
    EXPECT_EQ(found[i][2].str(), r.name);
    EXPECT_EQ(found[i][3].str(), r.direction == head::Direction::in ? "IN" : "OUT");
    EXPECT_EQ(std::stoul(found[i][4].str()), r.length) << r.name;
  }
}

TEST(HeadProtocolDoc, FrameHeaderTableMatchesTheCode) {
  const std::string section = head_section();
  const std::regex row(R"(\n\| (\d+) \| (\d+) \| `([a-z_0-9]+)` \|)");
  const auto found = rows(section, row);
  ASSERT_EQ(found.size(), head::frame_header_fields.size());
  std::size_t next = 0;
  for (std::size_t i = 0; i < found.size(); ++i) {
    const auto& f = head::frame_header_fields[i];
    EXPECT_EQ(std::stoul(found[i][1].str()), f.offset) << f.name;
    EXPECT_EQ(std::stoul(found[i][2].str()), f.size) << f.name;
    EXPECT_EQ(found[i][3].str(), f.name);
    EXPECT_EQ(f.offset, next) << "fields must be contiguous";
    next = f.offset + f.size;
  }
  EXPECT_EQ(next, head::frame_header_length);
}

TEST(HeadProtocolDoc, IdentifiersMatchTheCode) {
  const std::string section = head_section();
  EXPECT_NE(section.find(fmt::format("`{:04X}:{:04X}`", head::usb_vendor_id, head::usb_product_id)),
            std::string::npos);
  EXPECT_NE(section.find(fmt::format("`0x{:08X}`", head::frame_magic)), std::string::npos);
  EXPECT_NE(section.find(fmt::format("`0x{:08X}`", head::request_magic)), std::string::npos);
  EXPECT_NE(section.find(fmt::format("`0x{:08X}`", head::reply_magic)), std::string::npos);
}

}  // namespace
