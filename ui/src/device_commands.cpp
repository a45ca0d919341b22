// `scanmesh sim serve` and `scanmesh device ...`: the simulated scanner as a process of its own, and an
// operator's direct commands to the scanner a device configuration names (docs/devices.md).
#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <memory>
#include <optional>
#include <ostream>
#include <string>
#include <thread>

#include "commands.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/drivers/device_config.hpp"
#include "scanmesh/drivers/head_client.hpp"
#include "scanmesh/drivers/motion_controller.hpp"
#include "scanmesh/drivers/motion_endpoint.hpp"
#include "scanmesh/protocol/device_error.hpp"
#include "scanmesh/sim/motion_fault_plan.hpp"
#include "scanmesh/sim/scanner_sim.hpp"

namespace scanmesh::ui {
namespace {

using Clock = std::chrono::steady_clock;
using drivers::Axis;

// Set by SIGINT / SIGTERM so `sim serve` and `device watch` end cleanly (servers joined, laser off).
std::atomic<bool> g_interrupted{false};
extern "C" void on_interrupt(int /*signal*/) { g_interrupted = true; }

class InterruptScope {
 public:
  InterruptScope() {
    g_interrupted = false;
    previous_int_ = std::signal(SIGINT, on_interrupt);
    previous_term_ = std::signal(SIGTERM, on_interrupt);
  }
  ~InterruptScope() {
    std::signal(SIGINT, previous_int_);
    std::signal(SIGTERM, previous_term_);
  }
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;

 private:
  void (*previous_int_)(int) = SIG_DFL;
  void (*previous_term_)(int) = SIG_DFL;
};

// Sleeps until `until`, or until interrupted; false when interrupted.
bool wait_until(Clock::time_point until) {
  while (Clock::now() < until) {
    if (g_interrupted) return false;
    std::this_thread::sleep_for(
        std::min<Clock::duration>(std::chrono::milliseconds(50), until - Clock::now()));
  }
  return !g_interrupted;
}

drivers::DeviceConfig config_from(const std::string& path) {
  return path.empty() ? drivers::default_device_config() : drivers::load_device_config(path);
}

Axis parse_axis(const std::string& name) {
  if (name == "turntable") return Axis::turntable;
  if (name == "carriage") return Axis::carriage;
  throw ArgumentError(fmt::format("unknown axis \"{}\": expected turntable or carriage", name));
}

const char* unit_of(Axis axis) { return axis == Axis::turntable ? "°" : " mm"; }

// The scanner a configuration names; a device given as sim:// is the simulated scanner, started here in
// process and reached over loopback like any other.
struct Scanner {
  std::unique_ptr<sim::ScannerSim> local;  // owned; outlives the clients below (declared first)
  std::unique_ptr<drivers::MotionController> motion;
  std::unique_ptr<drivers::SensorHead> head;

  // Clients go first, so they can still switch the laser off and stop the axes on a live simulator.
  ~Scanner() {
    head.reset();
    motion.reset();
  }
  Scanner() = default;
  Scanner(const Scanner&) = delete;
  Scanner& operator=(const Scanner&) = delete;
  Scanner(Scanner&&) = default;
  Scanner& operator=(Scanner&&) = delete;
};

// `watchdog_ms` is machine time: a simulator running faster than the wall clock needs a longer one.
Scanner connect(const drivers::DeviceConfig& config,
                std::uint16_t watchdog_ms = motion::default_watchdog_ms) {
  Scanner s;
  if (config.motion.uri == "sim://" || config.head.uri == "sim://") {
    s.local = std::make_unique<sim::ScannerSim>();
  }
  drivers::ModbusEndpoint endpoint =
      drivers::parse_modbus_uri(config.motion.uri == "sim://" ? s.local->motion_uri() : config.motion.uri);
  endpoint.timeout_ms = config.motion.response_timeout_ms;
  drivers::MotionOptions motion;
  motion.read_attempts = 1 + config.motion.read_retries;
  motion.heartbeat_period = std::chrono::milliseconds(config.motion.heartbeat_ms);
  motion.watchdog_timeout_ms = watchdog_ms;
  s.motion = std::make_unique<drivers::MotionController>(endpoint, motion);
  drivers::SensorHeadOptions head;
  head.control_timeout = std::chrono::milliseconds(config.head.timeout_ms);
  head.frame_timeout = std::chrono::milliseconds(config.head.timeout_ms);
  s.head = std::make_unique<drivers::SensorHead>(
      drivers::SensorHead::open(config.head.uri == "sim://" ? s.local->head_uri() : config.head.uri, head));
  return s;
}

std::string axis_line(drivers::MotionController& motion, Axis axis) {
  const drivers::AxisStatus a = motion.status(axis);
  std::string state = a.fault    ? fmt::format("FAULT ({})", int(a.fault_code))
                      : a.homing ? "homing"
                      : a.moving ? "moving"
                      : a.homed  ? "in position"
                                 : "idle";
  return fmt::format("  {:<10} {:>10.2f}{:<3} {:>9} counts  {}{}{}", std::string(motion::axis_name(axis)),
                     a.position, unit_of(axis), a.counts, a.homed ? "homed, " : "not homed, ", state,
                     a.at_end_limit ? ", at end limit" : "");
}

std::string machine_line(drivers::MotionController& motion, drivers::SensorHead& head) {
  const drivers::MachineState m = motion.machine_state();
  const head::DeviceStatus h = head.status();
  return fmt::format("  e-stop {}, door {}, watchdog {}, laser permit {}, laser {}",
                     m.estop ? "PRESSED" : "released", m.door_open ? "OPEN" : "closed",
                     m.watchdog_tripped ? "TRIPPED" : "ok", m.laser_permit ? "yes" : "no",
                     (h.flags & head::DeviceStatus::laser_emitting) != 0 ? "ON" : "off");
}

void print_status(std::ostream& out, Scanner& s) {
  const drivers::MotionIdentity& id = s.motion->identity();
  out << fmt::format(
      "motion controller  {}\n  vendor 0x{:04x}, model {}, firmware {}.{}, protocol {}, serial {}\n",
      drivers::to_uri(s.motion->endpoint()), id.vendor_id, id.model, id.firmware_version >> 8,
      id.firmware_version & 0xff, id.protocol_version, id.serial);
  out << machine_line(*s.motion, *s.head) << "\n";
  for (const Axis axis : motion::all_axes) out << axis_line(*s.motion, axis) << "\n";
  const head::Identity hid = s.head->identity();
  const head::DeviceStatus h = s.head->status();
  out << fmt::format("sensor head        {}\n  model {}, serial {}, firmware {}.{}, sensor {} x {}\n",
                     s.head->uri(), hid.model, hid.serial, hid.firmware_major, hid.firmware_minor,
                     hid.sensor_width, hid.sensor_height);
  out << fmt::format("  streaming {}, exposure {} µs, frames sent {}, dropped {}, triggers seen {}\n",
                     (h.flags & head::DeviceStatus::streaming) != 0 ? "yes" : "no", h.exposure_us,
                     h.frames_sent, h.frames_dropped, h.triggers_seen);
  if (s.local) out << "(the simulated scanner, in this process: the configuration names sim://)\n";
}

void add_serve_command(CLI::App& sim_app, Action& action) {
  auto* cmd = sim_app.add_subcommand(
      "serve",
      "Run the simulated scanner as its own process: Modbus TCP (and RTU on a pty), the head on TCP");
  auto config = std::make_shared<std::string>();
  auto motion_port = std::make_shared<int>(1502);
  auto head_port = std::make_shared<int>(7600);
  auto serial = std::make_shared<bool>(false);
  auto seconds = std::make_shared<double>(0.0);
  auto time_scale = std::make_shared<double>(1.0);
  auto faults = std::make_shared<std::string>();
  cmd->add_option("--config", *config,
                  "A device configuration whose modbus-tcp:// and tcp:// URIs give the ports to serve on");
  cmd->add_option("--motion-port", *motion_port, "Modbus TCP port on 127.0.0.1 (0: any free port)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--head-port", *head_port, "Sensor-head TCP port on 127.0.0.1 (0: any free port)")
      ->check(CLI::Range(0, 65535));
  cmd->add_flag("--serial", *serial, "Also serve the motion controller as Modbus RTU on a pty pair");
  cmd->add_option("--seconds", *seconds, "Stop after this long (default: until Ctrl-C)")
      ->check(CLI::Range(0.0, 1e7));
  cmd->add_option("--time-scale", *time_scale, "Machine seconds per wall second")
      ->check(CLI::Range(0.01, 1000.0));
  cmd->add_option("--fault-plan", *faults, "A motion fault plan (JSON, docs/protocol.md) to play");
  cmd->callback([&action, config, motion_port, head_port, serial, seconds, time_scale, faults] {
    action = [=](CommandContext& ctx) {
      sim::ScannerSimOptions o;
      o.motion_port = std::uint16_t(*motion_port);
      o.head_port = std::uint16_t(*head_port);
      if (!config->empty()) {
        const drivers::DeviceConfig c = drivers::load_device_config(*config);
        if (c.motion.uri.rfind("modbus-tcp://", 0) == 0) {
          o.motion_port = std::uint16_t(drivers::parse_modbus_uri(c.motion.uri).port);
        }
        if (c.head.uri.rfind("tcp://", 0) == 0) o.head_port = drivers::parse_head_uri(c.head.uri).port;
      }
      o.serial_line = *serial;
      o.motion.time_scale = *time_scale;
      if (!faults->empty()) o.motion_faults = sim::load_motion_fault_plan(*faults);
      InterruptScope interrupts;
      sim::ScannerSim scanner(o);
      ctx.out << fmt::format("simulated scanner serving\n  motion controller  {}\n", scanner.motion_uri());
      if (*serial) ctx.out << fmt::format("  motion controller  {}\n", scanner.motion_serial_uri());
      ctx.out << fmt::format("  sensor head        {}\n", scanner.head_uri());
      ctx.out << fmt::format(
          "a device configuration for it:\n  [motion]\n  uri = \"{}\"\n  [head]\n  uri = \"{}\"\n{}",
          scanner.motion_uri(), scanner.head_uri(),
          *seconds > 0 ? fmt::format("serving for {:g} s\n", *seconds) : "Ctrl-C stops it\n");
      ctx.out.flush();
      const auto until = *seconds > 0 ? Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                           std::chrono::duration<double>(*seconds))
                                      : Clock::time_point::max();
      wait_until(until);
      ctx.out << "simulated scanner stopped\n";
    };
  });
}

void add_device_command(CLI::App& app, Action& action) {
  auto* device = app.add_subcommand("device", "Talk to the scanner a device configuration names");
  device->require_subcommand(1);
  auto config = std::make_shared<std::string>();
  device->add_option("--config", *config,
                     "Device configuration (TOML, docs/devices.md; default: the simulator)");
  auto on_scanner = [&action, config](std::function<void(CommandContext&, Scanner&)> f) {
    action = [config, f = std::move(f)](CommandContext& ctx) {
      Scanner s = connect(config_from(*config));
      f(ctx, s);
    };
  };

  device->add_subcommand("status", "Identity, safety state, both axes and the sensor head")
      ->callback(
          [on_scanner] { on_scanner([](CommandContext& ctx, Scanner& s) { print_status(ctx.out, s); }); });

  {
    auto* cmd = device->add_subcommand("home", "Home an axis on its switch");
    auto axis = std::make_shared<std::string>();
    cmd->add_option("AXIS", *axis, "turntable or carriage")->required();
    cmd->callback([on_scanner, axis] {
      on_scanner([axis](CommandContext& ctx, Scanner& s) {
        const Axis a = parse_axis(*axis);
        s.motion->home(a);
        ctx.out << axis_line(*s.motion, a) << "\n";
      });
    });
  }
  {
    auto* cmd = device->add_subcommand("move", "Move an axis to a position (degrees or mm) and wait for it");
    auto axis = std::make_shared<std::string>();
    auto position = std::make_shared<double>(0.0);
    auto relative = std::make_shared<bool>(false);
    auto speed = std::make_shared<double>(0.0);
    cmd->add_option("AXIS", *axis, "turntable or carriage")->required();
    cmd->add_option("POSITION", *position, "Target in degrees (turntable) or mm (carriage)")->required();
    cmd->add_flag("--relative", *relative, "POSITION is a distance from where the axis is");
    cmd->add_option("--speed", *speed, "Units per second (default: the axis's own)")
        ->check(CLI::Range(0.0, 1e6));
    cmd->callback([on_scanner, axis, position, relative, speed] {
      on_scanner([=](CommandContext& ctx, Scanner& s) {
        const Axis a = parse_axis(*axis);
        drivers::MoveProfile profile;
        profile.velocity = *speed;
        if (*relative) {
          s.motion->move_relative(a, *position, profile);
        } else {
          s.motion->move_absolute(a, *position, profile);
        }
        ctx.out << axis_line(*s.motion, a) << "\n";
      });
    });
  }
  {
    auto* cmd = device->add_subcommand("rotate", "Turn the turntable continuously, then stop");
    auto speed = std::make_shared<double>(0.0);
    auto seconds = std::make_shared<double>(5.0);
    cmd->add_option("SPEED", *speed, "Degrees per second (negative: clockwise seen from above)")->required();
    cmd->add_option("--seconds", *seconds, "How long to turn before stopping (default 5)")
        ->check(CLI::Range(0.0, 86400.0));
    cmd->callback([on_scanner, speed, seconds] {
      on_scanner([=](CommandContext& ctx, Scanner& s) {
        InterruptScope interrupts;
        s.motion->rotate_continuous(*speed);
        wait_until(Clock::now() +
                   std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(*seconds)));
        s.motion->stop();
        ctx.out << axis_line(*s.motion, Axis::turntable) << "\n";
      });
    });
  }
  device->add_subcommand("stop", "Stop both axes and switch the laser off")->callback([on_scanner] {
    on_scanner([](CommandContext& ctx, Scanner& s) {
      s.motion->stop();
      s.motion->set_laser(false);
      s.head->set_laser(false);
      ctx.out << machine_line(*s.motion, *s.head) << "\n";
    });
  });
  {
    auto* cmd = device->add_subcommand("laser", "Switch the laser on or off");
    auto state = std::make_shared<std::string>();
    auto seconds = std::make_shared<double>(0.0);
    cmd->add_option("STATE", *state, "on or off")->required()->check(CLI::IsMember({"on", "off"}));
    cmd->add_option("--seconds", *seconds,
                    "Keep it on this long (the laser needs a live host: it goes off when the command ends)")
        ->check(CLI::Range(0.0, 3600.0));
    cmd->callback([on_scanner, state, seconds] {
      on_scanner([=](CommandContext& ctx, Scanner& s) {
        const bool on = *state == "on";
        s.motion->set_laser(on);
        s.head->set_laser(on);
        ctx.out << machine_line(*s.motion, *s.head) << "\n";
        if (on) {
          InterruptScope interrupts;
          wait_until(Clock::now() +
                     std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(*seconds)));
          s.motion->set_laser(false);
          s.head->set_laser(false);
          ctx.out << "laser off: the command ended (the laser emits only while a host keeps it alive)\n";
        }
      });
    });
  }
  {
    auto* cmd = device->add_subcommand("watch", "Print the live state until Ctrl-C");
    auto seconds = std::make_shared<double>(0.0);
    auto interval = std::make_shared<int>(500);
    cmd->add_option("--seconds", *seconds, "Stop after this long (default: until Ctrl-C)")
        ->check(CLI::Range(0.0, 1e7));
    cmd->add_option("--interval-ms", *interval, "Time between lines")->check(CLI::Range(50, 60000));
    cmd->callback([on_scanner, seconds, interval] {
      on_scanner([=](CommandContext& ctx, Scanner& s) {
        InterruptScope interrupts;
        const auto start = Clock::now();
        const auto until =
            *seconds > 0
                ? start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(*seconds))
                : Clock::time_point::max();
        do {
          const double t = std::chrono::duration<double>(Clock::now() - start).count();
          const drivers::AxisStatus tt = s.motion->status(Axis::turntable);
          const drivers::AxisStatus ca = s.motion->status(Axis::carriage);
          ctx.out << fmt::format("{:7.1f} s  turntable {:8.2f}°{}  carriage {:7.2f} mm{}  triggers {} |{}\n",
                                 t, tt.position, tt.moving ? " (moving)" : "", ca.position,
                                 ca.moving ? " (moving)" : "", s.motion->trigger_counter(),
                                 machine_line(*s.motion, *s.head).substr(1));
          ctx.out.flush();
        } while (Clock::now() < until &&
                 wait_until(std::min(until, Clock::now() + std::chrono::milliseconds(*interval))));
      });
    });
  }
}

}  // namespace

DeviceCheck check_simulated_devices() {
  sim::ScannerSimOptions o;
  o.motion.time_scale = 20.0;  // machine time runs 20x the wall clock: homing and a turn take a moment
  auto scanner = std::make_unique<sim::ScannerSim>(o);
  drivers::DeviceConfig config;
  config.motion.uri = scanner->motion_uri();
  config.head.uri = scanner->head_uri();
  config.motion.heartbeat_ms = 50;
  Scanner s = connect(config, 10000);  // 10 s of machine time: half a second of wall clock
  s.local = std::move(scanner);
  DeviceCheck check;
  check.motion_uri = drivers::to_uri(s.motion->endpoint());
  check.head_uri = s.head->uri();
  check.head_serial = s.head->identity().serial;
  check.motion_serial = s.motion->identity().serial;
  for (const Axis axis : motion::all_axes) s.motion->home(axis);
  s.motion->configure_trigger_degrees(0.0, 360.0 / 512.0, 512);
  s.motion->move_absolute(Axis::turntable, 361.0);
  check.triggers = s.motion->trigger_counter();
  s.motion->move_absolute(Axis::turntable, 0.0);
  return check;
}

void add_device_commands(CLI::App& app, Action& action) {
  for (CLI::App* sub : app.get_subcommands({})) {
    if (sub->get_name() == "sim") add_serve_command(*sub, action);
  }
  add_device_command(app, action);
}

}  // namespace scanmesh::ui
