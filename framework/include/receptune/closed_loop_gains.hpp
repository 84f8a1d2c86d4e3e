#pragma once
// Closed-loop gains beyond the Ms circle (the robustness and noise measures of
// Astrom-Hagglund's MIGO and Garpinger-Hagglund's software-based PID design):
//
//   Mt         = sup_w |T(jw)|,         T = L / (1 + L)   (complementary sensitivity peak)
//   noise gain = sup_w |K(jw)| |S(jw)|, S = 1 / (1 + L)   (measurement noise -> control u)
//
// K is the transfer from measurement noise to the controller output v (the closed loop gives
// v = K S n with the sign convention of controller.hpp):
//   - state feedback (RE, RD, plugins): every measured channel of the time law (z = [x; x'; x''])
//     carries unit noise, K(s) = Cc (sI - A)^-1 Bz + Dz (1 x 3n), |K| its Euclidean norm. RE reads
//     x and x', RD x' and x'' directly (sensors, not differentiators), so K is the constant gain
//     vector and the noise gain is |theta| Ms.
//   - the built-in PID and PIDA (only y = l x is measured): q(s) = kp + ki/s + kd s (+ ka s^2) is
//     improper and sup |q S| = inf, so a derivative filter must be assumed. We assume the least
//     filtering an implementation needs, placed a decade above the loop's gain crossover:
//         kd s -> kd s / (1 + s Tf),   ka s^2 -> ka s^2 / (1 + s Tf)^2,   Tf = 1 / (N wc), N = 10,
//     wc = the highest frequency where |L(j wc)| = 1 (the frequency of max |L| if |L| < 1 everywhere).
//     At wc the filter changes the derivative term by 0.5 % in magnitude and 5.7 degrees in phase,
//     so the verified (unfiltered) S is the right sensitivity to multiply by: the figure describes
//     the designed loop, implemented. The textbook Tf = Td / N = kd / (N kp) is NOT used: it
//     depends on kp, and as kp -> 0 it filters the derivative away entirely (noise gain -> ~0 for
//     any kd), which an optimizer with a noise-gain bound would exploit. The high-frequency limit
//     of the filtered PID is |kp + kd / Tf| (+ ka / Tf^2).
//   - other output-feedback plugins: K = C(jw) as the plugin defines it (a plugin that includes its
//     own filter is bounded; an improper one has noise gain +inf, reported as such).
//
// Two evaluations: on the search grid (LoopGrid samples, the maximum refined on the cubic
// interpolant of L like the minimum distance in loop_grid.cpp; no plant evaluation), and exactly
// for verification (every local maximum of the Nyquist report's curve refined by Brent's method on
// the exact L, the tail beyond the curve sampled, and the w -> inf limits added).
#include <limits>
#include <string>
#include <vector>

#include <receptune/loop.hpp>
#include <receptune/nyquist.hpp>

namespace receptune {

/// |K(jw)| of the noise path described above, for one gain vector at a time.
class NoiseTransfer {
 public:
  enum class Kind { Pid, StateLaw, Transfer };
  /// `filter_factor`: N of the PID derivative filter (> 1).
  explicit NoiseTransfer(const Loop& loop, double filter_factor = 10.0);

  /// Prepares |K(jw)| for theta. `crossover`: the highest gain-crossover frequency of L (rad/s),
  /// used by the PID filter only (must then be finite and > 0).
  void set_gains(const Eigen::VectorXd& theta, double crossover);
  double magnitude(double w) const;
  double magnitude_squared(double w) const;  ///< |K(jw)|^2 (no root: the PID hot path)
  /// lim_{w -> inf} |K(jw)|; +inf when K is improper (then the noise gain is unbounded).
  double limit() const { return limit_; }
  /// Tf of the PID filter (0 for the other kinds).
  double filter_time_constant() const { return tf_; }
  Kind kind() const { return kind_; }
  /// One line for reports: what K is and which filter is assumed.
  std::string assumption() const;
  /// Whether the frequency given to set_gains was a true gain crossover (|L| crosses 1) or, for a
  /// loop whose |L| never crosses 1, the frequency of the largest |L|: the report says which.
  void set_crossover_found(bool found) { crossover_found_ = found; }

 private:
  double magnitude_general(double w) const;
  const Loop* loop_;
  Kind kind_ = Kind::Transfer;
  double N_ = 10.0;
  bool acceleration_ = false;
  bool crossover_found_ = true;
  double kp_ = 0, ki_ = 0, kd_ = 0, ka_ = 0, tf_ = 0, limit_ = 0;
  // state law
  Eigen::MatrixXcd A_;
  Eigen::MatrixXcd Bz_;
  Eigen::RowVectorXcd Cc_, Dz_;
  Eigen::VectorXd theta_;
};

/// The highest gain-crossover frequency from samples of L on an increasing grid (|L| crosses 1
/// between w_i and w_{i+1}: log-log interpolation); when |L| < 1 at every sample, the frequency of
/// the largest |L|. Needs n >= 1.
double sampled_crossover(const double* w, const cplx* L, long n);

/// Search-grid evaluation of Mt and the noise gain for one grid (frequencies + axis poles).
class GridClosedLoopGains {
 public:
  /// `w`: the increasing grid of L samples; `axis_poles`: frequencies of poles of L on the axis
  /// (cubic stencils never straddle one); `neutral`: the loop does not vanish at infinity.
  GridClosedLoopGains(std::vector<double> w, const std::vector<double>& axis_poles, bool neutral);

  /// sup |L / (1 + L)| from the samples L (size of the grid), refined near the largest samples;
  /// for neutral loops at least |J| / (1 - |J|), J = high_frequency_gain (the tail's supremum).
  double mt(const Eigen::VectorXcd& L, double high_frequency_gain) const;
  /// Frequencies beyond the grid where the caller also supplies L (tail_frequencies()), for the
  /// noise gain: |K| may keep growing above the grid's top, which was chosen for |L| only.
  void set_tail(std::vector<double> w_tail) { tail_ = std::move(w_tail); }
  const std::vector<double>& tail_frequencies() const { return tail_; }
  /// sup |K| / |1 + L|, refined likewise, plus a bound over the band beyond the grid: where L is
  /// not resolved in phase, |K(w)| / (1 - |L(w)|) (|K| increasing, |L| decreasing there), on the
  /// tail samples `L_tail` (at tail_frequencies(); nullptr: none) and up to w = inf with the last
  /// |L| (or |J| for neutral loops). `K` must have been set for these gains.
  double noise_gain(const Eigen::VectorXcd& L, const NoiseTransfer& K, double high_frequency_gain,
                    const Eigen::VectorXcd* L_tail = nullptr) const;
  double crossover(const Eigen::VectorXcd& L) const { return sampled_crossover(w_.data(), L.data(), L.size()); }

  /// Smooth upper bound of mt() on the samples (log-sum-exp soft-max with sharpness rho, exact
  /// gradient through the regressor phi when `grad` is non-null and phi is not empty).
  double smooth_mt(const Eigen::VectorXcd& L, const Eigen::MatrixXcd& phi, double rho, Eigen::VectorXd* grad) const;
  /// Smooth upper bound of the sampled noise gain (soft-max of log |K S| with sharpness rho).
  double smooth_noise_gain(const Eigen::VectorXcd& L, const NoiseTransfer& K, double high_frequency_gain,
                           double rho, const Eigen::VectorXcd* L_tail = nullptr) const;

  const std::vector<double>& frequencies() const { return w_; }

 private:
  template <class G>
  double refined_peak(const Eigen::VectorXcd& L, G&& g) const;
  /// The bound beyond the grid (see noise_gain), each term appended to `out` when non-null.
  double tail_bound(const Eigen::VectorXcd& L, const NoiseTransfer& K, double high_frequency_gain,
                    const Eigen::VectorXcd* L_tail, std::vector<double>* out) const;
  std::vector<double> w_;
  std::vector<double> tail_;
  mutable std::vector<double> work_;  ///< per-sample values (one object per thread, like the objective)
  std::vector<char> stencil_ok_;  ///< stencil j..j+3 free of axis poles
  bool neutral_;
};

/// Exact figures of a verified design (NaN: not computed; the reports print null).
struct ExactClosedLoopGains {
  double mt = std::numeric_limits<double>::quiet_NaN();
  double w_mt = std::numeric_limits<double>::quiet_NaN();          ///< where (inf: the neutral tail)
  double noise_gain = std::numeric_limits<double>::quiet_NaN();    ///< +inf when K is improper
  double w_noise_gain = std::numeric_limits<double>::quiet_NaN();  ///< where (inf: the high-frequency limit)
  double crossover = std::numeric_limits<double>::quiet_NaN();     ///< highest gain-crossover frequency (rad/s)
  double filter_time_constant = 0.0;
  std::string noise_assumption;  ///< or why the noise gain was not computed
};

/// From the exact Nyquist report (needs its curve: NyquistOptions::keep_curve) and the exact L.
ExactClosedLoopGains exact_closed_loop_gains(const Loop& loop, const Eigen::VectorXd& theta, const NyquistReport& report,
                                             double filter_factor = 10.0);

}  // namespace receptune
