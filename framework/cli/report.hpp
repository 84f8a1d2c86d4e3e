#pragma once
// JSON and human renderings of a verified analysis, shared by analyze, design and bench, so that
// result.json and `analyze --json` have the same keys by construction.
#include <nlohmann/json.hpp>
#include <ostream>

#include <receptune/verification.hpp>

namespace receptune::cli {

nlohmann::json verification_json(const Verification& v);
void print_verification(std::ostream& os, const Verification& v, const std::vector<std::string>& names,
                        const Eigen::VectorXd& gains);
/// JSON number or null for non-finite values (JSON has no inf).
nlohmann::json number_or_null(double x);

}  // namespace receptune::cli
