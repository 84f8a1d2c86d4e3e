#include "ipopt_optimizer.hpp"

#include <IpIpoptApplication.hpp>
#include <IpJournalist.hpp>
#include <IpTNLP.hpp>

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <mutex>
#include <sstream>
#include <vector>

#include <receptune/error.hpp>
#include <receptune/registry.hpp>

namespace receptune {

namespace {

using Ipopt::Index;
using Ipopt::Number;

/// The formulation as an Ipopt TNLP: n gains, m constraints c_i(x) <= 0, a dense Jacobian.
class TrackedNlp : public Ipopt::TNLP {
 public:
  TrackedNlp(Tracker& tracker, const Eigen::VectorXd& start, int m, double margin, long stall_iterations)
      : tracker_(tracker), start_(start), n_(tracker.dimension()), m_(m), margin_(margin),
        stall_iterations_(stall_iterations), x_(n_), grad_(n_), c_(m), jac_(m, n_) {}

  bool stopped() const { return stopped_; }
  /// This start ended by the progress rule (IpoptOptions::stall_iterations).
  bool stalled() const { return stalled_; }
  /// The next start from x0 (the same NLP object: IpoptApplication::ReOptimizeTNLP reuses the
  /// algorithm's objects, MUMPS instance included).
  void restart(const Eigen::VectorXd& x0) {
    start_ = x0;
    cached_ = false;
    stalled_ = false;
    objective_.clear();
  }
  std::exception_ptr error() const { return error_; }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = n_;
    m = m_;
    nnz_jac_g = n_ * m_;
    nnz_h_lag = 0;  // limited-memory Hessian
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index, Number* x_l, Number* x_u, Index, Number* g_l, Number* g_u) override {
    for (int j = 0; j < n_; ++j) {
      x_l[j] = tracker_.lower()[j];
      x_u[j] = tracker_.upper()[j];
    }
    for (int i = 0; i < m_; ++i) {
      g_l[i] = -1e19;  // Ipopt's default nlp_lower_bound_inf: no lower bound
      g_u[i] = -margin_;
    }
    return true;
  }

  bool get_starting_point(Index, bool init_x, Number* x, bool init_z, Number*, Number*, Index,
                          bool init_lambda, Number*) override {
    if (!init_x || init_z || init_lambda) return false;
    Eigen::Map<Eigen::VectorXd>(x, n_) = start_;
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& value) override {
    if (!evaluate(x)) return false;
    value = f_;
    return true;
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* grad) override {
    if (!evaluate(x)) return false;
    Eigen::Map<Eigen::VectorXd>(grad, n_) = grad_;
    return true;
  }
  bool eval_g(Index, const Number* x, bool, Index, Number* g) override {
    if (!evaluate(x)) return false;
    Eigen::Map<Eigen::VectorXd>(g, m_) = c_;
    return true;
  }
  bool eval_jac_g(Index, const Number* x, bool, Index, Index, Index* rows, Index* cols,
                  Number* values) override {
    if (values == nullptr) {  // structure: dense, row by row
      for (int i = 0, k = 0; i < m_; ++i)
        for (int j = 0; j < n_; ++j, ++k) {
          rows[k] = i;
          cols[k] = j;
        }
      return true;
    }
    if (!evaluate(x)) return false;
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(values, m_,
                                                                                      n_) = jac_;
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index, const Number*, const Number*, const Number*,
                         Index, const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {}

  bool intermediate_callback(Ipopt::AlgorithmMode mode, Index, Number obj_value, Number inf_pr, Number, Number,
                             Number, Number, Number, Number, Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    if (stopped_ || tracker_.done()) return false;
    // The progress rule: a start whose last stall_iterations iterates were all feasible (inf_pr <=
    // kFeasible) and whose objective fell by less than kStallDecrease of its value over them ends
    // here (a crawl on a kink of the sampled min|1+L|: at that pace the
    // 500 iterations of max_iter gain at most ~10 %); restoration-phase iterations reset the window.
    if (stall_iterations_ <= 0) return true;
    if (mode != Ipopt::RegularMode || !(inf_pr <= kFeasible)) {
      objective_.clear();
      return true;
    }
    objective_.push_back(obj_value);
    const std::size_t w = static_cast<std::size_t>(stall_iterations_);
    if (objective_.size() > w) {
      const double then = objective_[objective_.size() - 1 - w];
      if (!(then - obj_value > kStallDecrease * std::abs(then))) {
        stalled_ = true;
        return false;
      }
    }
    return true;
  }

 private:
  /// Evaluates x (one counted evaluation) unless it is the cached point; false to stop Ipopt.
  bool evaluate(const Number* xp) {
    const Eigen::Map<const Eigen::VectorXd> point(xp, n_);
    if (cached_ && point == x_) return true;
    if (stopped_ || tracker_.done()) {
      stopped_ = true;
      return false;
    }
    try {
      x_ = point;
      cached_ = false;
      tracker_.evaluate_model(x_, smooth_, &derivatives_);
      f_ = smooth_.f;
      c_ = smooth_.c_ineq;
      grad_ = derivatives_.grad_f;
      jac_ = derivatives_.jac_ineq;
      if (c_.size() != m_ || grad_.size() != n_ || (m_ > 0 && (jac_.rows() != m_ || jac_.cols() != n_)))
        throw ObjectiveFault("ipopt: the smooth model returned arrays of the wrong size (" +
                             std::to_string(c_.size()) + " constraints for " + std::to_string(m_) + ")");
      if (!std::isfinite(f_) || !c_.allFinite() || !grad_.allFinite() || !jac_.allFinite())
        throw ObjectiveFault("ipopt: the smooth model returned a non-finite value");
      cached_ = true;
      return true;
    } catch (...) {
      error_ = std::current_exception();
      stopped_ = true;
      return false;
    }
  }

  static constexpr double kFeasible = 1e-8;        // inf_pr of an iterate the rule judges
  static constexpr double kStallDecrease = 1e-2;  // relative decrease over the window

  Tracker& tracker_;
  Eigen::VectorXd start_;
  int n_, m_;
  double margin_;
  long stall_iterations_;
  std::vector<double> objective_;  // objective at the feasible iterates of the current window
  bool cached_ = false, stopped_ = false, stalled_ = false;
  Eigen::VectorXd x_;
  double f_ = 0.0;
  Eigen::VectorXd grad_, c_;
  Eigen::MatrixXd jac_;
  Fitness smooth_;
  ModelDerivatives derivatives_;
  std::exception_ptr error_;
};

/// Collects what Ipopt prints about the NLP (the derivative checker's report) into a string.
class CaptureJournal : public Ipopt::Journal {
 public:
  CaptureJournal() : Ipopt::Journal("receptune-derivative-checker", Ipopt::J_NONE) {}
  const std::string& text() const { return text_; }
  void clear() { text_.clear(); }

 protected:
  void PrintImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* s) override { text_ += s; }
  void PrintfImpl(Ipopt::EJournalCategory, Ipopt::EJournalLevel, const char* format,
                  va_list ap) override {
    char buffer[512];
    std::vsnprintf(buffer, sizeof buffer, format, ap);
    text_ += buffer;
  }
  void FlushBufferImpl() override {}

 private:
  std::string text_;
};

/// -1 when the checker's summary is absent, else the number of errors it reported.
int checker_errors(const std::string& text) {
  if (text.find("No errors detected by derivative checker.") != std::string::npos) return 0;
  const std::string key = "Derivative checker detected ";
  const auto at = text.find(key);
  if (at == std::string::npos) return -1;
  return std::atoi(text.c_str() + at + key.size());
}

std::string status_text(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "solved";
    case Ipopt::Solved_To_Acceptable_Level: return "solved to acceptable level";
    case Ipopt::Infeasible_Problem_Detected: return "infeasible problem detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "search direction too small";
    case Ipopt::Diverging_Iterates: return "diverging iterates";
    case Ipopt::User_Requested_Stop: return "stopped";
    case Ipopt::Feasible_Point_Found: return "feasible point found";
    case Ipopt::Maximum_Iterations_Exceeded: return "maximum iterations";
    case Ipopt::Restoration_Failed: return "restoration failed";
    case Ipopt::Error_In_Step_Computation: return "error in step computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "maximum CPU time";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "not enough degrees of freedom";
    case Ipopt::Invalid_Problem_Definition: return "invalid problem definition";
    case Ipopt::Invalid_Option: return "invalid option";
    case Ipopt::Invalid_Number_Detected: return "invalid number detected";
    default: return "Ipopt status " + std::to_string(static_cast<int>(s));
  }
}


std::mutex& ipopt_mutex() {
  static std::mutex m;
  return m;
}

}  // namespace

void IpoptOptions::describe(sdk::OptionTable& t) {
  IpoptOptions& o = *this;
  t.real("tol", o.tol, [](double v) { return v > 0.0; }, "a number > 0");
  t.integer("max_iter", o.max_iter, [](long v) { return v >= 1 && v <= 1000000000L; },
            "an integer >= 1");
  t.integer("restarts", o.restarts, [](long v) { return v >= -1; },
            "an integer >= 0, or -1 (restart while the budget lasts)");
  t.integer("stall_starts", o.stall_starts, [](long v) { return v >= -1; },
            "an integer >= 0 (0 disables the stop), or -1 (the default rule)");
  t.integer("stall_iterations", o.stall_iterations, [](long v) { return v >= -1; },
            "an integer >= 0 (0 disables the rule), or -1 (the default rule)");
  t.choice("mu_strategy", o.mu_strategy, {"monotone", "adaptive"});
  t.choice("mu_oracle", o.mu_oracle, {"quality-function", "probing", "loqo"});
  t.integer("limited_memory_max_history", o.limited_memory_max_history,
            [](long v) { return v >= 0 && v <= 1000; }, "an integer in [0, 1000]");
  t.choice("limited_memory_aug_solver", o.limited_memory_aug_solver, {"extended", "sherman-morrison"});
  t.integer("min_refinement_steps", o.min_refinement_steps, [](long v) { return v >= 0 && v <= 10; },
            "an integer in [0, 10] (Ipopt's max_refinement_steps)");
  t.integer("print_level", o.print_level, [](long v) { return v >= 0 && v <= 12; },
            "an integer in [0, 12]");
  t.real("constraint_margin", o.constraint_margin, [](double v) { return v >= 0.0; },
         "a number >= 0");
  t.choice("derivative_test", o.derivative_test, {"none", "first-order"});
  t.real("derivative_test_tol", o.derivative_test_tol, [](double v) { return v > 0.0; },
         "a number > 0");
}


void IpoptOptimizer::validate(const Objective& problem) const {
  if ((problem.has_model() ? problem.model_equality_count() : problem.equality_count()) > 0)
    throw Error("ipopt: equality constraints are not supported by this plugin yet");
  // mu_oracle chooses the barrier parameter of the adaptive strategy only: another rule than the
  // default, given with mu_strategy monotone, would be recorded but never used.
  if (options_.mu_strategy == "monotone" && options_.mu_oracle != IpoptOptions{}.mu_oracle)
    throw Error("ipopt: mu_oracle " + options_.mu_oracle +
                " has no effect with mu_strategy monotone (it sets the barrier parameter of the adaptive strategy); "
                "drop it or use mu_strategy adaptive");
}

std::string IpoptOptimizer::description() const {
  return "Ipopt interior point on the smooth constrained form, exact first derivatives, L-BFGS "
         "Hessian, multi-start from the initial population then random points";
}

OptimizationResult IpoptOptimizer::minimize(Tracker& tracker) {
  const IpoptOptions& o = options_;
  validate(tracker.problem());
  const int m = tracker.model_inequality_count();
  derivative_errors_ = -1;

  std::lock_guard<std::mutex> lock(ipopt_mutex());  // see the header: MUMPS is not thread-safe
  // One application per thread, reused by its runs (print_level 0; a console-printing run gets
  // its own): the options are set again for every run.
  thread_local Ipopt::SmartPtr<Ipopt::IpoptApplication> quiet_app;
  thread_local Ipopt::SmartPtr<CaptureJournal> quiet_journal;
  const bool reuse = o.print_level == 0;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<CaptureJournal> journal;
  if (reuse) {
    app = quiet_app;
    journal = quiet_journal;
  }
  if (Ipopt::IsNull(app)) {
    app = new Ipopt::IpoptApplication(o.print_level > 0);
    Ipopt::SmartPtr<Ipopt::OptionsList> options = app->Options();
    bool ok = options->SetIntegerValue("print_level", static_cast<Index>(o.print_level));
    options->SetStringValue("sb", "yes");  // banner off (an undocumented option of some versions)
    ok = ok && options->SetStringValue("hessian_approximation", "limited-memory");
    // Constraint values must really satisfy c(x) <= -margin at Ipopt's points, not a relaxed
    // version of it: the Tracker ranks feasible points first with no tolerance.
    ok = ok && options->SetNumericValue("bound_relax_factor", 0.0);
    if (!ok) throw Error("ipopt: the installed Ipopt rejected one of the options");
    std::istringstream no_options_file;  // never read ./ipopt.opt: results must not depend on cwd
    if (app->Initialize(no_options_file) != Ipopt::Solve_Succeeded)
      throw Error("ipopt: initialisation failed");
    journal = new CaptureJournal();
    journal->SetPrintLevel(Ipopt::J_NLP, Ipopt::J_WARNING);
    app->Jnlst()->AddJournal(Ipopt::GetRawPtr(journal));
    if (reuse) {
      quiet_app = app;
      quiet_journal = journal;
    }
  }
  journal->clear();
  Ipopt::SmartPtr<Ipopt::OptionsList> options = app->Options();
  bool ok = options->SetNumericValue("tol", o.tol);
  ok = ok && options->SetIntegerValue("max_iter", static_cast<Index>(o.max_iter));
  ok = ok && options->SetStringValue("mu_strategy", o.mu_strategy);
  ok = ok && options->SetStringValue("mu_oracle", o.mu_oracle);
  ok = ok && options->SetIntegerValue("limited_memory_max_history", static_cast<Index>(o.limited_memory_max_history));
  ok = ok && options->SetStringValue("limited_memory_aug_solver", o.limited_memory_aug_solver);
  ok = ok && options->SetIntegerValue("min_refinement_steps", static_cast<Index>(o.min_refinement_steps));
  ok = ok && options->SetStringValue("derivative_test", o.derivative_test);
  ok = ok && options->SetNumericValue("derivative_test_tol", o.derivative_test_tol);
  if (!ok) throw Error("ipopt: the installed Ipopt rejected one of the options");

  sdk::StartPoints starts(tracker, tracker.options().seed, "ipopt");
  sdk::Restarts restarts(o.restarts, sdk::rule_setting(tracker, o.stall_starts, sdk::kDefaultStallStarts));
  const long stall_iterations = sdk::rule_setting(tracker, o.stall_iterations, kDefaultStallIterations);
  restarts.use_start_points(starts);
  Ipopt::SmartPtr<TrackedNlp> nlp;
  const RunStatus run_status = restarts.run(tracker, [&](long started) {
    if (started == 1) options->SetStringValue("derivative_test", "none");  // first start only
    Ipopt::ApplicationReturnStatus status;
    // The first start builds Ipopt's algorithm (and the MUMPS instance, whose set-up cost more
    // than the solve on small problems); the later ones reuse it: same NLP structure, new point.
    const Eigen::VectorXd x0 = starts.next();
    bool fresh = Ipopt::IsNull(nlp);
    if (!fresh) {
      nlp->restart(x0);
      try {
        status = app->ReOptimizeTNLP(Ipopt::GetRawPtr(nlp));
      } catch (const Ipopt::IpoptException&) {
        // Ipopt refused to re-optimise (seen after some ends of the previous start): build the
        // algorithm again for this start (what the gate counted so far stays counted).
        if (nlp->error()) std::rethrow_exception(nlp->error());
        fresh = true;
      }
    }
    if (fresh) {
      nlp = new TrackedNlp(tracker, x0, m, o.constraint_margin, stall_iterations);
      status = app->OptimizeTNLP(Ipopt::GetRawPtr(nlp));
    }
    if (nlp->error()) std::rethrow_exception(nlp->error());
    if (status == Ipopt::Invalid_Option || status == Ipopt::Invalid_Problem_Definition ||
        status == Ipopt::Insufficient_Memory || status == Ipopt::Internal_Error ||
        status == Ipopt::Unrecoverable_Exception || status == Ipopt::NonIpopt_Exception_Thrown)
      throw Error("ipopt: " + status_text(status));
    if (started == 0 && o.derivative_test != "none") derivative_errors_ = checker_errors(journal->text());
    if (nlp->stalled() && !nlp->stopped())
      return sdk::StartOutcome{"no progress in " + std::to_string(stall_iterations) + " iterations",
                               RunStatus::stalled, false};
    const bool solved = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
    return sdk::StartOutcome{status_text(status), solved ? RunStatus::converged : RunStatus::finished,
                             nlp->stopped() || status == Ipopt::User_Requested_Stop};
  });
  std::string reason = "ipopt, " + restarts.summary() + ": " + restarts.last();
  if (o.derivative_test != "none")
    reason += derivative_errors_ < 0 ? ", derivative checker did not report"
                                     : ", derivative checker: " +
                                           std::to_string(derivative_errors_) + " error(s)";
  return tracker.result(reason, run_status);
}

// Registered by lazy_optimizers.cpp; built into receptune_optimizer_module (optimizer_module.cpp).

}  // namespace receptune
