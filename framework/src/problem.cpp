#include <receptune/problem.hpp>

#include <dlfcn.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>

#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/measured_plant.hpp>
#include <receptune/output_paths.hpp>
#include <receptune/registry.hpp>

#include "number_text.hpp"
#include "toml_input.hpp"

namespace receptune {

namespace fs = std::filesystem;

namespace {

using detail::one_line;
using detail::short_number;

std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::toupper(c); });
  return s;
}

std::string size_text(Eigen::Index r, Eigen::Index c) { return std::to_string(r) + "x" + std::to_string(c); }

// Reads values out of the parsed TOML, failing with "<origin>: <what> <defect>" on one line.
class Reader {
 public:
  explicit Reader(std::string origin) : origin_(std::move(origin)) {}

  [[noreturn]] void fail(const std::string& message) const { throw Error(one_line(origin_ + ": " + message)); }

  void check_keys(const toml::table& t, const std::vector<std::string>& allowed, const std::string& section) const {
    if (const std::string bad = detail::unknown_key(t, allowed); !bad.empty()) fail(section + bad);
  }

  /// An integer or float, finite.
  double number(const toml::node& n, const std::string& what) const {
    double x;
    if (auto* i = n.as_integer()) x = static_cast<double>(i->get());
    else if (auto* f = n.as_floating_point()) x = f->get();
    else fail(what + " is not a number");
    if (!std::isfinite(x)) fail(what + " = " + short_number(x) + " is not finite");
    return x;
  }

  long long integer(const toml::node& n, const std::string& what) const {
    if (auto* i = n.as_integer()) return i->get();
    fail(what + " must be an integer");
  }

  std::string string(const toml::node& n, const std::string& what) const {
    if (auto* s = n.as_string()) return s->get();
    fail(what + " must be a string");
  }

  /// An array of numbers; a single number counts as a 1-vector.
  Eigen::VectorXd vector(const toml::node& n, const std::string& what) const {
    if (n.is_number()) return Eigen::VectorXd::Constant(1, number(n, what));
    const toml::array* a = n.as_array();
    if (!a) fail(what + " must be an array of numbers, e.g. [1, 0]");
    if (a->empty()) fail(what + " is empty");
    Eigen::VectorXd v(static_cast<Eigen::Index>(a->size()));
    for (std::size_t i = 0; i < a->size(); ++i)
      v(static_cast<Eigen::Index>(i)) = number(*a->get(i), what + " entry " + std::to_string(i + 1));
    return v;
  }

  /// An array of rows; a single number counts as a 1x1 matrix.
  Eigen::MatrixXd matrix(const toml::node& n, const std::string& what) const {
    if (n.is_number()) return Eigen::MatrixXd::Constant(1, 1, number(n, what));
    const toml::array* a = n.as_array();
    if (!a || a->empty() || !a->get(0)->is_array())
      fail(what + " must be a non-empty array of rows, e.g. [[2, -1], [-1, 2]]");
    const std::size_t rows = a->size(), cols = a->get(0)->as_array()->size();
    if (cols == 0) fail(what + " row 1 is empty");
    Eigen::MatrixXd m(rows, cols);
    for (std::size_t r = 0; r < rows; ++r) {
      const toml::array* row = a->get(r)->as_array();
      if (!row) fail(what + " row " + std::to_string(r + 1) + " is not an array");
      if (row->size() != cols)
        fail(what + " row " + std::to_string(r + 1) + " has " + std::to_string(row->size()) +
             " entries, expected " + std::to_string(cols));
      for (std::size_t c = 0; c < cols; ++c)
        m(r, c) = number(*row->get(c), what + " row " + std::to_string(r + 1) + ", column " + std::to_string(c + 1));
    }
    return m;
  }

  double positive(const toml::node& n, const std::string& what) const {
    const double x = number(n, what);
    if (!(x > 0.0)) fail(what + " = " + short_number(x) + " must be > 0");
    return x;
  }

  double nonnegative(const toml::node& n, const std::string& what) const {
    const double x = number(n, what);
    if (!(x >= 0.0)) fail(what + " = " + short_number(x) + " must be >= 0");
    return x;
  }

  const std::string& origin() const { return origin_; }

 private:
  std::string origin_;
};

// Number of gains of a controller structure on `dofs` DOF: from the registry when the structure
// is registered, else from method.md section 2 for the four built-in names. Any other name is a
// typo or a plugin that was not loaded (plugins are loaded before problems are read: --plugin,
// RECEPTUNE_PLUGIN_PATH, a suite's plugins key): refused, naming what is known.
int gain_count(const Reader& rd, const std::string& section, const std::string& controller, int dofs) {
  if (controller_registry().contains(controller))
    return controller_registry().create(controller)->parameter_count(dofs);
  if (controller == "RE" || controller == "RD") return 2 * dofs;
  if (controller == "PID") return 3;
  if (controller == "PIDA" || controller == "PIDF") return 4;
  std::string known;
  for (const auto& e : controller_registry().entries()) known += (known.empty() ? "" : ", ") + e.name;
  rd.fail(section + "controller '" + controller + "' is not a registered structure (known: " +
          (known.empty() ? "RE, RD, PID, PIDA, PIDF" : known) +
          "; a plugin's structure needs --plugin FILE or RECEPTUNE_PLUGIN_PATH)");
}

const toml::node& required(const Reader& rd, const toml::table& t, const char* key, const std::string& section,
                           const std::string& hint) {
  const toml::node* n = t.get(key);
  if (!n) rd.fail(section + "missing " + key + " (" + hint + ")");
  return *n;
}

void expect_size(const Reader& rd, const Eigen::MatrixXd& m, Eigen::Index rows, Eigen::Index cols,
                 const std::string& what) {
  if (m.rows() != rows || m.cols() != cols)
    rd.fail(what + " is " + size_text(m.rows(), m.cols()) + ", expected " + size_text(rows, cols));
}

void expect_length(const Reader& rd, const Eigen::VectorXd& v, Eigen::Index n, const std::string& what) {
  if (v.size() != n)
    rd.fail(what + " has " + std::to_string(v.size()) + " entries, expected " + std::to_string(n));
}

std::shared_ptr<const Plant> make_plant(std::unique_ptr<Plant> p) { return std::shared_ptr<const Plant>(std::move(p)); }

// Builds the plant; for chains also returns the default regulation initial condition.
// `build` false (listing problems): everything is read and checked except the plant's own
// analysis (poles, factorizations); `dofs` is set either way.
std::shared_ptr<const Plant> read_matrices(const Reader& rd, const toml::table& t, bool build, int& dofs) {
  const std::string sec = "[plant] ";
  rd.check_keys(t, {"type", "M", "C", "K", "b", "l"}, sec);
  MatrixPlantData d;
  d.M = rd.matrix(required(rd, t, "M", sec, "mass matrix, array of rows"), sec + "M");
  if (d.M.rows() != d.M.cols()) rd.fail(sec + "M is " + size_text(d.M.rows(), d.M.cols()) + ", expected square");
  const Eigen::Index n = d.M.rows();
  d.K = rd.matrix(required(rd, t, "K", sec, "stiffness matrix, array of rows"), sec + "K");
  expect_size(rd, d.K, n, n, sec + "K");
  if (const toml::node* c = t.get("C")) {
    d.C = rd.matrix(*c, sec + "C");
    expect_size(rd, d.C, n, n, sec + "C");
  } else {
    d.C = Eigen::MatrixXd::Zero(n, n);  // undamped structure
  }
  d.b = rd.vector(required(rd, t, "b", sec, "actuator column"), sec + "b");
  expect_length(rd, d.b, n, sec + "b");
  if (const toml::node* l = t.get("l")) {
    d.l = rd.vector(*l, sec + "l");
    expect_length(rd, d.l, n, sec + "l");
  } else {
    d.l = d.b;  // colocated sensor (documented in docs/problem-format.md)
  }
  dofs = static_cast<int>(n);
  if (!build) return nullptr;
  try {
    return make_plant(std::make_unique<MatrixPlant>(std::move(d)));
  } catch (const Error& e) {
    rd.fail(sec + e.what());
  }
}

std::shared_ptr<const Plant> read_chain(const Reader& rd, const toml::table& t, Eigen::VectorXd& x0_default, bool build,
                                        int& dofs_out) {
  const std::string sec = "[plant] ";
  rd.check_keys(t, {"type", "n", "mass", "stiffness", "alpha", "beta"}, sec);
  const long long n = rd.integer(required(rd, t, "n", sec, "number of masses"), sec + "n");
  constexpr long long kMaxChain = 5000;  // dense n x n matrices: 5000 is already 600 MB of M, C, K
  if (n < 1 || n > kMaxChain)
    rd.fail(sec + "n = " + std::to_string(n) + " must be between 1 and " + std::to_string(kMaxChain));
  const double m = rd.positive(required(rd, t, "mass", sec, "mass of each body"), sec + "mass");
  const double k = rd.positive(required(rd, t, "stiffness", sec, "spring stiffness"), sec + "stiffness");
  const double alpha = rd.nonnegative(required(rd, t, "alpha", sec, "C = alpha K + beta M"), sec + "alpha");
  const double beta = rd.nonnegative(required(rd, t, "beta", sec, "C = alpha K + beta M"), sec + "beta");
  // Mass 1 is tied to the wall, mass n is the free end (actuator and sensor): problems.md chain_n.
  const Eigen::Index dofs = static_cast<Eigen::Index>(n);
  dofs_out = static_cast<int>(n);
  x0_default = Eigen::VectorXd::Unit(dofs, dofs - 1);  // regulation: unit displacement of the actuated (free-end) mass
  if (!build) return nullptr;
  MatrixPlantData d;
  d.M = m * Eigen::MatrixXd::Identity(dofs, dofs);
  d.K = Eigen::MatrixXd::Zero(dofs, dofs);
  for (Eigen::Index i = 0; i < dofs; ++i) {
    d.K(i, i) = i + 1 < dofs ? 2.0 * k : k;
    if (i + 1 < dofs) d.K(i, i + 1) = d.K(i + 1, i) = -k;
  }
  d.C = alpha * d.K + beta * d.M;
  d.b = Eigen::VectorXd::Unit(dofs, dofs - 1);
  d.l = d.b;
  try {
    return make_plant(std::make_unique<MatrixPlant>(std::move(d)));
  } catch (const Error& e) {
    rd.fail(sec + e.what());
  }
}

std::shared_ptr<const Plant> read_measured(const Reader& rd, const toml::table& t, const std::string& base_dir) {
  const std::string sec = "[plant] ";
  rd.check_keys(t, {"type", "frf", "rhp_poles", "imaginary_axis_poles", "l"}, sec);
  const std::string frf = rd.string(required(rd, t, "frf", sec, "CSV file of w, re, im columns"), sec + "frf");
  const long long p = rd.integer(
      required(rd, t, "rhp_poles", sec, "number P of open-loop right-half-plane poles, which data cannot reveal"),
      sec + "rhp_poles");
  if (p < 0) rd.fail(sec + "rhp_poles = " + std::to_string(p) + " must be >= 0");
  if (p > 100000) rd.fail(sec + "rhp_poles = " + std::to_string(p) + " is implausibly large (at most 100000)");
  std::vector<double> axis;
  if (const toml::node* a = t.get("imaginary_axis_poles")) {
    if (const toml::array* arr = a->as_array(); arr && arr->empty()) {
      // an empty list: no poles on the axis
    } else {
      const Eigen::VectorXd v = rd.vector(*a, sec + "imaginary_axis_poles");
      axis.assign(v.data(), v.data() + v.size());
    }
  }
  std::optional<Eigen::VectorXd> sensor;
  if (const toml::node* l = t.get("l")) sensor = rd.vector(*l, sec + "l");
  fs::path path(frf);
  if (path.is_relative()) path = fs::path(base_dir) / path;
  try {
    const Eigen::MatrixXd data = MeasuredPlant::read_csv(path.string());
    return make_plant(std::make_unique<MeasuredPlant>(data, static_cast<int>(p), axis, frf, sensor));
  } catch (const Error& e) {
    rd.fail(sec + e.what());
  }
}

std::optional<double> optional_number(const Reader& rd, const toml::table& t, const char* key,
                                      const std::string& section) {
  if (const toml::node* n = t.get(key)) return rd.number(*n, section + key);
  return std::nullopt;
}

std::vector<PublishedDesign> read_published(const Reader& rd, const toml::node& node, int dofs) {
  const toml::array* a = node.as_array();
  if (!a || !a->is_array_of_tables()) rd.fail("published must be written as [[published]] tables");
  std::vector<PublishedDesign> out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::table& t = *a->get(i)->as_table();
    std::string sec = "[[published]] #" + std::to_string(i + 1) + ": ";
    rd.check_keys(t, {"controller", "label", "gains", "gain_margin_db"}, sec);
    PublishedDesign d;
    d.controller = upper(rd.string(required(rd, t, "controller", sec, "e.g. \"PID\""), sec + "controller"));
    if (d.controller.empty()) rd.fail(sec + "controller is empty");
    if (const toml::node* l = t.get("label")) d.label = rd.string(*l, sec + "label");
    sec = "[[published]] #" + std::to_string(i + 1) + " (" + d.controller + (d.label.empty() ? "" : " ") +
          d.label + "): ";
    const Eigen::VectorXd g = rd.vector(required(rd, t, "gains", sec, "gain vector in parameter order"), sec + "gains");
    if (const int count = gain_count(rd, sec, d.controller, dofs); g.size() != count)
      rd.fail(sec + "gains has " + std::to_string(g.size()) + " entries, expected " + std::to_string(count) +
              " for " + d.controller + " on " + std::to_string(dofs) + " DOF");
    d.gains.assign(g.data(), g.data() + g.size());
    d.gain_margin_db = optional_number(rd, t, "gain_margin_db", sec);
    out.push_back(std::move(d));
  }
  return out;
}

bool one_of(const std::string& s, std::initializer_list<const char*> allowed) {
  for (const char* a : allowed)
    if (s == a) return true;
  return false;
}

// [[reference]]: best-known values of design cells (ReferenceValue).
std::vector<ReferenceValue> read_references(const Reader& rd, const toml::node& node, int dofs, double problem_ms) {
  const toml::array* a = node.as_array();
  if (!a || !a->is_array_of_tables()) rd.fail("reference must be written as [[reference]] tables");
  std::vector<ReferenceValue> out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::table& t = *a->get(i)->as_table();
    std::string sec = "[[reference]] #" + std::to_string(i + 1) + ": ";
    rd.check_keys(t,
                  {"controller", "formulation", "objective", "scenario", "derivative_on", "horizon", "tangency_tol",
                   "alpha", "ms", "value", "gains", "provenance"},
                  sec);
    ReferenceValue r;
    r.index = static_cast<int>(i + 1);
    r.controller = upper(rd.string(required(rd, t, "controller", sec, "e.g. \"PID\""), sec + "controller"));
    if (r.controller.empty()) rd.fail(sec + "controller is empty");
    r.formulation = upper(rd.string(required(rd, t, "formulation", sec, "\"F1\" .. \"F5\""), sec + "formulation"));
    if (!one_of(r.formulation, {"F1", "F2", "F3", "F4", "F5"}))
      rd.fail(sec + "formulation = \"" + r.formulation + "\" is unknown (expected F1 .. F5)");
    if (const toml::node* o = t.get("objective")) {
      r.objective = rd.string(*o, sec + "objective");
      std::transform(r.objective.begin(), r.objective.end(), r.objective.begin(),
                     [](unsigned char c) { return std::tolower(c); });
      if (r.formulation == "F1" || r.formulation == "F2")
        rd.fail(sec + "objective is not used by " + r.formulation + " (its value is h); leave it out");
      if (!one_of(r.objective, {"iae", "ise", "itae", "itse", "tangency"}))
        rd.fail(sec + "objective = \"" + r.objective + "\" is unknown (expected iae, ise, itae, itse or tangency)");
    } else if (r.formulation == "F5") {
      rd.fail(sec + "missing objective (F5 needs one: iae, ise, itae, itse or tangency)");
    } else if (r.formulation != "F1" && r.formulation != "F2") {
      r.objective = "iae";
    }
    if (const toml::node* s = t.get("scenario")) {
      r.scenario = rd.string(*s, sec + "scenario");
      if (!one_of(r.scenario, {"tracking", "regulation", "load"}))
        rd.fail(sec + "scenario = \"" + r.scenario + "\" is unknown (expected tracking, regulation or load)");
    }
    if (const toml::node* d = t.get("derivative_on")) {
      r.derivative_on = rd.string(*d, sec + "derivative_on");
      if (!one_of(r.derivative_on, {"measurement", "error"}))
        rd.fail(sec + "derivative_on = \"" + r.derivative_on + "\" is unknown (expected measurement or error)");
    }
    if (const toml::node* h = t.get("horizon")) r.horizon = rd.positive(*h, sec + "horizon");
    if (const toml::node* e = t.get("tangency_tol")) r.tangency_tol = rd.positive(*e, sec + "tangency_tol");
    if (const toml::node* al = t.get("alpha")) {
      r.alpha = rd.number(*al, sec + "alpha");
      if (!(*r.alpha >= 0.0 && *r.alpha <= 1.0)) rd.fail(sec + "alpha = " + short_number(*r.alpha) + " must be in [0, 1]");
    }
    r.ms = problem_ms;
    if (const toml::node* m = t.get("ms")) {
      r.ms = rd.number(*m, sec + "ms");
      if (!(r.ms > 1.0)) rd.fail(sec + "ms = " + short_number(r.ms) + " must be > 1");
    }
    r.value = rd.nonnegative(required(rd, t, "value", sec, "the verified value of the gains"), sec + "value");
    const Eigen::VectorXd g = rd.vector(required(rd, t, "gains", sec, "gain vector in parameter order"), sec + "gains");
    if (const int count = gain_count(rd, sec, r.controller, dofs); g.size() != count)
      rd.fail(sec + "gains has " + std::to_string(g.size()) + " entries, expected " + std::to_string(count) + " for " +
              r.controller + " on " + std::to_string(dofs) + " DOF");
    r.gains.assign(g.data(), g.data() + g.size());
    r.provenance = rd.string(required(rd, t, "provenance", sec, "how the value was found: budget, optimizers, seeds, polish"),
                             sec + "provenance");
    if (r.provenance.find_first_not_of(" \t") == std::string::npos) rd.fail(sec + "provenance is empty");
    for (const ReferenceValue& o : out)
      if (o.controller == r.controller && o.formulation == r.formulation && o.objective == r.objective &&
          o.scenario == r.scenario && o.derivative_on == r.derivative_on && o.horizon == r.horizon &&
          o.tangency_tol == r.tangency_tol && o.alpha == r.alpha && o.ms == r.ms)
        rd.fail(sec + "is the same cell as [[reference]] #" + std::to_string(o.index) + " (one value per cell)");
    out.push_back(std::move(r));
  }
  return out;
}

std::map<std::string, GainBounds> read_bounds(const Reader& rd, const toml::node& node, int dofs) {
  const toml::table* t = node.as_table();
  if (!t) rd.fail("bounds must be a table of [bounds.CONTROLLER] tables");
  std::map<std::string, GainBounds> out;
  for (auto&& [key, value] : *t) {
    const std::string name = upper(std::string(key.str()));
    const std::string sec = "[bounds." + std::string(key.str()) + "] ";
    const toml::table* b = value.as_table();
    if (!b) rd.fail(sec + "must be a table with lower = [...] and upper = [...]");
    rd.check_keys(*b, {"lower", "upper"}, sec);
    if (out.count(name)) rd.fail(sec + "duplicates the bounds of " + name + " (names are case-insensitive)");
    const std::optional<int> count = gain_count(rd, sec, name, dofs);
    // A single number stands for the same bound on every gain (needs the gain count).
    auto side = [&](const char* which) {
      const toml::node& n = required(rd, *b, which, sec, "one number per gain");
      if (n.is_number()) {
        if (!count) rd.fail(sec + which + ": a single number needs a known controller; give one per gain");
        return Eigen::VectorXd(Eigen::VectorXd::Constant(*count, rd.number(n, sec + which)));
      }
      return rd.vector(n, sec + which);
    };
    const Eigen::VectorXd lo = side("lower"), hi = side("upper");
    if (lo.size() != hi.size())
      rd.fail(sec + "lower has " + std::to_string(lo.size()) + " entries but upper has " + std::to_string(hi.size()));
    if (count && lo.size() != *count)
      rd.fail(sec + "has " + std::to_string(lo.size()) + " entries, expected " + std::to_string(*count) + " for " +
              name + " on " + std::to_string(dofs) + " DOF");
    for (Eigen::Index i = 0; i < lo.size(); ++i)
      if (!(lo(i) < hi(i)))
        rd.fail(sec + "entry " + std::to_string(i + 1) + ": lower = " + short_number(lo(i)) +
                " must be below upper = " + short_number(hi(i)));
    out[name] = GainBounds{std::vector<double>(lo.data(), lo.data() + lo.size()),
                           std::vector<double>(hi.data(), hi.data() + hi.size())};
  }
  return out;
}

// [design]: free-form options, kept as text for later stages. Sub-tables flatten to "a.b" keys,
// arrays of scalars to comma-separated lists.
void read_design(const Reader& rd, const toml::table& t, const std::string& prefix,
                 std::map<std::string, std::string>& out) {
  auto scalar = [&](const toml::node& n, const std::string& what) -> std::string {
    if (auto* s = n.as_string()) return s->get();
    if (auto* i = n.as_integer()) return std::to_string(i->get());
    if (auto* f = n.as_floating_point()) return detail::exact_number(f->get());
    if (auto* b = n.as_boolean()) return b->get() ? "true" : "false";
    rd.fail("[design] " + what + " must be a string, number, boolean, array of those, or table");
  };
  for (auto&& [key, node] : t) {
    const std::string name = prefix + std::string(key.str());
    if (const toml::table* sub = node.as_table()) {
      read_design(rd, *sub, name + ".", out);
    } else if (const toml::array* a = node.as_array()) {
      std::string list;
      for (std::size_t i = 0; i < a->size(); ++i)
        list += (i ? "," : "") + scalar(*a->get(i), name + " entry " + std::to_string(i + 1));
      out[name] = list;
    } else {
      out[name] = scalar(node, name);
    }
  }
}

std::string stem_of(const std::string& origin) {
  std::string s = fs::path(origin).filename().string();
  if (s.size() > 5 && s.compare(s.size() - 5, 5, ".toml") == 0) s.resize(s.size() - 5);
  return s;
}

std::vector<std::string> search_dirs() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("RECEPTUNE_PROBLEM_PATH")) {
    std::stringstream ss(env);
    std::string d;
    while (std::getline(ss, d, ':'))
      if (!d.empty()) dirs.push_back(d);
  }
  // The installed copy (cmake --install: <prefix>/share/receptune/problems), found from where
  // this library is, so an installed tool works without the source tree.
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&search_dirs), &info) && info.dli_fname) {
    std::error_code ec;
    const fs::path lib = fs::weakly_canonical(fs::path(info.dli_fname), ec);
    const fs::path installed = (lib.parent_path() / RECEPTUNE_LIB_TO_PROBLEMS).lexically_normal();
    if (!ec && fs::is_directory(installed, ec)) dirs.push_back(installed.string());
  }
  // The source tree this library was built from (a build-tree run).
  const fs::path source = fs::path(RECEPTUNE_SOURCE_DIR) / "benchmarks" / "problems";
  std::error_code ec;
  if (fs::is_directory(source, ec) &&
      std::find(dirs.begin(), dirs.end(), source.string()) == dirs.end())
    dirs.push_back(source.string());
  return dirs;
}

}  // namespace

namespace {

Problem parse_problem_text(const std::string& toml_text, const std::string& origin, const std::string& base_dir,
                           bool build_plant, int& n) {
  const Reader rd(origin);
  const toml::table root = detail::parse_toml(toml_text, origin);
  rd.check_keys(root,
                {"name", "description", "delay", "ms", "x0", "v0", "regulation_horizon", "tracking_horizon",
                 "plant", "published", "reference", "bounds", "design"},
                "");

  Problem pr;
  pr.source_path = origin;
  pr.name = root.get("name") ? rd.string(*root.get("name"), "name") : stem_of(origin);
  // The name makes default output folders (design-NAME-...): one plain path component.
  if (root.get("name") && !is_path_safe_name(pr.name))
    rd.fail("name = \"" + pr.name + "\" must be a plain name (letters, digits, - _ . + =, not starting with '.', "
            "at most 128 characters): it is used in file names");
  if (const toml::node* d = root.get("description")) pr.description = rd.string(*d, "description");

  pr.delay = rd.nonnegative(required(rd, root, "delay", "", "input delay tau in seconds, >= 0"), "delay");
  // 1/tau is a frequency scale of the loop: beyond kMaxPlantFrequency the scans cannot resolve it
  // (a delay of 1e-300 s once sent the magnitude scan to an infinite frequency: a hang).
  if (pr.delay > 0 && pr.delay < 1.0 / kMaxPlantFrequency)
    rd.fail("delay = " + short_number(pr.delay) + " s is below " + short_number(1.0 / kMaxPlantFrequency) +
            " s (1/tau beyond the analysis' reach of " + short_number(kMaxPlantFrequency) +
            " rad/s): use delay = 0 for a loop without delay");
  if (const toml::node* ms = root.get("ms")) {
    pr.ms = rd.number(*ms, "ms");
    if (!(pr.ms > 1.0)) rd.fail("ms = " + short_number(pr.ms) + " must be > 1 (the Ms circle has radius 1/Ms)");
  }
  if (const toml::node* h = root.get("regulation_horizon")) pr.regulation_horizon = rd.positive(*h, "regulation_horizon");
  if (const toml::node* h = root.get("tracking_horizon")) pr.tracking_horizon = rd.positive(*h, "tracking_horizon");

  const toml::node* plant_node = root.get("plant");
  if (!plant_node || !plant_node->is_table()) rd.fail("missing [plant] table");
  const toml::table& plant = *plant_node->as_table();
  const std::string type = rd.string(
      required(rd, plant, "type", "[plant] ", "\"matrices\", \"measured\" or \"chain\""), "[plant] type");
  Eigen::VectorXd x0_default;
  if (type == "matrices") pr.plant = read_matrices(rd, plant, build_plant, n);
  else if (type == "chain") pr.plant = read_chain(rd, plant, x0_default, build_plant, n);
  else if (type == "measured") pr.plant = read_measured(rd, plant, base_dir);
  else rd.fail("[plant] type = \"" + type + "\" is unknown (expected \"matrices\", \"measured\" or \"chain\")");
  if (pr.plant) n = pr.plant->dofs();

  // Regulation initial condition: x0 and v0 default to each other's size with zeros; chains
  // default x0 to a unit displacement of the free end.
  const toml::node* x0 = root.get("x0");
  const toml::node* v0 = root.get("v0");
  if (x0) pr.x0 = rd.vector(*x0, "x0");
  if (v0) pr.v0 = rd.vector(*v0, "v0");
  if (x0) expect_length(rd, pr.x0, n, "x0");
  if (v0) expect_length(rd, pr.v0, n, "v0");
  // ISE and ITSE square the response: beyond 1e100 they overflow (once printed as -nan).
  for (const auto& [vec, key] : {std::pair<const Eigen::VectorXd*, const char*>{&pr.x0, "x0"}, {&pr.v0, "v0"}})
    for (Eigen::Index i = 0; i < vec->size(); ++i)
      if (std::abs((*vec)[i]) > 1e100)
        rd.fail(std::string(key) + " has an entry " + short_number((*vec)[i]) +
                " beyond 1e100 in magnitude: the squared indices (ISE, ITSE) would overflow; rescale the units");
  if (!x0 && x0_default.size() > 0) pr.x0 = x0_default;
  else if (!x0 && v0) pr.x0 = Eigen::VectorXd::Zero(n);
  if (!v0 && pr.x0.size() > 0) pr.v0 = Eigen::VectorXd::Zero(n);

  if (const toml::node* p = root.get("published")) pr.published = read_published(rd, *p, n);
  if (const toml::node* r = root.get("reference")) pr.references = read_references(rd, *r, n, pr.ms);
  if (const toml::node* b = root.get("bounds")) pr.bounds = read_bounds(rd, *b, n);
  if (const toml::node* d = root.get("design")) {
    if (!d->is_table()) rd.fail("design must be a [design] table");
    read_design(rd, *d->as_table(), "", pr.design_options);
  }
  return pr;
}

}  // namespace

Problem parse_problem(const std::string& toml_text, const std::string& origin, const std::string& base_dir) {
  int n = 0;
  return parse_problem_text(toml_text, origin, base_dir, true, n);
}

std::vector<std::string> problem_search_path() { return search_dirs(); }

std::string find_bundled_problem(const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos) return "";
  for (const std::string& dir : search_dirs()) {
    const fs::path candidate = fs::path(dir) / (name + ".toml");
    std::error_code ec;
    if (fs::is_regular_file(candidate, ec)) return candidate.string();
  }
  return "";
}

std::vector<std::string> bundled_problem_names() {
  std::set<std::string> names;
  for (const std::string& dir : search_dirs()) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    for (const auto& entry : fs::directory_iterator(dir, ec))
      if (entry.is_regular_file(ec) && entry.path().extension() == ".toml") names.insert(entry.path().stem().string());
  }
  return {names.begin(), names.end()};
}

namespace {

Problem load_problem_file(const std::string& name_or_path, bool build_plant, int& n) {
  std::string path = name_or_path, origin = name_or_path;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    std::string name = name_or_path;
    if (name.size() > 5 && name.compare(name.size() - 5, 5, ".toml") == 0) name.resize(name.size() - 5);
    path = find_bundled_problem(name);
    origin = name + ".toml";
    if (path.empty()) {
      std::string msg = "cannot open problem file '" + name_or_path + "'";
      if (name_or_path.find('/') == std::string::npos) {
        std::string known;
        for (const std::string& k : bundled_problem_names()) known += (known.empty() ? "" : ", ") + k;
        msg += " (no such file, and no bundled problem of that name; bundled: " + (known.empty() ? "none" : known) + ")";
      }
      throw Error(msg);
    }
  }
  constexpr std::uintmax_t kMaxProblemBytes = 16u << 20;  // a problem file is text of a few kB
  const std::string text = detail::read_input_file(path, "problem file", kMaxProblemBytes);
  const fs::path parent = fs::path(path).parent_path();
  Problem p = parse_problem_text(text, origin, parent.empty() ? "." : parent.string(), build_plant, n);
  p.source_path = path;
  return p;
}

}  // namespace

Problem load_problem(const std::string& name_or_path) {
  int n = 0;
  return load_problem_file(name_or_path, true, n);
}

ProblemSummary summarize_problem(const std::string& name_or_path) {
  int n = 0;
  const Problem p = load_problem_file(name_or_path, false, n);
  return ProblemSummary{p.name, p.description, p.source_path, n, p.delay, p.ms};
}

}  // namespace receptune
