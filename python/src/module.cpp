// The `receptune._receptune` extension (docs/python.md): the library's analysis, simulation and
// design behind Python functions. The JSON records are built by the same library functions as the
// CLI's --json output (receptune/bench/requests.hpp, receptune/bench/design_text.hpp), so the dicts
// have the CLI's keys by construction. Every receptune::Error reaches Python as receptune.Error (a
// ValueError) with the CLI's one-line message; long computations run without the GIL.
#include <pybind11/complex.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <receptune/bench/design_text.hpp>
#include <receptune/bench/records.hpp>
#include <receptune/bench/requests.hpp>
#include <receptune/bench/runner.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/plugin_loader.hpp>
#include <receptune/registry.hpp>

#include "convert.hpp"
#include "number_text.hpp"
#include "python_optimizer.hpp"

namespace py = pybind11;
using namespace receptune;
using namespace receptune::bench;
using namespace receptune::python;

namespace {

// ---------------------------------------------------------------- the problem
// A loaded problem, shared (immutable) between the Python object and every computation.
struct PyProblem {
  std::shared_ptr<const Problem> p;
};

std::shared_ptr<const Problem> problem_from(const py::object& o) {
  if (py::isinstance<PyProblem>(o)) return o.cast<const PyProblem&>().p;
  if (py::isinstance<py::str>(o)) return std::make_shared<const Problem>(load_problem(o.cast<std::string>()));
  if (py::hasattr(o, "__fspath__")) return std::make_shared<const Problem>(load_problem(py::str(o).cast<std::string>()));
  throw Error("problem: expected a receptune.Problem, a bundled problem's name or a problem file's path");
}

const MatrixPlant* matrix_plant(const Problem& p) { return dynamic_cast<const MatrixPlant*>(p.plant.get()); }

py::object matrix_or_none(const Problem& p, Eigen::MatrixXd MatrixPlantData::*field) {
  const MatrixPlant* mp = matrix_plant(p);
  if (!mp) return py::none();
  return to_numpy(mp->data().*field);
}
py::object vector_or_none(const Problem& p, Eigen::VectorXd MatrixPlantData::*field) {
  const MatrixPlant* mp = matrix_plant(p);
  if (!mp) return py::none();
  return to_numpy(mp->data().*field);
}

// Frequencies from a scalar or a 1-D sequence: (values, was_scalar).
std::pair<Eigen::VectorXd, bool> frequencies_from(const py::object& w) {
  if (py::isinstance<py::float_>(w) || py::isinstance<py::int_>(w)) {
    Eigen::VectorXd v(1);
    v[0] = w.cast<double>();
    if (!std::isfinite(v[0])) throw Error("w: frequencies must be finite");
    return {v, true};
  }
  Eigen::VectorXd v = vector_from(w, "w");
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i])) throw Error("w: frequencies must be finite (entry " + std::to_string(i + 1) + ")");
  return {v, false};
}

// ---------------------------------------------------------------- loops
struct Setup {
  Problem problem;  // a copy: the Ms target may be overridden per call
  std::shared_ptr<const Controller> controller;
  std::shared_ptr<Loop> loop;
};

Setup make_setup(const py::object& problem, const std::string& controller, std::optional<double> ms = std::nullopt) {
  Setup s;
  s.problem = *problem_from(problem);
  s.controller = std::shared_ptr<const Controller>(controller_registry().create(controller));
  s.loop = std::make_shared<Loop>(s.problem.plant, s.controller, s.problem.delay);
  apply_ms_target(s.problem, ms);
  return s;
}

// Non-finite entries refused with the CLI's message for the same value on its command line
// ("--gains: 'nan' is not a finite number").
Eigen::VectorXd cli_finite(Eigen::VectorXd v, const std::string& flag) {
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (!std::isfinite(v[i]))
      throw Error(flag + ": '" + (std::isnan(v[i]) ? "nan" : v[i] > 0 ? "inf" : "-inf") + "' is not a finite number");
  return v;
}

Eigen::VectorXd gains_from(const py::object& gains, const Loop& loop) {
  Eigen::VectorXd theta = cli_finite(vector_from(gains, "gains"), "--gains");
  loop.check_gains(theta);
  return theta;
}

// ---------------------------------------------------------------- API
py::dict analyze(const py::object& problem, const std::string& controller, const py::object& gains,
                 const py::object& ms, const py::object& derivative_on, const py::object& setpoint_weights,
                 const py::object& horizon, const py::object& scenario, const py::object& noise_filter,
                 const py::object& saturation, const py::object& anti_windup) {
  Setup s = make_setup(problem, controller, optional_number(ms, "ms"));
  const Eigen::VectorXd theta = gains_from(gains, *s.loop);
  AnalysisRequest r;
  r.derivative_on = optional_text(derivative_on, "derivative_on");
  r.setpoint_weights = optional_text(setpoint_weights, "setpoint_weights");
  r.horizon = optional_number(horizon, "horizon");
  r.scenario = scenario.is_none() ? "" : scenario.cast<std::string>();
  r.noise_filter = optional_number(noise_filter, "noise_filter");
  r.saturation = optional_text(saturation, "saturation");
  r.anti_windup = optional_text(anti_windup, "anti_windup");
  const VerificationOptions vo = verification_options(r);
  nlohmann::json j;
  {
    py::gil_scoped_release release;
    j = analysis_json(s.problem, *s.loop, theta, verify(s.problem, *s.loop, theta, vo));
  }
  return to_python(j);
}

py::object loop_frequency_response(const py::object& problem, const std::string& controller,
                                                          const py::object& gains, const py::object& w) {
  Setup s = make_setup(problem, controller);
  const Eigen::VectorXd theta = gains_from(gains, *s.loop);
  const auto [freq, scalar] = frequencies_from(w);
  py::array_t<std::complex<double>> out(freq.size());
  std::complex<double>* o = out.mutable_data();
  {
    py::gil_scoped_release release;
    for (Eigen::Index i = 0; i < freq.size(); ++i) o[i] = s.loop->L(cplx(0.0, freq[i]), theta);
  }
  if (scalar) return py::cast(o[0]);
  return std::move(out);
}

py::dict simulate(const py::object& problem, const std::string& controller, const py::object& gains,
                  const py::object& scenario, const py::object& horizon, const py::object& derivative_on,
                  const py::object& setpoint_weights, const py::object& steps_per_delay, const py::object& output_row,
                  const py::object& record_every, const py::object& saturation, const py::object& anti_windup) {
  Setup s = make_setup(problem, controller);
  const Eigen::VectorXd theta = gains_from(gains, *s.loop);
  SimulationRequest r;
  r.scenario = scenario.is_none() ? "" : scenario.cast<std::string>();
  r.derivative_on = optional_text(derivative_on, "derivative_on");
  r.setpoint_weights = optional_text(setpoint_weights, "setpoint_weights");
  r.horizon = optional_number(horizon, "horizon");
  r.steps_per_delay = optional_integer(steps_per_delay, "steps_per_delay");
  if (!output_row.is_none()) r.output_row = finite_vector_from(output_row, "output_row");
  r.record = true;
  r.record_every = optional_integer(record_every, "record_every");
  r.saturation = optional_text(saturation, "saturation");
  r.anti_windup = optional_text(anti_windup, "anti_windup");
  const SimulationOptions o = simulation_options(s.problem, *s.controller, r);
  SimulationResult res;
  nlohmann::json j;
  {
    py::gil_scoped_release release;
    Simulator sim(*s.loop, o);
    res = sim.simulate(theta);
    j = simulation_json(s.problem, *s.loop, theta, o, res);
  }
  py::dict d = to_python(j);
  if (res.series) {
    const TimeSeries& ts = *res.series;
    const int n = s.problem.plant->dofs();
    d["t"] = to_numpy(ts.t);
    d["r"] = to_numpy(ts.r);
    d["y"] = to_numpy(ts.y);
    d["e"] = to_numpy(ts.e);
    d["u"] = to_numpy(ts.u);
    d["w"] = to_numpy(ts.w);
    d["x"] = rows_to_numpy(ts.x, n);
    d["xdot"] = rows_to_numpy(ts.xdot, n);
  }
  return d;
}

py::dict design(const py::object& problem, const std::string& controller, const py::object& optimizer,
                const py::object& formulation, const py::object& objective, const py::object& ms,
                const py::object& seed, const py::object& budget, const py::object& threads, const py::object& initial,
                const py::dict& optimizer_options, const py::dict& options) {
  Setup s = make_setup(problem, controller);
  DesignText over;
  auto put = [&](const char* key, const py::handle& v) {
    if (!v.is_none()) over.values[key] = option_text(v, key, std::string(key) == "saturation" || std::string(key) == "setpoint_weights");
  };
  put("optimizer", optimizer);
  put("formulation", formulation);
  put("objective", objective);
  put("ms", ms);
  put("seed", seed);
  put("budget", budget);
  // threads=None: all cores, as the CLI's design without --threads (the result is the same for any).
  put("threads", threads.is_none() ? py::object(py::int_(std::max(1u, std::thread::hardware_concurrency()))) : threads);
  for (const auto& [k, v] : options) put(py::str(k).cast<std::string>().c_str(), v);
  // No hang watchdog unless asked for (options={"idle_limit": S}): it ends the process, which in
  // an interpreter would end the user's session (a Python optimizer may sit in a debugger).
  if (!over.values.count("idle_limit")) over.values["idle_limit"] = "0";
  for (const auto& [k, v] : optimizer_options) {
    const std::string key = py::str(k).cast<std::string>();
    over.optimizer_options.push_back({"option." + key, option_text(v, key)});
  }
  DesignSpec spec = design_spec_with_overrides(s.problem, *s.loop, over);
  if (!initial.is_none()) spec.initial = cli_finite(vector_from(initial, "initial"), "--initial");
  nlohmann::json j;
  {
    py::gil_scoped_release release;
    const DesignOutcome out = run_design(s.problem, s.loop, spec);
    j = design_json(s.problem, *s.loop, spec, out);
  }
  py::dict d = to_python(j);
  for (const char* k : {"gains", "lower", "upper"}) d[k] = to_numpy(finite_vector_from(d[k], k));
  return d;
}

py::list controllers(const py::object& problem) {
  const nlohmann::json all = plugins_json();
  py::list out;
  for (const auto& c : all["controllers"]) {
    py::dict d = to_python(c);
    const std::string name = c["name"].get<std::string>();
    std::shared_ptr<const Controller> ctrl(controller_registry().create(name));
    if (problem.is_none()) {
      Eigen::VectorXd lo, hi;
      ctrl->default_bounds(2, lo, hi);
      d["parameters"] = c["gains_for_2_dof"].get<std::vector<std::string>>();
      d["lower"] = to_numpy(lo);
      d["upper"] = to_numpy(hi);
    } else {
      const std::shared_ptr<const Problem> p = problem_from(problem);
      try {
        auto loop = std::make_shared<Loop>(p->plant, ctrl, p->delay);
        Eigen::VectorXd lo, hi;
        search_box(*p, *loop, DesignSpec{}, lo, hi);
        d["parameters"] = loop->parameter_names();
        d["lower"] = to_numpy(lo);
        d["upper"] = to_numpy(hi);
      } catch (const Error& e) {
        d["parameters"] = py::none();  // the structure does not fit this plant (RE/RD on measured data)
        d["lower"] = py::none();
        d["upper"] = py::none();
        d["unavailable"] = e.what();
      }
    }
    out.append(d);
  }
  return out;
}

py::list optimizers() { return to_python(plugins_json()["optimizers"]); }

// The bench's observer for Python: each finished record goes to `progress(record)` (optional),
// called from a worker thread with the GIL re-acquired. An exception the callback raises stops the
// bench as a failing run does (the records written so far stay; `resume=True` continues): it
// propagates as the pybind11 error_already_set that holds the Python exception (its type, value
// and traceback, fetched under the GIL), run_bench rethrows it on the calling thread, and pybind11
// restores it there, so the caller gets the callback's own exception.
class PyBenchObserver : public BenchObserver {
 public:
  explicit PyBenchObserver(py::object progress) : progress_(std::move(progress)) {}
  void finished(const nlohmann::json& record) override {
    if (progress_.is_none() || failed_) return;  // after a failure, the runs still finishing are not reported
    py::gil_scoped_acquire gil;
    try {
      progress_(to_python(record));
    } catch (...) {
      failed_ = true;
      throw;
    }
  }

 private:
  py::object progress_;  // destroyed by bench() with the GIL held
  bool failed_ = false;  // finished() is called one at a time (runner.hpp)
};

py::dict bench_suite(const std::string& suite_path, const py::object& out_dir, const py::object& jobs, bool resume,
               const py::object& progress) {
  BenchOptions o;
  o.out_dir = out_dir.is_none() ? "" : py::str(out_dir).cast<std::string>();
  if (const auto j = optional_integer(jobs, "jobs")) {  // None: all cores, as the CLI without --jobs
    if (*j < 1 || *j > 1024) throw Error("jobs must be between 1 and 1024");
    o.jobs = *j;
  }
  o.resume = resume;
  PyBenchObserver observer(progress);
  BenchOutcome out;
  {
    py::gil_scoped_release release;
    out = run_bench(suite_path, o, observer);
  }
  py::dict d;
  d["runs_this_session"] = out.runs_this_session;
  d["records"] = out.records;
  d["wall_seconds"] = out.wall_seconds;
  d["files"] = out.files;
  return d;
}

py::list bench_records(const std::string& out_dir) {
  RecordFile f;
  {
    py::gil_scoped_release release;
    f = read_records((std::filesystem::path(out_dir) / "runs.jsonl").string());
  }
  py::list l;
  for (const auto& r : f.records) l.append(to_python(r));
  return l;
}

}  // namespace

PYBIND11_MODULE(_receptune, m) {
  m.doc() = "receptune: robust delayed-feedback controllers from receptances (C++ core).";
  static py::exception<Error> error(m, "Error", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      error(receptune::detail::one_line(e.what()).c_str());
    }
  });
  m.attr("__version__") = RECEPTUNE_VERSION_STRING;

  py::class_<PyProblem>(m, "Problem", "A design problem loaded from a TOML file (docs/problem-format.md).")
      .def_property_readonly("name", [](const PyProblem& p) { return p.p->name; })
      .def_property_readonly("description", [](const PyProblem& p) { return p.p->description; })
      .def_property_readonly("source_path", [](const PyProblem& p) { return p.p->source_path; })
      .def_property_readonly("n", [](const PyProblem& p) { return p.p->plant->dofs(); }, "degrees of freedom")
      .def_property_readonly("delay", [](const PyProblem& p) { return p.p->delay; }, "tau (s)")
      .def_property_readonly("ms", [](const PyProblem& p) { return p.p->ms; }, "robustness target Ms")
      .def_property_readonly("M", [](const PyProblem& p) { return matrix_or_none(*p.p, &MatrixPlantData::M); })
      .def_property_readonly("C", [](const PyProblem& p) { return matrix_or_none(*p.p, &MatrixPlantData::C); })
      .def_property_readonly("K", [](const PyProblem& p) { return matrix_or_none(*p.p, &MatrixPlantData::K); })
      .def_property_readonly("b", [](const PyProblem& p) { return vector_or_none(*p.p, &MatrixPlantData::b); })
      .def_property_readonly("l", [](const PyProblem& p) { return vector_or_none(*p.p, &MatrixPlantData::l); })
      .def_property_readonly("x0", [](const PyProblem& p) { return to_numpy(p.p->x0); })
      .def_property_readonly("v0", [](const PyProblem& p) { return to_numpy(p.p->v0); })
      .def_property_readonly("is_measured", [](const PyProblem& p) { return matrix_plant(*p.p) == nullptr; })
      .def_property_readonly("published",
                             [](const PyProblem& p) {
                               py::list l;
                               for (const auto& d : p.p->published) {
                                 py::dict e;
                                 e["controller"] = d.controller;
                                 e["label"] = d.label;
                                 e["gains"] = to_numpy(d.gains);
                                 e["gain_margin_db"] = d.gain_margin_db ? py::object(py::float_(*d.gain_margin_db)) : py::none();
                                 l.append(e);
                               }
                               return l;
                             })
      .def("receptance",
           [](const PyProblem& p, const py::object& w) -> py::object {
             const auto [freq, scalar] = frequencies_from(w);
             const int n = p.p->plant->dofs();
             py::array_t<std::complex<double>> out({static_cast<py::ssize_t>(freq.size()), static_cast<py::ssize_t>(n)});
             auto r = out.mutable_unchecked<2>();
             {
               py::gil_scoped_release release;
               for (Eigen::Index i = 0; i < freq.size(); ++i) {
                 const Eigen::VectorXcd h = p.p->plant->receptance_column(cplx(0.0, freq[i]));
                 for (int k = 0; k < n; ++k) r(i, k) = h[k];
               }
             }
             if (scalar) return out[py::int_(0)];
             return std::move(out);
           },
           py::arg("w"))
      .def("output_receptance",
           [](const PyProblem& p, const py::object& w) -> py::object {
             const auto [freq, scalar] = frequencies_from(w);
             py::array_t<std::complex<double>> out(freq.size());
             std::complex<double>* o = out.mutable_data();
             {
               py::gil_scoped_release release;
               for (Eigen::Index i = 0; i < freq.size(); ++i) o[i] = p.p->plant->output_receptance(cplx(0.0, freq[i]));
             }
             if (scalar) return py::cast(o[0]);
             return std::move(out);
           },
           py::arg("w"))
      .def("__repr__", [](const PyProblem& p) {
        return "<receptune.Problem '" + p.p->name + "': " + std::to_string(p.p->plant->dofs()) + " DOF, delay " +
               receptune::detail::exact_number(p.p->delay) + " s, Ms " + receptune::detail::exact_number(p.p->ms) + ">";
      });

  m.def("load_problem", [](const py::object& name_or_path) { return PyProblem{problem_from(name_or_path)}; },
        py::arg("name_or_path"));
  m.def("problems", []() { return bundled_problem_names(); });
  m.def("load_plugin", [](const std::string& path) { load_plugin(path); }, py::arg("path"));
  m.def("loaded_plugins", []() { return loaded_plugins(); });
  m.def("controllers", &controllers, py::arg("problem") = py::none());
  m.def("optimizers", &optimizers);
  m.def("analyze", &analyze, py::arg("problem"), py::arg("controller"), py::arg("gains"), py::kw_only(),
        py::arg("ms") = py::none(), py::arg("derivative_on") = py::none(), py::arg("setpoint_weights") = py::none(),
        py::arg("horizon") = py::none(), py::arg("scenario") = py::none(), py::arg("noise_filter") = py::none(),
        py::arg("saturation") = py::none(), py::arg("anti_windup") = py::none());
  m.def("loop_frequency_response", &loop_frequency_response, py::arg("problem"), py::arg("controller"),
        py::arg("gains"), py::arg("w"));
  m.def("simulate", &simulate, py::arg("problem"), py::arg("controller"), py::arg("gains"),
        py::arg("scenario") = py::none(), py::arg("horizon") = py::none(), py::kw_only(),
        py::arg("derivative_on") = py::none(), py::arg("setpoint_weights") = py::none(), py::arg("steps_per_delay") = py::none(),
        py::arg("output_row") = py::none(), py::arg("record_every") = py::none(), py::arg("saturation") = py::none(),
        py::arg("anti_windup") = py::none());
  m.def("design", &design, py::arg("problem"), py::arg("controller"), py::arg("optimizer") = py::none(),
        py::arg("formulation") = py::none(), py::arg("objective") = py::none(), py::arg("ms") = py::none(),
        py::arg("seed") = py::none(), py::arg("budget") = py::none(), py::arg("threads") = py::none(),
        py::arg("initial") = py::none(),
        py::arg("optimizer_options") = py::dict(), py::arg("options") = py::dict());

  m.def("bench", &bench_suite, py::arg("suite_path"), py::arg("out_dir") = py::none(), py::kw_only(), py::arg("jobs") = py::none(),
        py::arg("resume") = false, py::arg("progress") = py::none());
  m.def("bench_records", &bench_records, py::arg("out_dir"));

  bind_python_optimizers(m);

  // The CLI loads RECEPTUNE_PLUGIN_PATH at start; so does the module at import.
  load_plugins_from_environment();
}
