// Deterministic mode for tests of the threaded mapper: a gate at every bundle-
// adjustment iteration that the test opens one iteration at a time. With it a test
// replaces wall-clock pacing ("a slow BA on a loaded machine") by an exact
// interleaving: track N frames, let the mapper run one BA iteration, and so on.
#pragma once

#include <condition_variable>
#include <mutex>

namespace mavcore::slam {

class StepGate {
 public:
  // Test side: waits until the mapper is parked (blocked at a BA iteration, or idle
  // with an empty queue); if it is blocked at an iteration, lets exactly that one
  // iteration run and waits until the mapper is parked again. Returns true when an
  // iteration ran, false when the mapper was idle.
  bool Step() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return open_ || state_ != State::kRunning; });
    if (open_ || state_ == State::kIdle) return false;
    state_ = State::kRunning;
    ++permits_;
    cv_.notify_all();
    cv_.wait(lock, [this] { return open_ || (permits_ == 0 && state_ != State::kRunning); });
    return true;
  }
  // Test side: waits until the mapper is parked (see Step), runs nothing.
  void WaitParked() {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [this] { return open_ || state_ != State::kRunning; });
  }
  // Lets every iteration run from now on (teardown: the mapper must not stay blocked).
  void Open() {
    std::lock_guard<std::mutex> lock(mutex_);
    open_ = true;
    cv_.notify_all();
  }

  // Mapper side: at each BA iteration; blocks until the test grants it.
  void AtIteration() {
    std::unique_lock<std::mutex> lock(mutex_);
    state_ = State::kAtIteration;
    cv_.notify_all();
    cv_.wait(lock, [this] { return open_ || permits_ > 0; });
    if (permits_ > 0) --permits_;
    state_ = State::kRunning;
    cv_.notify_all();
  }
  // Mapper side: the queue is empty and nothing is processed (called under the
  // mapper's queue lock, as is Busy, so the two are never seen out of order).
  void Idle() {
    std::lock_guard<std::mutex> lock(mutex_);
    state_ = State::kIdle;
    cv_.notify_all();
  }
  // Mapper side: a keyframe was queued (wakes an idle mapper; one held at an
  // iteration stays held).
  void Busy() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (state_ == State::kIdle) state_ = State::kRunning;
  }

 private:
  enum class State { kRunning, kAtIteration, kIdle };
  std::mutex mutex_;
  std::condition_variable cv_;
  State state_ = State::kIdle;
  int permits_ = 0;
  bool open_ = false;
};

}  // namespace mavcore::slam
