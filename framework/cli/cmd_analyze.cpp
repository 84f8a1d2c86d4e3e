// `receptune analyze`: the exact verified analysis of one gain vector.
#include <filesystem>
#include <iostream>

#include <receptune/report_pictures.hpp>

#include "cli.hpp"
#include "report.hpp"
#include <receptune/bench/requests.hpp>

namespace receptune::cli {
namespace {

// `--plots DIR`: the pictures `design` writes, for the gains at hand (report_pictures.hpp).
void write_analysis_pictures(const std::string& dir, const Setup& s, const Eigen::VectorXd& theta, const Verification& v,
                             const VerificationOptions& vo, bool full_horizon) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error("cannot create the plots folder '" + dir + "': " + ec.message());
  PictureOptions po;
  po.ms_target = s.problem.ms;
  const Scenario sc = vo.scenario.empty() ? default_scenario(*s.controller) : scenario_from_string(vo.scenario);
  po.scenario = simulation_options_for(s.problem, sc);
  po.scenario.setpoint = vo.setpoint;
  po.scenario.saturation = vo.saturation;
  if (vo.horizon) po.scenario.horizon = *vo.horizon;
  po.full_horizon = full_horizon;
  po.title = s.problem.name + " / " + s.controller->name();
  write_verification_pictures(dir, s.problem, *s.loop, theta, v, po);
}

int run_analyze(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {"controller", "gains", "ms", "derivative-on", "setpoint-weights", "horizon", "scenario", "noise-filter", "plots",
                       "saturation", "anti-windup"},
                      {"json", "full-horizon"});
  Setup s = make_setup(a);
  Eigen::VectorXd theta = gains_from_args(a, *s.loop);
  bench::AnalysisRequest r;
  r.derivative_on = a.get("derivative-on");
  r.setpoint_weights = a.get("setpoint-weights");
  r.horizon = a.number("horizon");
  r.scenario = a.get_or("scenario", "");
  r.noise_filter = a.number("noise-filter");
  r.saturation = a.get("saturation");
  r.anti_windup = a.get("anti-windup");
  VerificationOptions vo = bench::verification_options(r);
  if (a.has("plots")) vo.nyquist.keep_curve = true;
  Verification v = verify(s.problem, *s.loop, theta, vo);
  if (auto dir = a.get("plots")) write_analysis_pictures(*dir, s, theta, v, vo, a.has("full-horizon"));
  if (a.has("json")) {
    std::cout << bench::analysis_json(s.problem, *s.loop, theta, v).dump(2) << "\n";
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
                      "                         [--derivative-on measurement|error] [--setpoint-weights b,c] [--horizon T]\n"
                      "                         [--scenario tracking|regulation|load] [--noise-filter N] [--json]\n"
                      "                         [--plots DIR [--full-horizon]] [--saturation U|lo,hi [--anti-windup MODE]]\n\n"
                      "PROBLEM is a problem file or a bundled problem's name (see benchmarks/problems).\n"
                      "Gains are in the controller's parameter order (`receptune plugins`).\n"
                      "Prints the Nyquist verdict (N = -P), the achieved Ms, all gain and phase margins,\n"
                      "Mt = sup|L/(1+L)| and the noise gain sup|K S| (PID: derivative filtered at Tf = 1/(N wc),\n"
                      "N = --noise-filter, default 10, wc = gain crossover), and, for matrix plants, the\n"
                      "closed-loop roots (smallest damping ratio), the time-domain indices of the scenario and\n"
                      "those of a unit load step at the plant input (load_*), and the delay margin (extra input delay\n"
                      "the loop tolerates). --plots DIR writes the pictures `design` writes (nyquist, bode,\n"
                      "sensitivity, poles, responses) for these gains.\n",
                      run_analyze);
}  // namespace receptune::cli
