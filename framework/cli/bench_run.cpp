#include "bench_run.hpp"

#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "bench_text.hpp"
#include <receptune/design.hpp>
#include <receptune/registry.hpp>

namespace receptune::cli {

const std::vector<std::string>& timing_fields() {
  static const std::vector<std::string> f = {"wall_time_s", "search_wall_time_s", "run_wall_time_s", "finished_at"};
  return f;
}

namespace {

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

nlohmann::json text_json(const DesignText& t) {
  nlohmann::json opts = nlohmann::json::array();
  for (const auto& [k, v] : t.optimizer_options) opts.push_back({k, v});
  return {{"values", t.values}, {"optimizer_options", opts}};
}

}  // namespace

nlohmann::json execute_run(const Suite& suite, const BenchCell& cell, std::uint64_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  nlohmann::json j;
  DesignText text;
  try {
    const Problem problem = load_problem(cell.problem);
    std::shared_ptr<const Controller> controller(controller_registry().create(cell.controller));
    auto loop = std::make_shared<Loop>(problem.plant, controller, problem.delay);
    text = run_design_text(problem, suite, cell, seed);
    const DesignSpec spec = make_design_spec(problem, *loop, text);
    const DesignOutcome out = run_design(problem, loop, spec);
    j = design_json(problem, *loop, spec, out);
    j["search_wall_time_s"] = out.search.wall_time_s;
    j["alpha"] = spec.formulation.alpha;
    j["tangency_tol"] = spec.formulation.tangency_tol;
  } catch (const std::exception& e) {
    j = nlohmann::json::object();
    j["problem"] = cell.problem_name;
    j["controller"] = cell.controller;
    j["optimizer"] = cell.optimizer.name;
    j["seed"] = seed;
    j["success"] = false;
    j["error"] = one_line(e.what());
    j["failure"] = "error: " + one_line(e.what());
  }
  j["suite"] = suite.name;
  j["cell"] = cell.id;
  j["formulation_label"] = cell.formulation;
  j["optimizer_label"] = cell.optimizer.label;
  j["problem_ref"] = cell.problem;
  j["design_text"] = text_json(text);
  j["run_wall_time_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  j["finished_at"] = utc_now();
  return j;
}

std::string record_key(const nlohmann::json& r) {
  if (!r.is_object() || !r.contains("cell") || !r["cell"].is_string() || !r.contains("seed") ||
      !r["seed"].is_number_unsigned())
    return "";
  return run_key(r["cell"].get<std::string>(), r["seed"].get<std::uint64_t>());
}

RecordFile read_records(const std::string& path) {
  RecordFile rf;
  std::ifstream f(path, std::ios::binary);
  if (!f) return rf;
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string all = ss.str();
  size_t pos = 0, line_no = 0;
  while (pos < all.size()) {
    ++line_no;
    const size_t nl = all.find('\n', pos);
    const bool complete = nl != std::string::npos;
    const std::string line = all.substr(pos, complete ? nl - pos : std::string::npos);
    const size_t next = complete ? nl + 1 : all.size();
    const bool last = next >= all.size();
    if (line.find_first_not_of(" \t\r") == std::string::npos) {
      if (complete) rf.valid_bytes = next;
      pos = next;
      continue;
    }
    nlohmann::json j = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    const bool ok = complete && !j.is_discarded() && !record_key(j).empty();
    if (!ok) {
      if (last) {  // cut off by a kill: drop it, the run is redone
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

RecordWriter::RecordWriter(const std::string& path, std::uintmax_t keep_bytes) : path_(path) {
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && std::filesystem::file_size(path, ec) != keep_bytes) {
    std::filesystem::resize_file(path, keep_bytes, ec);
    if (ec) throw Error("cannot cut '" + path + "' to its complete records: " + ec.message());
  }
  file_ = std::fopen(path.c_str(), "ab");
  if (!file_) throw Error("cannot open '" + path + "' for writing");
}

RecordWriter::~RecordWriter() {
  if (file_) std::fclose(file_);
}

void RecordWriter::write(const std::string& json_line) {
  std::lock_guard<std::mutex> lock(mutex_);
  // One fwrite of the whole line, then flush: a kill leaves at most one partial last line.
  const std::string line = json_line + "\n";
  if (std::fwrite(line.data(), 1, line.size(), file_) != line.size() || std::fflush(file_) != 0)
    throw Error("cannot write to '" + path_ + "'");
}

}  // namespace receptune::cli
