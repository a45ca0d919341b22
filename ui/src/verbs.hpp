#pragma once
// What the verb files share: registration, the context a verb runs in, and the printers of results that
// several verbs show.
#include <CLI/CLI.hpp>

#include <functional>
#include <iosfwd>
#include <memory>
#include <string>

#include "scanmesh/app/device_operations.hpp"
#include "scanmesh/app/operations.hpp"
#include "scanmesh/base/progress.hpp"
#include "scanmesh/export/mesh_document.hpp"
#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::ui {

/// What a verb runs with: the streams and the invocation's Progress (its cancel() is what Ctrl-C does
/// while a verb that listens for it runs).
struct CommandContext {
  std::ostream& out;
  std::ostream& err;
  Progress& progress;
  /// From now until the verb returns, SIGINT, SIGTERM and SIGHUP cancel `progress` instead of killing the
  /// process. A second one still does, except with `until_safe` (the device verbs): the machine is made
  /// safe first (laser off, axes stopped, a few bounded requests), so later signals only say that it is.
  /// Only verbs whose work checks the Progress ask for it.
  void listen_for_interrupt(bool until_safe = false);
  /// Progress shows no plain lines on `out` from now on (a verb printing JSON there); a terminal's bar on
  /// `err` stays.
  void keep_stdout_for_json();
  class ProgressView* view = nullptr;
};

/// The verb CLI11 selected sets this; run_cli calls it after parsing.
using Action = std::function<void(CommandContext&)>;

void add_grid_commands(CLI::App& app, Action& action);
void add_sim_commands(CLI::App& app, Action& action);
void add_region_commands(CLI::App& app, Action& action);
void add_mesh_commands(CLI::App& app, Action& action);
void add_export_command(CLI::App& app, Action& action);
void add_report_command(CLI::App& app, Action& action);
void add_demo_command(CLI::App& app, Action& action);
/// `sim serve` (under the existing `sim` verb, so add_sim_commands must run first) and `device ...`.
void add_device_commands(CLI::App& app, Action& action);

/// A finite number in [lo, hi] (above lo, when `above`): CLI::Range lets NaN through, since every
/// comparison with it is false.
CLI::Validator finite_in(double lo, double hi, bool above = false);

/// A path option's check: an empty value (an unset variable in a script) is refused with `refusal`.
CLI::Validator non_empty_path(const std::string& refusal);

/// `--config FILE` on `cmd`: the device configuration the verb talks to, empty for the simulator. An empty
/// value given on the command line is refused, so that an unset variable in a script ("--config $CFG")
/// never silently becomes the simulator.
std::shared_ptr<std::string> add_config_option(CLI::App* cmd);

void add_acquisition_commands(CLI::App& app, Action& action);

/// The region table and the diagnostics, as `scanmesh regions` prints them.
void print_region_table(std::ostream& out, const meshing::RegionMap& map);
/// The per-region quality table, with the Hausdorff and line conformance columns, and the error bounds.
void print_mesh_table(std::ostream& out, const formats::MeshSummary& summary);
/// What a mesh operation wrote and how long its stages took, then the table.
void print_mesh_result(std::ostream& out, const app::MeshResult& result);

}  // namespace scanmesh::ui
