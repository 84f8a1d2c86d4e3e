#pragma once
// Exact time-domain simulation of the delayed closed loop (method.md section 6) and its
// performance indices (IAE, ISE, ITAE, ITSE, overshoot, 2% settling time, peak |u|).
//
// The closed loop is the matrix plant  M x'' + C x' + K x = b w(t),  w(t) = v(t - tau) + d(t),
// with the controller's generic LTI time law (ControllerStateSpace, controller.hpp)
//     xc' = A xc + Bz z + Br r,   v = Cc xc + Dz z + Dr r + Dr1 r' + Dr2 r'',   z = [x; x'; x''].
// So RE, RD, PID, PIDA and any out-of-tree structure (e.g. a PID with a derivative filter, which
// has extra controller states) are simulated by the same code. The scheme is described in
// simulation.cpp; in short: the plant and the controller states form one LTI system
// X' = F X + G w + E r whose input w is the delayed controller output; the step is h = tau / m so
// the delay is exactly m steps; over each step w is the cubic Hermite interpolant of v and v' (both
// known exactly at the grid points), and the step is propagated exactly with matrix exponentials
// (Van Loan). Global error O(h^4); the algebraic loop of neutral structures (x'' on both sides)
// is resolved through the delay, and reference impulses (derivative on the error) are exact
// state jumps.
//
// A Simulator is built once per (plant, structure, delay, options) and then evaluates gain vectors
// fast: no allocation in the time loop, the discretisation is cached and reused for every gain
// vector that leaves the controller's (A, Bz, Br) unchanged (RE, RD, PID, PIDA: all of them).
// A Simulator holds mutable work buffers: use one per thread (it is copyable).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include <receptune/controller.hpp>
#include <receptune/loop.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/problem.hpp>
#include <receptune/saturation.hpp>

namespace receptune {

/// tracking:   unit step r(t) = 1 (t >= 0), x(0) = x'(0) = 0, indices of e = r - y.
/// regulation: r = 0, x(0) = x0, x'(0) = v0, indices of y (e = -y).
/// load:       r = 0, x(0) = x'(0) = 0, a unit step disturbance d(t) = 1 added to the plant input
///             after the delay (w = v(t - tau) + d), indices of y.
enum class Scenario { Tracking, Regulation, Load };

std::string to_string(Scenario s);
/// "tracking" | "regulation" | "load"; throws Error otherwise.
Scenario scenario_from_string(const std::string& text);
/// Tracking for output feedback (PID, PIDA), regulation for state feedback (RE, RD).
Scenario default_scenario(const Controller& controller);
/// Throws Error when `scenario` means nothing for the structure: state feedback (RE, RD) has
/// no reference input, so a setpoint step would score every candidate alike.
void check_scenario(const Controller& controller, Scenario scenario);

struct SimulationOptions {
  Scenario scenario = Scenario::Tracking;
  double horizon = 100.0;  ///< T (s); indices integrate over [0, T]
  SetpointWeights setpoint;  ///< how r enters the PID family (b, c); default b = 1, c = 0
  /// Regulation initial state (size n each; empty = zero). Ignored by the other scenarios.
  Eigen::VectorXd x0, v0;
  /// Regulated/measured output y = output_row . x (size n). Empty: the plant's sensor row l.
  Eigen::VectorXd output_row;
  /// Actuator limits and anti-windup (saturation.hpp). Inactive by default: the loop is linear and
  /// the exact kernel below is used; active, the saturated path (saturated_simulation.cpp). Then
  /// TimeIndices::peak_control is the peak of the applied (saturated) control.
  Saturation saturation;
  double reference = 1.0;    ///< step height of r (tracking)
  double disturbance = 1.0;  ///< step height of d (load)

  // ---- accuracy (the step is h = tau / steps_per_delay, or <= max_step when tau = 0) ----
  /// Whole steps per delay; 0 chooses it from max_step and step_accuracy.
  int steps_per_delay = 0;
  /// Upper bound on h (s); 0: horizon / 400.
  double max_step = 0.0;
  /// Upper bound on h * omega_max, omega_max = largest |eigenvalue| of the open-loop augmented
  /// matrix F (fastest plant/controller mode). 0.2 keeps the O(h^4) error of IAE below ~5e-6 on the
  /// reference problems (halving the step changes it by that much; see tests/test_simulation.cpp).
  double step_accuracy = 0.2;
  /// A coarser bound on h * omega_max for the runs of a retarded law on the modal path (plants
  /// above 40 DOFs known by their modes, e.g. the chains); 0 (default): step_accuracy for every
  /// run. A law is retarded here when it has no acceleration feedback (the x'' block of Dz is
  /// zero: v has no neutral term J w, so w carries no echoes of its own jumps) and no mode of its
  /// own that the coarse step leaves below this bound (|A|_inf h). Other laws keep step_accuracy.
  /// A design's search sets it (FormulationOptions::search_step_accuracy); the verification, the
  /// pictures and `simulate` leave it at 0 (docs/method.md section 6).
  double retarded_step_accuracy = 0.0;

  // ---- divergence ----
  /// The run stops as diverged when a displacement |x_i| exceeds B = divergence_factor * scale, a
  /// velocity |x_i'| exceeds B * max(1, omega_max) (omega_max: the plant's fastest mode; a
  /// velocity is a displacement times a frequency), or v is not finite. scale = max(1, |x0|, |v0|)
  /// * max(1, static compliance |K^-1 b|) * max(1, |r|, |d|) (the initial state, the static
  /// displacement of a unit input, the input steps).
  double divergence_factor = 1e6;
  /// Every index of a diverged run is divergence_penalty * (1 + T - t_stop): finite, large, and
  /// larger the earlier the response blew up.
  double divergence_penalty = 1e6;
  double settling_band = 0.02;  ///< settling-time band, relative (2%)

  /// Keep the time series (every `record_every` steps, plus the last point). Off in the hot path.
  bool record = false;
  int record_every = 1;
  /// With `record`: also the displacements and velocities (TimeSeries::x, xdot; n each per point,
  /// for a plant known by its modes two products with the mode shapes per point). false: x and
  /// xdot stay empty, the other series are the same (the response pictures need only t, r, y, u).
  bool record_states = true;
};

/// Performance of one run. Every field a run computed (SimulationFigures) is finite; the fields of the
/// figures a request left out are NaN. On divergence every index is the penalty.
struct TimeIndices {
  double iae = 0.0;   ///< int_0^T |e| dt
  double ise = 0.0;   ///< int e^2
  double itae = 0.0;  ///< int t |e|
  double itse = 0.0;  ///< int t e^2
  /// Percent. Tracking: largest excursion of y beyond the target r, relative to |r - y(0)|.
  /// Regulation/load: largest excursion of y through zero opposite to the first excursion,
  /// relative to that first excursion (|y(0)| when y(0) != 0).
  double overshoot = 0.0;
  /// Last time |y - y_target| exceeds settling_band * scale (scale: |r| for tracking, the peak
  /// |y| for regulation/load); T when the response is still outside the band at T.
  double settling_time = 0.0;
  bool settled = false;
  double peak_control = 0.0;  ///< max |v(t)| over [0, T], the regular part (impulses excluded)
  double peak_output = 0.0;   ///< max |y - y_target| over [0, T] (tracking: max |e|)
  double peak_y = 0.0;        ///< max |y| over [0, T]
  double final_value = 0.0;   ///< y(T)
  double steady_state_error = 0.0;  ///< y_target - y(T) (r - y(T) for tracking, -y(T) otherwise)
  /// True when the control contains impulses (derivative/acceleration on the error, tracking).
  bool impulsive_control = false;
  bool diverged = false;
  double stop_time = 0.0;  ///< T, or the time the divergence was detected
};

/// Time series of a run (SimulationOptions::record). u is the controller output v(t) (regular
/// part); the plant input is w(t) = u(t - tau) + d(t). At a grid point where the signals jump
/// (steps, impulses) the value after the jump is recorded.
struct TimeSeries {
  std::vector<double> t, r, y, e, u, w;
  std::vector<Eigen::VectorXd> x, xdot;  ///< displacements and velocities (n each; empty without record_states)
  /// Impulses of u: time, coefficient of delta, coefficient of delta'.
  struct Impulse { double t, delta, delta_prime; };
  std::vector<Impulse> impulses;
};

/// Optional early exit of a run (Simulator::simulate with a cut-off; off by default): the run
/// stops as soon as the chosen integral index, which never decreases along the run, exceeds
/// `bound`, i.e. once the candidate is provably worse than it (e.g. an optimizer's incumbent).
/// Bounds at or above SimulationOptions::divergence_penalty are ignored (a diverging run reports
/// the penalty, which could then be smaller). A run that completes is the same, bit for bit, as
/// without the cut-off.
struct IndexCutoff {
  enum class Index { IAE, ISE, ITAE, ITSE };
  Index index = Index::IAE;
  double bound = 0.0;
};

/// The figures a run computes (Simulator::simulate with a request of figures; by default every one, what
/// `simulate` and the verification report). A run computes at least the requested figures, each
/// the same, bit for bit, as a full run; the TimeIndices fields of the others are NaN. Always set:
/// diverged, stop_time, final_value, steady_state_error, impulsive_control. A search that ranks by
/// one index asks for that index alone (formulation.cpp): the run then skips the settling scan,
/// the extremes of e and the control peak, and the other integrals.
struct SimulationFigures {
  enum Figure : unsigned {
    IAE = 1u << 0,
    ISE = 1u << 1,
    ITAE = 1u << 2,
    ITSE = 1u << 3,
    Extremes = 1u << 4,     ///< overshoot, peak_output, peak_y
    ControlPeak = 1u << 5,  ///< peak_control
    Settling = 1u << 6,     ///< settling_time, settled
    All = (1u << 7) - 1
  };
  unsigned figures = All;
  /// One integral index alone (with the control peak when `control_peak`).
  static SimulationFigures only(IndexCutoff::Index index, bool control_peak = false);
};

struct SimulationResult {
  /// True when the run stopped at a cut-off: then only iae/ise/itae/itse are set, to their values
  /// at indices.stop_time (lower bounds of the full run's, the chosen one above the bound).
  bool cut_off = false;
  TimeIndices indices;
  std::optional<TimeSeries> series;
  double step = 0.0;       ///< h (s)
  int steps_per_delay = 0;  ///< m (0 when tau = 0)
  long steps = 0;           ///< steps taken
};

class ModalSimulation;  // modal_simulation.hpp (internal)

class Simulator {
 public:
  /// Throws Error for an unusable set-up: singular M (the explicit first-order form needs M^-1),
  /// negative/non-finite delay or horizon, wrong sizes of x0/v0/output_row, bad options.
  Simulator(const MatrixPlant& plant, std::shared_ptr<const Controller> controller, double delay,
            SimulationOptions options);
  /// The loop's plant must be a MatrixPlant.
  Simulator(const Loop& loop, SimulationOptions options);

  /// One run at gains theta (theta is passed to Controller::time_law).
  SimulationResult simulate(const Eigen::VectorXd& theta);
  /// One run that stops early once the candidate is provably worse than `cutoff` (IndexCutoff).
  SimulationResult simulate(const Eigen::VectorXd& theta, const IndexCutoff& cutoff);
  /// One run that computes (at least) the figures of `request` (SimulationFigures).
  SimulationResult simulate(const Eigen::VectorXd& theta, const SimulationFigures& request);
  /// One run with a time law given directly (tests, structures outside the registry).
  SimulationResult simulate(const ControllerStateSpace& law, const IndexCutoff* cutoff = nullptr,
                            const SimulationFigures& request = {});

  const SimulationOptions& options() const { return opt_; }
  double step() const { return h_; }
  int steps_per_delay() const { return m_; }

 private:
  void choose_step(double omega);
  double step_frequency(const ControllerStateSpace& law) const;
  /// key_lag: the lag of the law asked for (the cache key; law may be its lag-free limit).
  void build_discretisation(const ControllerStateSpace& law, double key_lag);
  SimulationResult run(const ControllerStateSpace& law, const IndexCutoff* cutoff, unsigned figures);
  SimulationResult run_modal(const ControllerStateSpace& law, const IndexCutoff* cutoff, unsigned figures);

  // Plants known by their modes (the chain): the whole run mode by mode (modal_simulation.cpp);
  // then d_ stays empty and nothing below is formed.
  std::shared_ptr<ModalSimulation> modal_;
  /// The modal path at the coarser step of retarded_step_accuracy (null when it is not coarser).
  std::shared_ptr<ModalSimulation> modal_retarded_;
  MatrixPlantData d_;
  std::shared_ptr<const Controller> controller_;
  std::shared_ptr<const MatrixPlant> plant_holder_;  // for Controller::time_law
  const Plant* plant_ = nullptr;
  double tau_ = 0.0;
  SimulationOptions opt_;
  int n_ = 0;
  Eigen::MatrixXd Minv_;
  Eigen::MatrixXd Ap_;  // plant first-order matrix [[0, I], [-M^-1 K, -M^-1 C]]
  Eigen::VectorXd Bp_;  // [0; M^-1 b]
  Eigen::RowVectorXd out_;  // output row over x
  double omega_plant_ = 0.0;
  double omega_step_ = 0.0;  // the mode frequency the current step h_ resolves
  /// A law's own modes refine the plant's step at most this many times (docs/method.md section 6).
  static constexpr double kMaxStepRefinement = 16.0;
  double h_ = 0.0;
  int m_ = 0;
  long steps_ = 0;
  double compliance_ = 1.0;

  // ---- discretisation cache: depends on the law's (A, Bz, Br) and its lag (tau > 0)
  bool have_disc_ = false;
  Eigen::MatrixXd cache_A_, cache_Bz_;
  Eigen::VectorXd cache_Br_;
  double cache_lag_ = 0.0;  // the law's lag (a lagged law's discretisation also depends on its C and Dz)
  Eigen::RowVectorXd cache_C_, cache_Dz_;
  int N_ = 0;              // augmented state size 2n + nc (a lagged law: 2n + nc + 2)
  Eigen::MatrixXd F_;      // N x N
  Eigen::VectorXd G_, E_;  // N
  Eigen::VectorXd Gd_;     // N: a lagged law's load column (the load bypasses the lag)
  Eigen::VectorXd J1_, J2_;  // N: a lag below the step: its layer's vectors (simulation.cpp, LoopState)
  Eigen::MatrixXd Phi_;    // e^{F h}
  Eigen::MatrixXd Gam_;    // N x 5: responses to the Hermite inputs w0, h w0', w1, h w1', and to r (and d: lagged)
  // ---- work buffers (sized once; reused by every run)
  std::vector<double> ring_;   // 4 per step: v_start, dv_start, v_end, dv_end
  std::vector<double> beta_, kappa_;  // 1 per step of the delay: a lag's layer amplitudes (lag below the step)
  std::vector<double> ytrace_;  // 4 per step: e0, de0, e1, de1 (for the settling post-pass)
};

/// The closed loop as one LTI system driven by the plant input w (see simulation.cpp):
///     X' = F X + G w + E r,   v = H X + J w + Dr r (+ Dr1 r' + Dr2 r''),   w(t) = v(t - tau) + d(t),
/// X = [x; x'; xc] (N = 2n + nc). J = Dz_acc M^-1 b is the neutral coefficient (|J| = |L(j inf)|).
/// Shared by the simulator and the root finder. Throws Error when M is (numerically) singular.
struct AugmentedLoop {
  int n = 0, nc = 0;
  Eigen::MatrixXd F;
  Eigen::VectorXd G, E;
  Eigen::RowVectorXd H;
  double J = 0.0, Dr = 0.0;
};
AugmentedLoop augment(const MatrixPlantData& plant, const ControllerStateSpace& law);
/// Throws Error when the law's sizes do not fit an n-DOF plant or an entry is not finite.
void check_time_law(const ControllerStateSpace& law, int n);

/// Convenience: the problem's scenario data (x0, v0, horizon for the scenario) into options.
SimulationOptions simulation_options_for(const Problem& problem, Scenario scenario);

}  // namespace receptune
