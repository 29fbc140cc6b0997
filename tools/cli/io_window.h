// When `mmism run`'s reader and writer threads start a piece of work: not while the model runs
// the 2D networks of a frame. Why: with as many model threads as cores, each I/O burst
// pre-empts one model thread for a scheduler time slice. In the 2D networks (dozens of short
// parallel regions with a static split) the other model thread then spins at the next barrier
// for that whole slice, so an overlapped millisecond of I/O cost about two. The 3D branch's
// set-abstraction layers hand out their blocks dynamically and wait by yielding, so there a
// pre-empted thread costs only its own share, and at two threads the depth head and the other
// 2D heads run one thread each beside each other, with no barrier between them. The window
// closes when a frame starts and opens when its 2D part is done (Model's progress callback
// "network2d"), or already when those lanes start ("network2d.lanes", reported only then), and
// stays open whenever the model is not inside a 2D part (always, when the det task is not
// run). I/O only waits to start; work in progress is never paused.
#pragma once
#include <chrono>
#include <condition_variable>
#include <mutex>

namespace mmism::cli {

class IoWindow {
 public:
  // The model thread: a frame's 2D part starts / has ended (also call it if the run throws).
  void close() { set(false); }
  void open() { set(true); }

  // An I/O thread, before a piece of work: waits until the window is open, at most `limit`
  // (a frame's 2D part takes tens of milliseconds; the limit only guards against a stall).
  void wait(std::chrono::milliseconds limit = std::chrono::milliseconds(200)) {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait_for(lock, limit, [&] { return open_; });
  }

 private:
  void set(bool open) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      open_ = open;
    }
    if (open) changed_.notify_all();
  }
  std::mutex mutex_;
  std::condition_variable changed_;
  bool open_ = true;
};

}  // namespace mmism::cli
