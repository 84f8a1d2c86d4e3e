// Optimizers written in Python behind the Optimizer interface (python_optimizer.hpp).
#include "python_optimizer.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <receptune/error.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/registry.hpp>

#include "convert.hpp"
#include "number_text.hpp"

namespace receptune::python {

namespace {

namespace py = pybind11;

constexpr const char* kOriginPrefix = "python:";

// receptune.BudgetExhausted: deliberately a BaseException (like KeyboardInterrupt and
// GeneratorExit), not an Exception, so that an optimizer's `except Exception` does not swallow the
// end of its budget and loop on (the gate's StopRequest is not a std::exception for the same
// reason). Created once, never freed (module lifetime).
PyObject* g_budget_exhausted = nullptr;

// ---------------------------------------------------------------- options
// A Python optimizer's hyperparameters: declared with their defaults at registration, set from
// text (problem file, suite, design(optimizer_options=...)) and handed to the factory as keyword
// arguments of the default's type.
enum class Kind { boolean, integer, real, text };

struct OptionDecl {
  Kind kind = Kind::text;
  std::string default_text;
};

std::string checked_text(const std::string& optimizer, const std::string& key, Kind kind, const std::string& text) {
  auto bad = [&](const char* rule) -> std::string {
    throw Error(optimizer + ": option '" + key + "' = '" + text + "' is invalid: expected " + rule);
  };
  switch (kind) {
    case Kind::boolean:
      if (text == "true" || text == "false") return text;
      return bad("true or false");
    case Kind::integer: {
      char* end = nullptr;
      errno = 0;
      const long v = std::strtol(text.c_str(), &end, 10);
      if (text.empty() || end != text.c_str() + text.size() || errno != 0) return bad("an integer");
      return std::to_string(v);
    }
    case Kind::real: {
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v)) return bad("a finite number");
      return receptune::detail::exact_number(v);
    }
    case Kind::text: return text;
  }
  return text;
}

py::object option_value(Kind kind, const std::string& text) {
  switch (kind) {
    case Kind::boolean: return py::bool_(text == "true");
    case Kind::integer: return py::int_(std::strtol(text.c_str(), nullptr, 10));
    case Kind::real: return py::float_(std::strtod(text.c_str(), nullptr));
    case Kind::text: return py::str(text);
  }
  return py::none();
}

// ---------------------------------------------------------------- the registration
struct Spec {
  std::string name, description;
  std::map<std::string, OptionDecl> options;
  bool uses_constraints = false;
  py::object factory;  // touched with the GIL held only
  Spec() = default;
  Spec(const Spec&) = delete;
  Spec& operator=(const Spec&) = delete;
  ~Spec() {
    // The last reference may go from a thread without the GIL, or after the interpreter ended
    // (the registry is a static of the framework library): never decref without an interpreter.
    if (!Py_IsInitialized()) {
      factory.release();
      return;
    }
    py::gil_scoped_acquire gil;
    factory = py::object();
  }
};

// ---------------------------------------------------------------- what fitness() returns
struct PyEvaluation {
  Evaluation e;
  Fitness fx;
};

struct PyBatch {
  Eigen::VectorXd f, violation, fitness;
  std::vector<bool> feasible;
  Eigen::MatrixXd c_ineq, c_eq;
};

// One line for a Python exception: "TypeError: message (at file.py:12)".
std::string python_error_line(const py::error_already_set& e) {
  std::string type = "exception";
  if (e.type()) type = py::str(e.type().attr("__name__")).cast<std::string>();
  std::string text = type;
  if (e.value()) {
    const std::string msg = py::str(e.value()).cast<std::string>();
    if (!msg.empty()) text += ": " + msg;
  }
  if (e.trace()) {
    py::handle tb = e.trace();
    while (py::hasattr(tb, "tb_next") && !tb.attr("tb_next").is_none()) tb = tb.attr("tb_next");
    std::string file = py::str(tb.attr("tb_frame").attr("f_code").attr("co_filename")).cast<std::string>();
    if (const auto slash = file.find_last_of('/'); slash != std::string::npos) file = file.substr(slash + 1);
    text += " (at " + file + ":" + py::str(tb.attr("tb_lineno")).cast<std::string>() + ")";
  }
  return receptune::detail::one_line(text);
}

// ---------------------------------------------------------------- the problem view
// What a Python optimizer sees of one run: valid while its minimize() runs, closed afterwards.
class ProblemView {
 public:
  ProblemView(Tracker& tracker, std::string optimizer) : tracker_(&tracker), optimizer_(std::move(optimizer)) {}

  PyEvaluation fitness(const py::handle& x) {
    const Eigen::VectorXd v = point(x, "x");
    PyEvaluation out;
    guarded([&](Tracker& t) {
      out.e = t.evaluate(v);
      out.fx = t.last_fitness();
    });
    return out;
  }

  // The gate's evaluate_batch: the points computed on the run's threads, committed in order.
  PyBatch fitness_batch(const py::handle& X) {
    const std::vector<Eigen::VectorXd> points = batch_points(X);
    PyBatch out;
    const auto k = static_cast<Eigen::Index>(points.size());
    const Tracker& t0 = open();
    out.f.resize(k);
    out.violation.resize(k);
    out.fitness.resize(k);
    out.feasible.resize(points.size());
    out.c_ineq.resize(k, t0.problem().inequality_count());
    out.c_eq.resize(k, t0.problem().equality_count());
    guarded([&](Tracker& t) {
      std::vector<Evaluation> evaluations;
      t.evaluate_batch(points, evaluations);
      for (Eigen::Index i = 0; i < k; ++i) {
        const Evaluation& e = evaluations[static_cast<size_t>(i)];
        const Fitness& fx = t.batch_fitness(static_cast<size_t>(i));
        out.f[i] = fx.f;
        out.violation[i] = e.violation;
        out.fitness[i] = e.fitness;
        out.feasible[static_cast<size_t>(i)] = e.feasible();
        if (fx.c_ineq.size() == out.c_ineq.cols()) out.c_ineq.row(i) = fx.c_ineq.transpose();
        if (fx.c_eq.size() == out.c_eq.cols()) out.c_eq.row(i) = fx.c_eq.transpose();
      }
    });
    return out;
  }

  const Tracker& open() const {
    if (!tracker_) throw Error("the problem view of optimizer '" + optimizer_ + "' was used after its run ended");
    return *tracker_;
  }
  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    tracker_ = nullptr;
  }
  const std::optional<RunStatus>& stop() const { return stop_; }
  const std::exception_ptr& fault() const { return fault_; }
  const std::string& optimizer() const { return optimizer_; }

 private:
  // Runs `evaluate` on the gate without the GIL, one caller at a time; turns the gate's refusal
  // into BudgetExhausted and a broken contract into receptune.Error (remembered: the run ends as
  // optimizer_failed / objective_failed even if the optimizer catches it).
  template <class F>
  void guarded(F&& evaluate) {
    open();
    try {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);  // released before the GIL is taken back
      if (!tracker_) throw Error("the problem view of optimizer '" + optimizer_ + "' was used after its run ended");
      evaluate(*tracker_);
    } catch (const StopRequest& s) {
      stop_ = s.status;
      raise_budget_exhausted(s.status);
    } catch (const OptimizerFault& f) {
      if (!fault_) fault_ = std::current_exception();
      throw Error(f.what());
    } catch (const ObjectiveFault& f) {
      if (!fault_) fault_ = std::current_exception();
      throw Error(f.what());
    }
  }

  [[noreturn]] void raise_budget_exhausted(RunStatus status) const {
    const Tracker& t = open();
    const std::string msg = status == RunStatus::time_limit
                                ? "time limit reached after " + std::to_string(t.evaluations()) + " evaluations"
                                : "evaluation budget exhausted (" + std::to_string(t.evaluations()) + " of " +
                                      std::to_string(t.options().budget) + " evaluations used)";
    py::object exc = py::reinterpret_borrow<py::object>(g_budget_exhausted)(msg);
    exc.attr("status") = to_string(status);
    exc.attr("evaluations") = t.evaluations();
    PyErr_SetObject(g_budget_exhausted, exc.ptr());
    throw py::error_already_set();
  }

  // x as a point: a 1-D sequence (the gate checks its size and values). Anything else breaks the
  // contract like a point of the wrong size does.
  Eigen::VectorXd point(const py::handle& x, const std::string& what) {
    try {
      return vector_from(x, what);
    } catch (const Error& e) {
      const OptimizerFault f(std::string("asked for a point that is not one (") + e.what() + ")");
      if (!fault_) fault_ = std::make_exception_ptr(f);
      throw Error(f.what());
    }
  }

  std::vector<Eigen::VectorXd> batch_points(const py::handle& X) {
    py::array_t<double, py::array::c_style | py::array::forcecast> a;
    try {
      a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(X);
    } catch (const py::error_already_set&) {
    }
    if (!a || a.ndim() != 2) {
      PyErr_Clear();
      const OptimizerFault f("asked for a batch that is not a 2-D array of points (one row per point)");
      if (!fault_) fault_ = std::make_exception_ptr(f);
      throw Error(f.what());
    }
    std::vector<Eigen::VectorXd> points(static_cast<size_t>(a.shape(0)), Eigen::VectorXd(a.shape(1)));
    const auto r = a.unchecked<2>();
    for (py::ssize_t i = 0; i < a.shape(0); ++i)
      for (py::ssize_t k = 0; k < a.shape(1); ++k) points[static_cast<size_t>(i)][k] = r(i, k);
    return points;
  }

  Tracker* tracker_;
  std::string optimizer_;
  std::mutex mutex_;
  std::optional<RunStatus> stop_;
  std::exception_ptr fault_;
};

// ---------------------------------------------------------------- the optimizer
class PyOptimizer : public Optimizer {
 public:
  explicit PyOptimizer(std::shared_ptr<const Spec> spec) : spec_(std::move(spec)) {
    for (const auto& [k, d] : spec_->options) values_[k] = d.default_text;
  }
  std::string name() const override { return spec_->name; }
  std::string description() const override { return spec_->description; }
  void set_option(const std::string& key, const std::string& value) override {
    const auto it = spec_->options.find(key);
    if (it == spec_->options.end()) {
      std::string known;
      for (const auto& [k, d] : spec_->options) known += (known.empty() ? "" : ", ") + k;
      throw Error(spec_->name + ": unknown option '" + key + "' (= '" + value + "'); known options: " +
                  (known.empty() ? "none" : known));
    }
    values_[key] = checked_text(spec_->name, key, it->second.kind, value);
  }
  std::map<std::string, std::string> options() const override { return values_; }
  bool uses_constraints() const override { return spec_->uses_constraints; }
  OptimizationResult minimize(Tracker& tracker) override;

 private:
  std::shared_ptr<const Spec> spec_;
  std::map<std::string, std::string> values_;
};

// The optimizer's return value: None, a message, or {"status": converged|stalled|finished, "message": ...}.
std::pair<RunStatus, std::string> returned_status(const py::object& r) {
  if (r.is_none()) return {RunStatus::finished, "the Python optimizer returned"};
  if (py::isinstance<py::str>(r)) return {RunStatus::finished, r.cast<std::string>()};
  if (py::isinstance<py::dict>(r)) {
    const py::dict d = py::reinterpret_borrow<py::dict>(r);
    std::string message = d.contains("message") ? py::str(d["message"]).cast<std::string>() : "";
    const std::string status = d.contains("status") ? py::str(d["status"]).cast<std::string>() : "finished";
    for (RunStatus s : {RunStatus::converged, RunStatus::stalled, RunStatus::finished})
      if (status == to_string(s)) return {s, message.empty() ? status : message};
    throw OptimizerFault("returned status '" + status + "'; expected converged, stalled or finished");
  }
  throw OptimizerFault("returned a " + py::str(r.get_type().attr("__name__")).cast<std::string>() +
                       "; expected None, a message or {'status': ..., 'message': ...}");
}

OptimizationResult PyOptimizer::minimize(Tracker& tracker) {
  py::gil_scoped_acquire gil;
  auto view = std::make_shared<ProblemView>(tracker, spec_->name);
  std::pair<RunStatus, std::string> status;
  try {
    py::dict kwargs;
    for (const auto& [k, text] : values_) kwargs[py::str(k)] = option_value(spec_->options.at(k).kind, text);
    const py::object optimizer = spec_->factory(**kwargs);
    if (!py::hasattr(optimizer, "minimize"))
      throw OptimizerFault("(its factory) returned an object without a minimize(problem) method");
    const py::object r = optimizer.attr("minimize")(py::cast(view));
    status = returned_status(r);
  } catch (py::error_already_set& e) {
    view->close();
    if (view->fault()) std::rethrow_exception(view->fault());
    if (e.matches(g_budget_exhausted) && view->stop()) throw StopRequest{*view->stop()};
    throw Error("raised " + python_error_line(e));
  }
  view->close();
  if (view->fault()) std::rethrow_exception(view->fault());
  return tracker.result(status.second, status.first);
}

// ---------------------------------------------------------------- registration
Kind kind_of(const py::handle& v, const std::string& key) {
  if (py::isinstance<py::bool_>(v)) return Kind::boolean;
  if (py::isinstance<py::int_>(v)) return Kind::integer;
  if (py::isinstance<py::float_>(v)) return Kind::real;
  if (py::isinstance<py::str>(v)) return Kind::text;
  throw Error("register_optimizer: option '" + key + "': the default must be a bool, int, float or str");
}

bool valid_name(const std::string& n) {
  if (n.empty()) return false;
  for (char c : n)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return false;
  return true;
}

const Registry<Optimizer>::Entry* entry_named(const std::string& name) {
  std::string key = name;
  for (char& c : key) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const auto& e : optimizer_registry().entries()) {
    std::string n = e.name;
    for (char& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (n == key) return &e;
  }
  return nullptr;
}

void register_optimizer(const std::string& name, const py::object& factory, const py::object& options,
                        const std::string& description, bool uses_constraints, bool replace) {
  if (!valid_name(name))
    throw Error("register_optimizer: name '" + name + "' must be letters, digits, '-' or '_'");
  if (!PyCallable_Check(factory.ptr())) throw Error("register_optimizer: factory must be callable");
  auto spec = std::make_shared<Spec>();
  spec->name = name;
  spec->description = description.empty() ? "Python optimizer" : description;
  spec->uses_constraints = uses_constraints;
  spec->factory = factory;
  if (!options.is_none()) {
    if (!py::isinstance<py::dict>(options)) throw Error("register_optimizer: options must be a dict of defaults");
    for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(options)) {
      const std::string key = py::str(k).cast<std::string>();
      if (!valid_name(key)) throw Error("register_optimizer: option name '" + key + "' must be letters, digits, '-' or '_'");
      const Kind kind = kind_of(v, key);
      spec->options[key] = {kind, checked_text(name, key, kind, option_text(v, key))};
    }
  }
  std::string origin = kOriginPrefix;
  origin += py::hasattr(factory, "__module__") ? py::str(factory.attr("__module__")).cast<std::string>() : "?";
  if (py::hasattr(factory, "__qualname__")) origin += "." + py::str(factory.attr("__qualname__")).cast<std::string>();
  if (const auto* e = entry_named(name)) {
    if (!replace || e->origin.rfind(kOriginPrefix, 0) != 0)
      throw Error("optimizer '" + name + "' is already registered (by " + e->origin + ")" +
                  (e->origin.rfind(kOriginPrefix, 0) == 0 ? "; register_optimizer(..., replace=True) replaces it" : ""));
    optimizer_registry().remove(name);
  }
  std::shared_ptr<const Spec> shared = std::move(spec);
  optimizer_registry().add(name, shared->description,
                           [shared]() -> std::unique_ptr<Optimizer> { return std::make_unique<PyOptimizer>(shared); },
                           origin);
}

void unregister_optimizer(const std::string& name) {
  const auto* e = entry_named(name);
  if (!e) throw Error("unregister_optimizer: no optimizer '" + name + "'");
  if (e->origin.rfind(kOriginPrefix, 0) != 0)
    throw Error("unregister_optimizer: '" + e->name + "' was not registered from Python (by " + e->origin + ")");
  optimizer_registry().remove(name);
}

// At interpreter exit, before the registry (a static of the C++ library) outlives Python.
void unregister_all() {
  std::vector<std::string> names;
  for (const auto& e : optimizer_registry().entries())
    if (e.origin.rfind(kOriginPrefix, 0) == 0) names.push_back(e.name);
  for (const auto& n : names) optimizer_registry().remove(n);
}

py::array_t<bool> bools_to_numpy(const std::vector<bool>& v) {
  py::array_t<bool> a(static_cast<py::ssize_t>(v.size()));
  bool* p = a.mutable_data();
  for (size_t i = 0; i < v.size(); ++i) p[i] = v[i];
  return a;
}

}  // namespace

void bind_python_optimizers(py::module_& m) {
  g_budget_exhausted = PyErr_NewExceptionWithDoc(
      "receptune.BudgetExhausted",
      "Raised by ProblemView.fitness / fitness_batch once the run's evaluation budget or time limit is "
      "used up. Let it propagate out of minimize(): the run then ends as budget_exhausted / time_limit. "
      "Attributes: status ('budget_exhausted' or 'time_limit'), evaluations. A BaseException, so that "
      "`except Exception` does not swallow it.",
      PyExc_BaseException, nullptr);
  if (!g_budget_exhausted) throw py::error_already_set();
  m.attr("BudgetExhausted") = py::handle(g_budget_exhausted);

  py::class_<PyEvaluation>(m, "Evaluation", "One point as the gate judged it.")
      .def_property_readonly("f", [](const PyEvaluation& e) { return e.fx.f; }, "objective value")
      .def_property_readonly("c_ineq", [](const PyEvaluation& e) { return to_numpy(e.fx.c_ineq); },
                             "inequality constraints, met when <= constraint_tolerance")
      .def_property_readonly("c_eq", [](const PyEvaluation& e) { return to_numpy(e.fx.c_eq); },
                             "equality constraints, met when |c| <= constraint_tolerance")
      .def_property_readonly("violation", [](const PyEvaluation& e) { return e.e.violation; },
                             "total constraint violation (0 when feasible)")
      .def_property_readonly("fitness", [](const PyEvaluation& e) { return e.e.fitness; },
                             "one scalar for optimizers without constraints: f when feasible, else the penalty")
      .def_property_readonly("feasible", [](const PyEvaluation& e) { return e.e.feasible(); })
      .def("__repr__", [](const PyEvaluation& e) {
        return "<receptune.Evaluation f=" + receptune::detail::short_number(e.e.f) +
               (e.e.feasible() ? " feasible" : " violation=" + receptune::detail::short_number(e.e.violation)) + ">";
      });
  py::class_<PyBatch>(m, "BatchEvaluation", "Many points as the gate judged them (one row / entry per point).")
      .def_property_readonly("f", [](const PyBatch& b) { return to_numpy(b.f); })
      .def_property_readonly("c_ineq", [](const PyBatch& b) { return to_numpy(b.c_ineq); })
      .def_property_readonly("c_eq", [](const PyBatch& b) { return to_numpy(b.c_eq); })
      .def_property_readonly("violation", [](const PyBatch& b) { return to_numpy(b.violation); })
      .def_property_readonly("fitness", [](const PyBatch& b) { return to_numpy(b.fitness); })
      .def_property_readonly("feasible", [](const PyBatch& b) { return bools_to_numpy(b.feasible); })
      .def("__len__", [](const PyBatch& b) { return b.f.size(); });

  py::class_<ProblemView, std::shared_ptr<ProblemView>>(
      m, "ProblemView",
      "The problem a Python optimizer minimizes: a box and fitness(x), every evaluation counted by "
      "the run's gate (the same as for the built-in optimizers).")
      .def_property_readonly("dimension", [](const ProblemView& v) { return v.open().dimension(); })
      .def_property_readonly("lower", [](const ProblemView& v) { return to_numpy(v.open().lower()); })
      .def_property_readonly("upper", [](const ProblemView& v) { return to_numpy(v.open().upper()); })
      .def_property_readonly("bounds",
                             [](const ProblemView& v) {
                               const Tracker& t = v.open();
                               std::vector<std::pair<double, double>> b;
                               for (int i = 0; i < t.dimension(); ++i) b.emplace_back(t.lower()[i], t.upper()[i]);
                               return b;
                             },
                             "[(lower, upper)] per coordinate (scipy.optimize's bounds)")
      .def_property_readonly("inequality_count", [](const ProblemView& v) { return v.open().problem().inequality_count(); })
      .def_property_readonly("equality_count", [](const ProblemView& v) { return v.open().problem().equality_count(); })
      .def_property_readonly("constraint_tolerance",
                             [](const ProblemView& v) { return v.open().problem().constraint_tolerance(); })
      .def_property_readonly("target_value", [](const ProblemView& v) { return v.open().problem().target_value(); },
                             "a feasible f at or below it meets the problem's goal (-inf: none); for stop rules")
      .def_property_readonly("seed", [](const ProblemView& v) { return v.open().options().seed; })
      .def_property_readonly("budget", [](const ProblemView& v) { return v.open().options().budget; })
      .def_property_readonly("evaluations", [](const ProblemView& v) { return v.open().evaluations(); })
      .def_property_readonly("remaining_budget", [](const ProblemView& v) { return std::max(0L, v.open().remaining()); })
      .def_property_readonly("done", [](const ProblemView& v) { return v.open().done(); },
                             "True once the budget or the time limit is used up")
      .def_property_readonly("initial_population",
                             [](const ProblemView& v) {
                               const Tracker& t = v.open();
                               return rows_to_numpy(t.options().initial_population, t.dimension());
                             },
                             "starting points the design hands over (rows; may be empty)")
      .def_property_readonly("best_x",
                             [](const ProblemView& v) -> py::object {
                               const Tracker& t = v.open();
                               return t.has_best() ? py::object(to_numpy(t.best())) : py::object(py::none());
                             },
                             "the gate's best point so far (None before the first evaluation)")
      .def("fitness", &ProblemView::fitness, py::arg("x"),
           "Counted exact evaluation of one point (coordinates outside the box are clipped into it).")
      .def("fitness_batch", &ProblemView::fitness_batch, py::arg("X"),
           "Counted exact evaluation of the rows of X, in order; BudgetExhausted if the budget ends within.")
      .def("__repr__", [](const ProblemView& v) {
        return "<receptune.ProblemView of optimizer '" + v.optimizer() + "'>";
      });

  m.def("register_optimizer", &register_optimizer, py::arg("name"), py::arg("factory"), py::kw_only(),
        py::arg("options") = py::none(), py::arg("description") = "", py::arg("uses_constraints") = false,
        py::arg("replace") = false);
  m.def("unregister_optimizer", &unregister_optimizer, py::arg("name"));
  py::module_::import("atexit").attr("register")(py::cpp_function(&unregister_all));
}

}  // namespace receptune::python
