#pragma once
// The `scanmesh` command line: every verb an operator or a script uses, on the library API.
#include <iosfwd>
#include <string>
#include <vector>

namespace scanmesh::ui {

/// Exit codes of the scanmesh command (also in docs/cli.md).
enum ExitCode : int {
  kExitOk = 0,
  kExitInternal = 1,  ///< a bug: an exception nothing expected
  kExitUsage = 2,     ///< the command line is wrong (unknown verb or option, value out of range)
  kExitInput = 3,     ///< an input or output file is unreadable, invalid or cannot be written
  kExitDevice = 4,    ///< the scanner failed or could not be reached (DeviceError)
};

/// Runs the command line `args` (without the program name). Normal output goes to `out`, diagnostics to
/// `err` as one line "scanmesh: error: ..." naming what is wrong. Returns an ExitCode.
int run_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace scanmesh::ui
