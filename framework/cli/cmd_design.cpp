// `receptune design`: from a problem file to a verified robust controller.
#include <filesystem>
#include <functional>
#include <iostream>
#include <thread>

#include "cli.hpp"
#include "design_setup.hpp"
#include <receptune/bench/requests.hpp>
#include "report.hpp"
#include <receptune/output_paths.hpp>
#include <receptune/registry.hpp>
#include <receptune/report_pictures.hpp>

namespace receptune::cli {
namespace {

// The pictures, with `beside` (writing the run's record) run beside their drawing.
void write_pictures(const std::filesystem::path& dir, const Problem& problem, const Loop& loop,
                    const DesignSpec& spec, const DesignOutcome& out, bool full_horizon,
                    const std::function<void()>& beside) {
  PictureOptions po;
  po.ms_target = spec.formulation.ms;
  po.scenario = spec.formulation.simulation;
  po.full_horizon = full_horizon;
  po.title = problem.name + " / " + loop.controller().name() + " / " + out.optimizer;
  po.threads = std::max(1, spec.run.threads);
  write_verification_pictures(dir, problem, loop, out.gains, out.verification, po, beside);
}

int run_design_cmd(const std::vector<std::string>& argv) {
  Args a = parse_args(argv,
                      {"controller", "optimizer", "formulation", "objective", "ms", "derivative-on", "setpoint-weights", "seed",
                       "budget", "time-limit", "idle-limit", "threads", "out", "option", "scenario", "horizon", "initial", "alpha", "mt", "seeding",
                       "min-damping", "max-effort", "noise-gain", "noise-filter", "saturation", "anti-windup", "exact-recheck", "stop-rules",
                       "search-step-accuracy"},
                      {"json", "no-plots", "quiet", "full-horizon"});
  Setup s = make_setup(a);
  DesignText cli;
  auto put = [&](const char* opt, const char* key) {
    if (auto v = a.get(opt)) cli.values[key] = *v;
  };
  put("optimizer", "optimizer");
  put("formulation", "formulation");
  put("objective", "objective");
  put("ms", "ms");
  put("seed", "seed");
  put("seeding", "seeding");
  put("stop-rules", "stop_rules");
  put("budget", "budget");
  put("time-limit", "time_limit");
  put("idle-limit", "idle_limit");
  put("threads", "threads");
  if (!a.get("threads")) cli.values["threads"] = std::to_string(std::max(1u, std::thread::hardware_concurrency()));
  put("scenario", "scenario");
  put("horizon", "horizon");
  put("alpha", "alpha");
  put("derivative-on", "derivative_on");
  put("setpoint-weights", "setpoint_weights");
  put("mt", "mt");
  put("min-damping", "min_damping");
  put("max-effort", "max_effort");
  put("noise-gain", "noise_gain");
  put("noise-filter", "noise_filter");
  put("saturation", "saturation");
  put("anti-windup", "anti_windup");
  put("exact-recheck", "exact_recheck");
  put("search-step-accuracy", "search_step_accuracy");
  for (const auto& kv : a.all("option")) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) throw Error("--option expects key=value (got '" + kv + "')");
    cli.optimizer_options.push_back({"option." + kv.substr(0, eq), kv.substr(eq + 1)});
  }
  DesignSpec spec = bench::design_spec_with_overrides(s.problem, *s.loop, cli);
  if (auto init = a.get("initial")) {
    std::vector<double> v = parse_number_list(*init, "--initial");
    spec.initial = Eigen::Map<Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
  }
  // Progress from the gate (RunOptions::progress, at most 4 times a second): one line on a
  // terminal's stderr, rewritten in place ("\r", then erase to the end of the line) and erased
  // when the search ends; nothing when stderr is not a terminal, with --quiet or with --json.
  const bool progress = stderr_is_terminal() && !a.has("quiet") && !a.has("json");
  if (progress)
    spec.run.progress = [](const Progress& p) { std::cerr << "\r  search: " << progress_line(p) << "\x1b[K" << std::flush; };
  // The output folder is created and probed before the search: a search of minutes must not end
  // in "cannot write". (Names in the default folder are path-safe: problem.hpp.)
  const std::string optimizer_name =
      optimizer_registry().contains(spec.optimizer) ? optimizer_registry().create(spec.optimizer)->name() : spec.optimizer;
  const std::string dir_name = a.get_or(
      "out", "design-" + path_safe_name(s.problem.name) + "-" + path_safe_name(s.controller->name()) + "-" +
                 path_safe_name(optimizer_name));
  const std::filesystem::path dir(dir_name);
  require_writable_folder(dir);
  DesignOutcome out = run_design(s.problem, s.loop, spec);
  if (progress) std::cerr << "\r\x1b[K" << std::flush;
  std::string json_text;
  auto write_record = [&] {
    json_text = design_json(s.problem, *s.loop, spec, out).dump(2) + "\n";
    write_text_file(dir / "result.json", json_text);
    write_text_file(dir / "search_report.txt", full_report(out.search));
  };
  if (a.has("no-plots"))
    write_record();
  else
    write_pictures(dir, s.problem, *s.loop, spec, out, a.has("full-horizon"), write_record);

  if (a.has("json")) {
    std::cout << json_text;
  } else {
    std::cout << "problem " << s.problem.name << ", controller " << s.controller->name() << ", optimizer "
              << out.optimizer << ", formulation " << to_string(spec.formulation.kind);
    if (spec.formulation.kind == FormulationKind::F5) std::cout << " (" << to_string(spec.formulation.objective) << ")";
    std::cout << ", Ms target " << spec.formulation.ms << "\n";
    std::cout << "search: " << out.evaluations << " evaluations (" << out.seeding_evaluations << " for the detuned seeds), "
              << out.wall_time_s << " s of wall time (search and verification); stopped: " << out.search.stop_reason << "\n";
    std::cout << "search report: " << brief_report(out.search) << "\n";
    const std::string bounds_note = gains_at_bounds_text(out.gains_at_bounds, s.loop->controller().name());
    if (!bounds_note.empty()) std::cout << bounds_note << "\n";
    for (const std::string& note : search_verification_notes(out))
      std::cout << "search and verification disagreed: " << note << "\n";
    std::cout << "verified by the exact analysis:\n";
    const MsRequirement req = ms_requirement(out.verification.nyquist, spec.formulation);
    print_verification(std::cout, out.verification, s.loop->parameter_names(), out.gains, req.text);
    std::cout << (out.success ? "RESULT: verified design" : "RESULT: " + out.failure);
    if (out.success && !req.met)
      std::cout << " (" << to_string(spec.formulation.kind) << "'s constraints are met; its Ms target is not reached, see above)";
    std::cout << "\n";
    std::cout << "written: " << (dir / "result.json").string() << ", the search's full report "
              << (dir / "search_report.txt").string() << (a.has("no-plots") ? "" : " and the SVG pictures")
              << "\n";
  }
  if (!out.success) {
    if (a.has("json")) std::cerr << "receptune: " << out.failure << "\n";
    return 1;
  }
  return 0;
}

}  // namespace
RECEPTUNE_CLI_COMMAND(design_cmd, "design", "search gains with an optimizer plugin and verify them exactly",
                      "usage: receptune design PROBLEM --controller NAME --optimizer NAME [--formulation F1..F5]\n"
                      "         [--objective iae|ise|itae|itse|tangency] [--ms VALUE] [--alpha A]\n"
                      "         [--derivative-on measurement|error] [--setpoint-weights b,c] [--scenario tracking|regulation|load]\n"
                      "         [--horizon T] [--seed N] [--seeding detuned|none] [--budget EVALS] [--time-limit S]\n"
                      "         [--idle-limit S] [--threads N] [--stop-rules on|off]\n"
                      "         [--mt VALUE] [--min-damping ZETA] [--max-effort U] [--noise-gain VALUE]\n"
                      "         [--noise-filter N]\n"
                      "         [--option key=value]... [--initial v1,v2,...] [--out DIR] [--json] [--no-plots]\n"
                      "         [--full-horizon] [--saturation U|lo,hi [--anti-windup none|clamping|back-calculation[:Tt]]]\n"
                      "         [--exact-recheck on|off] [--search-step-accuracy A]\n\n"
                      "Formulations (method.md section 5): F1 tangency, F2 tangency on the real axis, F3 IAE with\n"
                      "h <= 1e-5 (the papers' GA), F4 alpha*h + (1-alpha)*IAE, F5 minimise the objective subject to\n"
                      "min|1+L| >= 1/Ms (default). Defaults come from the problem's [design] table; the command line\n"
                      "wins. The winner is re-checked by the exact analysis; a design that fails its constraints is\n"
                      "reported as 'no feasible design' with exit code 1. --budget is a hard cap on the evaluations\n"
                      "one gate counts: every point where the objective or the constraints are computed, the\n"
                      "detuned seeding (at most a quarter of it) and every finite-difference perturbation\n"
                      "included (result.json: object cost). --seeding none starts the optimizer from its own\n"
                      "points (detuned: factors drawn from --seed). --time-limit (0: none) bounds the\n"
                      "seeding and the search, not the problem set-up and the final verification (seconds for\n"
                      "chain_200, whose exact closed-loop roots dominate). --idle-limit (default 300, 0: off): an\n"
                      "optimizer that holds control that long without calling the objective, or a search still\n"
                      "running max(30 s, 25%) after --time-limit, is taken as hung: one error line, exit code 2.\n"
                      "--threads: threads that evaluate a\n"
                      "generation of a population optimizer (default: all cores); the result is bit-identical\n"
                      "for any N. --stop-rules off: the budget (and --time-limit) are the only stops; on (default):\n"
                      "each optimizer also ends by its documented default rules (no better point in 30\n"
                      "generations, population collapse, 5 local starts without a better point; docs/optimizers.md).\n"
                      "Practical constraints, each optional, together with Ms (docs/practical-criteria.md):\n"
                      "--mt: sup|L/(1+L)| <= VALUE; --min-damping: every reported rightmost closed-loop root\n"
                      "has damping ratio >= ZETA (exact roots; costly, checked last); --max-effort: peak |u| of\n"
                      "the scenario <= U; --noise-gain: sup|K S| <= VALUE, K = controller from measurement\n"
                      "noise to u (PID/PIDA: derivative filtered at Tf = 1/(N wc), N = --noise-filter, 10).\n"
                      "--scenario load: unit step disturbance at the plant input (r = 0), e.g. with --objective iae.\n"
                      "--saturation: every time-domain index (objective, max_effort, verification) is that of the\n"
                      "loop with a saturated actuator and the chosen anti-windup (docs/method.md section 6).\n"
                      "Every candidate the search grid finds feasible and better than the best is re-checked by the exact\n"
                      "analysis (cost.exact_checks; --exact-recheck off only to measure it), and when the\n"
                      "verification refuses the best, the search's other feasible bests are verified in turn\n"
                      "(docs/method.md section 8); disagreements are printed and in result.json.\n"
                      "--search-step-accuracy A (default 1, 0: the documented step): the search simulates a PID\n"
                      "without acceleration feedback on a plant above 40 DOFs (the chains) with h w_max <= A\n"
                      "instead of 0.2 (A <= 0.2 keeps the documented step; the step is never longer than the\n"
                      "delay, so on the chains A above ~1 changes nothing); the verification recomputes every\n"
                      "reported index at the documented step,\n"
                      "and result.json's search_belief holds the search's own value (docs/method.md section 6).\n"
                      "Writes DIR/result.json, DIR/nyquist.svg, DIR/bode.svg, DIR/sensitivity.svg, DIR/response.svg,\n"
                      "DIR/poles.svg, and DIR/response_load.svg (for a load design: response_tracking.svg, or\n"
                      "response_regulation.svg for RE/RD); responses end where they have settled (--full-horizon: all)\n"
                      "(DIR defaults to design-PROBLEM-CONTROLLER-OPTIMIZER).\n",
                      run_design_cmd);
}  // namespace receptune::cli
