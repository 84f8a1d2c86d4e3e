#pragma once
// exact_closed_loop_gains (closed_loop_gains.hpp) with one more independent piece of work run
// beside its Mt and noise-gain parts (batch_pool.hpp): the verification's filtered-PID Ms, which
// needs only the derivative filter's Tf, fixed before those parts start.
#include <functional>

#include <receptune/closed_loop_gains.hpp>

namespace receptune {

/// As exact_closed_loop_gains(loop, theta, report, filter_factor); `beside(Tf)` (Tf of the PID
/// filter, 0 when there is none) runs as a part beside Mt and the noise gain, unless the noise
/// path failed before its part (then the exception of that part propagates). beside's own
/// exceptions propagate too (after Mt's and the noise gain's), so it should keep them.
ExactClosedLoopGains exact_closed_loop_gains(const Loop& loop, const Eigen::VectorXd& theta, const NyquistReport& report,
                                             double filter_factor, const std::function<void(double)>& beside);

}  // namespace receptune
