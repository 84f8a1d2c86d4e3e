#include <receptune/formulation.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>

#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>

namespace receptune {

namespace {
std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}
constexpr double kUnstable = 1e9, kInfeasible = 1e6;
}  // namespace

FormulationKind formulation_from_string(const std::string& s) {
  const std::string t = lower(s);
  if (t == "f1") return FormulationKind::F1;
  if (t == "f2") return FormulationKind::F2;
  if (t == "f3") return FormulationKind::F3;
  if (t == "f4") return FormulationKind::F4;
  if (t == "f5") return FormulationKind::F5;
  throw Error("unknown formulation '" + s + "' (known: F1, F2, F3, F4, F5)");
}

PerformanceIndex index_from_string(const std::string& s) {
  const std::string t = lower(s);
  if (t == "iae") return PerformanceIndex::IAE;
  if (t == "ise") return PerformanceIndex::ISE;
  if (t == "itae") return PerformanceIndex::ITAE;
  if (t == "itse") return PerformanceIndex::ITSE;
  if (t == "tangency" || t == "h") return PerformanceIndex::Tangency;
  throw Error("unknown objective '" + s + "' (known: iae, ise, itae, itse, tangency)");
}

std::string to_string(FormulationKind f) { return "F" + std::to_string(static_cast<int>(f) + 1); }
std::string to_string(PerformanceIndex i) {
  switch (i) {
    case PerformanceIndex::IAE: return "iae";
    case PerformanceIndex::ISE: return "ise";
    case PerformanceIndex::ITAE: return "itae";
    case PerformanceIndex::ITSE: return "itse";
    case PerformanceIndex::Tangency: return "tangency";
  }
  return "?";
}

void FormulationOptions::validate() const {
  if (!(ms > 1.0) || !std::isfinite(ms)) throw Error("Ms target must be a finite number > 1 (got " + std::to_string(ms) + ")");
  if (!(alpha >= 0.0 && alpha <= 1.0)) throw Error("F4 weight alpha must be in [0, 1] (got " + std::to_string(alpha) + ")");
  if (!(tangency_tol > 0.0)) throw Error("tangency tolerance must be > 0");
  if (!(softmin_rho > 0.0)) throw Error("soft-min sharpness must be > 0");
  if (!(simulation.horizon > 0.0) || !std::isfinite(simulation.horizon)) throw Error("horizon must be a finite number > 0");
}

bool DesignObjective::needs_simulation() const {
  switch (o_.kind) {
    case FormulationKind::F1:
    case FormulationKind::F2: return false;
    case FormulationKind::F3:
    case FormulationKind::F4: return true;
    case FormulationKind::F5: return o_.objective != PerformanceIndex::Tangency;
  }
  return false;
}

DesignObjective::DesignObjective(std::shared_ptr<const Loop> loop, FormulationOptions options, Eigen::VectorXd lower,
                                 Eigen::VectorXd upper)
    : loop_(std::move(loop)), o_(std::move(options)), lower_(std::move(lower)), upper_(std::move(upper)) {
  o_.validate();
  const int p = loop_->gains();
  if (lower_.size() != p || upper_.size() != p)
    throw Error("search box has " + std::to_string(lower_.size()) + " entries, the controller has " +
                std::to_string(p) + " gains");
  for (int k = 0; k < p; ++k)
    if (!(lower_[k] < upper_[k]) || !std::isfinite(lower_[k]) || !std::isfinite(upper_[k]))
      throw Error("search box: lower bound of " + loop_->parameter_names()[static_cast<size_t>(k)] +
                  " must be finite and below the upper bound");
  if (o_.kind == FormulationKind::F3 && o_.objective == PerformanceIndex::Tangency)
    o_.objective = PerformanceIndex::IAE;
  LoopGridOptions go = o_.grid;
  go.lower = lower_;
  go.upper = upper_;
  grid_ = std::make_shared<LoopGrid>(loop_, go);
  ws_ = grid_->make_workspace();
  if (needs_simulation()) {
    if (!dynamic_cast<const MatrixPlant*>(&loop_->plant()))
      throw Error("formulation " + to_string(o_.kind) + " with a time-domain objective needs a matrix plant "
                  "(measured FRF data cannot be simulated); use --objective tangency or F1/F2");
    sim_ = std::make_unique<Simulator>(*loop_, o_.simulation);
  }
}

DesignObjective::DesignObjective(const DesignObjective& other)
    : Objective(other), loop_(other.loop_), o_(other.o_), lower_(other.lower_), upper_(other.upper_),
      grid_(other.grid_), ws_(other.grid_->make_workspace()), last_(other.last_) {
  if (other.sim_) sim_ = std::make_unique<Simulator>(*other.sim_);
}

GridAssessment DesignObjective::assess(const Eigen::VectorXd& x) {
  GridAssessment a;
  grid_->assess(x, ws_, a);
  return a;
}

double DesignObjective::time_index(const Eigen::VectorXd& x) {
  const TimeIndices t = sim_->simulate(x).indices;
  switch (o_.objective) {
    case PerformanceIndex::ISE: return t.ise;
    case PerformanceIndex::ITAE: return t.itae;
    case PerformanceIndex::ITSE: return t.itse;
    default: return t.iae;
  }
}

Evaluation DesignObjective::evaluate(const Eigen::VectorXd& x) {
  GridAssessment a;
  grid_->assess(x, ws_, a);
  Evaluation e;
  e.stable = a.stable;
  const double target = 1.0 / o_.ms;
  const double d = a.min_distance;
  e.tangency = (d - target) * (d - target);
  const double left_target = -1.0 + target;
  const double left_violation =
      std::isfinite(a.leftmost_real_crossing) ? std::max(0.0, left_target - a.leftmost_real_crossing) : 0.0;
  // Time-domain indices only for stable candidates (an unstable one is ranked by its penalty).
  const bool sim = needs_simulation() && e.stable;
  const double J = sim ? time_index(x) : 0.0;
  switch (o_.kind) {
    case FormulationKind::F1:
      e.objective = e.tangency;
      e.violation = left_violation;
      break;
    case FormulationKind::F2: {
      const double off = std::isfinite(a.leftmost_real_crossing) ? a.leftmost_real_crossing - left_target : 1.0;
      e.objective = e.tangency + off * off;
      e.violation = left_violation;
      break;
    }
    case FormulationKind::F3:
      e.objective = J;
      e.violation = std::max(0.0, e.tangency - o_.tangency_tol);
      break;
    case FormulationKind::F4:
      e.objective = o_.alpha * e.tangency + (1.0 - o_.alpha) * J;
      e.violation = 0.0;
      break;
    case FormulationKind::F5:
      e.objective = o_.objective == PerformanceIndex::Tangency ? e.tangency : J;
      e.violation = std::max(0.0, target * (1.0 + o_.ms_safety) - d);
      break;
  }
  if (!std::isfinite(e.objective)) e.objective = kInfeasible;
  if (!e.stable) {
    const int z = loop_->plant().poles().rhp_count - a.encirclements_ccw;
    e.fitness = kUnstable * (1.0 + std::abs(z)) + kInfeasible * std::min(1.0, a.winding_residual) +
                kInfeasible * std::min(a.high_frequency_gain, 10.0);
    e.objective = needs_simulation() ? e.fitness : e.objective;
  } else if (e.violation > 0.0) {
    e.fitness = kInfeasible * (1.0 + e.violation);
  } else {
    e.fitness = e.objective;
  }
  last_ = e;
  return e;
}

int DesignObjective::constraint_count() const {
  const int hf = loop_->controller().neutral() ? 1 : 0;
  switch (o_.kind) {
    case FormulationKind::F1:
    case FormulationKind::F2:
    case FormulationKind::F5: return 1 + hf;
    case FormulationKind::F3: return 2 + hf;
    case FormulationKind::F4: return hf;
  }
  return hf;
}

// Soft-min of d_i = |1 + L_i| over the grid (ws_.L must hold L for x), with its exact gradient.
double DesignObjective::smooth_distance(const Eigen::VectorXd& x, Eigen::VectorXd* grad) {
  const Eigen::MatrixXcd& phi = grid_->regressor();
  if (!grid_->linear()) grad = nullptr;  // gradients by differences (evaluate_constrained)
  const Eigen::Index N = ws_.L.size();
  double dmin = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < N; ++i) dmin = std::min(dmin, std::abs(1.0 + ws_.L[i]));
  const double rho = o_.softmin_rho;
  double S = 0.0;
  if (grad) grad->setZero(x.size());
  for (Eigen::Index i = 0; i < N; ++i) {
    const cplx z = 1.0 + ws_.L[i];
    const double di = std::abs(z);
    const double wi = std::exp(-rho * (di - dmin));
    if (wi < 1e-300) continue;
    S += wi;
    if (grad && di > 0)
      for (Eigen::Index k = 0; k < x.size(); ++k) (*grad)[k] += wi * (std::conj(z) * phi(i, k)).real() / di;
  }
  if (grad) *grad /= S;
  return dmin - std::log(S) / rho;
}

void DesignObjective::evaluate_constrained(const Eigen::VectorXd& x, double& f, Eigen::VectorXd* grad_f,
                                           Eigen::VectorXd& c, Eigen::MatrixXd* jac) {
  const int p = dimension();
  if (!grid_->linear() && (grad_f || jac)) {
    // No regressor: forward differences of the smooth values (p extra assessments).
    evaluate_constrained(x, f, nullptr, c, nullptr);
    const Evaluation e0 = last_;
    if (grad_f) grad_f->resize(p);
    if (jac) jac->resize(c.size(), p);
    for (int k = 0; k < p; ++k) {
      Eigen::VectorXd y = x;
      const double hstep = 1e-6 * std::max(1.0, std::abs(x[k]));
      y[k] = x[k] + hstep <= upper_[k] ? x[k] + hstep : x[k] - hstep;
      double fk;
      Eigen::VectorXd ck;
      evaluate_constrained(y, fk, nullptr, ck, nullptr);
      const double dx = y[k] - x[k];
      if (grad_f) (*grad_f)[k] = (fk - f) / dx;
      if (jac) jac->col(k) = (ck - c) / dx;
    }
    last_ = e0;
    return;
  }
  Evaluation e = evaluate(x);  // also leaves L(jw_i) for x in ws_.L
  Eigen::VectorXd gd(p);
  const double ds = smooth_distance(x, &gd);
  const double target = 1.0 / o_.ms;
  c.resize(constraint_count());
  if (jac) jac->setZero(constraint_count(), p);
  int ci = 0;
  auto set = [&](double value, const Eigen::VectorXd& g) {
    c[ci] = value;
    if (jac) jac->row(ci) = g.transpose();
    ++ci;
  };
  // Objective: analytic for the distance terms, forward differences for the rest.
  auto time_part = [&](const Eigen::VectorXd& y) { return sim_ ? time_index(y) : 0.0; };
  auto fd = [&](auto&& fun, double f0, Eigen::VectorXd& g) {
    for (int k = 0; k < p; ++k) {
      Eigen::VectorXd y = x;
      const double hstep = 1e-4 * std::max(1.0, std::abs(x[k]));
      y[k] += hstep;
      g[k] = (fun(y) - f0) / hstep;
    }
  };
  Eigen::VectorXd g = Eigen::VectorXd::Zero(p);
  switch (o_.kind) {
    case FormulationKind::F1:
      f = (ds - target) * (ds - target);
      g = 2.0 * (ds - target) * gd;
      set(target - ds, -gd);
      break;
    case FormulationKind::F2: {
      f = e.objective;
      if (grad_f) {
        auto fun = [&](const Eigen::VectorXd& y) {
          Evaluation ey = evaluate(y);
          return ey.objective;
        };
        fd(fun, f, g);
        evaluate(x);
      }
      set(target - ds, -gd);
      break;
    }
    case FormulationKind::F3: {
      const double s = std::sqrt(o_.tangency_tol);
      f = e.stable ? time_part(x) : e.fitness;
      if (grad_f && e.stable) fd(time_part, f, g);
      set(target - s - ds, -gd);
      set(ds - target - s, gd);
      break;
    }
    case FormulationKind::F4: {
      const double J = e.stable ? time_part(x) : e.fitness;
      f = o_.alpha * (ds - target) * (ds - target) + (1.0 - o_.alpha) * J;
      if (grad_f && e.stable) {
        Eigen::VectorXd gJ(p);
        fd(time_part, J, gJ);
        g = o_.alpha * 2.0 * (ds - target) * gd + (1.0 - o_.alpha) * gJ;
      }
      break;
    }
    case FormulationKind::F5:
      if (o_.objective == PerformanceIndex::Tangency) {
        f = (ds - target) * (ds - target);
        g = 2.0 * (ds - target) * gd;
      } else {
        f = e.stable ? time_part(x) : e.fitness;
        if (grad_f && e.stable) fd(time_part, f, g);
      }
      set(target * (1.0 + o_.ms_safety) - ds, -gd);
      break;
  }
  if (loop_->controller().neutral() && !grid_->linear()) {
    set(loop_->high_frequency_gain(x).value_or(0.0) - (1.0 - target), Eigen::VectorXd::Zero(p));
  } else if (loop_->controller().neutral()) {
    const Eigen::VectorXcd& psi = grid_->high_frequency_regressor();
    const cplx Linf = psi.transpose() * x.cast<cplx>();
    const double m = std::abs(Linf);
    Eigen::VectorXd gm = Eigen::VectorXd::Zero(p);
    if (m > 0)
      for (int k = 0; k < p; ++k) gm[k] = (std::conj(Linf) * psi[k]).real() / m;
    set(m - (1.0 - target), gm);
  }
  if (grad_f) *grad_f = g;
  last_ = e;
}

std::vector<Eigen::VectorXd> detuned_population(DesignObjective& objective, const Eigen::VectorXd& theta0, int count,
                                                long& evaluations, double shrink) {
  std::vector<Eigen::VectorXd> pop;
  Eigen::VectorXd lo, hi;
  objective.bounds(lo, hi);
  auto clip = [&](Eigen::VectorXd t) {
    for (Eigen::Index k = 0; k < t.size(); ++k) t[k] = std::min(std::max(t[k], lo[k]), hi[k]);
    return t;
  };
  Eigen::VectorXd theta = clip(theta0);
  bool stable = false;
  for (int k = 0; k < 60 && count > 0; ++k) {
    ++evaluations;
    if (objective.assess(theta).stable) {
      stable = true;
      break;
    }
    theta = clip(theta * shrink);
  }
  if (stable) {
    const int m = std::max(1, count / 2);
    for (int j = m; j >= 1; --j) pop.push_back(clip(theta * (static_cast<double>(j) / m)));
  }
  // Stable points of a Halton sample of the box (deterministic).
  static const int primes[] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71};
  const int p = objective.dimension();
  for (long i = 1; static_cast<int>(pop.size()) < count && i <= 40L * count; ++i) {
    Eigen::VectorXd x(p);
    for (int k = 0; k < p; ++k) {
      const int base = primes[k % 20];
      double f = 1.0, r = 0.0;
      for (long n = i; n > 0; n /= base) {
        f /= base;
        r += f * static_cast<double>(n % base);
      }
      x[k] = lo[k] + r * (hi[k] - lo[k]);
    }
    ++evaluations;
    if (objective.assess(x).stable) pop.push_back(x);
  }
  return pop;
}

}  // namespace receptune
