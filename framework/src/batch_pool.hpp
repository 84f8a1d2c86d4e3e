#pragma once
// Worker threads for the gate's batch evaluations (optimizer.hpp, Tracker::evaluate_batch). The
// calling thread takes part as worker 0; `workers - 1` threads wait between batches (created once
// per gate, not per batch). Items are claimed one at a time from an atomic counter, so which worker
// computes which item depends on timing: the caller must make results depend on the item only (one
// objective per worker, results stored by index, committed afterwards in index order).
// A batch ends when its last item is done: the caller does not wait for a thread that never got
// an item (one woken late, or still starting), and such a thread joins the next batch instead.
// A thread without work spins a few tens of microseconds before it blocks, so the hand-off between
// the short batches of a population's generations (and of a batch's last item) is not paid with a
// sleeping thread's wake-up.
// An item may split its own work into parts with run_parts (below): a thread without items takes
// parts, one at a time, while the item's own thread takes them too, so one long item (the gate's
// exact re-check of a new best point) does not keep the batch waiting for a single thread, and
// parts of uneven cost still end together. A thread takes offered parts before new items.
// The CPU time of each extra thread goes, when the thread ends, to the CpuAccount installed on the
// thread that created the pool (receptune/cpu_time.hpp), so a run's CPU time counts its workers.
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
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
  /// f() on the calling thread, the pool's threads taking parts of its run_parts calls (work
  /// outside a batch, e.g. a design's verification). f's exception propagates.
  void run_one(const std::function<void()>& f);
  /// CPU seconds the extra threads have used since they started (not the caller's).
  double cpu_seconds() const;

 private:
  friend void run_parts(std::size_t, const std::function<void(std::size_t)>&);
  /// The parts of one run_parts call, offered to the pool's threads. Shared by its owner and the
  /// threads that took it from jobs_, so a helper that finds nothing left to claim after the
  /// owner has returned still holds valid memory.
  struct Job {
    const std::function<void(std::size_t)>* part = nullptr;  ///< valid while left > 0
    std::size_t count = 0;
    std::atomic<std::size_t> next{0};  ///< the next part to claim
    std::atomic<std::size_t> left{0};  ///< parts not finished (or skipped)
    std::atomic<bool> failed{false};   ///< a part threw: parts not started yet are skipped
    std::size_t error_index = 0;       ///< the lowest part that threw (mutex_)
    std::exception_ptr error;          ///< its exception (mutex_)
  };
  void work(int worker);
  bool claim_item(int worker);
  bool help();
  void run_part(Job& job, std::size_t i);
  void share(const std::shared_ptr<Job>& job);
  void withdraw(const Job* job);
  void notify();
  template <typename Ready>
  void wait_until(Ready&& ready);

  std::vector<std::thread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_;  ///< a batch, an offer, a batch's or a job's end, the stop
  int sleepers_ = 0;              ///< threads blocked on wake_ (mutex_)
  const std::function<void(int, std::size_t)>* task_ = nullptr;  ///< set before claims_ publishes a batch
  std::atomic<std::uint64_t> claims_{0};  ///< (items of the batch << 32) | next item to claim
  std::atomic<std::size_t> left_{0};      ///< items of the batch not finished
  std::atomic<bool> stop_{false};
  std::vector<std::shared_ptr<Job>> jobs_;  ///< jobs whose parts may not all be claimed yet (mutex_)
  std::atomic<int> open_jobs_{0};  ///< jobs_.size(), read without the lock
  std::atomic<int> active_{0};     ///< threads computing an item or a run_one (they may offer parts)
  std::atomic<std::uint64_t> run_ones_{0};  ///< run_one calls begun: each wakes the blocked threads
  CpuAccount* account_ = nullptr;  ///< the creator's account (current_cpu_account()), or none
};

/// part(i) for every i in [0, count). On the calling thread in order, or, when it is computing an
/// item of a BatchPool batch with more than one thread, the parts claimed one at a time by this
/// thread and by the batch's threads that have no items left. Returns when all have finished; the
/// exception of the lowest part that threw propagates (parts not started by then are skipped).
/// Parts must not share mutable state.
void run_parts(std::size_t count, const std::function<void(std::size_t)>& part);

/// run_parts, but every part runs even when others throw: each part's exception is held, and once
/// all have ended the one of the first part in `raise_order` that threw propagates (by default
/// the order 0, 1, ..., count - 1; a given order names every part once). Which parts ran and what
/// propagates are then the same for any thread count.
void run_every_part(std::size_t count, const std::function<void(std::size_t)>& part,
                    const std::vector<std::size_t>& raise_order = {});

/// Whether run_parts, called here, could run its parts at the same time (to skip a split that
/// only pays off in parallel).
bool parts_may_share();

/// Inside a batch (or BatchPool::run_one) a long loop is cut into up to max_parts (default
/// kMaxParts) parts of at least min_part elements, claimed one at a time by this thread and the
/// pool's threads without items (parts of uneven cost then still end together); elsewhere, one part.
inline constexpr std::size_t kMaxParts = 16;

inline std::size_t part_count(std::size_t n, std::size_t min_part, std::size_t max_parts = kMaxParts) {
  return parts_may_share() ? std::max<std::size_t>(1, std::min(max_parts, n / min_part)) : 1;
}

/// body(i0, i1, k) for the parts k of [0, n) (part_count above; part k is [k n / p, (k + 1) n / p));
/// body writes only its own indices (or part k's own output), and the caller combines them in
/// order afterwards, so the result is the same however the parts were run.
template <typename Body>
void in_parts(std::size_t n, std::size_t min_part, Body&& body) {
  const std::size_t p = part_count(n, min_part);
  if (p < 2) {
    body(std::size_t{0}, n, std::size_t{0});
    return;
  }
  run_parts(p, [&](std::size_t k) { body(k * n / p, (k + 1) * n / p, k); });
}

}  // namespace receptune
