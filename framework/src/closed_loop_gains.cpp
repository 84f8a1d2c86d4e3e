// Mt and the noise gain (closed_loop_gains.hpp for the definitions and the filter assumption).
#include <receptune/closed_loop_gains.hpp>

#include <algorithm>
#include <boost/math/tools/minima.hpp>
#include <cmath>
#include <exception>
#include <limits>
#include <optional>
#include <sstream>

#include <receptune/error.hpp>

#include "batch_pool.hpp"
#include "closed_loop_gains_beside.hpp"

#include "interval_search.hpp"

namespace receptune {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double t_mag(cplx L) {
  const double d = std::abs(1.0 + L);
  return d > 0 ? std::abs(L) / d : kInf;
}

bool straddles_pole(double a, double b, const std::vector<double>& poles) {
  for (double p : poles)
    if (p >= a && p <= b) return true;
  return false;
}

}  // namespace

// ---------------------------------------------------------------- NoiseTransfer

NoiseTransfer::NoiseTransfer(const Loop& loop, double filter_factor) : loop_(&loop), N_(filter_factor) {
  if (!(filter_factor > 1.0) || !std::isfinite(filter_factor))
    throw Error("noise gain: the derivative filter factor N must be a finite number > 1");
  const Controller& c = loop.controller();
  const std::string name = c.name();
  const auto names = loop.parameter_names();
  if (c.feedback() == Feedback::Output && (name == "PID" || name == "PIDA") && names.size() >= 3 &&
      names[0] == "kp" && names[1] == "ki" && names[2] == "kd") {
    kind_ = Kind::Pid;
    acceleration_ = name == "PIDA";
  } else if (c.feedback() == Feedback::State) {
    kind_ = Kind::StateLaw;
  } else {
    kind_ = Kind::Transfer;
  }
}

void NoiseTransfer::set_gains(const Eigen::VectorXd& theta, double crossover) {
  switch (kind_) {
    case Kind::Pid: {
      kp_ = theta[0];
      ki_ = theta[1];
      kd_ = theta[2];
      ka_ = acceleration_ ? theta[3] : 0.0;
      if (kd_ == 0.0 && ka_ == 0.0) {
        tf_ = 0.0;  // PI: proper, no filter needed
        limit_ = std::abs(kp_);
        break;
      }
      if (!(crossover > 0.0) || !std::isfinite(crossover))
        throw Error("noise gain: the PID derivative filter needs a finite gain-crossover frequency > 0");
      tf_ = 1.0 / (N_ * crossover);
      limit_ = std::abs(kp_ + kd_ / tf_ + ka_ / (tf_ * tf_));
      break;
    }
    case Kind::StateLaw: {
      const ControllerStateSpace law = lag_as_state(loop_->controller().time_law(loop_->plant(), theta, SetpointWeights{}));
      A_ = law.A.cast<cplx>();
      Bz_ = law.Bz.cast<cplx>();
      Cc_ = law.C.cast<cplx>();
      Dz_ = law.Dz.cast<cplx>();
      limit_ = law.Dz.norm();
      break;
    }
    case Kind::Transfer: {
      theta_ = theta;
      // Improper transfers grow without bound: compare two far frequencies.
      double ref = 1.0;
      for (double w : loop_->plant().poles().mode_frequencies) ref = std::max(ref, w);
      if (loop_->delay() > 0) ref = std::max(ref, 1.0 / loop_->delay());
      const double a = magnitude(1e6 * ref), b = magnitude(1e7 * ref);
      limit_ = (b > 1.5 * a || !std::isfinite(b)) ? kInf : b;
      break;
    }
  }
}

double NoiseTransfer::magnitude(double w) const {
  return kind_ == Kind::Pid ? std::sqrt(magnitude_squared(w)) : magnitude_general(w);
}

double NoiseTransfer::magnitude_squared(double w) const {
  if (kind_ != Kind::Pid) {
    const double m = magnitude_general(w);
    return m * m;
  }
  // q_f(jw) = kp + ki/(jw) + kd jw f + ka (jw)^2 f^2,  f = 1 / (1 + jw Tf)
  const cplx s(0.0, w);
  const cplx f = tf_ > 0 ? 1.0 / (1.0 + s * tf_) : cplx(1.0);
  cplx q = kp_ + kd_ * s * f + ka_ * s * s * f * f;
  if (ki_ != 0.0) q += cplx(0.0, -ki_ / w);
  return std::norm(q);
}

double NoiseTransfer::magnitude_general(double w) const {
  switch (kind_) {
    case Kind::Pid: return std::sqrt(magnitude_squared(w));
    case Kind::StateLaw: {
      if (A_.rows() == 0) return Dz_.norm();
      const Eigen::MatrixXcd R = cplx(0.0, w) * Eigen::MatrixXcd::Identity(A_.rows(), A_.cols()) - A_;
      const Eigen::RowVectorXcd K = Cc_ * R.partialPivLu().solve(Bz_) + Dz_;
      return K.norm();
    }
    case Kind::Transfer:
      return loop_->controller_transfer(cplx(0.0, w), theta_).norm();
  }
  return 0.0;
}

std::string NoiseTransfer::assumption() const {
  std::ostringstream os;
  switch (kind_) {
    case Kind::Pid:
      if (tf_ > 0) {
        os << "noise gain = sup |q_f S|, only y measured; derivative filtered kd s/(1 + s Tf)"
           << (acceleration_ ? ", ka s^2/(1 + s Tf)^2" : "");
        if (crossover_found_)
          os << ", Tf = 1/(N wc) = " << tf_ << " s (N = " << N_ << ", wc = gain crossover), for this figure only";
        else
          os << ", Tf = 1/(N w_peak) = " << tf_ << " s (N = " << N_
             << "; |L| never crosses 1, so no gain crossover: w_peak = frequency of the largest |L|), for this figure only";
      } else {
        os << "noise gain = sup |q S| (no derivative term: no filter)";
      }
      break;
    case Kind::StateLaw:
      os << "noise gain = sup |K S|, unit noise on every measured channel of the state-feedback law";
      break;
    case Kind::Transfer: os << "noise gain = sup |C S| with the plugin's own transfer C"; break;
  }
  return os.str();
}

double sampled_crossover(const double* w, const cplx* L, long n) {
  if (n < 1) throw Error("gain crossover: empty grid");
  for (long i = n - 2; i >= 0; --i) {
    const double a = std::norm(L[i]), b = std::norm(L[i + 1]);  // squared: no root per sample
    if ((a >= 1.0) != (b >= 1.0) && a > 0 && b > 0 && w[i] > 0) {
      // log|L| linear in log w between the samples
      const double t = std::log(a) / (std::log(a) - std::log(b));
      return std::exp(std::log(w[i]) + t * (std::log(w[i + 1]) - std::log(w[i])));
    }
  }
  long best = 0;
  for (long i = 1; i < n; ++i)
    if (std::norm(L[i]) > std::norm(L[best])) best = i;
  // |L| >= 1 everywhere cannot happen for a strictly proper loop; then the top sample is used.
  return w[best] > 0 ? w[best] : (n > 1 ? w[1] : 1.0);
}

// ---------------------------------------------------------------- grid figures

GridClosedLoopGains::GridClosedLoopGains(std::vector<double> w, const std::vector<double>& axis_poles, bool neutral)
    : w_(std::move(w)), neutral_(neutral) {
  const size_t N = w_.size();
  stencil_ok_.assign(N, 0);
  for (size_t j = 0; j + 3 < N; ++j) stencil_ok_[j] = straddles_pole(w_[j], w_[j + 3], axis_poles) ? 0 : 1;
}

// Max over the samples of g(L_i, w_i), then near every sample within 5 % of it the cubic through
// four neighbouring samples is maximised by golden section on each adjacent interval. `g2` returns
// the SQUARE of the quantity (no square root per sample: this runs once per candidate); each
// sample's value is computed once into the work buffer.
template <class G>
double GridClosedLoopGains::refined_peak(const Eigen::VectorXcd& L, G&& g2) const {
  const Eigen::Index N = L.size();
  work_.resize(static_cast<size_t>(N));
  double best = 0.0;
  for (Eigen::Index i = 0; i < N; ++i) {
    const double v = g2(L[i], w_[static_cast<size_t>(i)]);
    work_[static_cast<size_t>(i)] = v;
    best = std::max(best, v);
  }
  if (!std::isfinite(best)) return best;
  const double level = best / (1.05 * 1.05);
  double refined = best;
  for (Eigen::Index i = 1; i + 1 < N; ++i) {
    const double gi = work_[static_cast<size_t>(i)];
    if (gi < level || gi < work_[static_cast<size_t>(i - 1)] || gi < work_[static_cast<size_t>(i + 1)]) continue;
    for (int side = -1; side <= 0; ++side) {
      const Eigen::Index j0 = i + side - 1;
      if (j0 < 0 || j0 + 3 >= N || !stencil_ok_[static_cast<size_t>(j0)]) continue;
      const double* ws = &w_[static_cast<size_t>(j0)];
      const cplx* Ls = &L[j0];
      const double v = -detail::golden_section_min([&](double x) { return -g2(detail::cubic_through(ws, Ls, x), x); },
                                                   w_[static_cast<size_t>(i + side)], w_[static_cast<size_t>(i + side + 1)]);
      refined = std::max(refined, v);
    }
  }
  return std::sqrt(refined);
}

double GridClosedLoopGains::mt(const Eigen::VectorXcd& L, double high_frequency_gain) const {
  double m = refined_peak(L, [](cplx l, double) {
    const double d = std::norm(1.0 + l);
    return d > 0 ? std::norm(l) / d : kInf;
  });
  if (neutral_ && high_frequency_gain > 0)
    m = std::max(m, high_frequency_gain < 1.0 ? high_frequency_gain / (1.0 - high_frequency_gain) : kInf);
  return m;
}

// Beyond the grid the phase of L is not resolved: on [w_i, w_{i+1}] (grid top, tail samples,
// then infinity) |K S| <= |K(w_{i+1})| / (1 - max(|L(w_i)|, |L(w_{i+1})|)), given |K| increasing
// and |L| decreasing there (filtered PID and state laws above the loop's modes). Neutral loops:
// |L| -> |J|, which bounds |L| from below, so the last term uses max(|L_end|, |J|).
double GridClosedLoopGains::tail_bound(const Eigen::VectorXcd& L, const NoiseTransfer& K, double high_frequency_gain,
                                       const Eigen::VectorXcd* L_tail, std::vector<double>* out) const {
  double bound = 0.0;
  double l_prev = std::abs(L[L.size() - 1]);
  auto add = [&](double k, double l) {
    const double m = std::max(l_prev, l);
    const double b = m < 1.0 ? k / (1.0 - m) : kInf;
    bound = std::max(bound, b);
    if (out) out->push_back(b);
    l_prev = l;
  };
  if (L_tail)
    for (size_t i = 0; i < tail_.size(); ++i) add(K.magnitude(tail_[i]), std::abs((*L_tail)[static_cast<Eigen::Index>(i)]));
  add(K.limit(), neutral_ ? std::max(l_prev, high_frequency_gain) : l_prev);
  return bound;
}

double GridClosedLoopGains::noise_gain(const Eigen::VectorXcd& L, const NoiseTransfer& K, double high_frequency_gain,
                                       const Eigen::VectorXcd* L_tail) const {
  const double m = refined_peak(L, [&K](cplx l, double w) {
    const double d = std::norm(1.0 + l);
    return d > 0 ? K.magnitude_squared(w) / d : kInf;
  });
  return std::max(m, tail_bound(L, K, high_frequency_gain, L_tail, nullptr));
}

double GridClosedLoopGains::smooth_mt(const Eigen::VectorXcd& L, const Eigen::MatrixXcd& phi, double rho,
                                      Eigen::VectorXd* grad) const {
  const Eigen::Index N = L.size();
  double tmax = 0.0;
  for (Eigen::Index i = 0; i < N; ++i) tmax = std::max(tmax, t_mag(L[i]));
  if (!std::isfinite(tmax)) {
    if (grad) grad->setZero();
    return 1e6;
  }
  const bool g = grad && phi.rows() == N;
  if (g) grad->setZero(phi.cols());
  double S = 0.0;
  for (Eigen::Index i = 0; i < N; ++i) {
    const double ti = t_mag(L[i]);
    const double wi = std::exp(rho * (ti - tmax));
    if (wi < 1e-300) continue;
    S += wi;
    if (!g) continue;
    // t = |L| / |1 + L|:  dt = (d|L| - t d|1 + L|) / |1 + L|,  d|z| = Re(conj(z) dz) / |z|
    const cplx z = 1.0 + L[i];
    const double a = std::abs(L[i]), d = std::abs(z);
    if (a == 0.0) continue;
    for (Eigen::Index k = 0; k < phi.cols(); ++k) {
      const cplx dz = phi(i, k);
      const double da = (std::conj(L[i]) * dz).real() / a, dd = (std::conj(z) * dz).real() / d;
      (*grad)[k] += wi * (da - ti * dd) / d;
    }
  }
  if (g) *grad /= S;
  return tmax + std::log(S) / rho;
}

double GridClosedLoopGains::smooth_noise_gain(const Eigen::VectorXcd& L, const NoiseTransfer& K,
                                              double high_frequency_gain, double rho,
                                              const Eigen::VectorXcd* L_tail) const {
  const Eigen::Index N = L.size();
  std::vector<double> v(static_cast<size_t>(N));
  double vmax = -kInf;
  for (Eigen::Index i = 0; i < N; ++i) {
    const double d = std::norm(1.0 + L[i]);
    v[static_cast<size_t>(i)] = d > 0 ? 0.5 * std::log(K.magnitude_squared(w_[static_cast<size_t>(i)]) / d) : kInf;
  }
  const size_t first_tail = v.size();
  tail_bound(L, K, high_frequency_gain, L_tail, &v);
  for (size_t i = first_tail; i < v.size(); ++i) v[i] = v[i] > 0 ? std::log(v[i]) : -kInf;
  for (double x : v) vmax = std::max(vmax, x);
  if (!std::isfinite(vmax)) return vmax > 0 ? 1e12 : 0.0;
  double S = 0.0;
  for (double x : v) S += std::exp(rho * (x - vmax));
  return std::exp(vmax + std::log(S) / rho);
}

// ---------------------------------------------------------------- exact figures

namespace {

// Samples of a peak search per part (below): a part is a few hundred cheap comparisons plus the
// Brent refinements of its local maxima.
constexpr std::size_t kMinPeakPart = 256;

// The largest g(L, w) on the samples (ww, LL), every local maximum refined by Brent on the exact L
// in (w_{i-1}, w_{i+1}) (not across an axis pole), and in `arg` where it is (unchanged when no
// figure is larger than -inf). The samples are cut into parts (batch_pool.hpp) whose bests are
// compared in order, the first of equal ones kept: the figure of one sweep through the samples.
template <class G, class Exact>
double exact_peak(G&& g, Exact&& L, const std::vector<double>& ww, const std::vector<cplx>& LL,
                  const std::vector<double>& poles, double& arg) {
  struct Best {
    double value = -kInf;
    double arg = 0.0;
  };
  const std::size_t n = ww.size();
  std::vector<Best> part(part_count(n, kMinPeakPart));
  in_parts(n, kMinPeakPart, [&](std::size_t i0, std::size_t i1, std::size_t k) {
    Best& b = part[k];
    // g at i - 1, i and i + 1, each computed once (g depends on its sample only).
    auto at = [&](std::size_t i) { return g(LL[i], ww[i]); };
    auto visit = [&](std::size_t i, double left, double gi, double right) {
      if (gi > b.value) {
        b.value = gi;
        b.arg = ww[i];
      }
      if (i == 0 || i + 1 == n) return;
      if (gi < left || gi < right) return;
      if (straddles_pole(ww[i - 1], ww[i + 1], poles) || !std::isfinite(gi)) return;
      auto neg = [&](double x) { return -g(L(x), x); };
      auto res = detail::brent_min_frequency(neg, ww[i - 1], ww[i + 1]);
      if (-res.second > b.value) {
        b.value = -res.second;
        b.arg = res.first;
      }
    };
    if (i0 >= i1) return;
    double left = i0 > 0 ? at(i0 - 1) : 0.0, gi = at(i0);
    for (std::size_t i = i0; i < i1; ++i) {
      const double right = i + 1 < n ? at(i + 1) : 0.0;
      visit(i, left, gi, right);
      left = gi;
      gi = right;
    }
  });
  double best = -kInf;
  for (const Best& b : part)
    if (b.value > best) {
      best = b.value;
      arg = b.arg;
    }
  return best;
}

// The highest gain-crossover frequency of the report's curve, refined on the exact |L| (bisection
// in log w between the bracketing samples).
template <class Exact>
double exact_crossover(Exact&& L, const NyquistReport& r, const std::vector<double>& poles) {
  const std::vector<double>& w = r.w;
  const std::size_t N = w.size();
  for (std::size_t i = N - 1; i-- > 0;) {
    const double a = std::abs(r.curve[i]), b = std::abs(r.curve[i + 1]);
    if ((a >= 1.0) != (b >= 1.0) && w[i] > 0 && !straddles_pole(w[i], w[i + 1], poles)) {
      double lo = w[i], hi = w[i + 1];
      const bool a_above = a >= 1.0;
      for (int it = 0; it < 60; ++it) {
        const double m = std::sqrt(lo * hi);
        ((std::abs(L(m)) >= 1.0) == a_above ? lo : hi) = m;
      }
      return std::sqrt(lo * hi);
    }
  }
  return sampled_crossover(w.data(), r.curve.data(), static_cast<long>(N));
}

}  // namespace

ExactClosedLoopGains exact_closed_loop_gains(const Loop& loop, const Eigen::VectorXd& theta, const NyquistReport& r,
                                             double filter_factor) {
  return exact_closed_loop_gains(loop, theta, r, filter_factor, {});
}

ExactClosedLoopGains exact_closed_loop_gains(const Loop& loop, const Eigen::VectorXd& theta, const NyquistReport& r,
                                             double filter_factor, const std::function<void(double)>& beside) {
  if (r.w.empty() || r.w.size() != r.curve.size())
    throw Error("closed-loop gains need the Nyquist curve (NyquistOptions::keep_curve)");
  const LoopFunction f = make_loop_function(loop, theta);
  auto L = [&f](double w) { return f.L(cplx(0.0, w)); };
  const std::vector<double>& w = r.w;
  const std::vector<double> poles = loop.axis_poles_positive();
  ExactClosedLoopGains out;
  const double J = r.high_frequency_gain.value_or(0.0);
  const bool neutral = loop.controller().neutral();

  // The noise path first (cheap): the crossover and K fix the PID filter's Tf, which `beside`
  // needs. A failure here is the noise part's: it is raised in that part below, after Mt.
  std::exception_ptr noise_failure;
  std::optional<NoiseTransfer> K;
  try {
    out.crossover = exact_crossover(L, r, poles);
    K.emplace(loop, filter_factor);
    K->set_crossover_found(!r.phase_margins_deg.empty());
    try {
      K->set_gains(theta, out.crossover);
      out.filter_time_constant = K->filter_time_constant();
      out.noise_assumption = K->assumption();
    } catch (const Error& e) {
      out.noise_assumption = std::string("noise gain not computed: ") + e.what();
      K.reset();
    }
  } catch (...) {
    noise_failure = std::current_exception();
  }

  auto mt = [&] {
    out.mt = exact_peak([](cplx l, double) { return t_mag(l); }, L, w, r.curve, poles, out.w_mt);
    if (neutral && J > 0) {
      const double tail = J < 1.0 ? J / (1.0 - J) : kInf;
      if (tail > out.mt) {
        out.mt = tail;
        out.w_mt = kInf;
      }
    }
  };
  auto noise = [&] {
    if (noise_failure) std::rethrow_exception(noise_failure);
    if (!K) return;
    // Noise gain: the curve plus a sampled tail of three decades beyond it (K may still grow
    // there), then the w -> inf limit.
    constexpr int kTail = 3 * 20;
    std::vector<double> ww = w;
    std::vector<cplx> LL = r.curve;
    const std::size_t N = w.size();
    const double top = w.back();
    ww.resize(N + kTail);
    LL.resize(N + kTail);
    for (int k = 1; k <= kTail; ++k) ww[N + k - 1] = top * std::pow(10.0, k / 20.0);
    in_parts(kTail, 8, [&](std::size_t k0, std::size_t k1, std::size_t) {
      for (std::size_t k = N + k0; k < N + k1; ++k) LL[k] = L(ww[k]);
    });
    const NoiseTransfer& Kn = *K;
    out.noise_gain = exact_peak(
        [&Kn](cplx l, double x) {
          const double d = std::abs(1.0 + l);
          return d > 0 ? Kn.magnitude(x) / d : kInf;
        },
        L, ww, LL, poles, out.w_noise_gain);
    // Beyond: |S| -> 1 (strictly proper) or sup |S| = 1 / (1 - |J|) (neutral: e^{-jw tau} rotates).
    const double s_tail = neutral ? (J < 1.0 ? 1.0 / (1.0 - J) : kInf) : 1.0;
    const double tail = Kn.limit() * s_tail;
    if (tail > out.noise_gain) {
      out.noise_gain = tail;
      out.w_noise_gain = kInf;
    }
  };
  // Mt, the noise gain and `beside` are independent (distinct fields of out): parts, on the
  // threads of a BatchPool (batch_pool.hpp), in turn otherwise; the same figures either way. The
  // longest first (the noise gain with its tail, then `beside`, then Mt: on two threads they end
  // about together); failures are raised in the order Mt, noise gain, beside.
  const bool with_beside = beside && !noise_failure;
  const std::size_t mt_part = with_beside ? 2 : 1;  // parts: noise gain, (beside,) Mt
  run_every_part(
      mt_part + 1,
      [&](std::size_t k) {
        if (k == 0)
          noise();
        else if (k == mt_part)
          mt();
        else
          beside(out.filter_time_constant);
      },
      with_beside ? std::vector<std::size_t>{2, 0, 1} : std::vector<std::size_t>{1, 0});
  return out;
}

}  // namespace receptune
