#include <receptune/bench/exports.hpp>

#include <filesystem>
#include <fstream>
#include <map>

#include <receptune/bench/records.hpp>
#include <receptune/bench/text.hpp>
#include <receptune/error.hpp>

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

}  // namespace receptune::bench
