#include "progress_view.hpp"

#include <fmt/format.h>

#include <cmath>
#include <ostream>

namespace scanmesh::ui {
namespace {

// "mesh 1/2 > regions 2/4": where the work is.
std::string path_of(const ProgressState& state) {
  std::string path;
  for (const ProgressStage& s : state.stages) {
    if (!path.empty()) path += " > ";
    path += s.count > 0 ? fmt::format("{} {}/{}", s.name, s.index, s.count) : s.name;
  }
  return path;
}

}  // namespace

void ProgressView::show(const ProgressState& state) {
  if (state.stages.empty()) return;
  const ProgressStage& inner = state.stages.back();
  const std::string path = path_of(state);
  const auto now = std::chrono::steady_clock::now();
  if (!is_terminal_) {
    if (quiet_) return;
    // A line per stage, and a progress line at most every two seconds within a long one.
    if (path != last_path_) {
      log_ << "  ... " << path << "\n";
      last_path_ = path;
      last_draw_ = now;
    } else if (now - last_draw_ > std::chrono::seconds(2) && inner.fraction > 0) {
      log_ << fmt::format("  ... {} {:.0f}%{}\n", path, 100 * inner.fraction,
                          inner.detail.empty() ? "" : ", " + inner.detail);
      last_draw_ = now;
    }
    log_.flush();
    return;
  }
  if (path == last_path_ && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_path_ = path;
  last_draw_ = now;
  constexpr int kWidth = 24;
  const int filled = int(std::lround(inner.fraction * kWidth));
  std::string line = fmt::format("{} [{}{}] {:3.0f}%{}", path, std::string(std::size_t(filled), '#'),
                                 std::string(std::size_t(kWidth - filled), '.'), 100 * inner.fraction,
                                 inner.detail.empty() ? "" : "  " + inner.detail);
  if (line.size() > 118) line.resize(118);
  terminal_ << "\r" << line << std::string(drawn_ > line.size() ? drawn_ - line.size() : 0, ' ');
  terminal_.flush();
  drawn_ = line.size();
}

void ProgressView::finish() {
  if (!is_terminal_ || drawn_ == 0) return;
  terminal_ << "\r" << std::string(drawn_, ' ') << "\r";
  terminal_.flush();
  drawn_ = 0;
}

}  // namespace scanmesh::ui
