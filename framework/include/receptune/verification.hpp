#pragma once
// The exact check of a gain vector, whatever produced it (a user, a paper, an optimizer): the
// Nyquist verdict on a fresh adaptive grid (method.md section 3), and - where the plant has
// matrices - the closed-loop roots and the time-domain indices of the problem's scenario. Every
// figure receptune prints comes from here, never from an optimizer's belief.
#include <optional>
#include <string>

#include <receptune/loop.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>

namespace receptune {

struct VerificationOptions {
  NyquistOptions nyquist;
  DerivativeOn derivative_on = DerivativeOn::Measurement;
  std::optional<double> horizon;    ///< overrides the problem's horizon
  std::string scenario;             ///< "" = the structure's default (tracking for output feedback)
  bool time_domain = true;          ///< simulate and compute roots when the plant allows it
};

struct Verification {
  NyquistReport nyquist;
  double ms_target = 0.0;
  bool ms_met = false;              ///< achieved Ms <= target (1e-9 relative slack)
  // Time domain (empty when not computed):
  struct Indices {
    std::string scenario;
    double horizon = 0, iae = 0, ise = 0, itae = 0, itse = 0, overshoot = 0, settling_time = 0, peak_u = 0;
    bool diverged = false;
  };
  std::optional<Indices> indices;
  struct Roots {
    std::vector<cplx> dominant;       ///< rightmost first, one of each conjugate pair
    std::vector<double> damping;
    double spectral_abscissa = 0;
    std::optional<double> essential_abscissa;  ///< neutral structures
    bool stable = false;
  };
  std::optional<Roots> roots;
  std::vector<std::string> notes;
};

Verification verify(const Problem& problem, const Loop& loop, const Eigen::VectorXd& theta,
                    const VerificationOptions& options = {});

}  // namespace receptune
