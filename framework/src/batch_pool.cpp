#include "batch_pool.hpp"

#include <pthread.h>
#include <algorithm>
#include <chrono>
#include <ctime>
#include <limits>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace receptune {

namespace {

// How long a thread with nothing to do polls before it blocks on the condition variable.
constexpr std::chrono::microseconds kSpin(50);
// How long it goes on polling while another thread of the pool computes an item or a run_one,
// which may offer parts at any moment (an exact re-check offers a dozen rounds of them within a
// millisecond): a blocked thread woken by notify_all takes tens to hundreds of microseconds to run
// again (an idle virtual core), by when the round's parts are all taken. Between polls the thread
// yields its core, so another runnable task there is not kept waiting by the poll.
constexpr std::chrono::microseconds kActiveSpin(2000);

// claims_ holds a batch's item count in its high and the next item in its low 32 bits, so one
// compare-and-swap both checks that an item is left and claims it (a thread holding a value read
// during an earlier batch cannot claim past the end of the current one).
constexpr std::uint64_t kLow = 0xffffffffu;
constexpr std::size_t kMaxItems = 0xffffffffu;

void pause() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#else
  std::this_thread::yield();
#endif
}

// Polls ready() for up to kSpin; true when it became true.
template <typename Ready>
bool spin_until(Ready&& ready) {
  const auto end = std::chrono::steady_clock::now() + kSpin;
  for (unsigned i = 1;; ++i) {
    if (ready()) return true;
    if (i % 64 == 0 && std::chrono::steady_clock::now() >= end) return false;
    pause();
  }
}

// The pool whose batch item (or part of one) this thread is computing: run_parts offers there.
thread_local BatchPool* current_pool = nullptr;

// Sets current_pool for a scope.
class CurrentPool {
 public:
  explicit CurrentPool(BatchPool* pool) : outer_(current_pool) { current_pool = pool; }
  ~CurrentPool() { current_pool = outer_; }
  CurrentPool(const CurrentPool&) = delete;
  CurrentPool& operator=(const CurrentPool&) = delete;

 private:
  BatchPool* outer_;
};

// Counts a thread in BatchPool::active_ for a scope.
class Active {
 public:
  explicit Active(std::atomic<int>& count) : count_(count) { count_.fetch_add(1, std::memory_order_acq_rel); }
  ~Active() { count_.fetch_sub(1, std::memory_order_acq_rel); }
  Active(const Active&) = delete;
  Active& operator=(const Active&) = delete;

 private:
  std::atomic<int>& count_;
};

}  // namespace

BatchPool::BatchPool(int workers) : account_(current_cpu_account()) {
  for (int w = 1; w < workers; ++w) threads_.emplace_back([this, w] { work(w); });
}

BatchPool::~BatchPool() {
  stop_.store(true);
  notify();
  for (std::thread& t : threads_) t.join();
}

// Wakes the blocked threads after a change of the state they wait on (made before the call): a
// thread checks that state under mutex_ before it blocks, so no change is missed.
void BatchPool::notify() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (sleepers_ > 0) wake_.notify_all();
}

// Spins, then blocks, until ready() (which reads atomics only).
template <typename Ready>
void BatchPool::wait_until(Ready&& ready) {
  if (spin_until(ready)) return;
  if (active_.load(std::memory_order_acquire) > 0) {
    const auto end = std::chrono::steady_clock::now() + kActiveSpin;
    bool expired = false;
    for (unsigned i = 1; active_.load(std::memory_order_acquire) > 0; ++i) {
      if (ready()) return;
      if (i % 64 == 0) {
        if (std::chrono::steady_clock::now() >= end) {
          expired = true;
          break;
        }
        std::this_thread::yield();
      }
      pause();
    }
    // The last active thread has just ended its item or run_one; what its thread does next (the
    // next batch, another run_one, or ending the pool, whose join then need not wake a blocked
    // thread) usually follows within microseconds.
    if (!expired && spin_until(ready)) return;
    if (ready()) return;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  ++sleepers_;
  wake_.wait(lock, ready);
  --sleepers_;
}

// Claims and computes one item of the current batch; false if none is left.
bool BatchPool::claim_item(int worker) {
  std::uint64_t c = claims_.load(std::memory_order_acquire);
  do {
    if ((c & kLow) >= (c >> 32)) return false;
  } while (!claims_.compare_exchange_weak(c, c + 1, std::memory_order_acq_rel, std::memory_order_acquire));
  const std::size_t i = static_cast<std::size_t>(c & kLow);
  {
    CurrentPool scope(this);
    Active busy(active_);
    (*task_)(worker, i);
  }
  if (left_.fetch_sub(1, std::memory_order_acq_rel) == 1) notify();
  return true;
}

void BatchPool::run_part(Job& job, std::size_t i) {
  if (!job.failed.load(std::memory_order_acquire)) {
    try {
      (*job.part)(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!job.error || i < job.error_index) {
        job.error = std::current_exception();
        job.error_index = i;
      }
      job.failed.store(true, std::memory_order_release);
    }
  }
  if (job.left.fetch_sub(1, std::memory_order_acq_rel) == 1) notify();
}

// Takes parts of the oldest open job until none is left to claim; false if no job was open.
bool BatchPool::help() {
  if (open_jobs_.load(std::memory_order_acquire) == 0) return false;
  std::shared_ptr<Job> job;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (jobs_.empty()) return false;
    job = jobs_.front();
  }
  {
    CurrentPool scope(this);
    for (std::size_t i = job->next.fetch_add(1); i < job->count; i = job->next.fetch_add(1)) run_part(*job, i);
  }
  withdraw(job.get());  // every part is claimed: no other thread need look at it
  return true;
}

void BatchPool::withdraw(const Job* job) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = std::find_if(jobs_.begin(), jobs_.end(), [&](const std::shared_ptr<Job>& j) { return j.get() == job; });
  if (it == jobs_.end()) return;
  jobs_.erase(it);
  open_jobs_.store(static_cast<int>(jobs_.size()), std::memory_order_release);
}

// The owner's side of run_parts: offers the job, claims parts itself, waits for the parts that
// other threads took.
void BatchPool::share(const std::shared_ptr<Job>& job) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    jobs_.push_back(job);
    open_jobs_.store(static_cast<int>(jobs_.size()), std::memory_order_release);
    if (sleepers_ > 0) wake_.notify_all();
  }
  for (std::size_t i = job->next.fetch_add(1); i < job->count; i = job->next.fetch_add(1)) run_part(*job, i);
  withdraw(job.get());
  wait_until([&] { return job->left.load(std::memory_order_acquire) == 0; });
  if (job->error) std::rethrow_exception(job->error);
}

void BatchPool::work(int worker) {
  for (;;) {
    const std::uint64_t run_ones = run_ones_.load(std::memory_order_acquire);
    if (help() || claim_item(worker)) continue;  // offered parts before new items
    if (stop_.load()) break;
    wait_until([&] {
      const std::uint64_t c = claims_.load(std::memory_order_acquire);
      return stop_.load() || open_jobs_.load(std::memory_order_acquire) > 0 || (c & kLow) < (c >> 32) ||
             run_ones_.load(std::memory_order_acquire) != run_ones;
    });
  }
  if (account_) account_->add(thread_cpu_seconds());  // this thread's whole life
}

void BatchPool::run(std::size_t count, const std::function<void(int, std::size_t)>& task) {
  if (threads_.empty() || count < 2) {
    CurrentPool scope(nullptr);  // one thread: run_parts runs its parts in turn
    for (std::size_t i = 0; i < count; ++i) task(0, i);
    return;
  }
  if (count > kMaxItems) {  // more than claims_ can hold: in slices
    for (std::size_t first = 0; first < count; first += kMaxItems)
      run(std::min(kMaxItems, count - first), [&](int worker, std::size_t i) { task(worker, first + i); });
    return;
  }
  task_ = &task;
  left_.store(count, std::memory_order_relaxed);
  claims_.store(static_cast<std::uint64_t>(count) << 32, std::memory_order_release);
  notify();
  for (;;) {
    if (help() || claim_item(0)) continue;
    if (left_.load(std::memory_order_acquire) == 0) break;
    wait_until([&] { return left_.load(std::memory_order_acquire) == 0 || open_jobs_.load(std::memory_order_acquire) > 0; });
  }
}

void BatchPool::run_one(const std::function<void()>& f) {
  CurrentPool scope(this);
  Active busy(active_);
  // A blocked thread wakes now and polls while f runs (wait_until): the parts f offers then find
  // it running instead of waiting for its wake-up (tens to hundreds of microseconds).
  if (!threads_.empty()) {
    run_ones_.fetch_add(1, std::memory_order_acq_rel);
    notify();
  }
  f();
}

double BatchPool::cpu_seconds() const {
  double total = 0.0;
  for (const std::thread& t : threads_) {
    clockid_t id{};
    timespec ts{};
    // const_cast: native_handle() is not const, reading the clock does not change the thread.
    if (pthread_getcpuclockid(const_cast<std::thread&>(t).native_handle(), &id) == 0 && clock_gettime(id, &ts) == 0)
      total += static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
  return total;
}

void run_parts(std::size_t count, const std::function<void(std::size_t)>& part) {
  if (count < 2 || !parts_may_share()) {
    for (std::size_t i = 0; i < count; ++i) part(i);
    return;
  }
  auto job = std::make_shared<BatchPool::Job>();
  job->part = &part;
  job->count = count;
  job->left.store(count, std::memory_order_relaxed);
  current_pool->share(job);
}

void run_every_part(std::size_t count, const std::function<void(std::size_t)>& part,
                    const std::vector<std::size_t>& raise_order) {
  std::vector<std::exception_ptr> failed(count);
  run_parts(count, [&](std::size_t k) {
    try {
      part(k);
    } catch (...) {
      failed[k] = std::current_exception();
    }
  });
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t k = raise_order.empty() ? i : raise_order[i];
    if (failed[k]) std::rethrow_exception(failed[k]);
  }
}

bool parts_may_share() { return current_pool != nullptr && current_pool->workers() > 1; }

}  // namespace receptune
