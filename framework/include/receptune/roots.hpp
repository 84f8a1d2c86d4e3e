#pragma once
// Rightmost closed-loop roots of the delayed loop (method.md section 7), to machine precision.
//
// The closed loop of a matrix plant and a controller time law (ControllerStateSpace) has the
// characteristic function
//     D(s) = det [ Q(s)            0         -b ]
//                [ -Bz Z(s)     sI - A        0 ]      Q = M s^2 + C s + K,  Z(s) = [I; sI; s^2 I]
//                [ -e^{-s tau} Dz Z(s)  -e^{-s tau} Cc   1 ]
//          = det Q(s) det(sI - A) (1 + L(s)),
// an entire quasi-polynomial p0(s) + p1(s) e^{-s tau} (rank-one delayed feedback). For the built-in
// structures det(sI - A) = s^k (the PID integrator), so D is method.md's Delta: the integrator pole
// of L cancels and s = 0 is not a root unless it is one of Delta.
//
// Method: (1) spectral discretisation of the delay: Chebyshev collocation of the infinitesimal
// generator of the DDE, whose history is the SCALAR delayed controller output (the feedback is
// rank one), so the discretised matrix is only (2n + nc + P) square; (2) Newton on D(s) (Jacobi's
// formula for D'/D) from every approximate eigenvalue in the region the discretisation resolves;
// approximations that do not converge, and controller modes that are not seen by the loop
// (non-minimal realisation, e.g. the integrator of a PID with ki = 0), are discarded.
// Neutral structures (RD, PIDA: the law uses x'') have |L(j inf)| = |J| != 0 and a chain of
// infinitely many roots accumulating at Re s = ln|J| / tau: reported as the essential abscissa.
#include <complex>
#include <optional>
#include <vector>

#include <Eigen/Dense>

#include <receptune/controller.hpp>
#include <receptune/loop.hpp>
#include <receptune/matrix_plant.hpp>

namespace receptune {

struct RootOptions {
  /// How many rightmost roots to report (one of each conjugate pair).
  int max_roots = 12;
  /// Chebyshev collocation points on the delay interval; 0 chooses them from the frequency range
  /// where |L(jw)| is not small (all roots with Re s >~ -1/tau lie there).
  int collocation_points = 0;
  int max_newton_iterations = 50;
};

struct RootReport {
  /// Rightmost first, Im >= 0 (one of each conjugate pair), at most max_roots.
  std::vector<cplx> roots;
  std::vector<double> damping;  ///< -Re / |s| of each (1 for a stable real root)
  /// Sup of Re over the spectrum: max of the rightmost root and, for neutral loops, the
  /// essential abscissa. Finite.
  double spectral_abscissa = 0.0;
  /// ln|J| / tau for neutral closed loops (tau > 0, J != 0), where the root chain accumulates.
  std::optional<double> essential_abscissa;
  double high_frequency_gain = 0.0;  ///< |J| = |L(j inf)| (0 for retarded loops)
  bool stable = false;               ///< spectral_abscissa < 0 and the search complete
  int collocation_points = 0;
  double resolved_frequency = 0.0;   ///< roots with |Im s| below this were searched for
  /// Set when the loop has |L(jw)| near or above 1 up to this frequency but the discretisation
  /// (capped at 400 collocation points) resolves only up to resolved_frequency: roots beyond it
  /// may be missed, so `stable` is false (not certified) whatever the rightmost root found.
  std::optional<double> unresolved_frequency;
  int discarded = 0;                 ///< approximations dropped (no convergence / hidden modes)
  double max_relative_residual = 0.0;  ///< max over reported roots of |D(s)| / |D'(s)| / max(1, |s|)
};

/// Roots of the loop at gains theta (the loop's plant must be a MatrixPlant with invertible M).
RootReport closed_loop_roots(const Loop& loop, const Eigen::VectorXd& theta, const RootOptions& options = {});
/// Roots for a time law given directly.
RootReport closed_loop_roots(const MatrixPlantData& plant, const ControllerStateSpace& law, double delay,
                             const RootOptions& options = {});
/// As above with the plant's modes (MatrixPlant::modes(), may be null). Above 40 DOFs a
/// tridiagonal plant (the chain) is solved mode by mode: starting points from a reduced modal loop
/// (the 40 modes where |L| is largest) and from every open-loop pole, nothing of size 2n dense.
RootReport closed_loop_roots(const MatrixPlantData& plant, const ControllerStateSpace& law, double delay,
                             const RootOptions& options, const ModalForm* modes);

/// D(s) and D'(s) / D(s) of the characteristic function above (for tests and Newton).
struct CharacteristicValue {
  cplx value;
  cplx log_derivative;  ///< D'(s) / D(s)
};
CharacteristicValue characteristic_function(const MatrixPlantData& plant, const ControllerStateSpace& law,
                                            double delay, cplx s);

}  // namespace receptune
