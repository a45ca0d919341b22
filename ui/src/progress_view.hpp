#pragma once
// Progress as the command line shows it: a bar redrawn in place on a terminal, plain lines otherwise.
#include <chrono>
#include <iosfwd>
#include <string>

#include "scanmesh/base/progress.hpp"

namespace scanmesh::ui {

class ProgressView {
 public:
  /// Draws on `terminal` with carriage returns when `is_terminal`, else writes lines to `log`.
  ProgressView(std::ostream& terminal, std::ostream& log, bool is_terminal)
      : terminal_(terminal), log_(log), is_terminal_(is_terminal) {}
  void show(const ProgressState& state);
  /// Clears the bar (terminal only), so what follows starts on a clean line.
  void finish();
  /// No more plain lines on the log (a terminal's bar is still drawn).
  void quiet_log() { quiet_ = true; }

 private:
  std::ostream& terminal_;
  std::ostream& log_;
  bool is_terminal_;
  bool quiet_ = false;
  std::string last_path_;
  std::size_t drawn_ = 0;
  std::chrono::steady_clock::time_point last_draw_{};
};

}  // namespace scanmesh::ui
