#pragma once
// The designed controller in the forms an implementation needs (docs/method.md section 2 for the
// laws and signs): continuous transfer function, zeros/poles/gain, state space, and a discrete
// difference equation for a sampling period Ts (Tustin, zero-order hold or first-order hold),
// with ready-to-paste MATLAB/Octave and python-control lines. The CLI (`receptune export`) only
// parses and prints; the Python module can use the same functions.
//
// Output feedback (PID, PIDA) acts on e = r - y: u = q(s) e, the usual negative-feedback
// convention of MATLAB's feedback(C*P, 1) and python-control. The ideal q(s) = kp + ki/s + kd s
// (+ ka s^2) is improper, so the state-space and discrete forms use the filtered derivative
//     kd s -> kd s / (1 + Tf s),   ka s^2 -> ka s^2 / (1 + Tf s)^2,
// Tf given, or by default 1/(N wc) (N = 10, wc the highest gain crossover: the filter the noise
// gain assumes, docs/practical-criteria.md). State feedback (RE, RD) is a static gain row on the
// measured state; its discrete form is the same gains applied to the samples.
//
// The sampled loop is judged by the exact Nyquist analysis of the continuous loop with the
// implemented (filtered) controller and the sample-and-hold approximated by an extra delay Ts/2.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include <receptune/loop.hpp>

namespace receptune {

enum class DiscretisationMethod { Tustin, Zoh, Foh };
DiscretisationMethod discretisation_from_string(const std::string& s);  ///< tustin|zoh|foh
std::string to_string(DiscretisationMethod m);

/// A SISO transfer function with coefficients in descending powers (of s, or of z).
struct TransferFunction {
  std::vector<double> num, den;
};

struct StateSpaceForm {
  Eigen::MatrixXd A, B, C, D;
};

struct ExportOptions {
  /// Sampling period (s); 0: no discrete form.
  double ts = 0.0;
  DiscretisationMethod method = DiscretisationMethod::Tustin;
  /// Derivative filter time constant of PID/PIDA (s, > 0); unset: 1/(noise_filter wc).
  std::optional<double> filter_time_constant;
  double noise_filter = 10.0;  ///< N of the default filter
  /// Setpoint weights of the PID family (controller.hpp): unless b = 1 and c = 0 the reference
  /// path C_r differs from C_y (the text output then prints both; they are always computed).
  SetpointWeights setpoint;
};

struct ControllerExport {
  std::string structure;             ///< registry name
  bool output_feedback = true;
  std::string law;                   ///< the control law in words, signs and state order included
  std::vector<std::string> parameter_names;
  Eigen::VectorXd gains;
  // ---- output feedback ----
  TransferFunction ideal;            ///< q(s) as designed (improper when kd or ka != 0)
  std::vector<std::complex<double>> zeros, poles;  ///< of the ideal q(s)
  double zpk_gain = 0.0;
  double filter_time_constant = 0.0; ///< Tf used for the implemented form (0: none needed)
  TransferFunction filtered;         ///< q_f(s), proper
  /// Two-degree-of-freedom form u = C_r(s) r - C_y(s) y (MATLAB pid2): C_y is q (ideal, filtered
  /// above) and C_r = kp b + ki/s + c kd s/(1 + Tf s) (+ c ka s^2/(1 + Tf s)^2), as designed and
  /// implemented (same Tf and denominator as q_f).
  SetpointWeights setpoint;
  TransferFunction reference_ideal, reference_filtered;
  StateSpaceForm ss;                 ///< of q_f (controllable canonical form) or the static gain row
  std::string state_order;           ///< what the states (or the inputs of a static law) are
  // ---- discrete (ts > 0) ----
  double ts = 0.0;
  DiscretisationMethod method = DiscretisationMethod::Tustin;
  TransferFunction discrete;         ///< in z, descending powers; den monic (den[0] = 1)
  StateSpaceForm discrete_ss;
  std::string difference_equation;
  // ---- the loop ----
  double crossover = 0.0;            ///< highest gain-crossover frequency of the continuous loop (rad/s)
  std::vector<std::string> warnings;
  /// Exact figures of the designed loop (ideal controller), of the continuous loop with the
  /// implemented (filtered) controller, and of that loop with the extra Ts/2.
  double ms_design = 0.0, delay_margin_design = 0.0;
  double ms_continuous = 0.0, delay_margin_continuous = 0.0;
  bool stable_sampled = false;
  double ms_sampled = 0.0, delay_margin_sampled = 0.0;
  // ---- ready-to-paste lines ----
  std::vector<std::string> matlab, python;
};

/// Throws Error for a structure it does not know (plugins: their law is theirs) or bad options.
ControllerExport export_controller(const Loop& loop, const Eigen::VectorXd& theta, const ExportOptions& options);

/// Helpers, public for tests: Tustin substitution s = (2/Ts)(z - 1)/(z + 1) of a proper tf (den
/// made monic), and zero-order / first-order hold discretisation of a state-space form.
TransferFunction tustin(const TransferFunction& continuous, double ts);
StateSpaceForm hold_discretisation(const StateSpaceForm& continuous, double ts, DiscretisationMethod method);
/// Transfer function C (zI - A)^-1 B + D of a SISO state-space form (monic denominator).
TransferFunction ss_to_tf(const StateSpaceForm& ss);
/// Controllable canonical form (MATLAB tf2ss) of a proper tf.
StateSpaceForm tf_to_ss(const TransferFunction& tf);

}  // namespace receptune
