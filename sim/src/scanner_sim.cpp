#include "scanmesh/sim/scanner_sim.hpp"

#include "scanmesh/sim/appliance_scene.hpp"
#include "scanmesh/sim/figure.hpp"

#include <algorithm>
#include <chrono>
#include <utility>

namespace scanmesh::sim {

ScannerSimOptions appliance_options(const std::string& figure, std::uint64_t seed) {
  const auto catalog = figure_catalog();
  if (std::none_of(catalog.begin(), catalog.end(), [&](const FigureInfo& f) { return f.name == figure; }))
    (void)make_figure(figure);  // throws, listing the known names
  ScannerSimOptions o;
  o.motion.seed = seed;
  const HeadOptics optics = HeadOptics::cls20();
  o.head.width = std::uint16_t(optics.camera.width);
  o.head.height = std::uint16_t(optics.camera.height);
  o.head.max_frame_rate = optics.max_frame_rate;
  o.head.frames = std::make_shared<ApplianceScene>(figure, optics, o.motion.machine.turntable_counts_per_rev,
                                                   o.motion.machine.carriage_counts_per_mm, seed);
  return o;
}

ScannerSim::ScannerSim(ScannerSimOptions options) : motion_(std::make_unique<MotionSim>(options.motion)) {
  motion_->set_fault_plan(options.motion_faults);
  modbus_tcp_ = ModbusServer::tcp(*motion_, options.motion_port);
  if (options.serial_line) modbus_pty_ = ModbusServer::pty(*motion_);
  MotionSim* motion = motion_.get();
  options.head.laser_permitted = [motion] { return motion->laser_permit(); };
  options.head.axes_now = [motion] {
    return TriggerPulse{motion->actual_counts(motion::Axis::turntable),
                        motion->actual_counts(motion::Axis::carriage)};
  };
  head_ = std::make_unique<HeadTcpServer>(std::move(options.head), options.head_port);
  // The trigger line with its sync data: each pulse reaches the head with the encoder counts the
  // controller latched at the crossing, within a millisecond of it.
  trigger_line_ = std::thread([this] {
    (void)motion_->take_trigger_latches();  // pulses from before the head was listening
    while (!stop_) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      for (const auto& latch : motion_->take_trigger_latches())
        head_->trigger({latch.turntable_counts, latch.carriage_counts, latch.machine_ms});
    }
  });
}

// Servers first (they borrow the controller), the controller last.
ScannerSim::~ScannerSim() {
  stop_ = true;
  trigger_line_.join();
  head_.reset();
  modbus_pty_.reset();
  modbus_tcp_.reset();
}

std::string ScannerSim::motion_uri() const { return modbus_tcp_->uri(); }
std::string ScannerSim::motion_serial_uri() const { return modbus_pty_ ? modbus_pty_->uri() : std::string(); }
std::string ScannerSim::head_uri() const { return head_->uri(); }

ApplianceScene* ScannerSim::scene() noexcept {
  return dynamic_cast<ApplianceScene*>(head_->device().config().frames.get());
}

}  // namespace scanmesh::sim
