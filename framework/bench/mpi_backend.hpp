#pragma once
// What MpiSession (receptune/bench/mpi.hpp) needs of MPI. Implemented by the module
// receptune_bench_mpi (mpi_module.cpp), the only code that links the MPI library: it is opened
// only by a bench started by an MPI launcher, so that no other process (a design, a plain bench,
// the Python module) loads MPI and its libraries (Open MPI: libmpi, libopen-pal, libopen-rte,
// hwloc, libevent, ...) at start-up.
#include <string>
#include <vector>

namespace receptune::bench::detail {

class MpiBackend {
 public:
  virtual ~MpiBackend() = default;
  /// MPI_Init_thread (MPI_THREAD_FUNNELED), rank and size of MPI_COMM_WORLD. Throws Error.
  virtual void init(int& rank, int& size) = 0;
  virtual void finalize() = 0;
  virtual bool all_ok(bool ok) = 0;
  /// Rank 0's values (or its abort) to every rank.
  virtual void broadcast(std::vector<long>& values, bool& abort) = 0;
  /// A message with tag `tag` to rank 0.
  virtual void send(const std::string& text, int tag) = 0;
  /// The next waiting message: its tag, or -1 when none waits (non-blocking).
  virtual int poll(std::string& text) = 0;
  virtual void abort(int code) = 0;
};

}  // namespace receptune::bench::detail

/// The module's entry point: its backend (one per process, never freed).
extern "C" receptune::bench::detail::MpiBackend* receptune_mpi_backend();
