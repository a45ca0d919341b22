// A third-party Modbus client, Debian's mbpoll, reads the simulated controller's identity registers over
// TCP and over the pty pair (issue 6 item 7).
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <map>
#include <string>

#include "scanmesh/sim/modbus_server.hpp"
#include "scanmesh/sim/motion_sim.hpp"

namespace scanmesh::test {
namespace {

bool mbpoll_installed() { return access("/usr/bin/mbpoll", X_OK) == 0; }

/// Runs a command (bounded by timeout(1)) and returns its output and exit status.
std::pair<std::string, int> run(const std::string& command) {
  std::string output;
  FILE* pipe = popen(("timeout 10 " + command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return {"popen failed", -1};
  std::array<char, 512> buffer{};
  while (std::fgets(buffer.data(), static_cast<int>(buffer.size()), pipe) != nullptr) output += buffer.data();
  const int status = pclose(pipe);
  return {output, WIFEXITED(status) ? WEXITSTATUS(status) : -1};
}

/// mbpoll prints one "[reference]: \tvalue" line per register.
std::map<int, long> registers_printed(const std::string& output) {
  std::map<int, long> values;
  std::size_t pos = 0;
  while ((pos = output.find('[', pos)) != std::string::npos) {
    int reference = 0;
    long value = 0;
    if (std::sscanf(output.c_str() + pos, "[%d]: %ld", &reference, &value) == 2) values[reference] = value;
    ++pos;
  }
  return values;
}

void expect_identity(const std::string& output) {
  const auto values = registers_printed(output);
  ASSERT_EQ(values.size(), 4U) << output;
  EXPECT_EQ(values.at(1), 0x534D) << output;  // vendor id
  EXPECT_EQ(values.at(2), 0x0C20) << output;  // model
  EXPECT_EQ(values.at(3), 0x0104) << output;  // firmware 1.4
  EXPECT_EQ(values.at(4), 1) << output;       // protocol version
}

TEST(ModbusMbpoll, ReadsTheIdentityOverTcp) {
  if (!mbpoll_installed()) GTEST_SKIP() << "mbpoll not installed (Debian package mbpoll)";
  sim::MotionSim sim;
  const auto server = sim::ModbusServer::tcp(sim);
  const auto [output, status] =
      run("mbpoll -m tcp -a 1 -r 1 -c 4 -1 -p " + std::to_string(server->port()) + " 127.0.0.1");
  EXPECT_EQ(status, 0) << output;
  expect_identity(output);
}

TEST(ModbusMbpoll, ReadsTheIdentityOverThePty) {
  if (!mbpoll_installed()) GTEST_SKIP() << "mbpoll not installed (Debian package mbpoll)";
  sim::MotionSim sim;
  const auto server = sim::ModbusServer::pty(sim);
  const auto [output, status] =
      run("mbpoll -m rtu -b 115200 -P even -a 1 -r 1 -c 4 -1 " + server->client_path());
  EXPECT_EQ(status, 0) << output;
  expect_identity(output);
}

TEST(ModbusMbpoll, WriteToAReadOnlyRegisterIsRefused) {
  if (!mbpoll_installed()) GTEST_SKIP() << "mbpoll not installed (Debian package mbpoll)";
  sim::MotionSim sim;
  const auto server = sim::ModbusServer::tcp(sim);
  const auto [output, status] =
      run("mbpoll -m tcp -a 1 -r 1 -1 -p " + std::to_string(server->port()) + " 127.0.0.1 7");
  EXPECT_NE(status, 0) << output;
  EXPECT_NE(output.find("Illegal data address"), std::string::npos) << output;
}

}  // namespace
}  // namespace scanmesh::test
