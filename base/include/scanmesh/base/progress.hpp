#pragma once
// Progress and cancellation of long work (meshing, measuring, writing, scanning), shared by the operations
// that report it and the front-ends that show it.
#include <atomic>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "scanmesh/base/error.hpp"

namespace scanmesh {

/// Thrown by Progress::check() after cancel(): the work stops at its next check. Operations that save
/// files save them whole or not at all, so a cancelled operation leaves the previous files as they were.
class Cancelled : public Error {
 public:
  Cancelled() : Error("cancelled") {}
  /// A cancellation that says what it did, e.g. "cancelled: laser off, both axes stopped".
  explicit Cancelled(const std::string& what) : Error(what) {}
};

/// One level of the work under way, outermost first in ProgressState::stages.
struct ProgressStage {
  std::string name;     ///< what runs, e.g. "mesh"
  int index = 0;        ///< 1-based position among its siblings
  int count = 0;        ///< number of siblings
  double fraction = 0;  ///< done of this stage, in [0, 1]
  std::string detail;   ///< what it works on now, e.g. "region 'nose' (9 of 17)"
};

/// What an observer is shown: the stages from the outermost to the one running now.
struct ProgressState {
  std::vector<ProgressStage> stages;
};

/// Where long work reports how far it got, and where a front-end asks it to stop.
///
/// Thread-safety: every member may be called from any thread. The observer is called on the thread that
/// reports, never concurrently with itself, and must not call back into this Progress. cancel() is also
/// safe in a signal handler (a lock-free atomic store). The work runs on one thread; stages are begun
/// and ended by that thread.
class Progress {
 public:
  using Observer = std::function<void(const ProgressState&)>;

  Progress() = default;
  explicit Progress(Observer observer) : observer_(std::move(observer)) {}
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// A stage that lasts as long as the scope; ending it pops it off the state. Nested scopes are stages
  /// within the running one.
  class Scope {
   public:
    Scope(Scope&& other) noexcept : progress_(other.progress_) { other.progress_ = nullptr; }
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;
    Scope& operator=(Scope&&) = delete;
    ~Scope();

   private:
    friend class Progress;
    explicit Scope(Progress* progress) : progress_(progress) {}
    Progress* progress_;
  };

  /// Begins stage `index` of `count` named `name` inside the running one. Checks for cancellation first.
  [[nodiscard]] Scope stage(std::string_view name, int index, int count);
  /// Sets how far the running stage is (clamped to [0, 1]) and what it works on now. Checks for
  /// cancellation first.
  void advance(double fraction, std::string_view detail = {});

  /// Asks the work to stop at its next check.
  void cancel() noexcept { cancelled_.store(true, std::memory_order_relaxed); }
  bool cancelled() const noexcept { return cancelled_.load(std::memory_order_relaxed); }
  /// Throws Cancelled once cancel() was called.
  void check() const {
    if (cancelled()) throw Cancelled();
  }
  /// A copy of the state now.
  ProgressState state() const;

 private:
  void notify_locked();

  Observer observer_;
  mutable std::mutex mutex_;  // guards state_ and serialises the observer
  ProgressState state_;
  std::atomic<bool> cancelled_{false};
  static_assert(std::atomic<bool>::is_always_lock_free);
};

/// Reports to `progress` when it is not null, so library code can take an optional Progress*.
inline void check_progress(const Progress* progress) {
  if (progress != nullptr) progress->check();
}

}  // namespace scanmesh
