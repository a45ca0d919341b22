#pragma once
// Shared main for the benchmarks: runs them, then prints each declared comparison as a ratio against its
// reference, measured in the same run.
#include <string>

namespace scanmesh::bench {

/// Declares that benchmark `subject` is to be compared with benchmark `reference` (full benchmark names),
/// with an optional target such as "< 0.5 s" printed beside the figures. Call at static-initialization time
/// through SCANMESH_COMPARE.
int declare_comparison(const std::string& subject, const std::string& reference, const std::string& target);

}  // namespace scanmesh::bench

#define SCANMESH_COMPARE_CAT2(a, b) a##b
#define SCANMESH_COMPARE_CAT(a, b) SCANMESH_COMPARE_CAT2(a, b)
#define SCANMESH_COMPARE(subject, reference, target)                      \
  static const int SCANMESH_COMPARE_CAT(scanmesh_comparison_, __LINE__) = \
      ::scanmesh::bench::declare_comparison(subject, reference, target)
