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

std::vector<std::string> write_iohprofiler(const std::vector<CellData>& cells, const std::string& suite,
                                           const std::string& dir) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(dir) / "iohprofiler";
  std::error_code ec;
  fs::remove_all(root, ec);  // rebuilt from the records every time, like every summary file
  std::vector<std::string> files;
  for (size_t id = 0; id < cells.size(); ++id) {
    const CellData& c = cells[id];
    const std::string fname = safe_file_part(c.problem + "_" + c.controller + "_" + c.formulation);
    const std::string fid = std::to_string(id + 1);
    for (const auto& [optimizer, runs] : c.runs) {
      // One scenario per dimension (every run of a cell has the same number of gains).
      std::map<size_t, std::vector<const RunData*>> by_dim;
      for (const RunData& r : runs)
        if (r.dimension > 0 && !r.history.empty()) by_dim[r.dimension].push_back(&r);
      if (by_dim.empty()) continue;
      const fs::path alg_dir = root / safe_file_part(optimizer);
      const std::string data_dir = "data_f" + fid + "_" + fname;
      fs::create_directories(alg_dir / data_dir);
      nlohmann::json meta = {{"version", "0.3.3"},
                             {"suite", "receptune " + suite},
                             {"function_id", id + 1},
                             {"function_name", fname},
                             {"maximization", false},
                             {"algorithm", {{"name", optimizer}, {"info", "receptune bench, " + c.name()}}},
                             {"experiment_attributes",
                              nlohmann::json::array({{{"reference", exact_number_text(c.targets.reference)}},
                                                     {{"reference_source", c.targets.fixed ? c.targets.source
                                                                                           : "best of this bench"}}})},
                             {"run_attributes", nlohmann::json::array({"seed", "verified"})},
                             {"attributes", nlohmann::json::array({"evaluations", "raw_y"})},
                             {"scenarios", nlohmann::json::array()}};
      for (const auto& [dim, rs] : by_dim) {
        const std::string dat = data_dir + "/IOHprofiler_f" + fid + "_DIM" + std::to_string(dim) + ".dat";
        std::ostringstream text;
        nlohmann::json scenario = {{"dimension", dim}, {"path", dat}, {"runs", nlohmann::json::array()}};
        for (const RunData* r : rs) {
          text << "evaluations raw_y\n";
          for (const auto& [e, f] : r->history) text << static_cast<long long>(e) << " " << exact_number_text(f) << "\n";
          const auto& best = r->history.back();
          nlohmann::json x = nlohmann::json::array();
          if (auto g = r->record->find("gains"); g != r->record->end()) x = *g;
          scenario["runs"].push_back({{"instance", 1},
                                      {"evals", static_cast<long>(r->evaluations)},
                                      {"best", {{"evals", static_cast<long>(best.first)}, {"y", best.second}, {"x", x}}},
                                      {"seed", r->seed},
                                      {"verified", r->success ? 1 : 0}});
        }
        std::ofstream f(alg_dir / dat, std::ios::binary);
        if (!f || !(f << text.str())) throw Error("cannot write '" + (alg_dir / dat).string() + "'");
        files.push_back((alg_dir / dat).string());
        meta["scenarios"].push_back(scenario);
      }
      const fs::path json_path = alg_dir / ("IOHprofiler_f" + fid + "_" + fname + ".json");
      std::ofstream f(json_path, std::ios::binary);
      if (!f || !(f << meta.dump(1, '\t') << "\n")) throw Error("cannot write '" + json_path.string() + "'");
      files.push_back(json_path.string());
    }
  }
  return files;
}

}  // namespace detail

}  // namespace receptune::bench
