#include <receptune/formulation.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <sstream>

#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/roots.hpp>
#include <receptune/sdk/random.hpp>
#include <receptune/sdk/sampling.hpp>

#include "batch_pool.hpp"
#include "interval_search.hpp"
#include "number_text.hpp"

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
  if (!(ms > 1.0) || !std::isfinite(ms)) throw Error("Ms target must be a finite number > 1 (got " + detail::exact_number(ms) + ")");
  if (!(alpha >= 0.0 && alpha <= 1.0)) throw Error("F4 weight alpha must be in [0, 1] (got " + detail::exact_number(alpha) + ")");
  if (!(tangency_tol > 0.0)) throw Error("tangency tolerance must be > 0");
  if (!(softmin_rho > 0.0)) throw Error("soft-min sharpness must be > 0");
  if (!(simulation.horizon > 0.0) || !std::isfinite(simulation.horizon)) throw Error("horizon must be a finite number > 0");
  auto positive = [](const std::optional<double>& v, const char* key) {
    if (v && (!(*v > 0.0) || !std::isfinite(*v)))
      throw Error(std::string(key) + " must be a finite number > 0 (got " + detail::exact_number(*v) + ")");
  };
  positive(mt, "mt");
  positive(max_effort, "max_effort");
  positive(noise_gain, "noise_gain");
  if (min_damping && !(*min_damping >= 0.0 && *min_damping < 1.0))
    throw Error("min_damping must be in [0, 1) (got " + detail::exact_number(*min_damping) + ")");
  if (!(noise_filter > 1.0) || !std::isfinite(noise_filter))
    throw Error("noise_filter (the N of the PID derivative filter) must be a finite number > 1");
  if (!(search_step_accuracy >= 0.0) || !std::isfinite(search_step_accuracy))
    throw Error("search_step_accuracy must be a finite number >= 0 (0: the documented step)");
}

int FormulationOptions::practical_count() const {
  return (mt ? 1 : 0) + (noise_gain ? 1 : 0) + (max_effort ? 1 : 0) + (min_damping ? 1 : 0);
}

double rule_crossing(double leftmost, double nearest_to_minus_one, int rhp_poles) {
  return rhp_poles > 0 ? nearest_to_minus_one : leftmost;
}

double real_axis_violation(double x, double ms, int rhp_poles, double margin) {
  if (!std::isfinite(x)) return 0.0;
  const double r = (1.0 / ms) * (1.0 + margin);
  if (rhp_poles > 0) return std::max(0.0, r - std::abs(x + 1.0));
  return std::max(0.0, -1.0 + r - x);
}

double real_axis_offset(double x, double ms, int rhp_poles) {
  if (!std::isfinite(x)) return 1.0;
  return rhp_poles > 0 ? std::abs(x + 1.0) - 1.0 / ms : x - (-1.0 + 1.0 / ms);
}

MsRequirement ms_requirement(const NyquistReport& n, const FormulationOptions& f) {
  MsRequirement r;
  std::ostringstream os;
  os.precision(6);
  const double h = (n.min_distance - 1.0 / f.ms) * (n.min_distance - 1.0 / f.ms);
  const std::string name = to_string(f.kind);
  if (!n.stable) {
    r.constraint = f.kind == FormulationKind::F3 || f.kind == FormulationKind::F5;
    r.text = "NOT met (the closed loop is not verified stable)";
    return r;
  }
  switch (f.kind) {
    case FormulationKind::F5:
      r.constraint = true;
      r.met = n.ms <= f.ms * (1.0 + 1e-6);
      os << (r.met ? "met" : "NOT met") << " (F5 constraint Ms <= target, 1e-6 relative slack)";
      break;
    case FormulationKind::F3:
      r.constraint = true;
      r.met = h <= f.tangency_tol * 1.0001;
      os << (r.met ? "met" : "NOT met") << " (F3 constraint: tangency h = " << h << (r.met ? " <= " : " > ")
         << f.tangency_tol << ", i.e. min|1+L| within " << std::sqrt(f.tangency_tol) << " of 1/Ms)";
      break;
    default:
      r.met = h <= f.tangency_tol * 1.0001;
      os << (r.met ? "reached" : "not reached") << " (" << name << " minimises the tangency h = " << h
         << (r.met ? " <= " : " > ") << f.tangency_tol << "; Ms is its objective, not a constraint";
      if (f.kind == FormulationKind::F2)
        os << "; its real-axis equality is a constraint, to (difference)^2 <= " << f.tangency_tol;
      os << ")";
      break;
  }
  r.text = os.str();
  return r;
}

std::string real_axis_rule_failure(const NyquistReport& n, const FormulationOptions& f) {
  std::ostringstream why;
  const double target = 1.0 / f.ms;
  const int P = n.rhp_poles;
  // Crossings of the negative real axis, x = -10^(-GM/20) for every reported gain margin.
  std::vector<double> xs;
  for (double db : n.gain_margins_db) xs.push_back(-std::pow(10.0, -db / 20.0));
  if (P == 0) {
    // Re L >= -1 + 1/Ms at every crossing <=> every gain margin >= -20 log10(1 - 1/Ms).
    const double gm_min = -20.0 * std::log10(1.0 - target);
    if (!n.gain_margins_db.empty() && n.gain_margins_db.front() < gm_min - 1e-3) {
      why << "a real-axis crossing lies left of -1 + 1/Ms (gain margin " << n.gain_margins_db.front() << " dB < "
          << gm_min << " dB)";
      return why.str();
    }
  } else {
    // Slack 1e-4 on |x + 1|, about the 1e-3 dB the P = 0 rule allows on the gain margin.
    for (double x : xs)
      if (real_axis_violation(x, f.ms, P) > 1e-4) {
        why << "a real-axis crossing at " << x << " lies inside the Ms disc (|Re L + 1| = " << std::abs(x + 1.0)
            << " < 1/Ms = " << target << ")";
        return why.str();
      }
  }
  if (f.kind != FormulationKind::F2) return "";
  if (xs.empty()) return "F2: the curve does not cross the negative real axis";
  double x = xs.front();  // leftmost (gain margins ascend)
  if (P > 0)
    for (double c : xs)
      if (std::abs(c + 1.0) < std::abs(x + 1.0)) x = c;
  const double off = real_axis_offset(x, f.ms, P);
  if (off * off > f.tangency_tol * 1.0001) {
    if (P == 0)
      why << "F2: the leftmost real-axis crossing " << x << " is not at -1 + 1/Ms = " << -1.0 + target;
    else
      why << "F2: the real-axis crossing nearest to -1, " << x << ", is not on the Ms circle (|Re L + 1| = "
          << std::abs(x + 1.0) << ", 1/Ms = " << target << ")";
    why << " ((difference)^2 = " << off * off << " > " << f.tangency_tol << ")";
    return why.str();
  }
  return "";
}

bool DesignObjective::objective_is_time() const {
  switch (o_.kind) {
    case FormulationKind::F1:
    case FormulationKind::F2: return false;
    case FormulationKind::F3:
    case FormulationKind::F4: return true;
    case FormulationKind::F5: return o_.objective != PerformanceIndex::Tangency;
  }
  return false;
}

bool DesignObjective::needs_simulation() const { return objective_is_time() || o_.max_effort.has_value(); }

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
  const bool matrices = dynamic_cast<const MatrixPlant*>(&loop_->plant()) != nullptr;
  if (needs_simulation()) {
    if (!matrices && objective_is_time())
      throw Error("formulation " + to_string(o_.kind) + " with a time-domain objective needs a matrix plant "
                  "(measured FRF data cannot be simulated); use --objective tangency or F1/F2");
    if (!matrices) throw Error("max_effort needs a matrix plant (measured FRF data cannot be simulated)");
    check_scenario(loop_->controller(), o_.simulation.scenario);
    SimulationOptions so = o_.simulation;
    if (!o_.max_effort) so.retarded_step_accuracy = o_.search_step_accuracy;
    sim_ = std::make_unique<Simulator>(*loop_, so);
  }
  if (o_.min_damping && !matrices)
    throw Error("min_damping needs a matrix plant (closed-loop roots need M, C, K, not measured data)");
  init_practical();
  init_band_top();
}

double min_modulus_over_box(const Eigen::VectorXcd& a, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper) {
  // Zonotope c + sum t_k g_k, t_k in [-1, 1]; generators turned into the upper half-plane and
  // sorted by angle give its vertices, counter-clockwise.
  cplx c = 0.0;
  std::vector<cplx> g;
  for (Eigen::Index k = 0; k < a.size(); ++k) {
    c += a[k] * 0.5 * (lower[k] + upper[k]);
    cplx gk = a[k] * 0.5 * (upper[k] - lower[k]);
    if (gk.imag() < 0 || (gk.imag() == 0 && gk.real() < 0)) gk = -gk;
    if (gk != cplx(0.0)) g.push_back(gk);
  }
  if (g.empty()) return std::abs(c);
  std::sort(g.begin(), g.end(), [](cplx x, cplx y) { return std::arg(x) < std::arg(y); });
  std::vector<cplx> v;
  cplx z = c;
  for (const cplx& gk : g) z -= gk;
  for (const cplx& gk : g) v.push_back(z), z += 2.0 * gk;
  for (const cplx& gk : g) v.push_back(z), z -= 2.0 * gk;
  auto cross = [](cplx x, cplx y) { return x.real() * y.imag() - x.imag() * y.real(); };
  double area = 0.0;
  bool inside = true;
  double best = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < v.size(); ++i) {
    const cplx p = v[i], q = v[(i + 1) % v.size()], e = q - p;
    area += cross(p, q);
    inside = inside && cross(e, -p) >= 0.0;
    const double len2 = std::norm(e);
    const double t = len2 > 0 ? std::clamp(-(p.real() * e.real() + p.imag() * e.imag()) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, std::abs(p + t * e));
  }
  return inside && area > 0.0 ? 0.0 : best;
}

void DesignObjective::init_band_top() {
  const Plant& plant = loop_->plant();
  if (plant.evaluates_off_axis() || loop_->controller().neutral() || !std::isfinite(plant.max_frequency())) return;
  band_top_ = plant.max_frequency();
  const cplx s(0.0, band_top_);
  double least = std::numeric_limits<double>::infinity();
  std::string how;
  if (grid_->linear()) {
    phi_top_ = loop_->regressor(s);
    least = min_modulus_over_box(phi_top_, lower_, upper_);
    how = "the smallest over the box";
  } else {
    for (long i = 0; i <= 256 && least > kCertifiableTopGain; ++i) {
      const Eigen::VectorXd x = i == 0 ? Eigen::VectorXd(0.5 * (lower_ + upper_)) : sdk::halton_point(i, lower_, upper_);
      least = std::min(least, std::abs(loop_->L(s, x)));
    }
    how = "the smallest at 257 sampled points of the box";
  }
  if (least > kCertifiableTopGain) {
    std::ostringstream os;
    os << "no gain vector in the search box can be certified on these data: |L| at the top of the measured band (w = "
       << band_top_ << " rad/s) is at least " << least << " (" << how << ") > " << kCertifiableTopGain
       << ", where the data stop before the loop rolls off (docs/problem-format.md); measure to higher frequency "
          "or let the box reach smaller gains";
    throw Error(os.str());
  }
}

double DesignObjective::band_top_violation(const Eigen::VectorXd& x) const {
  if (band_top_ <= 0.0) return 0.0;
  const cplx L = grid_->linear() ? cplx(phi_top_.transpose() * x.cast<cplx>()) : loop_->L(cplx(0.0, band_top_), x);
  // The same safety as Ms (ms_safety): a candidate on the limit is not left to rounding.
  const double bound = kCertifiableTopGain * (1.0 - o_.ms_safety);
  return std::max(0.0, std::abs(L) - bound) / kCertifiableTopGain;
}

DesignObjective::DesignObjective(const DesignObjective& other)
    : Objective(other), loop_(other.loop_), o_(other.o_), lower_(other.lower_), upper_(other.upper_),
      grid_(other.grid_), ws_(other.grid_->make_workspace()), last_(other.last_) {
  if (other.sim_) sim_ = std::make_unique<Simulator>(*other.sim_);
  init_practical();
  band_top_ = other.band_top_;
  phi_top_ = other.phi_top_;
  skip_infeasible_sim_ = other.skip_infeasible_sim_;
}

void DesignObjective::init_practical() {
  if (!o_.mt && !o_.noise_gain) return;
  cl_ = std::make_unique<GridClosedLoopGains>(grid_->frequencies(), loop_->axis_poles_positive(),
                                              loop_->controller().neutral());
  if (o_.noise_gain) {
    noise_ = std::make_unique<NoiseTransfer>(*loop_, o_.noise_filter);
    ws2_ = grid_->make_workspace();
    // Three decades beyond the grid's top, 40 points per decade: the grid stops where |L| is small
    // for every candidate, but the filtered controller's |K| still grows there.
    if (grid_->linear() && loop_->plant().evaluates_off_axis()) {
      const double top = grid_->frequencies().back();
      std::vector<double> wt;
      for (int k = 1; k <= 120; ++k) wt.push_back(top * std::pow(10.0, k / 40.0));
      tail_phi_.resize(static_cast<Eigen::Index>(wt.size()), loop_->gains());
      for (size_t i = 0; i < wt.size(); ++i)
        tail_phi_.row(static_cast<Eigen::Index>(i)) = loop_->regressor(cplx(0.0, wt[i])).transpose();
      tail_L_.resize(static_cast<Eigen::Index>(wt.size()));
      cl_->set_tail(std::move(wt));
    }
  }
}

const Eigen::VectorXcd* DesignObjective::tail_loop(const Eigen::VectorXd& x) {
  if (tail_phi_.rows() == 0) return nullptr;
  ws2_.theta = x.cast<cplx>();
  tail_L_.noalias() = tail_phi_ * ws2_.theta;
  return &tail_L_;
}

GridAssessment DesignObjective::assess(const Eigen::VectorXd& x) {
  GridAssessment a;
  grid_->assess(x, ws_, a);
  ++work_.assessments;
  return a;
}

// The figures the formulation reads from a run (pick_index, practical_violation's max_effort, the
// time gradients of evaluate_constrained): the objective's index and the control peak, nothing
// else (the verification simulates in full).
SimulationFigures DesignObjective::time_request() const {
  IndexCutoff::Index index = IndexCutoff::Index::IAE;
  switch (o_.objective) {
    case PerformanceIndex::ISE: index = IndexCutoff::Index::ISE; break;
    case PerformanceIndex::ITAE: index = IndexCutoff::Index::ITAE; break;
    case PerformanceIndex::ITSE: index = IndexCutoff::Index::ITSE; break;
    default: break;
  }
  SimulationFigures q = SimulationFigures::only(index, o_.max_effort.has_value());
  if (!objective_is_time()) q.figures &= ~(SimulationFigures::IAE | SimulationFigures::ISE |
                                           SimulationFigures::ITAE | SimulationFigures::ITSE);
  return q;
}

double DesignObjective::pick_index(const TimeIndices& t) const {
  switch (o_.objective) {
    case PerformanceIndex::ISE: return t.ise;
    case PerformanceIndex::ITAE: return t.itae;
    case PerformanceIndex::ITSE: return t.itse;
    default: return t.iae;
  }
}

DesignEvaluation DesignObjective::evaluate(const Eigen::VectorXd& x) {
  GridAssessment a;
  grid_->assess(x, ws_, a);
  ++work_.assessments;
  return judged(x, a, false);
}

// The exact re-check (objective.hpp): the frequency-domain verdict and figures of the exact
// analysis (its own adaptive grid on this candidate's curve, refined minimum of |1 + L|), the
// rest as in evaluate(), the time-domain indices from a simulation of its own.
void DesignObjective::confirm(const Eigen::VectorXd& x, Fitness& out) {
  GridAssessment a;
  grid_->assess(x, ws_, a);  // ws_.L() for the practical constraints
  ++work_.assessments;
  NyquistOptions no = o_.grid.nyquist;
  no.keep_curve = false;
  // Where the parts can run at the same time (batch_pool.hpp), the simulation that judged()
  // makes of a stable candidate runs beside the analysis instead of after it (the re-check is on
  // a batch's critical path); judged() takes it, and counts it, only where it simulates anyway,
  // so the figures and the counts are those of the sequence. A simulation that fails here is
  // made again in judged(), which then fails as it would have.
  NyquistReport n;
  std::optional<TimeIndices> time;
  const bool beside = sim_ && needs_simulation() && parts_may_share();
  run_parts(beside ? 2 : 1, [&](std::size_t part) {
    if (part == 0) {
      n = analyze_nyquist(*loop_, x, no);
      return;
    }
    try {
      time = sim_->simulate(x, time_request()).indices;
    } catch (...) {
    }
  });
  ++work_.exact_analyses;
  a.stable = n.stable;
  a.encirclements_ccw = n.encirclements_ccw;
  a.winding_residual = n.winding_residual;
  a.min_distance = n.min_distance;
  if (n.high_frequency_gain) a.high_frequency_gain = *n.high_frequency_gain;
  // Crossings of the negative real axis, x = -10^(-GM/20): the leftmost and the one nearest to -1.
  a.leftmost_real_crossing = a.nearest_real_crossing = std::numeric_limits<double>::infinity();
  for (double db : n.gain_margins_db) {
    const double c = -std::pow(10.0, -db / 20.0);
    a.leftmost_real_crossing = std::isfinite(a.leftmost_real_crossing) ? std::min(a.leftmost_real_crossing, c) : c;
    if (!std::isfinite(a.nearest_real_crossing) || std::abs(c + 1.0) < std::abs(a.nearest_real_crossing + 1.0))
      a.nearest_real_crossing = c;
  }
  to_fitness(judged(x, a, true, time ? &*time : nullptr), out);
}

// Everything evaluate() derives from a frequency-domain assessment (the grid's or, for confirm(),
// the exact analysis's).
DesignEvaluation DesignObjective::judged(const Eigen::VectorXd& x, const GridAssessment& a, bool exact,
                                         const TimeIndices* beside) {
  DesignEvaluation e;
  e.stable = a.stable;
  const double target = 1.0 / o_.ms;
  const double d = a.min_distance;
  e.min_distance = d;
  e.tangency = (d - target) * (d - target);
  // The search's safety margins (ms_safety; F2's 90 % band) are the grid's allowance for its own
  // error: the grid's figures keep them, the exact re-check's (exact) are judged by the
  // formulation's constraints themselves, as the verification judges them. A candidate the grid
  // finds feasible is then feasible for the exact analysis whenever the grid errs by less than
  // the margin, and an optimizer that converges onto a constraint's edge is not refused by the
  // re-check at every improvement (docs/method.md section 8).
  const double safety = exact ? 0.0 : o_.ms_safety;
  // F1/F2's real-axis rule (rule_crossing): the safety margin only where P > 0, whose
  // crossings F2 drives onto the circle from either side; P = 0 keeps the published rule.
  const int P = loop_->plant().poles().rhp_count;
  const double crossing = rule_crossing(a.leftmost_real_crossing, a.nearest_real_crossing, P);
  const double left_violation = real_axis_violation(crossing, o_.ms, P, P > 0 ? safety : 0.0);
  // The constraint terms first: they need no simulation (J enters the objective only).
  auto set_terms = [&](double J) {
    switch (o_.kind) {
      case FormulationKind::F1:
        e.objective = e.tangency;
        e.constraint = left_violation;
        break;
      case FormulationKind::F2: {
        // The equality is a constraint, |offset| <= sqrt(tangency_tol) (what check_constraints
        // verifies), kept to 90 % of that band on the grid; the offset also stays in the objective
        // so that the search is drawn onto the circle from anywhere.
        const double off = real_axis_offset(crossing, o_.ms, P);
        e.objective = e.tangency + off * off;
        e.constraint = left_violation + std::max(0.0, std::abs(off) - (exact ? 1.0 : 0.9) * std::sqrt(o_.tangency_tol));
        break;
      }
      case FormulationKind::F3:
        // h <= tangency_tol, kept to h <= tangency_tol (1 - ms_safety) on the grid.
        e.objective = J;
        e.constraint = e.tangency - o_.tangency_tol * (1.0 - safety);
        break;
      case FormulationKind::F4:
        e.objective = o_.alpha * e.tangency + (1.0 - o_.alpha) * J;
        e.constraint = 0.0;
        break;
      case FormulationKind::F5:
        e.objective = o_.objective == PerformanceIndex::Tangency ? e.tangency : J;
        e.constraint = target * (1.0 + safety) - d;
        break;
    }
    if (!std::isfinite(e.constraint)) e.constraint = 1.0;
  };
  set_terms(0.0);
  e.violation = std::max(0.0, e.constraint);
  e.band_top = band_top_violation(x);
  e.violation += e.band_top;
  figures_ = PracticalFigures{};
  // Practical terms that need no simulation (all but max_effort) before it: the same values.
  const bool practical_first = e.stable && !o_.max_effort;
  if (practical_first) {
    e.practical = practical_violation(x, a, nullptr, e.violation);
    e.violation += e.practical;
  }
  // Time-domain indices only for stable candidates (an unstable one is ranked by its penalty), and
  // with set_skip_infeasible_simulation only where the constraints above leave them a role.
  const bool sim = needs_simulation() && e.stable && !(skip_infeasible_sim_ && practical_first && e.violation > 0.0);
  // (the re-check simulates again: the same count for any thread count)
  last_time_valid_ = sim;
  if (sim) {
    last_time_ = beside ? *beside : sim_->simulate(x, time_request()).indices;
    ++work_.simulations;
  }
  const bool time_skipped = needs_simulation() && e.stable && !sim;
  if (sim && objective_is_time()) set_terms(pick_index(last_time_));
  if (!std::isfinite(e.objective)) e.objective = kInfeasible;
  if (e.stable && !practical_first) {
    e.practical = practical_violation(x, a, sim ? &last_time_ : nullptr, e.violation);
    e.violation += e.practical;
  }
  if (!e.stable) {
    // Z = P - N_ccw only where the grid determines the winding; above the delay-resolved band with
    // |L| >= 1 it does not (no root count is assumed, the tail gain alone ranks the candidate).
    const bool unresolved = a.unresolved_gain >= 1.0;
    const int z = unresolved ? 0 : loop_->plant().poles().rhp_count - a.encirclements_ccw;
    const double residual = std::min(1.0, a.winding_residual) + std::min(a.high_frequency_gain, 10.0) +
                            (unresolved ? std::min(a.unresolved_gain, 10.0) : 0.0);
    e.fitness = kUnstable * (1.0 + std::abs(z)) + kInfeasible * residual;
    // c_0 (formulation.hpp): the same order as the penalty, >= 1e4.
    e.instability = 1e4 * (1.0 + std::abs(z)) + 10.0 * (std::isfinite(residual) ? residual : 11.0);
    e.objective = objective_is_time() ? e.fitness : e.objective;
  } else if (e.violation > 0.0) {
    e.fitness = kInfeasible * (1.0 + e.violation);
    if (time_skipped && objective_is_time()) e.objective = e.fitness;
  } else {
    e.fitness = e.objective;
  }
  last_ = e;
  return e;
}

// Relative violations of the practical constraints of a stable candidate (ws_.L() holds L for x).
// Cheap ones first; the roots only when everything else is met (the expensive one, see the header).
double DesignObjective::practical_violation(const Eigen::VectorXd& x, const GridAssessment& a, const TimeIndices* t,
                                            double violation_so_far) {
  constexpr double kCap = 1e3;  // one term never exceeds this (fitness stays finite and ordered)
  const double keep = 1.0 / (1.0 + o_.ms_safety);
  auto excess = [&](double value, double bound) {
    if (!std::isfinite(value)) return kCap;
    return std::min(kCap, std::max(0.0, value - bound * keep) / bound);
  };
  double v = 0.0;
  if (o_.mt) {
    const double m = cl_->mt(ws_.L(), a.high_frequency_gain);
    figures_.mt = m;
    v += excess(m, *o_.mt);
  }
  if (o_.noise_gain) {
    noise_->set_gains(x, cl_->crossover(ws_.L()));
    const double g = cl_->noise_gain(ws_.L(), *noise_, a.high_frequency_gain, tail_loop(x));
    figures_.noise_gain = g;
    v += excess(g, *o_.noise_gain);
  }
  if (o_.max_effort && t) {
    figures_.peak_u = t->peak_control;
    // Same simulator as the verification: no safety margin needed.
    v += t->diverged ? kCap : std::min(kCap, std::max(0.0, t->peak_control - *o_.max_effort) / *o_.max_effort);
  }
  if (o_.min_damping && violation_so_far + v <= 0.0) {
    const double z = min_damping_at(x);
    figures_.min_damping = z;
    v += std::max(0.0, *o_.min_damping - z);
  }
  return v;
}

// Smallest damping ratio of the reported rightmost closed-loop roots (exact; -1 when they cannot
// be computed, which no damping floor accepts).
double DesignObjective::min_damping_at(const Eigen::VectorXd& x) const {
  try {
    const RootReport r = closed_loop_roots(*loop_, x);
    double z = 1.0;
    for (double d : r.damping) z = std::min(z, d);
    if (r.essential_abscissa && *r.essential_abscissa >= 0.0) z = std::min(z, -1.0);
    return z;
  } catch (const Error&) {
    return -1.0;
  }
}

// Smooth noise gain at x, with L for x assessed into `ws`.
double DesignObjective::smooth_noise_at(const Eigen::VectorXd& x, LoopGrid::Workspace& ws) {
  GridAssessment a;
  grid_->assess(x, ws, a);
  ++work_.assessments;
  noise_->set_gains(x, cl_->crossover(ws.L()));
  return cl_->smooth_noise_gain(ws.L(), *noise_, a.high_frequency_gain, o_.softmin_rho, tail_loop(x));
}

int DesignObjective::constraint_count() const {
  const int hf = loop_->controller().neutral() ? 1 : 0;
  const int extra = hf + o_.practical_count() + (band_top_ > 0.0 ? 1 : 0);
  switch (o_.kind) {
    case FormulationKind::F1:
    case FormulationKind::F2:
    case FormulationKind::F5: return 1 + extra;
    case FormulationKind::F3: return 2 + extra;
    case FormulationKind::F4: return extra;
  }
  return extra;
}

// Soft-min of d_i = |1 + L_i| over the grid (ws_.L() must hold L for x), with its exact gradient.
double DesignObjective::smooth_distance(const Eigen::VectorXd& x, Eigen::VectorXd* grad) {
  const Eigen::MatrixXcd& phi = grid_->regressor();
  if (!grid_->linear()) grad = nullptr;  // gradients by differences (evaluate_constrained)
  const Eigen::VectorXcd& L = ws_.L();
  const Eigen::Index N = L.size();
  double dmin = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < N; ++i) dmin = std::min(dmin, std::abs(1.0 + L[i]));
  const double rho = o_.softmin_rho;
  double S = 0.0;
  if (grad) grad->setZero(x.size());
  for (Eigen::Index i = 0; i < N; ++i) {
    const cplx z = 1.0 + L[i];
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
    const DesignEvaluation e0 = last_;
    const PracticalFigures f0 = figures_;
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
    figures_ = f0;
    return;
  }
  DesignEvaluation e = evaluate(x);  // also leaves L(jw_i) for x in ws_.L() and the indices in last_time_
  const PracticalFigures figures_x = figures_;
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
  // Time-domain values at x (from evaluate) and, when a gradient needs them, at x + h_k e_k: one
  // simulation per gain, shared by the objective J and the max_effort constraint.
  const bool time_ok = sim_ && e.stable && last_time_valid_;
  const TimeIndices t0 = time_ok ? last_time_ : TimeIndices{};
  std::vector<TimeIndices> tk;
  std::vector<double> hk;
  if (time_ok && ((grad_f && objective_is_time()) || (jac && o_.max_effort))) {
    tk.resize(static_cast<size_t>(p));
    hk.resize(static_cast<size_t>(p));
    for (int k = 0; k < p; ++k) {
      Eigen::VectorXd y = x;
      hk[static_cast<size_t>(k)] = 1e-4 * std::max(1.0, std::abs(x[k]));
      y[k] += hk[static_cast<size_t>(k)];
      tk[static_cast<size_t>(k)] = sim_->simulate(y, time_request()).indices;
      ++work_.simulations;
    }
  }
  // d(index)/d(theta) by the forward differences above.
  auto time_gradient = [&](auto&& value, Eigen::VectorXd& g) {
    const double v0 = value(t0);
    for (int k = 0; k < p; ++k)
      g[k] = tk.empty() ? 0.0 : (value(tk[static_cast<size_t>(k)]) - v0) / hk[static_cast<size_t>(k)];
  };
  auto J_of = [this](const TimeIndices& t) { return pick_index(t); };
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
        for (int k = 0; k < p; ++k) {
          Eigen::VectorXd y = x;
          const double hstep = 1e-4 * std::max(1.0, std::abs(x[k]));
          y[k] += hstep;
          g[k] = (evaluate(y).objective - f) / hstep;
        }
        evaluate(x);
      }
      set(target - ds, -gd);
      break;
    }
    case FormulationKind::F3: {
      const double s = std::sqrt(o_.tangency_tol);
      f = e.stable ? J_of(t0) : e.fitness;
      if (grad_f && e.stable) time_gradient(J_of, g);
      set(target - s - ds, -gd);
      set(ds - target - s, gd);
      break;
    }
    case FormulationKind::F4: {
      const double J = e.stable ? J_of(t0) : e.fitness;
      f = o_.alpha * (ds - target) * (ds - target) + (1.0 - o_.alpha) * J;
      if (grad_f && e.stable) {
        Eigen::VectorXd gJ(p);
        time_gradient(J_of, gJ);
        g = o_.alpha * 2.0 * (ds - target) * gd + (1.0 - o_.alpha) * gJ;
      }
      break;
    }
    case FormulationKind::F5:
      if (o_.objective == PerformanceIndex::Tangency) {
        f = (ds - target) * (ds - target);
        g = 2.0 * (ds - target) * gd;
      } else {
        f = e.stable ? J_of(t0) : e.fitness;
        if (grad_f && e.stable) time_gradient(J_of, g);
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
  // ---- practical constraints, each relative to its bound (c <= 0 when met) ----
  constexpr double kCap = 1e3;
  const double keep = 1.0 / (1.0 + o_.ms_safety);
  if (o_.mt) {
    const double bound = *o_.mt * keep;
    Eigen::VectorXd gm = Eigen::VectorXd::Zero(p);
    const double m = cl_->smooth_mt(ws_.L(), grid_->regressor(), o_.softmin_rho, jac ? &gm : nullptr);
    set(std::min(kCap, m / bound - 1.0), gm / bound);
  }
  if (o_.noise_gain) {
    const double bound = *o_.noise_gain * keep;
    const double n0 = smooth_noise_at(x, ws2_);
    Eigen::VectorXd gn = Eigen::VectorXd::Zero(p);
    if (jac && std::isfinite(n0) && n0 < kCap * bound)
      for (int k = 0; k < p; ++k) {
        Eigen::VectorXd y = x;
        const double hstep = 1e-6 * std::max(1.0, std::abs(x[k]));
        y[k] += hstep;
        gn[k] = (smooth_noise_at(y, ws2_) - n0) / hstep / bound;
      }
    set(std::min(kCap, n0 / bound - 1.0), gn);
  }
  if (o_.max_effort) {
    const double bound = *o_.max_effort;
    auto effort = [&](const TimeIndices& t) { return t.diverged ? kCap : std::min(kCap, t.peak_control / bound - 1.0); };
    Eigen::VectorXd ge = Eigen::VectorXd::Zero(p);
    if (time_ok && jac) time_gradient(effort, ge);
    set(time_ok ? effort(t0) : kCap, ge);
  }
  if (o_.min_damping) {
    const double z0 = figures_x.min_damping ? *figures_x.min_damping : min_damping_at(x);
    Eigen::VectorXd gz = Eigen::VectorXd::Zero(p);
    if (jac)
      for (int k = 0; k < p; ++k) {
        Eigen::VectorXd y = x;
        const double hstep = 1e-6 * std::max(1.0, std::abs(x[k]));
        y[k] += hstep;
        gz[k] = -(min_damping_at(y) - z0) / hstep;
      }
    set(*o_.min_damping - z0, gz);
  }
  // ---- measured data: the band-top rule (c_3 of the problem view), smooth and signed ----
  if (band_top_ > 0.0) {
    const double bound = kCertifiableTopGain * (1.0 - o_.ms_safety);
    Eigen::VectorXd gt = Eigen::VectorXd::Zero(p);
    if (grid_->linear()) {
      // |L_top| = |phi_top^T theta|, d|L_top|/dtheta_k = Re(conj(L_top) phi_top,k) / |L_top|.
      const cplx Lt = phi_top_.transpose() * x.cast<cplx>();
      const double m = std::abs(Lt);
      if (m > 0)
        for (int k = 0; k < p; ++k) gt[k] = (std::conj(Lt) * phi_top_[k]).real() / m / kCertifiableTopGain;
      set((m - bound) / kCertifiableTopGain, gt);
    } else {  // no regressor: the differences above differentiate it
      set((std::abs(loop_->L(cplx(0.0, band_top_), x)) - bound) / kCertifiableTopGain, gt);
    }
  }
  if (grad_f) *grad_f = g;
  last_ = e;
  figures_ = figures_x;
}

int DesignObjective::inequality_count() const {
  return 1 + (o_.kind == FormulationKind::F4 ? 0 : 1) + (o_.practical_count() > 0 ? 1 : 0) + (band_top_ > 0.0 ? 1 : 0);
}

void DesignObjective::to_fitness(const DesignEvaluation& e, Fitness& out) const {
  out.f = e.objective;
  out.c_ineq.resize(inequality_count());
  int i = 0;
  out.c_ineq[i++] = e.instability;
  if (o_.kind != FormulationKind::F4) out.c_ineq[i++] = e.constraint;
  if (o_.practical_count() > 0) out.c_ineq[i++] = e.practical;
  if (band_top_ > 0.0) out.c_ineq[i++] = e.band_top;
  out.c_eq.resize(0);
}

void DesignObjective::fitness(const Eigen::VectorXd& x, Fitness& out) { to_fitness(evaluate(x), out); }

double DesignObjective::target_value() const {
  if (o_.kind == FormulationKind::F1 || o_.kind == FormulationKind::F2) return 1e-2 * o_.tangency_tol;
  return Objective::target_value();
}

bool DesignObjective::has_analytic_gradient() const {
  return grid_->linear() && !objective_is_time() && o_.kind != FormulationKind::F2 && !o_.noise_gain &&
         !o_.max_effort && !o_.min_damping;
}

void DesignObjective::model(const Eigen::VectorXd& x, Fitness& exact, Fitness& smooth, ModelDerivatives* d) {
  const bool grad = d && has_analytic_gradient();
  if (grad) {
    evaluate_constrained(x, smooth.f, &d->grad_f, smooth.c_ineq, &d->jac_ineq);
    d->jac_eq.resize(0, dimension());
  } else {
    evaluate_constrained(x, smooth.f, nullptr, smooth.c_ineq, nullptr);
  }
  smooth.c_eq.resize(0);
  to_fitness(last_, exact);
}

std::vector<Eigen::VectorXd> detuned_population(Tracker& gate, const Eigen::VectorXd& theta0, int count,
                                                long max_evaluations, std::uint64_t seed, double shrink,
                                                bool until_feasible) {
  const long cap = gate.evaluations() + std::max(0L, max_evaluations);
  std::vector<Eigen::VectorXd> pop;
  const Eigen::VectorXd& lo = gate.lower();
  const Eigen::VectorXd& hi = gate.upper();
  auto clip = [&](Eigen::VectorXd t) {
    for (Eigen::Index k = 0; k < t.size(); ++k) t[k] = std::min(std::max(t[k], lo[k]), hi[k]);
    return t;
  };
  // Stable on the grid: c_0 (instability) is 0 (formulation.hpp).
  auto stable = [&](const Fitness& fx) { return fx.c_ineq.size() > 0 && fx.c_ineq[0] <= 0.0; };
  sdk::Random random(sdk::derive_seed(seed, 0x5eed));
  Eigen::VectorXd theta = clip(theta0);
  // The ray's first stable point; with until_feasible, its first feasible one when the ray has
  // one (the ray may leave the stable set and enter it again: a lightly damped plant under
  // integral action), else the first stable one. Walked as a scan (Tracker::evaluate_scan): on
  // the gate's threads a few points ahead, the points and the cost those of a point-by-point walk.
  Eigen::VectorXd anchor;
  bool found = false, stopped = false;
  std::vector<Eigen::VectorXd> ray;
  std::vector<Evaluation> ray_e;
  const long ahead = 2L * gate.threads();
  for (long k = 0; k < 60 && !stopped && count > 0 && gate.evaluations() < cap && !gate.done();) {
    ray.resize(static_cast<std::size_t>(std::min({ahead, 60 - k, cap - gate.evaluations(), gate.remaining()})));
    for (Eigen::VectorXd& t : ray) {
      t = theta;
      theta = clip(theta * shrink);
    }
    k += static_cast<long>(gate.evaluate_scan(ray, ray_e, [&](std::size_t j) {
      if (stable(gate.last_fitness()) && !found) {
        found = true;
        anchor = ray[j];
        if (!until_feasible) return stopped = true;
      }
      if (until_feasible && ray_e[j].feasible()) {
        anchor = ray[j];
        return stopped = true;
      }
      return false;
    }));
  }
  theta = anchor;
  if (found) {
    const int m = std::max(1, count / 2);
    for (int j = m; j >= 1; --j) {
      // seed 0: alpha = j / m; otherwise stratified uniform in ((j - 1) / m, j / m].
      const double alpha = seed == 0 ? static_cast<double>(j) / m : (j - random.uniform()) / m;
      pop.push_back(clip(theta * alpha));
    }
  }
  // Stable points of a Halton sample of the box (seeded Cranley-Patterson shift when seed != 0).
  const int p = gate.dimension();
  Eigen::VectorXd shift = Eigen::VectorXd::Zero(p);
  if (seed != 0)
    for (int k = 0; k < p; ++k) shift[k] = random.uniform();
  // A scan (the gate's threads computing up to 16 points each ahead) that stops at the count-th
  // stable point: the points, the seeds and the cost are those of a point-by-point scan.
  std::vector<Eigen::VectorXd> batch;
  std::vector<Evaluation> evaluations;
  for (long i = 1; static_cast<int>(pop.size()) < count && i <= 40L * count && gate.evaluations() < cap && !gate.done();) {
    const long needed = static_cast<long>(count) - static_cast<long>(pop.size());
    const long k = std::min({std::max(needed, 16L * gate.threads()), 40L * count - i + 1, cap - gate.evaluations(),
                             gate.remaining()});
    batch.resize(static_cast<std::size_t>(k));
    for (long j = 0; j < k; ++j) batch[static_cast<std::size_t>(j)] = sdk::halton_point(i + j, lo, hi, shift);
    i += static_cast<long>(gate.evaluate_scan(batch, evaluations, [&](std::size_t j) {
      if (stable(gate.last_fitness())) pop.push_back(batch[j]);
      return static_cast<int>(pop.size()) >= count;
    }));
  }
  return pop;
}

}  // namespace receptune
