// The watchdog of run_optimizer (optimizer.hpp, RunOptions::idle_limit_s): a thread that ends
// the process when the optimizer is hung.
#pragma once

#include <receptune/optimizer.hpp>

#include <condition_variable>
#include <mutex>
#include <string>
#include <thread>

namespace receptune {

/// Seconds a process was seen running, from readings of a wall-clock quantity (seconds since the
/// last gate call, seconds past the time limit) taken at each tick of the watchdog. An increase
/// between two readings is credited up to `cap` seconds only: a process that was stopped
/// (SIGSTOP, Ctrl-Z, a suspended machine) or not scheduled for a long time is not taken as hung
/// for the time it could not run. A reading below the previous one (the quantity restarted: a
/// gate call) restarts the count from that reading, capped too.
class CreditedSeconds {
 public:
  explicit CreditedSeconds(double cap) : cap_(cap) {}
  /// Takes a new reading and returns the credited seconds.
  double update(double reading);

 private:
  double cap_;
  double last_ = 0.0;
  double credited_ = 0.0;
};

/// While alive, checks twice a second (or at a tenth of the idle limit, if shorter) that the
/// optimizer of `tracker` is not hung: it has called the gate within idle_limit_s of running
/// time, and the run has not overrun its time limit by idle_grace_s() of running time (both
/// credited by CreditedSeconds with a cap of four ticks, so a stopped process is not killed
/// when it is continued). When it is hung, writes one line naming
/// `optimizer` and the limit to stderr and ends the process with exit code 2 (std::_Exit: a
/// hung thread cannot be stopped, and destructors would wait for it). Nothing is started when
/// neither limit applies.
class RunWatchdog {
 public:
  RunWatchdog(const Tracker& tracker, std::string optimizer);
  ~RunWatchdog();
  RunWatchdog(const RunWatchdog&) = delete;
  RunWatchdog& operator=(const RunWatchdog&) = delete;

  /// The hang message for `idle_s` seconds without a gate call and `overrun_s` seconds past the
  /// time limit (credited running time), or "" when the run is not hung.
  static std::string diagnose(const Tracker& tracker, const std::string& optimizer, double idle_s, double overrun_s);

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
