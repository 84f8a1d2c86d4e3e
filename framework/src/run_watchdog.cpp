// The watchdog of run_optimizer (run_watchdog.hpp).
#include "run_watchdog.hpp"

#include "number_text.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>

namespace receptune {

namespace {

// Measured seconds to 3 digits; the limits are printed as given (detail::short_number, 8 digits).
std::string measured(double s) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g", s);
  return buffer;
}

}  // namespace

double idle_grace_s(double time_limit_s) { return std::max(30.0, 0.25 * time_limit_s); }

double CreditedSeconds::update(double reading) {
  if (reading < last_)
    credited_ = std::min(reading, cap_);
  else
    credited_ += std::min(reading - last_, cap_);
  last_ = reading;
  return credited_;
}

std::string RunWatchdog::diagnose(const Tracker& tracker, const std::string& optimizer, double idle_s,
                                  double overrun_s) {
  const RunOptions& o = tracker.options();
  if (o.idle_limit_s > 0.0 && !tracker.in_gate() && idle_s > o.idle_limit_s)
    return "optimizer " + optimizer + " has not called the objective for " + measured(idle_s) +
           " s (idle limit " + detail::short_number(o.idle_limit_s) + " s): it is taken as hung and the process ends";
  if (o.time_limit_s > 0.0 && overrun_s > idle_grace_s(o.time_limit_s))
    return "the run of optimizer " + optimizer + " has not ended " + detail::short_number(idle_grace_s(o.time_limit_s)) +
           " s after its time limit of " + detail::short_number(o.time_limit_s) + " s (" +
           (tracker.in_gate() ? "an evaluation does not return" : "the optimizer does not return") +
           "): it is taken as hung and the process ends";
  return "";
}

RunWatchdog::RunWatchdog(const Tracker& tracker, std::string optimizer)
    : tracker_(tracker), optimizer_(std::move(optimizer)) {
  const RunOptions& o = tracker.options();
  if (o.idle_limit_s > 0.0 || o.time_limit_s > 0.0) thread_ = std::thread([this] { watch(); });
}

RunWatchdog::~RunWatchdog() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

void RunWatchdog::watch() {
  const RunOptions& o = tracker_.options();
  double period = 0.5;
  if (o.idle_limit_s > 0.0) period = std::min(period, 0.1 * o.idle_limit_s);
  const double tick = std::max(period, 0.01);
  CreditedSeconds idle(4.0 * tick), overrun(4.0 * tick);
  // The idle time runs from the look at which the gate was last seen in a call or with a new
  // count of calls (the gate reads no clock): up to one look later than the call's exit, so a
  // hang is reported up to one look late, never early.
  std::uint32_t calls = tracker_.gate_calls();
  auto idle_from = std::chrono::steady_clock::now();
  std::unique_lock<std::mutex> lock(mutex_);
  while (!wake_.wait_for(lock, std::chrono::duration<double>(tick), [this] { return stop_; })) {
    const bool in_gate = tracker_.in_gate();
    const std::uint32_t now_calls = tracker_.gate_calls();
    const auto now = std::chrono::steady_clock::now();
    if (in_gate || now_calls != calls) {
      calls = now_calls;
      idle_from = now;
    }
    const double idle_s = idle.update(std::chrono::duration<double>(now - idle_from).count());
    const double overrun_s =
        o.time_limit_s > 0.0 ? overrun.update(std::max(0.0, tracker_.elapsed() - o.time_limit_s)) : 0.0;
    const std::string hung = diagnose(tracker_, optimizer_, idle_s, overrun_s);
    if (hung.empty()) continue;
    std::fprintf(stderr, "receptune: error: %s\n", hung.c_str());
    std::fflush(stderr);
    std::_Exit(2);
  }
}

}  // namespace receptune
