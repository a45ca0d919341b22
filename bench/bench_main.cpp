#include "bench_main.hpp"

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <map>
#include <vector>

namespace scanmesh::bench {
namespace {

struct Comparison {
  std::string subject, reference, target;
};

std::vector<Comparison>& comparisons() {
  static std::vector<Comparison> c;
  return c;
}

// Keeps each benchmark's mean real time per iteration (seconds) while printing as usual.
class RecordingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const auto& r : runs) {
      if (r.run_type == Run::RT_Iteration && r.iterations > 0) {
        seconds[r.benchmark_name()] = r.GetAdjustedRealTime() / benchmark::GetTimeUnitMultiplier(r.time_unit);
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, double> seconds;
};

std::string pretty(double s) {
  if (s < 1e-3) return fmt::format("{:.1f} us", s * 1e6);
  if (s < 1.0) return fmt::format("{:.2f} ms", s * 1e3);
  return fmt::format("{:.3f} s", s);
}

}  // namespace

int declare_comparison(const std::string& subject, const std::string& reference, const std::string& target) {
  comparisons().push_back({subject, reference, target});
  return 0;
}

}  // namespace scanmesh::bench

int main(int argc, char** argv) {
  using namespace scanmesh::bench;
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RecordingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  if (comparisons().empty()) return 0;
  fmt::print("\n{:<44} {:>11}   {:<40} {:>11} {:>9}   {}\n", "subject", "time", "reference", "time", "ratio",
             "target");
  for (const auto& c : comparisons()) {
    auto s = reporter.seconds.find(c.subject), r = reporter.seconds.find(c.reference);
    if (s == reporter.seconds.end() || r == reporter.seconds.end()) continue;  // filtered out
    fmt::print("{:<44} {:>11}   {:<40} {:>11} {:>8.2f}x   {}\n", c.subject, pretty(s->second), c.reference,
               pretty(r->second), s->second / r->second, c.target);
  }
  return 0;
}
