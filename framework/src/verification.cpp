#include <receptune/verification.hpp>

namespace receptune {

Verification verify(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                    const VerificationOptions& options) {
  Verification v;
  v.nyquist = analyze_nyquist(loop, theta, options.nyquist);
  v.ms_target = problem.ms;
  v.ms_met = v.nyquist.stable && v.nyquist.ms <= problem.ms * (1.0 + 1e-9);
  return v;
}

}  // namespace receptune
