#include "scanmesh/base/progress.hpp"

#include <algorithm>
#include <cmath>

namespace scanmesh {

Progress::Scope::~Scope() {
  if (progress_ == nullptr) return;
  const std::lock_guard lock(progress_->mutex_);
  // The running stage is the parent again; observers hear of it at its next advance or child stage.
  if (!progress_->state_.stages.empty()) progress_->state_.stages.pop_back();
}

Progress::Scope Progress::stage(std::string_view name, int index, int count) {
  check();
  const std::lock_guard lock(mutex_);
  state_.stages.push_back({std::string(name), index, count, 0.0, {}});
  notify_locked();
  return Scope(this);
}

void Progress::advance(double fraction, std::string_view detail) {
  check();
  const std::lock_guard lock(mutex_);
  if (state_.stages.empty()) return;
  ProgressStage& s = state_.stages.back();
  s.fraction = std::isfinite(fraction) ? std::clamp(fraction, 0.0, 1.0) : 0.0;
  s.detail = detail;
  notify_locked();
}

ProgressState Progress::state() const {
  const std::lock_guard lock(mutex_);
  return state_;
}

void Progress::notify_locked() {
  if (observer_) observer_(state_);
}

}  // namespace scanmesh
