// `receptune analyze`: the exact verified analysis of one gain vector.
#include <iostream>

#include "cli.hpp"
#include "report.hpp"

namespace receptune::cli {
namespace {

int run_analyze(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {"controller", "gains", "ms", "derivative-on", "horizon", "scenario", "noise-filter"}, {"json"});
  Setup s = make_setup(a);
  Eigen::VectorXd theta = gains_from_args(a, *s.loop);
  VerificationOptions vo;
  vo.derivative_on = derivative_on_from_args(a);
  if (auto h = a.number("horizon")) {
    if (*h <= 0) throw Error("--horizon must be > 0");
    vo.horizon = *h;
  }
  vo.scenario = a.get_or("scenario", "");
  if (auto nf = a.number("noise-filter")) {
    if (!(*nf > 1.0)) throw Error("--noise-filter must be > 1");
    vo.noise_filter = *nf;
  }
  Verification v = verify(s.problem, *s.loop, theta, vo);
  if (a.has("json")) {
    nlohmann::json j = verification_json(v);
    j["problem"] = s.problem.name;
    j["controller"] = s.controller->name();
    j["parameter_names"] = s.loop->parameter_names();
    j["gains"] = std::vector<double>(theta.data(), theta.data() + theta.size());
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "problem " << s.problem.name << ", controller " << s.controller->name() << ", delay "
              << s.problem.delay << " s\n";
    print_verification(std::cout, v, s.loop->parameter_names(), theta);
  }
  return 0;
}

}  // namespace
RECEPTUNE_CLI_COMMAND(analyze_cmd, "analyze", "exact Nyquist / roots / time-domain check of given gains",
                      "usage: receptune analyze PROBLEM --controller NAME --gains v1,v2,... [--ms VALUE]\n"
                      "                         [--derivative-on measurement|error] [--horizon T]\n"
                      "                         [--scenario tracking|regulation|load] [--noise-filter N] [--json]\n\n"
                      "PROBLEM is a problem file or a bundled problem's name (see benchmarks/problems).\n"
                      "Gains are in the controller's parameter order (`receptune plugins`).\n"
                      "Prints the Nyquist verdict (N = -P), the achieved Ms, all gain and phase margins,\n"
                      "Mt = sup|L/(1+L)| and the noise gain sup|K S| (PID: derivative filtered at Tf = 1/(N wc),\n"
                      "N = --noise-filter, default 10, wc = gain crossover), and, for matrix plants, the\n"
                      "closed-loop roots (smallest damping ratio), the time-domain indices of the scenario and\n"
                      "those of a unit load step at the plant input (load_*).\n",
                      run_analyze);
}  // namespace receptune::cli
