#pragma once
// Human rendering of a verified analysis for analyze and design; the JSON rendering
// (verification_json) is the library's (receptune/bench/design_text.hpp), so that result.json,
// `analyze --json` and bench records have the same keys by construction.
#include <ostream>

#include <receptune/bench/design_text.hpp>
#include <receptune/verification.hpp>

namespace receptune::cli {

using bench::number_or_null;
using bench::verification_json;
/// `ms_status`: how the design's formulation judged the Ms target (ms_requirement); empty: the
/// plain comparison with the target (1e-6 relative slack), as analyze prints it.
void print_verification(std::ostream& os, const Verification& v, const std::vector<std::string>& names,
                        const Eigen::VectorXd& gains, const std::string& ms_status = "");

}  // namespace receptune::cli
