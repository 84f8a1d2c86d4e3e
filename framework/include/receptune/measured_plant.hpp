#pragma once
// A plant known only by measured frequency-response data on a grid w_1 < ... < w_N
// (method.md section 1): either the scalar l H(jw) b (for PID/PIDA; "output data") or the column
// H(jw) b, one complex column per DOF ("state data", for RE/RD; with a sensor row l it serves
// PID/PIDA too, through l H b). Between samples the FRF is interpolated linearly in log-magnitude
// and unwrapped phase against w (exact for a pure delay, and shape-preserving through resonance
// peaks when the data resolves them). Outside [w_1, w_N] nothing is known: evaluation throws, and
// the Nyquist analysis states the assumption it makes about the unmeasured tails.
#include <istream>

#include <receptune/plant.hpp>

namespace receptune {

class MeasuredPlant final : public Plant {
 public:
  /// `data` columns: w, then (re, im) pairs. Without `sensor`: one pair = scalar l H b (output
  /// data), n > 1 pairs = H b per DOF (state data, no output). With `sensor` (size = number of
  /// pairs): the pairs are H b per DOF and l H b = sensor . (H b).
  /// `rhp_poles` = P supplied by the user; `imaginary_axis_poles` = frequencies w >= 0 of open-loop
  /// poles on the axis (e.g. 0 for a rigid-body mode), each of order one.
  /// Throws Error (one line) on: fewer than 2 samples, an even column count, non-finite values,
  /// w not positive and strictly increasing, a zero-magnitude sample (log|H| is interpolated),
  /// P < 0, a bad sensor size.
  MeasuredPlant(const Eigen::MatrixXd& data, int rhp_poles, std::vector<double> imaginary_axis_poles,
                std::string source, std::optional<Eigen::VectorXd> sensor = std::nullopt);
  /// Reads a CSV file: rows "w, re1, im1[, re2, im2 ...]"; one header line (first non-comment
  /// line, if it is not numeric) allowed; '#' starts a comment; blank lines skipped.
  /// Throws Error naming the file and line on anything else.
  static Eigen::MatrixXd read_csv(const std::string& path);
  /// The same from a stream (`path` names it in messages): the fuzz target's entry point.
  static Eigen::MatrixXd parse_csv(std::istream& in, const std::string& path);

  int dofs() const override { return n_; }
  bool has_state_column() const override { return state_; }
  Eigen::VectorXcd receptance_column(cplx s) const override;
  cplx output_receptance(cplx s) const override;
  bool evaluates_off_axis() const override { return false; }
  double min_frequency() const override { return w_.front(); }
  double max_frequency() const override { return w_.back(); }
  const OpenLoopPoles& poles() const override { return poles_; }
  std::optional<Eigen::VectorXd> sensor() const override { return sensor_; }
  std::string describe() const override;

  const std::vector<double>& frequencies() const { return w_; }
  /// Number of complex columns in the data (1 for output data).
  int columns() const { return static_cast<int>(logmag_.size()); }

 private:
  cplx interpolate(int column, double w) const;
  std::vector<double> w_;
  std::vector<std::vector<double>> logmag_, phase_;  // per column, unwrapped
  int n_ = 1;
  bool state_ = false;
  std::optional<Eigen::VectorXd> sensor_;
  OpenLoopPoles poles_;
  std::string source_;
};

}  // namespace receptune
