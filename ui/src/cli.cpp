#include "scanmesh/ui/cli.hpp"

#include <unistd.h>

#include <csignal>
#include <string_view>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <optional>

#include "progress_view.hpp"
#include "scanmesh/app/mesh_project.hpp"
#include "scanmesh/base/error.hpp"
#include "scanmesh/protocol/device_error.hpp"
#include "verbs.hpp"

namespace scanmesh::ui {
namespace {

// The Progress a listening verb's SIGINT / SIGTERM cancels. cancel() is a lock-free atomic store, safe in
// a signal handler.
std::atomic<Progress*> g_interruptible{nullptr};
std::atomic<int> g_interrupts{0};
std::atomic<bool> g_until_safe{false};
extern "C" void on_interrupt(int signal) {
  if (g_interrupts.fetch_add(1) == 0) {
    if (Progress* p = g_interruptible.load()) p->cancel();
    return;
  }
  if (g_until_safe.load()) {
    // A device verb: quitting now could leave the laser on or an axis turning, which the bounded stop
    // under way prevents.
    static constexpr char kWait[] = "\nscanmesh: switching the laser off and stopping the axes first\n";
    (void)!write(STDERR_FILENO, kWait, sizeof kWait - 1);
    return;
  }
  // A second signal before the verb has wound down: say so, then end the way the signal ends a process.
  // Only async-signal-safe calls here. Saves are atomic, so a file being saved is left as it was.
  static constexpr char kMessage[] =
      "\nscanmesh: interrupted again: quitting at once (a file being saved is left as it was)\n";
  (void)!write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
  struct sigaction fallback {};
  fallback.sa_handler = SIG_DFL;
  sigemptyset(&fallback.sa_mask);
  sigaction(signal, &fallback, nullptr);
  raise(signal);
}

// Restores the previous handlers when the verb returns.
class InterruptScope {
 public:
  InterruptScope(Progress& progress, bool until_safe) {
    g_interruptible = &progress;
    g_interrupts = 0;
    g_until_safe = until_safe;
    struct sigaction action {};
    action.sa_handler = on_interrupt;
    sigemptyset(&action.sa_mask);
    action.sa_flags = 0;  // a second Ctrl-C ends the process the usual way, after saying so (on_interrupt)
    sigaction(SIGINT, &action, &previous_int_);
    sigaction(SIGTERM, &action, &previous_term_);
    sigaction(SIGHUP, &action, &previous_hup_);  // the terminal closed under the command
  }
  ~InterruptScope() {
    sigaction(SIGINT, &previous_int_, nullptr);
    sigaction(SIGTERM, &previous_term_, nullptr);
    sigaction(SIGHUP, &previous_hup_, nullptr);
    g_interruptible = nullptr;
    g_until_safe = false;
  }
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;

 private:
  struct sigaction previous_int_ {};
  struct sigaction previous_term_ {};
  struct sigaction previous_hup_ {};
};

std::optional<InterruptScope>* g_scope = nullptr;

}  // namespace

CLI::Validator finite_in(double lo, double hi, bool above) {
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        double v = 0;
        const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
        const bool number = r.ec == std::errc() && r.ptr == text.data() + text.size() && std::isfinite(v);
        if (number && (above ? v > lo : v >= lo) && v <= hi) return {};
        return fmt::format("{} is not a number {} {:g} up to {:g}", text, above ? "above" : "from", lo, hi);
      },
      fmt::format("{}{:g}..{:g}", above ? ">" : "", lo, hi));
}

CLI::Validator non_empty_path(const std::string& refusal) {
  return CLI::Validator([refusal](std::string& path) { return path.empty() ? refusal : std::string(); },
                        "FILE");
}

std::shared_ptr<std::string> add_config_option(CLI::App* cmd) {
  auto config = std::make_shared<std::string>();
  cmd->add_option("--config", *config, "Device configuration (TOML, docs/devices.md; default: the simulator)")
      ->check(non_empty_path("an empty path names no configuration (leave --config out for the simulator)"));
  return config;
}

void CommandContext::keep_stdout_for_json() {
  if (view != nullptr) view->quiet_log();
}

void CommandContext::listen_for_interrupt(bool until_safe) {
  if (g_scope != nullptr && !g_scope->has_value()) g_scope->emplace(progress, until_safe);
}

int run_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
            const CliOptions& options) {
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
  add_acquisition_commands(app, action);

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
  // "--option=" with nothing after the '=' (an unset variable in a script: --config=$CFG): CLI11 would take
  // the next word for its value, so that a verb or another option became a file name.
  for (const std::string& word : args) {
    if (word == "--") break;
    if (word.size() > 3 && word.rfind("--", 0) == 0 && word.back() == '=' &&
        word.find('=') == word.size() - 1) {
      err << "scanmesh: error: " << word << " gives " << word.substr(0, word.size() - 1)
          << " no value (an empty value names nothing; leave the option out instead)\n";
      return kExitUsage;
    }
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
  ProgressView view(err, out, options.terminal);
  Progress progress([&view](const ProgressState& s) { view.show(s); });
  CommandContext ctx{out, err, progress, &view};
  std::optional<InterruptScope> scope;
  g_scope = &scope;
  auto fail = [&](const std::string& message, int code) {
    view.finish();
    err << "scanmesh: error: " << message << "\n";
    return code;
  };
  int code = kExitOk;
  try {
    if (action) action(ctx);
    view.finish();
  } catch (const Cancelled& e) {
    view.finish();
    // A verb that says what its cancellation did (a device verb's safe stop) says it; the others save
    // atomically, which the default says.
    if (std::string_view(e.what()) != Cancelled().what()) {
      err << "scanmesh: " << e.what() << "\n";
    } else {
      err << "scanmesh: cancelled; nothing was left half-written (a file being saved stays as it was)\n";
    }
    code = kExitCancelled;
  } catch (const app::LineSetErrors& e) {
    view.finish();
    print_region_table(out, e.map());
    code = fail(e.what(), kExitInput);
  } catch (const FileError& e) {
    code = fail(e.what(), kExitInput);
  } catch (const DeviceError& e) {
    code = fail(e.what(), kExitDevice);
  } catch (const Error& e) {
    code = fail(e.what(), kExitUsage);
  } catch (const std::filesystem::filesystem_error& e) {
    code = fail(e.path1().string() + ": " + e.code().message(), kExitInput);
  } catch (const std::exception& e) {
    view.finish();
    err << "scanmesh: internal error: " << e.what() << "\n";
    code = kExitInternal;
  }
  scope.reset();
  g_scope = nullptr;
  return code;
}

}  // namespace scanmesh::ui
