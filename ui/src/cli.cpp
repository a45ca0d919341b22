#include "scanmesh/ui/cli.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <iostream>

#include "commands.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/protocol/device_error.hpp"

namespace scanmesh::ui {

int run_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CLI::App app{"scanmesh: cylindrical laser scanner and animation mesher", "scanmesh"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "scanmesh 0.1.0");
  Action action;
  add_sim_commands(app, action);
  add_grid_commands(app, action);
  add_region_commands(app, action);
  add_mesh_commands(app, action);
  add_export_command(app, action);
  add_report_command(app, action);
  add_demo_command(app, action);
  add_device_commands(app, action);

  // An unknown verb gets its own message naming it (CLI11 would only say that a verb is required).
  const CLI::App* group = &app;
  for (const std::string& word : args) {
    if (word.empty() || word[0] == '-' || group->get_subcommands({}).empty()) break;
    const auto subs = group->get_subcommands({});
    auto it =
        std::find_if(subs.begin(), subs.end(), [&](const CLI::App* s) { return s->get_name() == word; });
    if (it == subs.end()) {
      std::string known;
      for (const auto* s : subs) known += (known.empty() ? "" : ", ") + s->get_name();
      err << "scanmesh: error: unknown verb \"" << word << "\" (verbs here: " << known
          << "; see scanmesh --help)\n";
      return kExitUsage;
    }
    group = *it;
  }
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 consumes from the back
  try {
    app.parse(reversed);
  } catch (const CLI::CallForHelp&) {
    out << app.help();  // the selected verb's help when a verb was given
    return kExitOk;
  } catch (const CLI::CallForAllHelp&) {
    out << app.help("", CLI::AppFormatMode::All);
    return kExitOk;
  } catch (const CLI::CallForVersion&) {
    out << "scanmesh 0.1.0\n";
    return kExitOk;
  } catch (const CLI::ParseError& e) {
    err << "scanmesh: error: " << e.what() << " (see scanmesh --help)\n";
    return kExitUsage;
  }
  CommandContext ctx{out, err};
  try {
    if (action) action(ctx);
    return kExitOk;
  } catch (const FileError& e) {
    err << "scanmesh: error: " << e.what() << "\n";
    return kExitInput;
  } catch (const DeviceError& e) {
    err << "scanmesh: error: " << e.what() << "\n";
    return kExitDevice;
  } catch (const Error& e) {
    err << "scanmesh: error: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::filesystem::filesystem_error& e) {
    err << "scanmesh: error: " << e.path1().string() << ": " << e.code().message() << "\n";
    return kExitInput;
  } catch (const std::exception& e) {
    err << "scanmesh: internal error: " << e.what() << "\n";
    return kExitInternal;
  }
}

}  // namespace scanmesh::ui
