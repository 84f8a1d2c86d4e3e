#include "bench_mpi.hpp"

#include <cstdlib>

#include <receptune/error.hpp>

#ifdef RECEPTUNE_HAVE_MPI
#include <mpi.h>
#endif

namespace receptune::cli {

#ifdef RECEPTUNE_HAVE_MPI

namespace {
constexpr int kTagRecord = 1;
constexpr int kTagDone = 2;

// Started by mpirun/mpiexec (Open MPI, MPICH/Hydra, PMIx)? A plain `receptune bench` must not
// initialise MPI (a singleton start is slow and may print warnings in containers).
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v)) return true;
  return false;
}
}  // namespace

bool mpi_available() { return true; }

MpiSession::MpiSession() {
  if (!launched_by_mpi()) return;
  int provided = 0;
  if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
    throw Error("MPI_Init_thread failed");
  if (provided < MPI_THREAD_FUNNELED) {
    MPI_Finalize();
    throw Error("the MPI library does not support threads (MPI_THREAD_FUNNELED)");
  }
  active_ = true;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiSession::~MpiSession() {
  if (active_) MPI_Finalize();
}

bool MpiSession::all_ok(bool ok) const {
  if (!active_) return ok;
  int mine = ok ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  return all == 1;
}

void MpiSession::broadcast(std::vector<long>& values, bool& abort) const {
  if (!active_) return;
  long n = abort ? -1 : static_cast<long>(values.size());
  MPI_Bcast(&n, 1, MPI_LONG, 0, MPI_COMM_WORLD);
  abort = n < 0;
  if (abort) return;
  values.resize(static_cast<size_t>(n));
  if (n > 0) MPI_Bcast(values.data(), static_cast<int>(n), MPI_LONG, 0, MPI_COMM_WORLD);
}

void MpiSession::send_record(const std::string& line) const {
  MPI_Send(line.data(), static_cast<int>(line.size()), MPI_CHAR, 0, kTagRecord, MPI_COMM_WORLD);
}

void MpiSession::send_done() const { MPI_Send(nullptr, 0, MPI_CHAR, 0, kTagDone, MPI_COMM_WORLD); }

MpiSession::Message MpiSession::poll(std::string& record) const {
  int flag = 0;
  MPI_Status st;
  MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
  if (!flag) return Message::None;
  int count = 0;
  MPI_Get_count(&st, MPI_CHAR, &count);
  record.assign(static_cast<size_t>(count), '\0');
  MPI_Recv(count ? &record[0] : nullptr, count, MPI_CHAR, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return st.MPI_TAG == kTagDone ? Message::Done : Message::Record;
}

void MpiSession::abort(int code) const {
  MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

#else  // single process, no MPI

bool mpi_available() { return false; }
MpiSession::MpiSession() = default;
MpiSession::~MpiSession() = default;
bool MpiSession::all_ok(bool ok) const { return ok; }
void MpiSession::broadcast(std::vector<long>&, bool&) const {}
void MpiSession::send_record(const std::string&) const {}
void MpiSession::send_done() const {}
MpiSession::Message MpiSession::poll(std::string&) const { return Message::None; }
void MpiSession::abort(int code) const { std::exit(code); }

#endif

}  // namespace receptune::cli
