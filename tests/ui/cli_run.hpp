#pragma once
// Running the scanmesh command line in process, as the CLI tests do.
#include <sstream>
#include <string>
#include <vector>

#include "scanmesh/ui/cli.hpp"

namespace scanmesh::testing {

struct Result {
  int code;
  std::string out, err;
};

/// run_cli with its output captured.
inline Result run(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  const int code = ui::run_cli(args, out, err);
  return {code, out.str(), err.str()};
}

}  // namespace scanmesh::testing
