#include <receptune/verification.hpp>

#include <exception>
#include <limits>
#include <optional>

#include <receptune/registry.hpp>

#include <algorithm>
#include <sstream>

#include "batch_pool.hpp"
#include "closed_loop_gains_beside.hpp"

#include <receptune/error.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/roots.hpp>
#include <receptune/simulation.hpp>

namespace receptune {

namespace {

// The scenario's indices and the load-step indices, by exact simulation (method.md section 6).
void add_time_domain(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta, Scenario sc,
                     const VerificationOptions& options, Verification& v) {
  SimulationOptions so = simulation_options_for(problem, sc);
  so.setpoint = options.setpoint;
  so.saturation = options.saturation;
  if (options.horizon) so.horizon = *options.horizon;
  Simulator sim(loop, so);
  const SimulationResult res = sim.simulate(theta);
  Verification::Indices ix;
  ix.scenario = to_string(sc);
  ix.horizon = so.horizon;
  ix.iae = res.indices.iae;
  ix.ise = res.indices.ise;
  ix.itae = res.indices.itae;
  ix.itse = res.indices.itse;
  ix.overshoot = res.indices.overshoot;
  ix.settling_time = res.indices.settling_time;
  ix.settled = res.indices.settled;
  ix.peak_u = res.indices.peak_control;
  ix.diverged = res.indices.diverged;
  if (loop.controller().feedback() == Feedback::Output) ix.setpoint = options.setpoint;
  v.indices = ix;
  // The load scenario, reported for every design.
  SimulationOptions lo = simulation_options_for(problem, Scenario::Load);
  lo.setpoint = options.setpoint;
  lo.saturation = options.saturation;
  const TimeIndices lt = sc == Scenario::Load ? res.indices : Simulator(loop, lo).simulate(theta).indices;
  Verification::LoadIndices li;
  li.horizon = sc == Scenario::Load ? so.horizon : lo.horizon;
  li.iae = lt.iae;
  li.ise = lt.ise;
  li.itae = lt.itae;
  li.itse = lt.itse;
  li.peak = lt.peak_output;
  li.peak_u = lt.peak_control;
  li.settling_time = lt.settling_time;
  li.settled = lt.settled;
  li.diverged = lt.diverged;
  v.load = li;
  }

// A PID's derivative is implemented filtered: the same loop with the noise gain's filter (Tf, 0:
// none), as the built-in PIDF (docs/practical-criteria.md), judged by the exact analysis. Empty
// when the loop is not such a PID.
std::optional<NyquistReport> filtered_pid_report(const Loop& loop, const Eigen::VectorXd& theta, double tf,
                                                 const NyquistOptions& options) {
  const std::optional<PidForm> k = loop.controller().pid_form(theta);
  if (!k || k->tf != 0.0 || k->ka != 0.0 || k->kd == 0.0 || !(tf > 0.0) || !controller_registry().contains("PIDF"))
    return std::nullopt;
  const Loop filtered(loop.plant_ptr(), std::shared_ptr<const Controller>(controller_registry().create("PIDF")), loop.delay());
  NyquistOptions no = options;
  no.keep_curve = false;
  return analyze_nyquist(filtered, Eigen::Vector4d(k->kp, k->ki, k->kd, tf), no);
}

// The frequency-domain half of a verification: the exact Nyquist analysis with its curve, the
// exact closed-loop gains refined from it and the filtered PID's Ms.
void add_frequency_domain(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                          const VerificationOptions& options, Verification& v) {
  NyquistOptions no = options.nyquist;
  no.keep_curve = true;  // Mt and the noise gain are refined from the curve
  v.nyquist = analyze_nyquist(loop, theta, no);
  // More counter-clockwise encirclements than open-loop RHP poles (Z = P - N_ccw < 0) is
  // impossible: for measured data, whose P the user supplies, the given P is the likely culprit.
  if (!loop.plant().evaluates_off_axis() && v.nyquist.certified && v.nyquist.winding_determined &&
      v.nyquist.closed_loop_rhp < 0)
    throw Error("the data encircle -1 " + std::to_string(v.nyquist.encirclements_ccw) +
                " times counter-clockwise, more than the P = " + std::to_string(v.nyquist.rhp_poles) +
                " open-loop right-half-plane poles given (Z = P - N_ccw = " +
                std::to_string(v.nyquist.closed_loop_rhp) +
                " is impossible): the problem's rhp_poles is likely wrong (the data say at least " +
                std::to_string(v.nyquist.encirclements_ccw) + ")");
  v.ms_target = problem.ms;
  v.ms_met = v.nyquist.stable && v.nyquist.ms <= problem.ms * (1.0 + 1e-6);
  try {
    // The filtered PID's analysis runs beside Mt and the noise gain (it needs only their Tf); its
    // figures and failure count only once the gains are computed, as if it ran after them.
    std::optional<NyquistReport> filtered;
    std::exception_ptr filtered_failure;
    v.closed_loop = exact_closed_loop_gains(loop, theta, v.nyquist, options.noise_filter, [&](double tf) {
      try {
        filtered = filtered_pid_report(loop, theta, tf, options.nyquist);
      } catch (...) {
        filtered_failure = std::current_exception();
      }
    });
    v.notes.push_back(v.closed_loop.noise_assumption);
    if (filtered_failure) std::rethrow_exception(filtered_failure);
    if (filtered) {
      v.filtered_stable = filtered->stable;
      v.filtered_ms = filtered->stable ? filtered->ms : std::numeric_limits<double>::infinity();
    }
  } catch (const Error& e) {
    v.notes.push_back(std::string("Mt and noise gain not computed: ") + e.what());
  }
  if (!options.nyquist.keep_curve) {
    v.nyquist.w.clear();
    v.nyquist.curve.clear();
  }
}

// Closed-loop roots: an independent stability verdict (method.md section 7), with its notes.
void add_roots(const RootReport& rr, Verification& v) {
  Verification::Roots r;
  r.dominant = rr.roots;
  r.damping = rr.damping;
  r.spectral_abscissa = rr.spectral_abscissa;
  r.essential_abscissa = rr.essential_abscissa;
  r.stable = rr.stable;
  for (double d : rr.damping) r.min_damping = std::min(r.min_damping, d);
  v.roots = r;
  if (rr.unresolved_frequency && rr.spectral_abscissa < 0) {
    std::ostringstream os;
    os << "closed-loop roots searched only for |Im s| < " << rr.resolved_frequency << " rad/s while |L| is not small up to "
       << *rr.unresolved_frequency << " rad/s: the roots give no independent stability verdict";
    v.notes.push_back(os.str());
  } else if (r.stable != v.nyquist.stable)
    v.notes.push_back(std::string("roots and Nyquist disagree (roots say ") + (r.stable ? "stable" : "unstable") +
                      ", spectral abscissa " + std::to_string(r.spectral_abscissa) +
                      "): the design is within numerical reach of the stability boundary");
}

}  // namespace

Verification verify(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                    const VerificationOptions& options) {
  loop.check_gains(theta);
  // A bad scenario name, or one that means nothing for the structure, is an error for every plant.
  const Scenario sc = options.scenario.empty() ? default_scenario(loop.controller()) : scenario_from_string(options.scenario);
  check_scenario(loop.controller(), sc);
  const bool matrix = dynamic_cast<const MatrixPlant*>(&loop.plant()) != nullptr;
  const bool time_domain = options.time_domain && matrix;
  // The three pieces are independent: inside a BatchPool (batch_pool.hpp) they run at the same
  // time; their results and notes are put together below in one fixed order.
  Verification v, timed;
  std::optional<RootReport> roots;
  std::string roots_error, time_error;
  run_parts(time_domain ? 3 : 1, [&](std::size_t part) {
    if (part == 0) {
      add_frequency_domain(problem, loop, theta, options, v);
    } else if (part == 1) {
      try {
        roots = closed_loop_roots(loop, theta);
      } catch (const Error& e) {
        roots_error = e.what();
      }
    } else {
      // Time-domain indices of the scenario (a plant the simulator cannot take, e.g. a singular
      // M, keeps its frequency-domain verdict with a note).
      try {
        add_time_domain(problem, loop, theta, sc, options, timed);
      } catch (const Error& e) {
        time_error = e.what();
      }
    }
  });
  if (!options.time_domain) return v;
  if (!matrix) {
    v.notes.push_back("measured plant: no closed-loop roots or time-domain simulation (they need M, C, K)");
    return v;
  }
  if (roots)
    add_roots(*roots, v);
  else
    v.notes.push_back("closed-loop roots not computed: " + roots_error);
  v.indices = timed.indices;
  v.load = timed.load;
  if (!time_error.empty()) v.notes.push_back("time-domain indices not computed: " + time_error);
  // A loop the exact analysis finds unstable may grow too slowly to diverge within the horizon;
  // its indices are then the documented penalty (as a diverged simulation's at t = T), never
  // figures that look like a good design.
  if (!v.nyquist.stable) {
    const double penalty = SimulationOptions{}.divergence_penalty;
    auto penalise = [&](double& iae, double& ise, double& itae, double& itse, bool& diverged) {
      if (diverged) return;
      iae = ise = itae = itse = penalty;
      diverged = true;
    };
    if (v.indices) penalise(v.indices->iae, v.indices->ise, v.indices->itae, v.indices->itse, v.indices->diverged);
    if (v.load) penalise(v.load->iae, v.load->ise, v.load->itae, v.load->itse, v.load->diverged);
    if (v.indices || v.load)
      v.notes.push_back("unstable closed loop: the time-domain indices are the divergence penalty " +
                        std::to_string(penalty));
  }
  return v;
}

}  // namespace receptune
