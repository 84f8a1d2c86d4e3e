#pragma once
// Worker threads for the gate's batch evaluations (optimizer.hpp, Tracker::evaluate_batch). The
// calling thread takes part as worker 0; `workers - 1` threads wait between batches (created once
// per gate, not per batch). Items are handed out by an atomic counter, so which worker computes
// which item depends on timing: the caller must make results depend on the item only (one
// objective per worker, results stored by index, committed afterwards in index order).
// The CPU time of each extra thread goes, when the thread ends, to the CpuAccount installed on the
// thread that created the pool (receptune/cpu_time.hpp), so a run's CPU time counts its workers.
#include <atomic>
#include <condition_variable>
#include <cstddef>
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
  void work(int worker);
  void drain(int worker);
  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_, finished_;
  const std::function<void(int, std::size_t)>* task_ = nullptr;
  std::size_t count_ = 0;
  std::atomic<std::size_t> next_{0};
  long generation_ = 0;
  int busy_ = 0;
  bool stop_ = false;
  CpuAccount* account_ = nullptr;  ///< the creator's account (current_cpu_account()), or none
};

}  // namespace receptune
