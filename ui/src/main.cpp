#include <unistd.h>

#include <iostream>

#include "scanmesh/ui/cli.hpp"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  scanmesh::ui::CliOptions options;
  options.terminal = ::isatty(STDERR_FILENO) == 1;
  return scanmesh::ui::run_cli(args, std::cout, std::cerr, options);
}
