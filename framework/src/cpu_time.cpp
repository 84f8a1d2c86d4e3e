#include <receptune/cpu_time.hpp>

#include <time.h>

#include <cmath>

namespace receptune {

namespace {
thread_local CpuAccount* installed = nullptr;
}

double thread_cpu_seconds() {
  timespec ts{};
  if (::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0) return 0.0;
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void CpuAccount::add(double seconds) {
  if (seconds > 0.0 && std::isfinite(seconds)) nanoseconds_ += static_cast<std::int64_t>(std::llround(seconds * 1e9));
}

double CpuAccount::seconds() const { return 1e-9 * static_cast<double>(nanoseconds_.load()); }

CpuAccount* current_cpu_account() { return installed; }

ScopedCpuAccount::ScopedCpuAccount(CpuAccount& account) : previous_(installed) { installed = &account; }

ScopedCpuAccount::~ScopedCpuAccount() { installed = previous_; }

}  // namespace receptune
