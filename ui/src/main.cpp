#include <iostream>

#include "scanmesh/ui/cli.hpp"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  return scanmesh::ui::run_cli(args, std::cout, std::cerr);
}
