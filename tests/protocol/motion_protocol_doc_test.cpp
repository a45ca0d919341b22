// docs/protocol.md's motion register table and the register map in code agree: every register, its
// address, count and access, in both directions.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "scanmesh/protocol/motion_registers.hpp"

namespace scanmesh {
namespace {

struct Row {
  int address = 0, count = 0;
  std::string access;
};

std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line.substr(1));
  std::string cell;
  while (std::getline(in, cell, '|')) {
    const auto first = cell.find_first_not_of(' ');
    const auto last = cell.find_last_not_of(' ');
    out.push_back(first == std::string::npos ? std::string() : cell.substr(first, last - first + 1));
  }
  return out;
}

std::map<std::string, Row> documented_registers() {
  std::ifstream in(SCANMESH_SOURCE_DIR "/docs/protocol.md");
  EXPECT_TRUE(in) << "docs/protocol.md missing";
  std::string line;
  bool in_section = false, in_table = false;
  std::map<std::string, Row> rows;
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) in_section = line == "## Motion controller (Modbus)";
    if (!in_section) continue;
    if (line.rfind("| address | count | access | name |", 0) == 0) {
      in_table = true;
      continue;
    }
    if (in_table && line.rfind("| ---", 0) == 0) continue;
    if (in_table && line.rfind('|', 0) != 0) break;
    if (!in_table) continue;
    const auto c = cells(line);
    EXPECT_GE(c.size(), 4U) << line;
    if (c.size() < 4) continue;
    std::string name = c[3];
    if (name.size() >= 2 && name.front() == '`') name = name.substr(1, name.size() - 2);
    EXPECT_EQ(rows.count(name), 0U) << "documented twice: " << name;
    rows[name] = Row{std::stoi(c[0]), std::stoi(c[1]), c[2]};
  }
  return rows;
}

TEST(MotionProtocolDoc, RegisterTableAgreesWithTheCode) {
  const auto documented = documented_registers();
  ASSERT_FALSE(documented.empty()) << "no register table under '## Motion controller (Modbus)'";
  for (const auto& r : motion::registers) {
    const auto it = documented.find(std::string(r.name));
    ASSERT_NE(it, documented.end()) << "not documented: " << r.name;
    EXPECT_EQ(it->second.address, r.address) << r.name;
    EXPECT_EQ(it->second.count, r.count) << r.name;
    EXPECT_EQ(it->second.access, r.access == motion::Access::read ? "R" : "RW") << r.name;
  }
  for (const auto& [name, row] : documented)
    EXPECT_TRUE(motion::find_register(name).has_value()) << "documented but not in the code: " << name;
  EXPECT_EQ(documented.size(), motion::registers.size());
}

TEST(MotionProtocolDoc, RegistersDoNotOverlapAndFitTheSpace) {
  for (const auto& a : motion::registers) {
    EXPECT_TRUE(a.count == 1 || a.count == 2) << a.name;
    EXPECT_LE(a.address + a.count, motion::register_space) << a.name;
    for (const auto& b : motion::registers)
      if (a.name != b.name) {
        EXPECT_TRUE(a.address + a.count <= b.address || b.address + b.count <= a.address)
            << a.name << " overlaps " << b.name;
      }
  }
}

TEST(MotionProtocolDoc, WordOrderIsHighWordFirst) {
  std::uint16_t words[2] = {0, 0};
  motion::encode_i32(-2, words);
  EXPECT_EQ(words[0], 0xFFFF);
  EXPECT_EQ(words[1], 0xFFFE);
  motion::encode32(0x12345678U, words);
  EXPECT_EQ(words[0], 0x1234);
  EXPECT_EQ(words[1], 0x5678);
  EXPECT_EQ(motion::decode_i32(words), 0x12345678);
}

}  // namespace
}  // namespace scanmesh
