#pragma once
// runs.jsonl: one JSON record per finished run (receptune/bench/runner.hpp says what a record
// holds), appended as runs finish, read back by --resume and --summarize.
//
// Reading is bounded: runs.jsonl must be a regular file (a symlink to one is fine; a device,
// FIFO or folder is refused before anything is read), at most kMaxRecordFileBytes long, and no
// record line longer than kMaxRecordLineBytes. A writer holds an advisory lock (flock) on the
// file for as long as it is open, so a second bench on the same folder refuses at once instead
// of running every pending run a second time.
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace receptune::bench {

constexpr std::uintmax_t kMaxRecordFileBytes = std::uintmax_t{1} << 30;  // 1 GiB
constexpr std::uintmax_t kMaxRecordLineBytes = std::uintmax_t{64} << 20;  // 64 MiB

/// Key of a record in runs.jsonl (cell id + seed), "" when the record has neither.
std::string record_key(const nlohmann::json& record);

struct RecordFile {
  std::vector<nlohmann::json> records;
  std::uintmax_t valid_bytes = 0;  ///< length of the prefix made of complete, parsable lines
  bool truncated_tail = false;     ///< the last record was cut (a bench killed while writing)
};
/// Reads runs.jsonl. A last record that is cut off or does not parse (followed by nothing but
/// blank lines) is dropped (truncated_tail); any other bad line is an Error naming its line
/// number. A missing file gives no records; a file that is not regular, or too long, is an Error.
RecordFile read_records(const std::string& path);

/// Appends records to runs.jsonl, one line each, written at once; safe from several threads.
/// Opening takes the exclusive advisory lock, creating the file if needed, and reads what the
/// file already holds (existing()); a second writer on the same file throws Error.
class RecordWriter {
 public:
  explicit RecordWriter(const std::string& path);
  ~RecordWriter();
  RecordWriter(const RecordWriter&) = delete;
  RecordWriter& operator=(const RecordWriter&) = delete;
  /// The records the file held when it was opened (under the lock).
  const RecordFile& existing() const { return existing_; }
  /// Cuts the file to its complete records (drops a truncated tail) before the first write.
  void drop_truncated_tail();
  void write(const std::string& json_line);

 private:
  std::mutex mutex_;
  int fd_ = -1;
  std::string path_;
  RecordFile existing_;
};

}  // namespace receptune::bench
