// The scanmesh command as an operator runs it, as its own process: Ctrl-C half-way through a mesh, a
// remesh that loads the saved mesh, a report with the scan gone.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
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
  int motion_port;        // the head listens on the next one
  ServedScanner(int first_port, const std::string& name, const std::string& seconds)
      : dir(scanmesh::testing::temp_dir(name)), motion_port(first_port + int(::getpid() % 20000)) {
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
  /// Ctrl-C to the server; expects it to exit cleanly, removes the folder, returns what it printed.
  std::string stop() {
    ::kill(server.pid, SIGINT);
    std::string served = drain(server.out);
    drain(server.err);
    EXPECT_EQ(wait_exit(server.pid), 0);
    fs::remove_all(dir);
    return served;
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

  const std::string served = scanner.stop();
  EXPECT_NE(served.find("simulated scanner stopped"), std::string::npos) << served;
}

// A TCP port on 127.0.0.1 that nothing listens on: one the kernel just handed out and took back.
int unused_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  EXPECT_EQ(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len), 0);
  ::close(fd);
  return ntohs(a.sin_port);
}

// Two shells on one scanner: while the first runs a rotation, the second reads the controller (the head
// answers its holder only, and says who that is), is refused control, and stops the rotation with `device
// stop`, which the first session then reports instead of a success. `device stop` reaches each device on
// its own: with the head or the controller unreachable it still stops what it reaches, and says what not.
TEST(CliProcess, ASecondShellReadsAndStopsButDoesNotCommand) {
  ServedScanner scanner(25000, "cli-second-shell", "60");
  ASSERT_NE(scanner.listening.find("sensor head"), std::string::npos) << scanner.listening;
  const std::string& cfg = scanner.cfg;
  const fs::path& dir = scanner.dir;
  ASSERT_EQ(run_cli({"device", "--config", cfg, "home", "turntable"}).code, 0);

  Child rotating = spawn({"device", "--config", cfg, "rotate", "30", "--seconds", "20"});
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  const Ran status = run_cli({"device", "--config", cfg, "status"});
  EXPECT_EQ(status.code, 0) << status.err;
  EXPECT_NE(status.out.find("homed, moving"), std::string::npos) << status.out;
  EXPECT_NE(status.out.find("laser not read (head in use elsewhere)"), std::string::npos) << status.out;
  EXPECT_NE(status.out.find("is in use by the host at 127.0.0.1:"), std::string::npos) << status.out;
  const Ran home = run_cli({"device", "--config", cfg, "home", "carriage"});
  EXPECT_EQ(home.code, 4);
  EXPECT_NE(home.err.find("another session controls the scanner"), std::string::npos) << home.err;
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const Ran still = run_cli({"device", "--config", cfg, "status"});
  EXPECT_NE(still.out.find("homed, moving"), std::string::npos) << still.out;  // neither stopped it

  const Ran stop = run_cli({"device", "--config", cfg, "stop"});
  EXPECT_EQ(stop.code, 0) << stop.out << stop.err;
  EXPECT_NE(stop.out.find("motion controller: laser request off, both axes stopped"), std::string::npos)
      << stop.out;
  // The head comes second: the rotating session, seeing its turntable stopped, may already have let go of
  // it by then.
  EXPECT_TRUE(stop.out.find("sensor head: held by another session") != std::string::npos ||
              stop.out.find("sensor head: laser off, streaming stopped") != std::string::npos)
      << stop.out;
  const std::string rot_out = drain(rotating.out), rot_err = drain(rotating.err);
  EXPECT_EQ(wait_exit(rotating.pid), 4) << rot_out << rot_err;
  EXPECT_NE(rot_err.find("the rotation ended after"), std::string::npos) << rot_err;
  EXPECT_NE(rot_err.find("stopped from outside this session"), std::string::npos) << rot_err;
  const Ran after = run_cli({"device", "--config", cfg, "status"});
  EXPECT_EQ(after.out.find("moving"), std::string::npos) << after.out;
  EXPECT_NE(after.out.find("watchdog ok, laser permit no, laser off"), std::string::npos) << after.out;

  // One device unreachable: a free port stands in for a head (or controller) that is switched off.
  const int free_port = unused_port();
  const auto config_with = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::ifstream in(cfg);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto at = text.find(from);
    text.replace(at, from.size(), to);
    const fs::path p = dir / name;
    std::ofstream(p) << text;
    return p.string();
  };
  const std::string head_port = std::to_string(scanner.motion_port + 1);
  const std::string no_head = config_with("no-head.toml", "tcp://127.0.0.1:" + head_port,
                                          "tcp://127.0.0.1:" + std::to_string(free_port));
  Child rotating_again = spawn({"device", "--config", cfg, "rotate", "30", "--seconds", "20"});
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  const Ran head_down = run_cli({"device", "--config", no_head, "stop"});
  EXPECT_EQ(head_down.code, 4);
  EXPECT_NE(head_down.out.find("motion controller: laser request off, both axes stopped"), std::string::npos)
      << head_down.out;
  EXPECT_NE(head_down.out.find("sensor head: NOT REACHED: "), std::string::npos) << head_down.out;
  EXPECT_NE(head_down.err.find("the sensor head was not reached; its laser obeys the controller's permit"),
            std::string::npos)
      << head_down.err;
  drain(rotating_again.out);
  const std::string again_err = drain(rotating_again.err);
  EXPECT_EQ(wait_exit(rotating_again.pid), 4);
  EXPECT_NE(again_err.find("the rotation ended after"), std::string::npos) << again_err;
  // A dead camera does not keep the controller from being read, homed or its laser request dropped; the
  // status says what was not reached and fails, and the laser cannot be switched on without the head.
  const Ran status_no_head = run_cli({"device", "--config", no_head, "status"});
  EXPECT_EQ(status_no_head.code, 4);
  EXPECT_NE(status_no_head.out.find("watchdog ok, laser permit no, laser not read (head not reached)"),
            std::string::npos)
      << status_no_head.out;
  EXPECT_NE(status_no_head.out.find("  NOT REACHED: sensor head at tcp://127.0.0.1:"), std::string::npos)
      << status_no_head.out;
  EXPECT_EQ(run_cli({"device", "--config", no_head, "home", "turntable"}).code, 0);
  EXPECT_EQ(run_cli({"device", "--config", no_head, "laser", "off"}).code, 0);
  const Ran laser_no_head = run_cli({"device", "--config", no_head, "laser", "on", "--seconds", "1"});
  EXPECT_EQ(laser_no_head.code, 4);
  EXPECT_NE(laser_no_head.err.find("sensor head at tcp://127.0.0.1:"), std::string::npos)
      << laser_no_head.err;
  const std::string no_motion =
      config_with("no-motion.toml", "127.0.0.1:" + std::to_string(scanner.motion_port) + "?",
                  "127.0.0.1:" + std::to_string(free_port) + "?");
  const Ran motion_down = run_cli({"device", "--config", no_motion, "stop"});
  EXPECT_EQ(motion_down.code, 4);
  EXPECT_NE(motion_down.out.find("motion controller: NOT REACHED: "), std::string::npos) << motion_down.out;
  EXPECT_NE(motion_down.out.find("sensor head: laser off, streaming stopped"), std::string::npos)
      << motion_down.out;
  EXPECT_NE(motion_down.err.find("the axes could not be stopped: the motion controller was not reached; "
                                 "press the e-stop"),
            std::string::npos)
      << motion_down.err;

  scanner.stop();
}

// SIGINT, SIGTERM and SIGHUP during a device verb end it with the laser off and both axes stopped by the
// client itself: right after, the turntable is at rest, the laser off and the watchdog untripped (had the
// client sent nothing, the axis would still be turning and the watchdog would trip a second later). A
// second signal while it stops does not cut the stop short.
TEST(CliProcess, SignalsDuringDeviceVerbsStopTheMachineFirst) {
  ServedScanner scanner(23000, "cli-device-signals", "120");
  ASSERT_NE(scanner.listening.find("sensor head"), std::string::npos) << scanner.listening;
  const std::string& cfg = scanner.cfg;
  ASSERT_EQ(run_cli({"device", "--config", cfg, "home", "turntable"}).code, 0);

  struct Case {
    std::vector<std::string> verb;
    int signal;
    int twice;  // a second signal right after the first
    int code;   // the exit code: 130 when a signal cut the verb short; watch ends at Ctrl-C as meant
  };
  const std::vector<Case> cases = {
      {{"move", "turntable", "350"}, SIGTERM, 0, 130},
      // Two different signals are never merged into one, as two of the same kind can be.
      {{"move", "turntable", "300"}, SIGTERM, SIGINT, 130},
      // Last of the three: an interrupted homing leaves the axis not homed, as it should.
      {{"home", "turntable"}, SIGINT, 0, 130},
      {{"rotate", "40", "--seconds", "30"}, SIGHUP, 0, 130},
      {{"laser", "on", "--seconds", "30"}, SIGTERM, 0, 130},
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
      // The timed verbs say how far they got.
      const bool timed = c.verb[0] == "rotate" || c.verb[0] == "laser";
      EXPECT_NE(err.find(timed ? " s of 30 s: the laser was switched off and both axes stopped"
                               : "scanmesh: cancelled: the laser was switched off and both axes stopped"),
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
  scanner.stop();
}

}  // namespace
}  // namespace scanmesh
