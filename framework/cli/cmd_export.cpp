// `receptune export`: a designed controller in the forms an implementation needs (export.hpp).
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "report.hpp"
#include <receptune/export.hpp>
#include <receptune/registry.hpp>

namespace receptune::cli {
namespace {

std::string poly_text(const std::vector<double>& p, const char* var) {
  std::ostringstream os;
  const int n = static_cast<int>(p.size()) - 1;
  bool first = true;
  for (int i = 0; i <= n; ++i) {
    const double c = p[static_cast<std::size_t>(i)];
    if (c == 0.0) continue;
    os << (first ? (c < 0 ? "-" : "") : (c < 0 ? " - " : " + "));
    if (std::abs(c) != 1.0 || n - i == 0) os << std::abs(c) << (n - i >= 1 ? " " : "");
    if (n - i >= 1) os << var;
    if (n - i > 1) os << "^" << n - i;
    first = false;
  }
  if (first) os << "0";
  return os.str();
}

nlohmann::json matrix_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json r = nlohmann::json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) r.push_back(m(i, j));
    rows.push_back(r);
  }
  return rows;
}

nlohmann::json to_json(const ControllerExport& x, const std::string& format) {
  nlohmann::json j;
  j["structure"] = x.structure;
  j["format"] = format;
  j["law"] = x.law;
  j["parameter_names"] = x.parameter_names;
  j["gains"] = std::vector<double>(x.gains.data(), x.gains.data() + x.gains.size());
  j["state_order"] = x.state_order;
  if (x.output_feedback) {
    j["tf"] = {{"num", x.ideal.num}, {"den", x.ideal.den}};
    nlohmann::json z = nlohmann::json::array(), p = nlohmann::json::array();
    for (auto c : x.zeros) z.push_back({c.real(), c.imag()});
    for (auto c : x.poles) p.push_back({c.real(), c.imag()});
    j["zpk"] = {{"zeros", z}, {"poles", p}, {"gain", x.zpk_gain}};
    j["filter_time_constant"] = x.filter_time_constant;
    j["tf_filtered"] = {{"num", x.filtered.num}, {"den", x.filtered.den}};
    // u = C_r r - C_y y: C_y is tf / tf_filtered above, C_r the reference path (setpoint weights).
    j["setpoint_weights"] = {x.setpoint.b, x.setpoint.c};
    j["tf_reference"] = {{"num", x.reference_ideal.num}, {"den", x.reference_ideal.den}};
    j["tf_reference_filtered"] = {{"num", x.reference_filtered.num}, {"den", x.reference_filtered.den}};
  }
  j["ss"] = {{"A", matrix_json(x.ss.A)}, {"B", matrix_json(x.ss.B)}, {"C", matrix_json(x.ss.C)}, {"D", matrix_json(x.ss.D)}};
  if (x.ts > 0) {
    j["ts"] = x.ts;
    j["method"] = to_string(x.method);
    if (x.output_feedback) {
      j["discrete_tf"] = {{"num", x.discrete.num}, {"den", x.discrete.den}, {"variable", "z"}};
      j["discrete_ss"] = {{"A", matrix_json(x.discrete_ss.A)}, {"B", matrix_json(x.discrete_ss.B)},
                          {"C", matrix_json(x.discrete_ss.C)}, {"D", matrix_json(x.discrete_ss.D)}};
    }
    j["difference_equation"] = x.difference_equation;
    j["sampled_stable"] = x.stable_sampled;
    j["sampled_ms"] = number_or_null(x.ms_sampled);
    j["sampled_delay_margin"] = number_or_null(x.delay_margin_sampled);
  }
  j["gain_crossover_frequency"] = x.crossover > 0 ? nlohmann::json(x.crossover) : nlohmann::json(nullptr);
  j["design_ms"] = number_or_null(x.ms_design);
  j["design_delay_margin"] = number_or_null(x.delay_margin_design);
  j["implemented_ms"] = number_or_null(x.ms_continuous);
  j["implemented_delay_margin"] = number_or_null(x.delay_margin_continuous);
  j["matlab"] = x.matlab;
  j["python"] = x.python;
  j["warnings"] = x.warnings;
  return j;
}

void print_text(const ControllerExport& x, const std::string& format) {
  std::cout << "controller " << x.structure << ":";
  for (Eigen::Index i = 0; i < x.gains.size(); ++i) std::cout << " " << x.parameter_names[static_cast<std::size_t>(i)] << "=" << x.gains[i];
  std::cout << "\nlaw: " << x.law << "\n";
  if (x.output_feedback) {
    if (format == "tf" || format == "discrete") {
      std::cout << "C(s) = (" << poly_text(x.ideal.num, "s") << ") / (" << poly_text(x.ideal.den, "s") << ")   (as designed)\n";
      if (x.filter_time_constant > 0)
        std::cout << "with the derivative filter Tf = " << x.filter_time_constant << " s:\nCf(s) = (" << poly_text(x.filtered.num, "s")
                  << ") / (" << poly_text(x.filtered.den, "s") << ")\n";
      if (!(x.setpoint == SetpointWeights{}))
        std::cout << "two degrees of freedom, setpoint weights b = " << x.setpoint.b << ", c = " << x.setpoint.c
                  << ": u = C_r(s) r - C_y(s) y with C_y = C above and\nC_r(s) = (" << poly_text(x.reference_ideal.num, "s")
                  << ") / (" << poly_text(x.reference_ideal.den, "s") << ")   (as designed)\n"
                  << "C_r,f(s) = (" << poly_text(x.reference_filtered.num, "s") << ") / ("
                  << poly_text(x.reference_filtered.den, "s") << ")   (implemented, the same filter)\n";
    }
    if (format == "zpk") {
      // One factor per root, as MATLAB's zpk prints them: s, (s + a), (s - (a+bj)).
      const auto factor = [](std::complex<double> z) {
        std::ostringstream f;
        if (z == 0.0) f << " s";
        else if (z.imag() == 0.0) f << " (s " << (z.real() < 0 ? "+ " : "- ") << std::abs(z.real()) << ")";
        else f << " (s - (" << z.real() << (z.imag() >= 0 ? "+" : "") << z.imag() << "j))";
        return f.str();
      };
      std::cout << "C(s) = " << x.zpk_gain;
      for (auto z : x.zeros) std::cout << factor(z);
      std::cout << " /";
      if (x.poles.empty()) std::cout << " 1";
      for (auto p : x.poles) std::cout << factor(p);
      std::cout << "   (as designed)\n";
    }
    if (format == "ss") {
      std::cout << "state space of Cf(s) (Tf = " << x.filter_time_constant << " s), " << x.state_order << ":\n"
                << "A =\n" << x.ss.A << "\nB =\n" << x.ss.B << "\nC =\n" << x.ss.C << "\nD =\n" << x.ss.D << "\n";
    }
  } else {
    std::cout << "static gain row K on " << x.state_order << ":\nK = " << x.ss.D << "\n";
  }
  if (x.ts > 0) {
    std::cout << "discrete (" << (x.output_feedback ? to_string(x.method) + ", " : std::string("sampled, ")) << "Ts = " << x.ts << " s):\n";
    if (x.output_feedback)
      std::cout << "C(z) = (" << poly_text(x.discrete.num, "z") << ") / (" << poly_text(x.discrete.den, "z") << ")\n";
    std::cout << x.difference_equation << "\n";
    std::cout << "sampled loop (sample-and-hold as an extra delay Ts/2): " << (x.stable_sampled ? "stable" : "UNSTABLE")
              << ", Ms " << x.ms_sampled << ", delay margin " << x.delay_margin_sampled << " s\n";
  }
  std::cout << "designed loop: Ms " << x.ms_design << ", delay margin " << x.delay_margin_design << " s\n";
  std::cout << "implemented continuous loop: Ms " << x.ms_continuous << ", delay margin " << x.delay_margin_continuous << " s\n";
  std::cout << "MATLAB/Octave:\n";
  for (const auto& l : x.matlab) std::cout << "  " << l << "\n";
  std::cout << "python-control:\n";
  for (const auto& l : x.python) std::cout << "  " << l << "\n";
  for (const auto& w : x.warnings) std::cout << "warning: " << w << "\n";
}

int run_export(const std::vector<std::string>& argv) {
  Args a = parse_args(argv, {"format", "ts", "method", "tf"}, {"json"});
  if (a.positional.empty()) throw Error("missing DIR/result.json (written by `receptune design`)");
  if (a.positional.size() > 1) throw Error("unexpected argument '" + a.positional[1] + "'");
  const std::string path = a.positional[0];
  std::ifstream in(path);
  if (!in) throw Error("cannot read '" + path + "'");
  nlohmann::json r;
  try {
    r = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw Error(path + ": not JSON (" + e.what() + ")");
  }
  std::string problem, controller;
  std::vector<double> gains;
  double noise_filter = 10.0;
  SetpointWeights setpoint;
  try {
    problem = r.contains("problem_path") ? r.at("problem_path").get<std::string>() : r.at("problem").get<std::string>();
    controller = r.at("controller").get<std::string>();
    gains = r.at("gains").get<std::vector<double>>();
    if (r.contains("noise_filter") && r["noise_filter"].is_number()) noise_filter = r["noise_filter"].get<double>();
    if (r.contains("setpoint_weights") && r["setpoint_weights"].is_array()) {
      const auto w = r["setpoint_weights"].get<std::vector<double>>();
      if (w.size() != 2) throw Error("setpoint_weights must be [b, c]");
      setpoint = {w[0], w[1]};
    } else if (r.contains("derivative_on") && r["derivative_on"] == "error") {
      setpoint.c = 1.0;
    }
  } catch (const std::exception& e) {
    throw Error(path + ": not a design result (needs problem, controller, gains: " + e.what() + ")");
  }
  const std::string format = a.get_or("format", "tf");
  if (format != "tf" && format != "ss" && format != "zpk" && format != "discrete")
    throw Error("--format must be tf, ss, zpk or discrete (got '" + format + "')");
  ExportOptions o;
  o.noise_filter = noise_filter;
  o.setpoint = setpoint;
  if (auto ts = a.number("ts")) {
    if (!(*ts > 0)) throw Error("--ts must be > 0");
    o.ts = *ts;
  }
  if (format == "discrete" && !(o.ts > 0)) throw Error("--format discrete needs --ts T (the sampling period, s)");
  if (auto m = a.get("method")) o.method = discretisation_from_string(*m);
  if (auto tf = a.number("tf")) o.filter_time_constant = *tf;
  const Problem p = load_problem(problem);
  auto c = std::shared_ptr<const Controller>(controller_registry().create(controller));
  const Loop loop(p.plant, c, p.delay);
  const Eigen::VectorXd theta = Eigen::Map<const Eigen::VectorXd>(gains.data(), static_cast<Eigen::Index>(gains.size()));
  const ControllerExport x = export_controller(loop, theta, o);
  if (a.has("json")) std::cout << to_json(x, format).dump(2) << "\n";
  else print_text(x, format);
  return 0;
}

}  // namespace
RECEPTUNE_CLI_COMMAND(export_cmd, "export", "the designed controller as tf / ss / zpk / a discrete difference equation",
                      "usage: receptune export DIR/result.json [--format tf|ss|zpk|discrete] [--ts T]\n"
                      "                        [--method tustin|zoh|foh] [--tf TF] [--json]\n\n"
                      "Prints the controller of a design (result.json of `receptune design`): its law with the sign\n"
                      "convention and state order in words, C(s) as a transfer function (tf), zeros/poles/gain (zpk)\n"
                      "or a state-space form (ss), and with --ts the discrete transfer function and difference\n"
                      "equation for that sampling period (--method, default tustin), plus ready-to-paste\n"
                      "MATLAB/Octave and python-control lines. PID/PIDA are improper as designed: ss and the\n"
                      "discrete forms use the derivative filter kd s/(1 + Tf s) with Tf = --tf, by default\n"
                      "1/(N wc) (N = the design's noise_filter, wc = gain crossover). The implemented and the\n"
                      "sampled loops (sample-and-hold as an extra delay Ts/2) are re-checked exactly: Ms and delay\n"
                      "margin; a warning when Ts > 0.1/wc (docs/method.md section 3).\n",
                      run_export);
}  // namespace receptune::cli
