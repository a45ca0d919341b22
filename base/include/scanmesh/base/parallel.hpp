#pragma once
// Independent pieces of work on the machine's cores (the appliance has two): the pictures and files of a
// save, for one.
#include <functional>
#include <vector>

namespace scanmesh {

/// Runs every task once, on up to `threads` threads (0: as many as the hardware has), the calling thread
/// among them, and returns when all are done. Tasks must not depend on each other's order. When tasks
/// throw, the others still run and the first exception in task order is rethrown.
void run_tasks(const std::vector<std::function<void()>>& tasks, unsigned threads = 0);

}  // namespace scanmesh
