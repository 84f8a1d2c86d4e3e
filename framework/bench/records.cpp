#include <receptune/bench/records.hpp>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <receptune/bench/suite.hpp>
#include <receptune/error.hpp>

namespace receptune::bench {

std::string record_key(const nlohmann::json& r) {
  if (!r.is_object() || !r.contains("cell") || !r["cell"].is_string() || !r.contains("seed") ||
      !r["seed"].is_number_unsigned())
    return "";
  return run_key(r["cell"].get<std::string>(), r["seed"].get<std::uint64_t>());
}

namespace {

/// Opens `path` without blocking on a FIFO and checks that it is a regular file; -1 when it
/// does not exist (and `create` is false).
int open_regular(const std::string& path, bool create) {
  const int fd = ::open(path.c_str(), (create ? O_RDWR | O_CREAT : O_RDONLY) | O_NONBLOCK | O_CLOEXEC, 0644);
  if (fd < 0) {
    if (errno == ENOENT && !create) return -1;
    throw Error("cannot open '" + path + "': " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw Error("'" + path + "' is not a regular file (a bench record file must be one)");
  }
  if (static_cast<std::uintmax_t>(st.st_size) > kMaxRecordFileBytes) {
    ::close(fd);
    throw Error("'" + path + "' is larger than the 1 GiB a bench record file may be");
  }
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  return fd;
}

/// The whole file from offset 0, at most kMaxRecordFileBytes (it may grow while being read).
std::string read_bounded(int fd, const std::string& path) {
  std::string all;
  char buf[1 << 16];
  for (off_t at = 0;;) {
    const ssize_t n = ::pread(fd, buf, sizeof buf, at);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw Error("cannot read '" + path + "': " + std::strerror(errno));
    }
    if (n == 0) break;
    all.append(buf, static_cast<size_t>(n));
    at += n;
    if (all.size() > kMaxRecordFileBytes) throw Error("'" + path + "' is larger than the 1 GiB a bench record file may be");
  }
  return all;
}

RecordFile parse_records(const std::string& all, const std::string& path) {
  RecordFile rf;
  size_t pos = 0, line_no = 0;
  while (pos < all.size()) {
    ++line_no;
    const size_t nl = all.find('\n', pos);
    const bool complete = nl != std::string::npos;
    const size_t len = (complete ? nl : all.size()) - pos;
    const size_t next = complete ? nl + 1 : all.size();
    if (len > kMaxRecordLineBytes)
      throw Error(path + ":" + std::to_string(line_no) + ": a line longer than 64 MiB is not a bench record");
    const std::string line = all.substr(pos, len);
    if (line.find_first_not_of(" \t\r") == std::string::npos) {
      if (complete) rf.valid_bytes = next;
      pos = next;
      continue;
    }
    nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    const bool ok = complete && !j.is_discarded() && !record_key(j).empty();
    if (!ok) {
      // The last record (nothing but blank lines after it) cut off by a kill: drop it, the run
      // is redone.
      if (all.find_first_not_of(" \t\r\n", next) == std::string::npos) {
        rf.truncated_tail = true;
        break;
      }
      throw Error(path + ":" + std::to_string(line_no) + ": not a bench record (corrupt line in the middle of the file)");
    }
    rf.records.push_back(std::move(j));
    rf.valid_bytes = next;
    pos = next;
  }
  return rf;
}

}  // namespace

RecordFile read_records(const std::string& path) {
  const int fd = open_regular(path, false);
  if (fd < 0) return {};
  try {
    const std::string all = read_bounded(fd, path);
    ::close(fd);
    return parse_records(all, path);
  } catch (...) {
    ::close(fd);
    throw;
  }
}

RecordWriter::RecordWriter(const std::string& path) : path_(path) {
  fd_ = open_regular(path, true);
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    if (e == EWOULDBLOCK)
      throw Error("another bench is writing '" + path + "' (it holds the file's lock): wait for it to finish, or use another --out");
    throw Error("cannot lock '" + path + "': " + std::strerror(e));
  }
  try {
    existing_ = parse_records(read_bounded(fd_, path), path);
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
}

RecordWriter::~RecordWriter() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock
}

void RecordWriter::drop_truncated_tail() {
  std::lock_guard<std::mutex> lock(mutex_);
  struct stat st {};
  if (::fstat(fd_, &st) == 0 && static_cast<std::uintmax_t>(st.st_size) != existing_.valid_bytes &&
      ::ftruncate(fd_, static_cast<off_t>(existing_.valid_bytes)) != 0)
    throw Error("cannot cut '" + path_ + "' to its complete records: " + std::strerror(errno));
}

void RecordWriter::write(const std::string& json_line) {
  std::lock_guard<std::mutex> lock(mutex_);
  // The whole line at the end of the file in as few writes as the kernel allows: a kill leaves at
  // most one partial last line.
  const std::string line = json_line + "\n";
  if (::lseek(fd_, 0, SEEK_END) < 0) throw Error("cannot write to '" + path_ + "': " + std::strerror(errno));
  for (size_t done = 0; done < line.size();) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error("cannot write to '" + path_ + "': " + std::strerror(errno));
    done += static_cast<size_t>(n);
  }
}

}  // namespace receptune::bench
