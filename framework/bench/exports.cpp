#include <receptune/bench/exports.hpp>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <receptune/bench/records.hpp>
#include <receptune/bench/text.hpp>
#include <receptune/error.hpp>

#include "summary_data.hpp"

namespace receptune::bench {

namespace {
// formulation.hpp: any infeasible point has penalised fitness >= 1e6.
constexpr double kFeasibleBelow = 1e6;

}  // namespace

std::string write_improvements_csv(const std::vector<nlohmann::json>& records, const std::string& dir) {
  std::map<std::string, const nlohmann::json*> by_key;
  for (const auto& r : records)
    if (const std::string k = record_key(r); !k.empty()) by_key.emplace(k, &r);
  const std::string path = (std::filesystem::path(dir) / "improvements.csv").string();
  std::ofstream f(path, std::ios::binary);
  if (!f) throw Error("cannot write '" + path + "'");
  f << "cell,problem,controller,formulation,optimizer,seed,evaluation,best_f,feasible,verified\n";
  for (const auto& [key, r] : by_key) {
    (void)key;
    const std::string head = csv_field(r->value("cell", "")) + "," + csv_field(r->value("problem", "")) + "," +
                             csv_field(r->value("controller", "")) + "," + csv_field(r->value("formulation_label", "")) +
                             "," + csv_field(r->value("optimizer_label", "")) + "," + r->at("seed").dump() + ",";
    const std::string verified = r->value("success", false) ? "true" : "false";
    auto h = r->find("history");
    if (h == r->end() || !h->is_array()) continue;
    for (const auto& p : *h) {
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number()) continue;
      const double e = p[0].get<double>(), v = p[1].get<double>();
      f << head << exact_number_text(e) << "," << exact_number_text(v) << "," << (v < kFeasibleBelow ? "true" : "false")
        << "," << verified << "\n";
    }
  }
  if (!f) throw Error("cannot write '" + path + "'");
  return path;
}

namespace detail {

namespace {

/// A value of the .info file's key = value line: no comma, quote, '=' or line break (IOHanalyzer
/// splits the line at commas and the first '=', and strips quotes).
std::string info_value(std::string s) {
  for (char& ch : s)
    if (ch == ',' || ch == '\'' || ch == '"' || ch == '=' || ch == '\n' || ch == '\r' || ch == '|' || ch == ':')
      ch = '_';
  return s;
}

/// One run's block of the target-based .dat file (two-column format): the separation line, one
/// line per improvement of the best-so-far value, and - when the last improvement came earlier -
/// a last line at the run's final evaluation (so that a run that misses a target counts all its
/// evaluations in IOHanalyzer's ERT).
std::string dat_block(const RunData& r) {
  std::ostringstream t;
  t << "\"function evaluation\" \"best-so-far f(x)\"\n";
  for (const auto& [e, f] : r.history) t << static_cast<long long>(e) << " " << exact_number_text(f) << "\n";
  const long long last = static_cast<long long>(r.evaluations);
  if (last > static_cast<long long>(r.history.back().first))
    t << last << " " << exact_number_text(r.history.back().second) << "\n";
  return t.str();
}

}  // namespace

std::vector<std::string> write_iohprofiler(const std::vector<CellData>& cells, const std::string& suite,
                                           const std::string& dir) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(dir) / "iohprofiler";
  std::error_code ec;
  fs::remove_all(root, ec);  // rebuilt from the records every time, like every summary file
  std::vector<std::string> files;
  auto write = [&](const fs::path& p, const std::string& text) {
    std::ofstream f(p, std::ios::binary);
    if (!f || !(f << text)) throw Error("cannot write '" + p.string() + "'");
    files.push_back(p.string());
  };
  for (size_t id = 0; id < cells.size(); ++id) {
    const CellData& c = cells[id];
    const std::string fname = safe_file_part(c.problem + "_" + c.controller + "_" + c.formulation);
    const std::string fid = std::to_string(id + 1);
    for (const auto& [optimizer, runs] : c.runs) {
      // One three-line entry per dimension (every run of a cell has the same number of gains).
      std::map<size_t, std::vector<const RunData*>> by_dim;
      for (const RunData& r : runs)
        if (r.dimension > 0 && !r.history.empty() && r.evaluations >= 1) by_dim[r.dimension].push_back(&r);
      if (by_dim.empty()) continue;
      const fs::path alg_dir = root / safe_file_part(optimizer);
      const std::string data_dir = "data_f" + fid + "_" + fname;
      fs::create_directories(alg_dir / data_dir);
      std::ostringstream info;
      for (const auto& [dim, rs] : by_dim) {
        const std::string dat = data_dir + "/IOHprofiler_f" + fid + "_DIM" + std::to_string(dim) + ".dat";
        std::string blocks, seeds, verified;
        for (const RunData* r : rs) {
          blocks += dat_block(*r);
          seeds += (seeds.empty() ? "" : " ") + std::to_string(r->seed);
          verified += (verified.empty() ? "" : " ") + std::string(r->success ? "1" : "0");
        }
        write(alg_dir / dat, blocks);
        info << "suite = '" << info_value("receptune " + suite) << "', funcId = " << fid << ", funcName = '"
             << info_value(fname) << "', DIM = " << dim << ", maximization = F, algId = '" << info_value(optimizer)
             << "'\n";
        info << "% receptune bench " << c.name() << ": best-so-far f(x) = the search value (penalised, >= 1e6 "
             << "infeasible); reference " << exact_number_text(c.targets.reference) << " ("
             << (c.targets.fixed ? c.targets.source : std::string("best of this bench")) << "); seeds " << seeds
             << "; verified " << verified << "\n";
        info << dat;
        for (const RunData* r : rs)
          info << ", 1:" << static_cast<long long>(r->evaluations) << "|" << exact_number_text(r->history.back().second);
        info << "\n";
      }
      write(alg_dir / ("IOHprofiler_f" + fid + "_" + fname + ".info"), info.str());
    }
  }
  return files;
}

}  // namespace detail

}  // namespace receptune::bench
