#pragma once
// Provenance and integrity of bench records (docs/bench.md "Records").
//
// Every record carries `config` (what determines the run: the problem file's SHA-256, the cell,
// controller, formulation, the optimizer and every one of its options with defaults filled in,
// the design options - budget, time limit, seeding, Ms, scenario, ... -, the restart policy and
// the seed), `config_hash` = SHA-256 of config's compact JSON text, and how it was made:
// receptune_version, git_commit (read at build time), host, threads, cpu_seconds (CPU time of the
// run: the thread that ran it plus the gate's worker threads, receptune/cpu_time.hpp) and
// wall_seconds. `--resume` and `--summarize` compare them and refuse,
// with one line naming the first difference, records that disagree with the suite or each other.
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace receptune::bench {

/// Set at build time (framework/bench/build_info.cmake).
const char* receptune_version();
const char* git_commit();
/// This machine's host name ("unknown" if it has none).
std::string host_name();

/// SHA-256 of `data` as 64 lower-case hex digits (FIPS 180-4).
std::string sha256_hex(const std::string& data);

/// The first place where two JSON values differ, as "path: A vs B" ("" when equal); object keys
/// are compared in order, arrays element by element.
std::string first_difference(const nlohmann::json& a, const nlohmann::json& b, const std::string& path = "");

/// Checks that records may be summarised together: each record's config_hash matches its
/// config; every record of one cell has the same config apart from the seed; all records share
/// the budget, time limit, restart policy, receptune version and git commit; no run (cell + seed)
/// appears twice. `origins[i]` names where records[i] came from (a folder), for the message.
/// Throws Error with one line naming the first difference.
void check_records_agree(const std::vector<nlohmann::json>& records, const std::vector<std::string>& origins);

}  // namespace receptune::bench
