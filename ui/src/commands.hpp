#pragma once
// Verb registration: each group of verbs adds its subcommands to the application.
#include <CLI/CLI.hpp>
#include <functional>
#include <iosfwd>

namespace scanmesh::ui {

/// What a verb needs while it runs.
struct CommandContext {
  std::ostream& out;
  std::ostream& err;
};

/// The verb that CLI11 selected sets this; run_cli calls it after parsing.
using Action = std::function<void(CommandContext&)>;

void add_grid_commands(CLI::App& app, Action& action);
void add_sim_commands(CLI::App& app, Action& action);
void add_region_commands(CLI::App& app, Action& action);
void add_demo_command(CLI::App& app, Action& action);

}  // namespace scanmesh::ui
