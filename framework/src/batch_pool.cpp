#include "batch_pool.hpp"

#include <pthread.h>
#include <ctime>

namespace receptune {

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

void BatchPool::drain(int worker) {
  for (std::size_t i = next_.fetch_add(1); i < count_; i = next_.fetch_add(1)) (*task_)(worker, i);
}

void BatchPool::work(int worker) {
  long seen = 0;
  for (;;) {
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
      if (--busy_ == 0) finished_.notify_one();
    }
  }
}

void BatchPool::run(std::size_t count, const std::function<void(int, std::size_t)>& task) {
  if (threads_.empty() || count < 2) {
    for (std::size_t i = 0; i < count; ++i) task(0, i);
    return;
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

}  // namespace receptune
