#pragma once
// Verb registration: each group of verbs adds its subcommands to the application.
#include <CLI/CLI.hpp>
#include <functional>
#include <iosfwd>

#include "scanmesh/meshing/regions.hpp"

namespace scanmesh::ui {

/// What a verb needs while it runs.
struct CommandContext {
  std::ostream& out;
  std::ostream& err;
};

/// The verb that CLI11 selected sets this; run_cli calls it after parsing.
using Action = std::function<void(CommandContext&)>;

/// The region table and the diagnostics, as `scanmesh regions` prints them.
void print_region_table(std::ostream& out, const meshing::RegionMap& map);

void add_grid_commands(CLI::App& app, Action& action);
void add_sim_commands(CLI::App& app, Action& action);
void add_region_commands(CLI::App& app, Action& action);
void add_demo_command(CLI::App& app, Action& action);

}  // namespace scanmesh::ui
