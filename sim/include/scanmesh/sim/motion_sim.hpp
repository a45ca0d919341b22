#pragma once
// The simulated motion controller: turntable and carriage physics (trapezoidal profiles, encoders, home and
// end-limit switches, stalls), the position-compare trigger, e-stop, door interlock, heartbeat watchdog and
// the laser permit, behind the register map of scanmesh/protocol/motion_registers.hpp. Thread-safe: every
// call locks. Time is machine time: wall time since construction times `time_scale`, advanced lazily in
// 1 ms machine steps whenever the simulator is touched, so what any observer sees is consistent.
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "scanmesh/protocol/motion_registers.hpp"
#include "scanmesh/sim/motion_fault_plan.hpp"

namespace scanmesh::sim {

/// A controller's machine constants, as it reports them in registers 8..15 (docs/protocol.md).
struct MachineConstants {
  std::int32_t turntable_counts_per_rev = motion::turntable_counts_per_rev;
  std::uint16_t carriage_counts_per_mm = motion::carriage_counts_per_mm;
  std::int32_t carriage_travel_counts = motion::carriage_max_counts;
  std::int32_t max_velocity_counts = motion::max_velocity_counts;
  std::int32_t stop_deceleration_counts = motion::stop_deceleration_counts;
};

struct MotionSimOptions {
  // A constructor rather than an aggregate, so {scale, seed} needs no machine.
  MotionSimOptions(double scale = 1.0, std::uint64_t seed_ = 1, MachineConstants machine_ = {})  // NOLINT
      : time_scale(scale), seed(seed_), machine(machine_) {}
  double time_scale = 1.0;   ///< machine seconds per wall second (> 0)
  std::uint64_t seed = 1;    ///< fixes the power-on positions and encoder offsets
  MachineConstants machine;  ///< another build of the machine (other gearing, a shorter carriage)
};

class MotionSim {
 public:
  explicit MotionSim(const MotionSimOptions& options = {});
  ~MotionSim();
  MotionSim(const MotionSim&) = delete;
  MotionSim& operator=(const MotionSim&) = delete;

  /// Which connection sent a request: one id per Modbus TCP connection (the RTU line is one). A connection
  /// belongs to the master whose session key it wrote (docs/protocol.md, "One controlling master"), or is
  /// a master of its own. Control belongs to the master whose heartbeat armed the watchdog, until it
  /// releases or the watchdog trips; the others may read, switch the laser request off and stop an axis,
  /// and get exception 6 (busy) for anything else.
  using Master = std::uint64_t;

  // The register interface the Modbus servers call. Both return 0 or a Modbus exception code.
  std::uint8_t read_registers(std::uint16_t address, std::uint16_t count, std::uint16_t* out,
                              Master master = 0);
  std::uint8_t write_registers(std::uint16_t address, std::uint16_t count, const std::uint16_t* values,
                               Master master = 0);

  /// Connection `master` closed: its session key is forgotten.
  void forget(Master master);

  /// Installs a fault plan, replacing the previous one.
  void set_fault_plan(const MotionFaultPlan& plan);
  /// The wire fault that hits this request, if any (consumes one `times` of it).
  std::optional<MotionFault> take_wire_fault(std::uint8_t function, std::uint16_t address,
                                             std::uint16_t count);

  // The operator's panel.
  void press_estop();
  void release_estop();
  void open_door();
  void close_door();

  // Observation (tests, the head simulator's laser).
  bool laser_permit();
  bool axis_moving(motion::Axis axis);
  std::int32_t actual_counts(motion::Axis axis);
  /// Ground truth for tests: where the axis physically is, in counts from the turntable's index mark 0
  /// (any whole revolution) or the carriage's home switch, whatever its encoder says.
  double physical_counts(motion::Axis axis);
  /// Ground truth for tests: where the turntable's home switch closed in its last homing, in counts from
  /// the index mark it then found (negative: before it).
  double last_switch_edge();
  std::uint16_t command_count(motion::Axis axis);
  std::uint32_t trigger_counter();
  /// One position-compare pulse as the controller's hardware compare makes it: at the exact crossing,
  /// interpolated inside the control cycle, with both encoders latched at that instant.
  struct TriggerLatch {
    std::uint32_t number = 0;  ///< 1 for the first pulse after the trigger was armed
    std::int32_t turntable_counts = 0, carriage_counts = 0;
    double machine_ms = 0;  ///< the crossing's machine time
  };
  /// The pulses fired since the last call, oldest first (the trigger line to the head takes them). At most
  /// the last 65536 are kept.
  std::vector<TriggerLatch> take_trigger_latches();
  double machine_ms();
  double time_scale() const noexcept;

 private:
  struct State;
  std::unique_ptr<State> state_;  // owned; guarded by its mutex
};

}  // namespace scanmesh::sim
