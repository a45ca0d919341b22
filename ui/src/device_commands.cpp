// `scanmesh sim serve` and `scanmesh device ...`: the simulated scanner as a process of its own, and an
// operator's direct commands to the scanner a device configuration names (docs/devices.md).
#include <fmt/format.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <memory>
#include <ostream>
#include <string>

#include "scanmesh/app/device_operations.hpp"
#include "scanmesh/app/scanner_session.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

using drivers::Axis;

const char* unit_of(Axis axis) { return axis == Axis::turntable ? "°" : " mm"; }

std::string axis_line(Axis axis, const drivers::AxisStatus& a) {
  std::string state = a.fault         ? fmt::format("FAULT ({})", int(a.fault_code))
                      : a.homing      ? "homing"
                      : a.moving      ? "moving"
                      : a.in_position ? "in position"
                                      : "idle";
  return fmt::format("  {:<10} {:>10.2f}{:<3} {:>9} counts  {}{}{}", std::string(motion::axis_name(axis)),
                     a.position, unit_of(axis), a.counts, a.homed ? "homed, " : "not homed, ", state,
                     a.at_end_limit ? ", at end limit" : "");
}

std::string machine_line(const app::ScannerStatus& s) {
  const drivers::MachineState& m = s.machine;
  return fmt::format(
      "  e-stop {}, door {}, watchdog {}, laser permit {}, laser {}", m.estop ? "PRESSED" : "released",
      m.door_open ? "OPEN" : "closed", m.watchdog_tripped ? "TRIPPED" : "ok", m.laser_permit ? "yes" : "no",
      !s.head_unavailable.empty() ? (s.head_fault == DeviceFault::in_use ? "not read (head in use elsewhere)"
                                                                         : "not read (head not reached)")
      : s.laser_emitting()        ? "ON"
                                  : "off");
}

void print_status(std::ostream& out, const app::ScannerStatus& s) {
  const drivers::MotionIdentity& id = s.motion_identity;
  out << fmt::format(
      "motion controller  {}\n  vendor 0x{:04x}, model {}, firmware {}.{}, protocol {}, serial {}\n",
      s.motion_uri, id.vendor_id, id.model, id.firmware_version >> 8, id.firmware_version & 0xff,
      id.protocol_version, id.serial);
  out << machine_line(s) << "\n";
  for (const Axis axis : motion::all_axes) out << axis_line(axis, s.axis(axis)) << "\n";
  if (!s.head_unavailable.empty()) {
    out << fmt::format("sensor head        {}\n  {}: {}\n", s.head_uri,
                       s.head_fault == DeviceFault::in_use ? "not read" : "NOT REACHED", s.head_unavailable);
    return;
  }
  const head::Identity& hid = s.head_identity;
  const head::DeviceStatus& h = s.head;
  out << fmt::format("sensor head        {}\n  model {}, serial {}, firmware {}.{}, sensor {} x {}\n",
                     s.head_uri, hid.model, hid.serial, hid.firmware_major, hid.firmware_minor,
                     hid.sensor_width, hid.sensor_height);
  out << fmt::format("  streaming {}, exposure {} µs, frames sent {}, dropped {}, triggers seen {}\n",
                     (h.flags & head::DeviceStatus::streaming) != 0 ? "yes" : "no", h.exposure_us,
                     h.frames_sent, h.frames_dropped, h.triggers_seen);
  if (s.simulated) out << "(the simulated scanner, in this process: the configuration names sim://)\n";
}

struct ServeOptions {
  app::SimulatorServeOptions serve;
};
struct MoveOptions {
  std::string axis;
  double position = 0, speed = 0;
  bool relative = false;
};
struct RotateOptions {
  double speed = 0, seconds = 5;
};
struct LaserOptions {
  std::string state;
  double seconds = 0;
};
struct WatchOptions {
  double seconds = 0;
  int interval_ms = 500;
};

void add_serve_command(CLI::App& sim_app, Action& action) {
  auto* cmd = sim_app.add_subcommand(
      "serve",
      "Run the simulated scanner as its own process: Modbus TCP (and RTU on a pty), the head on TCP");
  auto o = std::make_shared<ServeOptions>();
  app::SimulatorServeOptions& s = o->serve;
  cmd->add_option("--config", s.config,
                  "A device configuration whose modbus-tcp:// and tcp:// URIs give the ports to serve on")
      ->check(
          non_empty_path("an empty path names no configuration (leave --config out for the default ports)"));
  cmd->add_option("--motion-port", s.motion_port, "Modbus TCP port on 127.0.0.1 (0: any free port)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--head-port", s.head_port, "Sensor-head TCP port on 127.0.0.1 (0: any free port)")
      ->check(CLI::Range(0, 65535));
  cmd->add_flag("--serial", s.serial, "Also serve the motion controller as Modbus RTU on a pty pair");
  cmd->add_option("--seconds", s.seconds, "Stop after this long (default: until Ctrl-C)")
      ->check(finite_in(0.0, 1e7));
  cmd->add_option("--time-scale", s.time_scale, "Machine seconds per wall second")
      ->check(finite_in(0.01, 1000.0));
  cmd->add_option("--fault-plan", s.fault_plan, "A motion fault plan (JSON, docs/protocol.md) to play");
  cmd->callback([&action, o] {
    action = [o](CommandContext& ctx) {
      ctx.listen_for_interrupt();
      const double seconds = o->serve.seconds;
      app::serve_simulator(o->serve, ctx.progress, [&](const app::SimulatorEndpoints& e) {
        ctx.out << fmt::format("simulated scanner serving\n  motion controller  {}\n", e.motion_uri);
        if (!e.motion_serial_uri.empty())
          ctx.out << fmt::format("  motion controller  {}\n", e.motion_serial_uri);
        ctx.out << fmt::format("  sensor head        {}\n", e.head_uri);
        ctx.out << fmt::format(
            "a device configuration for it:\n  [motion]\n  uri = \"{}\"\n  [head]\n  uri = \"{}\"\n{}",
            e.motion_uri, e.head_uri,
            seconds > 0 ? fmt::format("serving for {:g} s\n", seconds) : "Ctrl-C stops it\n");
        ctx.out.flush();
      });
      ctx.out << "simulated scanner stopped\n";
    };
  });
}

void add_device_command(CLI::App& app, Action& action) {
  auto* device = app.add_subcommand("device", "Talk to the scanner a device configuration names");
  device->require_subcommand(1);
  auto config = add_config_option(device);
  auto on_scanner = [&action, config](std::function<void(CommandContext&, app::ScannerSession&)> f) {
    action = [config, f = std::move(f)](CommandContext& ctx) {
      // Every device verb: SIGINT, SIGTERM and SIGHUP end it with the laser off and the axes stopped. The
      // waits for motion and the timed verbs (rotate, laser) end on them with Cancelled; watch, whose end
      // Ctrl-C is, ends as at its time.
      ctx.listen_for_interrupt(true);
      const auto session = app::ScannerSession::open(app::device_config(*config));
      session->interrupt_with(ctx.progress);
      try {
        f(ctx, *session);
      } catch (const Cancelled& c) {
        if (std::string_view(c.what()).find("switched off") != std::string_view::npos) throw;
        throw Cancelled("cancelled: the laser was switched off and both axes stopped");
      }
    };
  };

  device->add_subcommand("status", "Identity, safety state, both axes and the sensor head")
      ->callback([on_scanner] {
        on_scanner([](CommandContext& ctx, app::ScannerSession& s) {
          const app::ScannerStatus status = s.status();
          print_status(ctx.out, status);
          // A head held by another session is the normal case from a second shell; one not reached is a
          // fault to report, after all that could be read.
          if (!status.head_unavailable.empty() && status.head_fault != DeviceFault::in_use) {
            ctx.out.flush();
            throw DeviceError(status.head_fault, "the sensor head was not reached (see above)");
          }
        });
      });
  {
    auto* cmd = device->add_subcommand("home", "Home an axis on its switch");
    auto axis = std::make_shared<std::string>();
    cmd->add_option("AXIS", *axis, "turntable or carriage")->required();
    cmd->callback([on_scanner, axis] {
      on_scanner([axis](CommandContext& ctx, app::ScannerSession& s) {
        const Axis a = app::parse_axis(*axis);
        ctx.out << axis_line(a, app::home_axis(s, a)) << "\n";
      });
    });
  }
  {
    auto* cmd = device->add_subcommand("move", "Move an axis to a position (degrees or mm) and wait for it");
    auto o = std::make_shared<MoveOptions>();
    cmd->add_option("AXIS", o->axis, "turntable or carriage")->required();
    cmd->add_option("POSITION", o->position, "Target in degrees (turntable) or mm (carriage)")->required();
    cmd->add_flag("--relative", o->relative, "POSITION is a distance from where the axis is");
    cmd->add_option("--speed", o->speed, "Units per second (default: the axis's own)")
        ->check(finite_in(0.0, 1e6, true));
    cmd->callback([on_scanner, o] {
      on_scanner([o](CommandContext& ctx, app::ScannerSession& s) {
        const Axis a = app::parse_axis(o->axis);
        ctx.out << axis_line(a, app::move_axis(s, a, o->position, o->relative, o->speed)) << "\n";
      });
    });
  }
  {
    auto* cmd = device->add_subcommand("rotate", "Turn the turntable continuously, then stop");
    auto o = std::make_shared<RotateOptions>();
    cmd->add_option("SPEED", o->speed, "Degrees per second (negative: clockwise seen from above)")
        ->required();
    cmd->add_option("--seconds", o->seconds, "How long to turn before stopping (default 5)")
        ->check(finite_in(0.0, 86400.0));
    cmd->callback([on_scanner, o] {
      on_scanner([o](CommandContext& ctx, app::ScannerSession& s) {
        ctx.listen_for_interrupt();
        ctx.out << axis_line(Axis::turntable, app::rotate_for(s, o->speed, o->seconds, ctx.progress)) << "\n";
      });
    });
  }
  device
      ->add_subcommand("stop",
                       "Stop both axes and switch the laser off, whatever session runs them, reaching each "
                       "device on its own")
      ->callback([&action, config] {
        action = [config](CommandContext& ctx) {
          ctx.listen_for_interrupt(true);
          const app::StopReport r = app::stop_reachable(app::device_config(*config));
          if (r.motion_reached) {
            const drivers::MachineState& m = r.machine;
            ctx.out << fmt::format(
                "motion controller: laser request off, both axes stopped\n  e-stop {}, door {}, watchdog {}, "
                "laser permit {}\n",
                m.estop ? "PRESSED" : "released", m.door_open ? "OPEN" : "closed",
                m.watchdog_tripped ? "TRIPPED" : "ok", m.laser_permit ? "yes" : "no");
          } else {
            ctx.out << "motion controller: NOT REACHED: " << r.motion_problem << "\n";
          }
          if (r.simulated)
            ctx.out << "(the simulated scanner, in this process: no configuration names a real one)\n";
          if (r.head_reached) {
            ctx.out << "sensor head: laser off, streaming stopped\n";
          } else if (r.head_in_use && r.motion_reached) {
            // The head answers its holder only; its laser obeys the controller's permit, which is off now.
            ctx.out << "sensor head: held by another session, whose laser the controller's permit now keeps "
                       "off\n  "
                    << r.head_problem << "\n";
          } else {
            ctx.out << "sensor head: NOT REACHED: " << r.head_problem << "\n";
          }
          ctx.out.flush();
          if (!r.motion_reached)
            throw DeviceError(DeviceFault::unreachable,
                              r.head_reached ? "the axes could not be stopped: the motion controller was not "
                                               "reached; press the e-stop"
                                             : "neither device was reached: press the e-stop");
          if (!r.head_reached && !r.head_in_use)
            throw DeviceError(DeviceFault::unreachable,
                              "the sensor head was not reached; its laser obeys the controller's permit, "
                              "which is now off");
        };
      });
  device
      ->add_subcommand(
          "reset", "Clear the controller's latched faults (e-stop once released, watchdog, stall, end limit)")
      ->callback([on_scanner] {
        on_scanner([](CommandContext& ctx, app::ScannerSession& s) {
          const app::ScannerStatus after = app::reset_machine(s);
          ctx.out << machine_line(after) << "\n";
          for (const Axis axis : motion::all_axes) ctx.out << axis_line(axis, after.axis(axis)) << "\n";
        });
      });
  {
    auto* cmd = device->add_subcommand("laser", "Switch the laser on or off");
    auto o = std::make_shared<LaserOptions>();
    cmd->add_option("STATE", o->state, "on or off")->required()->check(CLI::IsMember({"on", "off"}));
    cmd->add_option("--seconds", o->seconds,
                    "Keep it on this long (the laser needs a live host: it goes off when the command ends)")
        ->check(finite_in(0.0, 3600.0));
    cmd->callback([on_scanner, o] {
      on_scanner([o](CommandContext& ctx, app::ScannerSession& s) {
        ctx.listen_for_interrupt();
        const bool on = o->state == "on";
        ctx.out << machine_line(app::laser_for(s, on, o->seconds, ctx.progress)) << "\n";
        if (on)
          ctx.out << "laser off: the command ended (the laser emits only while a host keeps it alive)\n";
      });
    });
  }
  {
    auto* cmd = device->add_subcommand("watch", "Print the live state until Ctrl-C");
    auto o = std::make_shared<WatchOptions>();
    cmd->add_option("--seconds", o->seconds, "Stop after this long (default: until Ctrl-C)")
        ->check(finite_in(0.0, 1e7));
    cmd->add_option("--interval-ms", o->interval_ms, "Time between lines")->check(CLI::Range(50, 60000));
    cmd->callback([on_scanner, o] {
      on_scanner([o](CommandContext& ctx, app::ScannerSession& s) {
        ctx.listen_for_interrupt();
        app::watch(s, o->seconds, std::chrono::milliseconds(o->interval_ms), ctx.progress,
                   [&](const app::WatchSample& w) {
                     const auto& tt = w.status.turntable;
                     const auto& ca = w.status.carriage;
                     ctx.out << fmt::format(
                         "{:7.1f} s  turntable {:8.2f}°{}  carriage {:7.2f} mm{}  triggers {} |{}\n",
                         w.seconds, tt.position, tt.moving ? " (moving)" : "", ca.position,
                         ca.moving ? " (moving)" : "", w.status.trigger_counter,
                         machine_line(w.status).substr(1));
                     ctx.out.flush();
                   });
      });
    });
  }
}

}  // namespace

void add_device_commands(CLI::App& app, Action& action) {
  for (CLI::App* sub : app.get_subcommands({})) {
    if (sub->get_name() == "sim") add_serve_command(*sub, action);
  }
  add_device_command(app, action);
}

}  // namespace scanmesh::ui
