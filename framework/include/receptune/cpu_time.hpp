#pragma once
// CPU time of a piece of work that uses several threads (a bench run with `threads` > 1 or an
// optimizer's fitness batches: the gate's worker threads, BatchPool).
//
// A CpuAccount collects the CPU seconds of the helper threads a piece of work starts: install it
// on the thread that does the work (ScopedCpuAccount); every BatchPool created on that thread
// while it is installed adds each of its worker threads' CPU time to it when the worker ends (the
// pool's destructor joins them, so after the pool is gone the account holds all of it). The work's
// total CPU time is then the calling thread's own (thread_cpu_seconds before/after) plus
// account.seconds(). Accounts are per thread: runs on parallel bench workers (--jobs) never mix.
//
//   CpuAccount helpers;
//   const double cpu0 = thread_cpu_seconds();
//   { ScopedCpuAccount scope(helpers); run_design(...); }
//   const double cpu = thread_cpu_seconds() - cpu0 + helpers.seconds();
#include <atomic>
#include <cstdint>

namespace receptune {

/// CPU seconds used so far by the calling thread (CLOCK_THREAD_CPUTIME_ID; 0 if unavailable).
double thread_cpu_seconds();

class CpuAccount {
 public:
  void add(double seconds);
  double seconds() const;

 private:
  std::atomic<std::int64_t> nanoseconds_{0};
};

/// The calling thread's installed account (nullptr when none).
CpuAccount* current_cpu_account();

/// Installs `account` on the calling thread for its lifetime (restores the previous one after).
class ScopedCpuAccount {
 public:
  explicit ScopedCpuAccount(CpuAccount& account);
  ~ScopedCpuAccount();
  ScopedCpuAccount(const ScopedCpuAccount&) = delete;
  ScopedCpuAccount& operator=(const ScopedCpuAccount&) = delete;

 private:
  CpuAccount* previous_;
};

}  // namespace receptune
