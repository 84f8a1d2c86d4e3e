#include <receptune/bench/mpi.hpp>

#include <cstdlib>

#include <receptune/error.hpp>

#ifdef RECEPTUNE_HAVE_MPI
#include <mpi.h>
#endif

namespace receptune::bench {

#ifdef RECEPTUNE_HAVE_MPI

// Every call goes through the PMPI_ names (the MPI profiling interface, same functions): the
// sequential MUMPS that Ipopt links exports dummy MPI_Init / MPI_Comm_rank / MPI_Finalize, and
// the dynamic linker may bind the plain names to those (every rank would then be rank 0).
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
  if (PMPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
    throw Error("MPI initialisation failed");
  if (provided < MPI_THREAD_FUNNELED) {
    PMPI_Finalize();
    throw Error("the MPI library does not support threads (MPI_THREAD_FUNNELED)");
  }
  active_ = true;
  PMPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  PMPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiSession::~MpiSession() {
  if (active_) PMPI_Finalize();
}

bool MpiSession::all_ok(bool ok) const {
  if (!active_) return ok;
  int mine = ok ? 1 : 0, all = 0;
  PMPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  return all == 1;
}

void MpiSession::broadcast(std::vector<long>& values, bool& abort) const {
  if (!active_) return;
  long n = abort ? -1 : static_cast<long>(values.size());
  PMPI_Bcast(&n, 1, MPI_LONG, 0, MPI_COMM_WORLD);
  abort = n < 0;
  if (abort) return;
  values.resize(static_cast<size_t>(n));
  if (n > 0) PMPI_Bcast(values.data(), static_cast<int>(n), MPI_LONG, 0, MPI_COMM_WORLD);
}

void MpiSession::send_record(const std::string& line) const {
  PMPI_Send(line.data(), static_cast<int>(line.size()), MPI_CHAR, 0, kTagRecord, MPI_COMM_WORLD);
}

void MpiSession::send_done() const { PMPI_Send(nullptr, 0, MPI_CHAR, 0, kTagDone, MPI_COMM_WORLD); }

MpiSession::Message MpiSession::poll(std::string& record) const {
  int flag = 0;
  MPI_Status st;
  PMPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
  if (!flag) return Message::None;
  int count = 0;
  PMPI_Get_count(&st, MPI_CHAR, &count);
  record.assign(static_cast<size_t>(count), '\0');
  PMPI_Recv(count ? &record[0] : nullptr, count, MPI_CHAR, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  return st.MPI_TAG == kTagDone ? Message::Done : Message::Record;
}

void MpiSession::abort(int code) const {
  PMPI_Abort(MPI_COMM_WORLD, code);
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

}  // namespace receptune::bench
