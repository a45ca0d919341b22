// The scanmesh command as an operator runs it, as its own process: Ctrl-C half-way through a mesh, a
// remesh that loads the saved mesh, a report with the scan gone.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "app/app_fixtures.hpp"

namespace scanmesh {
namespace {

namespace fs = std::filesystem;

struct Child {
  pid_t pid = -1;
  int out = -1, err = -1;
};

Child spawn(const std::vector<std::string>& args) {
  int out[2], err[2];
  if (::pipe(out) != 0 || ::pipe(err) != 0) return {};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::dup2(err[1], STDERR_FILENO);
    ::close(out[0]);
    ::close(err[0]);
    std::vector<char*> argv;
    std::string bin = SCANMESH_CLI;
    argv.push_back(bin.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(out[1]);
  ::close(err[1]);
  return {pid, out[0], err[0]};
}

std::string drain(int fd) {
  std::string s;
  char buf[4096];
  for (ssize_t n; (n = ::read(fd, buf, sizeof buf)) > 0;) s.append(buf, std::size_t(n));
  ::close(fd);
  return s;
}

// Reads `fd` until `text` appears (or the stream ends); returns what was read.
std::string read_until(int fd, const std::string& text) {
  std::string s;
  char c;
  while (s.find(text) == std::string::npos && ::read(fd, &c, 1) == 1) s.push_back(c);
  return s;
}

int wait_exit(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::map<std::string, std::string> contents(const fs::path& dir) {
  std::map<std::string, std::string> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    files[e.path().filename().string()] = testing::read_text(e.path());
  return files;
}

using Inputs = testing::SquareOnCylinder;

TEST(CliProcess, CtrlCWhileMeshingStopsAndLeavesTheSavedMeshAsItWas) {
  const Inputs in("cli-ctrl-c", 4.0);
  const fs::path out = in.dir / "out";
  Child first = spawn({"mesh", in.scan.string(), in.lines.string(), "-o", out.string()});
  drain(first.err);
  drain(first.out);
  ASSERT_EQ(wait_exit(first.pid), 0);
  const auto before = contents(out);
  ASSERT_EQ(before.size(), 13U);

  // Again, much finer, interrupted while the regions are meshed.
  Inputs fine("cli-ctrl-c-fine", 0.6);
  fs::copy_file(fine.lines, in.lines, fs::copy_options::overwrite_existing);
  Child c = spawn({"mesh", in.scan.string(), in.lines.string(), "-o", out.string(), "--seed", "5"});
  const std::string seen = read_until(c.out, "> mesh 3/4");
  ASSERT_NE(seen.find("> mesh 3/4"), std::string::npos) << seen;
  ::kill(c.pid, SIGINT);
  const std::string rest = drain(c.out), err = drain(c.err);
  EXPECT_EQ(wait_exit(c.pid), 130) << seen << rest << err;
  EXPECT_EQ(err, "scanmesh: cancelled; nothing was left half-written (a file being saved stays as it was)\n");
  EXPECT_EQ(contents(out), before);
}

// A second signal while the first one's cancellation winds down ends the process at once, saying so.
// SIGTERM and SIGINT together, as a session manager and an impatient operator send them: two different
// signals are never merged into one.
TEST(CliProcess, ASecondSignalQuitsAtOnceAndSaysSo) {
  const Inputs in("cli-ctrl-c-twice", 0.6);
  const fs::path out = in.dir / "out";
  Child c = spawn({"mesh", in.scan.string(), in.lines.string(), "-o", out.string()});
  const std::string seen = read_until(c.out, "> mesh 3/4");
  ASSERT_NE(seen.find("> mesh 3/4"), std::string::npos) << seen;
  ::kill(c.pid, SIGTERM);
  ::kill(c.pid, SIGINT);
  drain(c.out);
  const std::string err = drain(c.err);
  int status = 0;
  ::waitpid(c.pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status)) << "exit " << WEXITSTATUS(status) << ": " << err;
  EXPECT_TRUE(WTERMSIG(status) == SIGINT || WTERMSIG(status) == SIGTERM) << WTERMSIG(status);
  EXPECT_NE(err.find("scanmesh: interrupted again: quitting at once (a file being saved is left as it was)"),
            std::string::npos)
      << err;
}

TEST(CliProcess, RemeshLoadsTheSavedMeshAndReportNeedsOnlyTheFolder) {
  const Inputs in("cli-remesh-state", 4.0);
  const fs::path out = in.dir / "out";
  Child m = spawn({"mesh", in.scan.string(), in.lines.string(), "-o", out.string()});
  drain(m.err);
  drain(m.out);
  ASSERT_EQ(wait_exit(m.pid), 0);
  Child r = spawn({"remesh", out.string(), "--region", "patch", "--seed", "3"});
  const std::string err = drain(r.err), text = drain(r.out);
  ASSERT_EQ(wait_exit(r.pid), 0) << err;
  EXPECT_EQ(text.find("note: meshed the job again"), std::string::npos) << text;
  EXPECT_NE(text.find("> restore 3/4"), std::string::npos) << text;
  fs::remove(in.scan);
  Child rep = spawn({"report", out.string()});
  const std::string table = drain(rep.out), rep_err = drain(rep.err);
  EXPECT_EQ(wait_exit(rep.pid), 0) << rep_err;
  EXPECT_NE(table.find("whole mesh"), std::string::npos) << table;
  // With the scan gone, a remesh says which file is missing.
  Child gone = spawn({"remesh", out.string(), "--region", "patch"});
  drain(gone.out);
  const std::string gone_err = drain(gone.err);
  EXPECT_EQ(wait_exit(gone.pid), 3);
  EXPECT_NE(gone_err.find(in.scan.string()), std::string::npos) << gone_err;
}

// One `device` command, run to its end: exit code, stdout, stderr.
struct Ran {
  int code = -1;
  std::string out, err;
};
Ran run_cli(const std::vector<std::string>& args) {
  Child c = spawn(args);
  Ran r;
  r.err = drain(c.err);
  r.out = drain(c.out);
  r.code = wait_exit(c.pid);
  return r;
}

// `sim serve` as its own process on ports from `first_port` and the process id (so parallel runs do not
// collide), with the configuration naming it in a fresh folder.
struct ServedScanner {
  fs::path dir;
  std::string cfg;
  Child server;
  std::string listening;  // what the server printed until it listened
  ServedScanner(int first_port, const std::string& name, const std::string& seconds)
      : dir(scanmesh::testing::temp_dir(name)) {
    const int motion_port = first_port + int(::getpid() % 20000);
    fs::create_directories(dir);
    const fs::path config = dir / "scanner.toml";
    {
      std::ofstream f(config);
      f << "[motion]\nuri = \"modbus-tcp://127.0.0.1:" << motion_port
        << "?unit=1\"\n[head]\nuri = \"tcp://127.0.0.1:" << motion_port + 1 << "\"\n";
    }
    cfg = config.string();
    server = spawn({"sim", "serve", "--config", cfg, "--seconds", seconds});
    listening = read_until(server.out, "sensor head");
  }
};

// The README's two-terminal session as an operator types it: `sim serve` in one terminal, `device`
// commands in the other with pauses between them longer than the controller's watchdog. A session that
// ends cleanly releases the controller, so the next command finds it ready; a session killed without a
// goodbye trips the watchdog, which `device reset` clears. The ports come from the process id, so
// parallel runs do not collide.
TEST(CliProcess, TheTwoTerminalSessionSurvivesPausesAndAKilledSessionIsReset) {
  ServedScanner scanner(21000, "cli-two-terminals", "60");
  ASSERT_NE(scanner.listening.find("sensor head"), std::string::npos) << scanner.listening;
  const std::string& cfg = scanner.cfg;
  Child& server = scanner.server;
  const fs::path& dir = scanner.dir;
  const auto pause = [] { std::this_thread::sleep_for(std::chrono::seconds(3)); };

  const Ran status = run_cli({"device", "--config", cfg, "status"});
  ASSERT_EQ(status.code, 0) << status.err;
  EXPECT_NE(status.out.find("watchdog ok"), std::string::npos) << status.out;
  pause();
  const Ran home = run_cli({"device", "--config", cfg, "home", "turntable"});
  ASSERT_EQ(home.code, 0) << home.err;
  pause();
  const Ran move = run_cli({"device", "--config", cfg, "move", "turntable", "90"});
  ASSERT_EQ(move.code, 0) << move.err;
  EXPECT_NE(move.out.find(" 90.00° "), std::string::npos) << move.out;

  // A rotation whose process dies without a word: the controller's watchdog stops it and latches.
  Child rotating = spawn({"device", "--config", cfg, "rotate", "30", "--seconds", "30"});
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ::kill(rotating.pid, SIGKILL);
  drain(rotating.out);
  drain(rotating.err);
  wait_exit(rotating.pid);
  std::this_thread::sleep_for(std::chrono::milliseconds(2000));  // past the 1 s watchdog
  const Ran tripped = run_cli({"device", "--config", cfg, "status"});
  ASSERT_EQ(tripped.code, 0) << tripped.err;
  EXPECT_NE(tripped.out.find("watchdog TRIPPED"), std::string::npos) << tripped.out;
  EXPECT_NE(tripped.out.find("FAULT (5)"), std::string::npos) << tripped.out;  // the turntable's latch
  const Ran refused = run_cli({"device", "--config", cfg, "home", "turntable"});
  EXPECT_EQ(refused.code, 4);
  EXPECT_NE(refused.err.find("homing the turntable refused: the watchdog expired"), std::string::npos)
      << refused.err;
  const Ran reset = run_cli({"device", "--config", cfg, "reset"});
  ASSERT_EQ(reset.code, 0) << reset.err;
  EXPECT_NE(reset.out.find("watchdog ok"), std::string::npos) << reset.out;
  EXPECT_EQ(reset.out.find("FAULT"), std::string::npos) << reset.out;
  pause();
  const Ran again = run_cli({"device", "--config", cfg, "home", "turntable"});
  EXPECT_EQ(again.code, 0) << again.err;

  ::kill(server.pid, SIGINT);
  const std::string served = drain(server.out);
  drain(server.err);
  EXPECT_EQ(wait_exit(server.pid), 0);
  EXPECT_NE(served.find("simulated scanner stopped"), std::string::npos) << served;
  fs::remove_all(dir);
}

// SIGINT, SIGTERM and SIGHUP during a device verb end it with the laser off and both axes stopped by the
// client itself: right after, the turntable is at rest, the laser off and the watchdog untripped (had the
// client sent nothing, the axis would still be turning and the watchdog would trip a second later). A
// second signal while it stops does not cut the stop short.
TEST(CliProcess, SignalsDuringDeviceVerbsStopTheMachineFirst) {
  ServedScanner scanner(23000, "cli-device-signals", "120");
  ASSERT_NE(scanner.listening.find("sensor head"), std::string::npos) << scanner.listening;
  const std::string& cfg = scanner.cfg;
  Child& server = scanner.server;
  const fs::path& dir = scanner.dir;
  ASSERT_EQ(run_cli({"device", "--config", cfg, "home", "turntable"}).code, 0);

  struct Case {
    std::vector<std::string> verb;
    int signal;
    int twice;  // a second signal right after the first
    int code;   // the exit code: the waits for motion are cancelled, the timed verbs end their wait
  };
  const std::vector<Case> cases = {
      {{"move", "turntable", "350"}, SIGTERM, 0, 130},
      // Two different signals are never merged into one, as two of the same kind can be.
      {{"move", "turntable", "300"}, SIGTERM, SIGINT, 130},
      // Last of the three: an interrupted homing leaves the axis not homed, as it should.
      {{"home", "turntable"}, SIGINT, 0, 130},
      {{"rotate", "40", "--seconds", "30"}, SIGHUP, 0, 0},
      {{"laser", "on", "--seconds", "30"}, SIGTERM, 0, 0},
      {{"watch", "--seconds", "30"}, SIGINT, 0, 0},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"device", "--config", cfg};
    args.insert(args.end(), c.verb.begin(), c.verb.end());
    const std::string name = c.verb[0] + " " + std::to_string(c.signal);
    Child child = spawn(args);
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    ::kill(child.pid, c.signal);
    if (c.twice != 0) ::kill(child.pid, c.twice);
    const std::string out = drain(child.out), err = drain(child.err);
    EXPECT_EQ(wait_exit(child.pid), c.code) << name << ": " << out << err;
    if (c.code == 130) {
      EXPECT_NE(err.find("scanmesh: cancelled: the laser was switched off and both axes stopped"),
                std::string::npos)
          << name << ": " << err;
    }
    if (c.twice != 0) {
      EXPECT_NE(err.find("switching the laser off and stopping the axes first"), std::string::npos)
          << name << ": " << err;
    }
    const Ran after = run_cli({"device", "--config", cfg, "status"});
    ASSERT_EQ(after.code, 0) << after.err;
    EXPECT_NE(after.out.find("watchdog ok, laser permit no, laser off"), std::string::npos)
        << name << after.out;
    EXPECT_EQ(after.out.find("moving"), std::string::npos) << name << after.out;
    EXPECT_EQ(after.out.find("FAULT"), std::string::npos) << name << after.out;
    EXPECT_NE(after.out.find("streaming no"), std::string::npos) << name << after.out;
  }
  // And a second later still: nothing the watchdog had to stop.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const Ran later = run_cli({"device", "--config", cfg, "status"});
  EXPECT_NE(later.out.find("watchdog ok"), std::string::npos) << later.out;
  ::kill(server.pid, SIGINT);
  drain(server.out);
  drain(server.err);
  EXPECT_EQ(wait_exit(server.pid), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace scanmesh
