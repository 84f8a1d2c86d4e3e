#pragma once
// Worker threads for the gate's batch evaluations (optimizer.hpp, Tracker::evaluate_batch). The
// calling thread takes part as worker 0; `workers - 1` threads wait between batches (created once
// per gate, not per batch). Items are handed out by an atomic counter, so which worker computes
// which item depends on timing: the caller must make results depend on the item only (one
// objective per worker, results stored by index, committed afterwards in index order).
// A thread that has finished its part spins a few tens of microseconds before it blocks, so the
// hand-off between the short batches of a population's generations (and of a batch's last item)
// is not paid with a sleeping thread's wake-up.
// An item may split its own work in two with run_both (below): a thread left without items
// takes the second part, so one long item (the gate's exact re-check of a new best point) does
// not keep the batch waiting for a single thread.
// The CPU time of each extra thread goes, when the thread ends, to the CpuAccount installed on the
// thread that created the pool (receptune/cpu_time.hpp), so a run's CPU time counts its workers.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include <receptune/cpu_time.hpp>

namespace receptune {

class BatchPool {
 public:
  /// `workers` >= 1 (1: everything runs on the caller, no thread is started).
  explicit BatchPool(int workers);
  ~BatchPool();
  BatchPool(const BatchPool&) = delete;
  BatchPool& operator=(const BatchPool&) = delete;
  int workers() const { return static_cast<int>(threads_.size()) + 1; }
  /// task(worker, item) for every item in [0, count), each exactly once; returns when all are
  /// done. task must not throw (it stores its failures by item).
  void run(std::size_t count, const std::function<void(int, std::size_t)>& task);
  /// CPU seconds the extra threads have used since they started (not the caller's).
  double cpu_seconds() const;

 private:
  friend void run_both(const std::function<void()>&, const std::function<void()>&);
  friend bool run_both_may_share();
  struct Offer {
    const std::function<void()>* job = nullptr;
    bool taken = false;          ///< help_mutex_
    std::atomic<bool> done{false};  ///< set under help_mutex_ (read without it while spinning)
    std::exception_ptr error;
  };
  void work(int worker);
  void drain(int worker);
  void help();
  bool help_one(std::unique_lock<std::mutex>& lock);
  void fork(const std::function<void()>& first, const std::function<void()>& second);
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_, finished_;
  const std::function<void(int, std::size_t)>* task_ = nullptr;
  std::size_t count_ = 0;
  std::atomic<std::size_t> next_{0};
  std::atomic<long> generation_{0};  ///< changed under mutex_ (read without it while spinning)
  std::atomic<int> busy_{0};         ///< likewise
  std::atomic<bool> stop_{false};    ///< likewise
  // Second parts offered by run_both (help_mutex_): threads still computing items (active_) may
  // offer; a thread without items takes offers until no thread computes items any more.
  std::mutex help_mutex_;
  std::condition_variable offered_, taken_done_;
  std::vector<Offer*> offers_;
  std::atomic<int> open_offers_{0};
  std::atomic<int> active_{0};  ///< changed under help_mutex_
  CpuAccount* account_ = nullptr;  ///< the creator's account (current_cpu_account()), or none
};

/// Runs first() and then second(), or, when the calling thread is computing an item of a
/// BatchPool batch with more than one thread, second() possibly at the same time on a thread of
/// that batch that has no items left. Returns when both have finished; an exception of either
/// propagates (first()'s if both throw; second() is skipped when first() throws and no other
/// thread has started it). The two must not share mutable state.
void run_both(const std::function<void()>& first, const std::function<void()>& second);

/// Whether run_both, called here, could run its parts at the same time (to skip a split that
/// only pays off in parallel).
bool run_both_may_share();

}  // namespace receptune
