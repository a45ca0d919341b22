#pragma once
// The `scanmesh` command line: every verb an operator or a script uses, each a thin layer over app/.
#include <iosfwd>
#include <string>
#include <vector>

namespace scanmesh::ui {

/// Exit codes of the scanmesh command (also in docs/cli.md).
enum ExitCode : int {
  kExitOk = 0,
  kExitInternal = 1,     ///< a bug: an exception nothing expected
  kExitUsage = 2,        ///< the command line is wrong (unknown verb or option, value out of range)
  kExitInput = 3,        ///< an input or output file is unreadable, invalid or cannot be written
  kExitDevice = 4,       ///< the scanner failed or could not be reached (DeviceError)
  kExitCancelled = 130,  ///< stopped by Ctrl-C or SIGTERM; what it saves is saved whole or not at all
};

/// How progress of long work is shown: a bar redrawn on `err` when it is a terminal, otherwise plain lines
/// on `out` (so the one-line error contract of `err` holds in scripts and logs).
struct CliOptions {
  bool terminal = false;
};

/// Runs the command line `args` (without the program name). Normal output goes to `out`, diagnostics to
/// `err` as one line "scanmesh: error: ..." naming what is wrong. Returns an ExitCode.
int run_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err,
            const CliOptions& options = {});

}  // namespace scanmesh::ui
