#include "batch_pool.hpp"

#include <pthread.h>
#include <algorithm>
#include <chrono>
#include <ctime>
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace receptune {

namespace {

// How long a thread with nothing to do polls before it blocks on a condition variable.
constexpr std::chrono::microseconds kSpin(50);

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

// The pool whose batch item this thread is computing (run_both offers its second part there).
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

}  // namespace

BatchPool::BatchPool(int workers) : account_(current_cpu_account()) {
  for (int w = 1; w < workers; ++w) threads_.emplace_back([this, w] { work(w); });
}

BatchPool::~BatchPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (std::thread& t : threads_) t.join();
}

// Takes the first open offer and runs it (lock held on entry and on return); false if none.
bool BatchPool::help_one(std::unique_lock<std::mutex>& lock) {
  if (offers_.empty()) return false;
  Offer* o = offers_.front();
  offers_.erase(offers_.begin());
  --open_offers_;
  o->taken = true;
  lock.unlock();
  try {
    (*o->job)();
  } catch (...) {
    o->error = std::current_exception();
  }
  lock.lock();
  o->done = true;
  taken_done_.notify_all();
  return true;
}

// A thread without items: runs offered parts until no thread computes items any more.
void BatchPool::help() {
  std::unique_lock<std::mutex> lock(help_mutex_);
  if (--active_ == 0) {
    offered_.notify_all();
    return;
  }
  for (;;) {
    if (help_one(lock)) continue;
    if (active_ == 0) return;
    lock.unlock();
    spin_until([&] { return open_offers_.load() > 0 || active_.load() == 0; });
    lock.lock();
    offered_.wait(lock, [&] { return !offers_.empty() || active_ == 0; });
  }
}

void BatchPool::drain(int worker) {
  {
    CurrentPool scope(this);
    for (std::size_t i = next_.fetch_add(1); i < count_; i = next_.fetch_add(1)) {
      (*task_)(worker, i);
      if (open_offers_.load() > 0) {  // a part offered by a longer item comes before new items
        std::unique_lock<std::mutex> lock(help_mutex_);
        help_one(lock);
      }
    }
  }
  help();
}

void BatchPool::fork(const std::function<void()>& first, const std::function<void()>& second) {
  Offer offer;
  offer.job = &second;
  {
    std::lock_guard<std::mutex> lock(help_mutex_);
    offers_.push_back(&offer);
    ++open_offers_;
  }
  offered_.notify_one();
  std::exception_ptr error;
  try {
    first();
  } catch (...) {
    error = std::current_exception();
  }
  bool mine = false;
  {
    std::lock_guard<std::mutex> lock(help_mutex_);
    if (!offer.taken) {
      offers_.erase(std::find(offers_.begin(), offers_.end(), &offer));
      --open_offers_;
      mine = true;
    }
  }
  if (mine) {
    if (!error) second();  // may throw: nothing of the offer is left to wait for
  } else {
    spin_until([&] { return offer.done.load(); });
    std::unique_lock<std::mutex> lock(help_mutex_);
    taken_done_.wait(lock, [&] { return offer.done.load(); });
  }
  if (error) std::rethrow_exception(error);
  if (offer.error) std::rethrow_exception(offer.error);
}

void BatchPool::work(int worker) {
  long seen = 0;
  for (;;) {
    spin_until([&] { return stop_.load() || generation_.load() != seen; });
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) {
        if (account_) account_->add(thread_cpu_seconds());  // this thread's whole life
        return;
      }
      seen = generation_;
    }
    drain(worker);
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (busy_.fetch_sub(1) == 1) finished_.notify_one();
    }
  }
}

void BatchPool::run(std::size_t count, const std::function<void(int, std::size_t)>& task) {
  if (threads_.empty() || count < 2) {
    CurrentPool scope(nullptr);  // one thread: run_both runs its parts in turn
    for (std::size_t i = 0; i < count; ++i) task(0, i);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(help_mutex_);
    active_ = workers();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    task_ = &task;
    count_ = count;
    next_.store(0);
    busy_ = static_cast<int>(threads_.size());
    ++generation_;
  }
  wake_.notify_all();
  drain(0);
  spin_until([&] { return busy_.load() == 0; });
  std::unique_lock<std::mutex> lock(mutex_);
  finished_.wait(lock, [&] { return busy_ == 0; });
  task_ = nullptr;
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

void run_both(const std::function<void()>& first, const std::function<void()>& second) {
  if (!run_both_may_share()) {
    first();
    second();
    return;
  }
  current_pool->fork(first, second);
}

bool run_both_may_share() { return current_pool != nullptr && current_pool->workers() > 1; }

}  // namespace receptune
