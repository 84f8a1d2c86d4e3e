#pragma once
// `mpirun -np K receptune bench SUITE`: rank r runs pending runs r, r + K, r + 2K, ...
// and sends each finished record to rank 0, which writes runs.jsonl exactly as a threaded run
// does. Only the main thread of each rank calls MPI (MPI_THREAD_FUNNELED); worker threads hand
// their records over through a queue. The MPI calls live in the module receptune_bench_mpi,
// opened only when the process was started by an MPI launcher: any other process does not load
// MPI. Built without MPI, or not started by an MPI launcher, this is a single rank and MPI is
// never initialised.
#include <string>
#include <vector>

namespace receptune::bench {

namespace detail {
class MpiBackend;
}

class MpiSession {
 public:
  MpiSession();
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

  bool active() const { return active_; }
  int rank() const { return rank_; }
  int size() const { return size_; }

  /// True on every rank iff `ok` is true on every rank.
  bool all_ok(bool ok) const;
  /// Rank 0's `values` (indices of the runs to do) to every rank, or rank 0's `abort = true`
  /// (it failed before the runs; the others then stop too).
  void broadcast(std::vector<long>& values, bool& abort) const;
  /// Rank > 0: one record to rank 0; then done() once when this rank has finished.
  void send_record(const std::string& line) const;
  void send_done() const;
  enum class Message { None, Record, Done };
  /// Rank 0: the next waiting message, if any (non-blocking).
  Message poll(std::string& record) const;
  /// Terminates every rank (fatal error on one of them).
  [[noreturn]] void abort(int code) const;

 private:
  detail::MpiBackend* mpi_ = nullptr;  ///< the module's (active_ only)
  bool active_ = false;
  int rank_ = 0, size_ = 1;
};

/// "with MPI", "without MPI", or, built with MPI but its module missing beside libreceptune.so,
/// a sentence naming the missing file (what `bench --help` says of this installation).
std::string mpi_build_description();

}  // namespace receptune::bench
