// The watchdog of run_optimizer (optimizer.hpp, RunOptions::idle_limit_s): a thread that ends
// the process when the optimizer is hung.
#pragma once

#include <receptune/optimizer.hpp>

#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace receptune {

/// While alive, checks twice a second (or at a tenth of the idle limit, if shorter) that the
/// optimizer of `tracker` is not hung: it has called the gate within idle_limit_s, and the run
/// has not overrun its time limit by idle_grace_s(). When it is hung, writes one line naming
/// `optimizer` and the limit to stderr and ends the process with exit code 2 (std::_Exit: a
/// hung thread cannot be stopped, and destructors would wait for it). Nothing is started when
/// neither limit applies.
class RunWatchdog {
 public:
  RunWatchdog(const Tracker& tracker, std::string optimizer);
  ~RunWatchdog();
  RunWatchdog(const RunWatchdog&) = delete;
  RunWatchdog& operator=(const RunWatchdog&) = delete;

  /// The hang message for the current state, or "" when the run is not hung.
  static std::string diagnose(const Tracker& tracker, const std::string& optimizer);

 private:
  void watch();
  const Tracker& tracker_;
  std::string optimizer_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace receptune
