#include <receptune/bench/mpi.hpp>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <receptune/error.hpp>
#include <receptune/plugin_loader.hpp>

#include "mpi_backend.hpp"

namespace receptune::bench {

namespace {
constexpr int kTagRecord = 1;
constexpr int kTagDone = 2;

// Started by mpirun/mpiexec (Open MPI, MPICH/Hydra, PMIx)? A plain `receptune bench` must not
// initialise MPI (a singleton start is slow and may print warnings in containers), nor load it.
bool launched_by_mpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(v)) return true;
  return false;
}
}  // namespace

#ifdef RECEPTUNE_BENCH_MPI_MODULE
std::string mpi_build_description() {
  const std::string path = builtin_module_path(RECEPTUNE_BENCH_MPI_MODULE);
  std::error_code ec;
  if (std::filesystem::is_regular_file(path, ec)) return "with MPI";
  return "with MPI, but its module " + path + " is missing (reinstall receptune; runs without mpirun work)";
}
#else
std::string mpi_build_description() { return "without MPI"; }
#endif

MpiSession::MpiSession() {
#ifdef RECEPTUNE_BENCH_MPI_MODULE
  if (!launched_by_mpi()) return;
  using Entry = detail::MpiBackend* (*)();
  mpi_ = reinterpret_cast<Entry>(builtin_module_symbol(RECEPTUNE_BENCH_MPI_MODULE, "receptune_mpi_backend"))();
  mpi_->init(rank_, size_);
  active_ = true;
#else
  (void)launched_by_mpi;
#endif
}

MpiSession::~MpiSession() {
  if (active_) mpi_->finalize();
}

bool MpiSession::all_ok(bool ok) const { return active_ ? mpi_->all_ok(ok) : ok; }

void MpiSession::broadcast(std::vector<long>& values, bool& abort) const {
  if (active_) mpi_->broadcast(values, abort);
}

void MpiSession::send_record(const std::string& line) const {
  if (active_) mpi_->send(line, kTagRecord);
}

void MpiSession::send_done() const {
  if (active_) mpi_->send(std::string(), kTagDone);
}

MpiSession::Message MpiSession::poll(std::string& record) const {
  if (!active_) return Message::None;
  const int tag = mpi_->poll(record);
  return tag < 0 ? Message::None : tag == kTagDone ? Message::Done : Message::Record;
}

void MpiSession::abort(int code) const {
  if (active_) mpi_->abort(code);
  std::exit(code);
}

}  // namespace receptune::bench
