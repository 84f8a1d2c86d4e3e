#pragma once
// The plant M x'' + C x' + K x = b u(t - tau), known through its receptance H(s) = (M s^2 + C s + K)^-1
// (method.md section 1). Two kinds exist: matrices (MatrixPlant) and measured FRF data
// (MeasuredPlant). Everything downstream (controllers, Nyquist, optimizers) sees only this interface.
#include <Eigen/Dense>
#include <complex>
#include <optional>
#include <string>
#include <vector>

namespace receptune {

using cplx = std::complex<double>;

/// What is known about the open-loop poles (roots of det(M s^2 + C s + K)).
struct OpenLoopPoles {
  std::vector<cplx> all;            ///< every finite root (empty for measured plants)
  int rhp_count = 0;                ///< P: poles with Re > 0 (not counting those on the axis)
  std::vector<double> imaginary_axis;  ///< w >= 0 of poles ON the imaginary axis (0 = rigid body), one per distinct pole
  std::vector<int> imaginary_axis_order;  ///< multiplicity of each pole on the axis
  std::vector<double> mode_frequencies;   ///< |Im| of lightly damped poles: where the grid needs points
  std::vector<double> mode_bandwidths;    ///< |Re| of the same poles (half-power half-width)
};

class Plant {
 public:
  virtual ~Plant() = default;

  virtual int dofs() const = 0;
  /// True when the full receptance column H(s) b is known (needed by RE/RD); false when only
  /// the collocated/sensor output l H(s) b is known (measured SISO data).
  virtual bool has_state_column() const = 0;
  /// H(s) b (n-vector). Throws Error when unknown.
  virtual Eigen::VectorXcd receptance_column(cplx s) const = 0;
  /// l H(s) b, the scalar the output-feedback structures (PID, PIDA) close the loop on.
  virtual cplx output_receptance(cplx s) const = 0;
  /// True when H can be evaluated off the imaginary axis (matrix plants): the Nyquist
  /// indentations are then evaluated explicitly.
  virtual bool evaluates_off_axis() const = 0;
  /// Frequency band on which the plant is known ([0, inf) for matrices).
  virtual double min_frequency() const { return 0.0; }
  virtual double max_frequency() const { return std::numeric_limits<double>::infinity(); }
  virtual const OpenLoopPoles& poles() const = 0;
  /// lim_{s->inf} s^2 H(s) b = M^-1 b, when M is known and invertible: the high-frequency gain of
  /// neutral structures (RD, PIDA) depends on it (method.md section 2).
  virtual std::optional<Eigen::VectorXd> inverse_mass_times_b() const { return std::nullopt; }
  /// The sensor row l (y = l x) and the actuator column b, when known.
  virtual std::optional<Eigen::VectorXd> sensor() const { return std::nullopt; }
  virtual std::optional<Eigen::VectorXd> actuator() const { return std::nullopt; }
  /// Human description (for reports).
  virtual std::string describe() const = 0;
};

}  // namespace receptune
