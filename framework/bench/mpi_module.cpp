// The module receptune_bench_mpi: MpiSession's MPI calls (mpi_backend.hpp), opened by a bench
// started by an MPI launcher (mpi.cpp).
#include "mpi_backend.hpp"

#include <dlfcn.h>
#include <mpi.h>

#include <receptune/error.hpp>

namespace receptune::bench::detail {

namespace {

// Every call goes through the PMPI_ names (the MPI profiling interface, same functions): the
// sequential MUMPS that Ipopt links exports dummy MPI_Init / MPI_Comm_rank / MPI_Finalize, and
// the dynamic linker may bind the plain names to those (every rank would then be rank 0).
class Backend final : public MpiBackend {
 public:
  void init(int& rank, int& size) override {
    // This module is opened with RTLD_LOCAL; MPI libraries that open their own components
    // (Open MPI's MCA plugins) expect their symbols in the global scope: make the MPI library
    // that provides PMPI_Init global before it starts.
    Dl_info info;
    if (dladdr(reinterpret_cast<void*>(&PMPI_Init_thread), &info) && info.dli_fname)
      dlopen(info.dli_fname, RTLD_NOW | RTLD_GLOBAL | RTLD_NOLOAD);
    int provided = 0;
    if (PMPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
      throw Error("MPI initialisation failed");
    if (provided < MPI_THREAD_FUNNELED) {
      PMPI_Finalize();
      throw Error("the MPI library does not support threads (MPI_THREAD_FUNNELED)");
    }
    PMPI_Comm_rank(MPI_COMM_WORLD, &rank);
    PMPI_Comm_size(MPI_COMM_WORLD, &size);
  }

  void finalize() override { PMPI_Finalize(); }

  bool all_ok(bool ok) override {
    int mine = ok ? 1 : 0, all = 0;
    PMPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    return all == 1;
  }

  void broadcast(std::vector<long>& values, bool& abort) override {
    long n = abort ? -1 : static_cast<long>(values.size());
    PMPI_Bcast(&n, 1, MPI_LONG, 0, MPI_COMM_WORLD);
    abort = n < 0;
    if (abort) return;
    values.resize(static_cast<size_t>(n));
    if (n > 0) PMPI_Bcast(values.data(), static_cast<int>(n), MPI_LONG, 0, MPI_COMM_WORLD);
  }

  void send(const std::string& text, int tag) override {
    PMPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, 0, tag, MPI_COMM_WORLD);
  }

  int poll(std::string& text) override {
    int flag = 0;
    MPI_Status st;
    PMPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
    if (!flag) return -1;
    int count = 0;
    PMPI_Get_count(&st, MPI_CHAR, &count);
    text.assign(static_cast<size_t>(count), '\0');
    PMPI_Recv(count ? &text[0] : nullptr, count, MPI_CHAR, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD,
              MPI_STATUS_IGNORE);
    return st.MPI_TAG;
  }

  void abort(int code) override { PMPI_Abort(MPI_COMM_WORLD, code); }
};

}  // namespace

}  // namespace receptune::bench::detail

extern "C" __attribute__((visibility("default"))) receptune::bench::detail::MpiBackend* receptune_mpi_backend() {
  static receptune::bench::detail::Backend backend;
  return &backend;
}
