#include <receptune/loop_grid.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include <receptune/error.hpp>

#include "interval_search.hpp"

namespace receptune {

namespace {
constexpr double kPi = 3.14159265358979323846;

double step_angle(cplx a, cplx b) { return std::arg(b * std::conj(a)); }
constexpr double kNegligibleReach = 0.3;

// True when some significant regressor component changes too much between two rows.
bool rough(const Eigen::VectorXcd& a, const Eigen::VectorXcd& b, const Eigen::VectorXd& scale,
           double max_angle, double max_rel) {
  // Where no candidate of the box can have |L| > kNegligibleReach, 1 + L stays in the disc of
  // radius 0.3 around 1: principal argument steps are exact whatever the spacing, the distance
  // to -1 exceeds 0.7 > 1/Ms for every Ms > 1.43 and no crossing can violate F1/F2 (Ms > 1.43).
  double reach = 0.0;
  for (Eigen::Index k = 0; k < a.size(); ++k) reach += scale[k] * std::max(std::abs(a[k]), std::abs(b[k]));
  if (reach < kNegligibleReach) return false;
  for (Eigen::Index k = 0; k < a.size(); ++k) {
    const double ma = std::abs(a[k]) * scale[k], mb = std::abs(b[k]) * scale[k];
    if (std::max(ma, mb) < 1e-3) continue;  // negligible for every candidate in the box
    if (std::abs(step_angle(a[k], b[k])) > max_angle) return true;
    if (std::abs(mb - ma) > max_rel * std::max(ma, mb)) return true;
  }
  return false;
}

}  // namespace

LoopGrid::LoopGrid(std::shared_ptr<const Loop> loop, const LoopGridOptions& o) : loop_(std::move(loop)) {
  const Loop& L = *loop_;
  linear_ = L.controller().linear_in_gains();
  p_ = L.gains();
  if (o.lower.size() != p_ || o.upper.size() != p_) throw Error("search box has the wrong size");
  neutral_ = L.controller().neutral();
  rhp_ = L.plant().poles().rhp_count;
  // |theta_k| <= scale_k over the box.
  Eigen::VectorXd scale(p_);
  for (int k = 0; k < p_; ++k) scale[k] = std::max(std::abs(o.lower[k]), std::abs(o.upper[k]));
  if (!linear_) scale = Eigen::VectorXd::Ones(5);
  const double max_angle = o.nyquist.max_angle_deg * kPi / 180.0;
  const double tau = L.delay();
  const Plant& plant = L.plant();
  const double lo_band = plant.min_frequency(), hi_band = plant.max_frequency();
  // Non-linear structures: the "regressor" used for refinement is L at a few probe gain vectors
  // (box centre and Halton points), each with unit scale.
  std::vector<Eigen::VectorXd> probes_theta;
  if (!linear_) {
    probes_theta.push_back(0.5 * (o.lower + o.upper));
    for (int i = 1; i <= 4; ++i) {
      Eigen::VectorXd t(p_);
      for (int k = 0; k < p_; ++k)
        t[k] = o.lower[k] + detail::van_der_corput(i, detail::halton_base(k)) * (o.upper[k] - o.lower[k]);
      probes_theta.push_back(t);
    }
    for (auto& t : probes_theta) L.controller().validate(t);
  }
  auto raw_at = [&](cplx s) -> Eigen::VectorXcd {
    if (linear_) return L.regressor(s);
    Eigen::VectorXcd r(static_cast<Eigen::Index>(probes_theta.size()));
    for (size_t j = 0; j < probes_theta.size(); ++j) r[static_cast<Eigen::Index>(j)] = L.L(s, probes_theta[j]);
    return r;
  };
  auto phi_at = [&](double w) {
    const double wc = std::min(std::max(w, lo_band), hi_band);  // measured data: hold at the band edges
    Eigen::VectorXcd r = raw_at(cplx(0.0, wc));
    if (wc != w) r *= std::exp(cplx(0.0, -(w - wc) * tau));
    return r;
  };

  // High-frequency limit of phi e^{jw tau} (neutral structures).
  phi_inf_ = Eigen::VectorXcd::Zero(linear_ ? p_ : 5);
  double scale_w = 1.0;
  for (double w : plant.poles().mode_frequencies) scale_w = std::max(scale_w, w);
  if (tau > 0) scale_w = std::max(scale_w, 1.0 / tau);
  if (neutral_ && std::isinf(hi_band)) {
    const double wbig = scale_w * 1e7;
    phi_inf_ = raw_at(cplx(0.0, wbig)) * std::exp(cplx(0.0, wbig * tau));
  }
  // Top of the grid: where the box bound on |L - L_inf| falls below the tail level.
  double W = scale_w * 10.0;
  for (double w = scale_w * 10.0; w < scale_w * 1e8; w *= 1.25) {
    Eigen::VectorXcd r = raw_at(cplx(0.0, std::min(w, hi_band))) * std::exp(cplx(0.0, std::min(w, hi_band) * tau));
    double bound = 0.0;
    for (Eigen::Index k = 0; k < r.size(); ++k) bound += scale[k] * std::abs(r[k] - phi_inf_[k]);
    W = w;
    if (bound < kNegligibleReach || w >= hi_band) break;
  }
  W = std::min(W, hi_band);
  if (tau > 0) W = std::min(W, 0.5 * o.max_points * max_angle / tau);  // keep the delay resolvable
  std::vector<double> axis = L.axis_poles_positive();
  std::sort(axis.begin(), axis.end());
  for (double wp : axis) W = std::max(W, 2.0 * wp);

  // Integrators vary with theta (ki may be 0), plant poles at the origin do not: indent whenever
  // any candidate could have a pole there.
  Eigen::VectorXd probe(p_);
  for (int k = 0; k < p_; ++k) probe[k] = linear_ ? (scale[k] > 0 ? scale[k] : 1.0) : 0.5 * (o.lower[k] + o.upper[k]);
  origin_indentation_ = L.poles_at_origin(probe) > 0;
  if (!linear_)
    for (int k = 0; k < p_; ++k) {  // any candidate with an integrator needs the indentation
      Eigen::VectorXd t = probe;
      t[k] = o.upper[k];
      origin_indentation_ = origin_indentation_ || L.poles_at_origin(t) > 0;
    }
  const double eps0 = o.nyquist.indentation_radius;

  // Seeds: log grid, delay rotation, modes (as in the exact analysis).
  std::vector<double> seeds;
  const double low = std::min(scale_w, plant.poles().mode_frequencies.empty()
                                           ? scale_w
                                           : *std::min_element(plant.poles().mode_frequencies.begin(),
                                                               plant.poles().mode_frequencies.end()));
  const double w_start = std::max(low * 1e-4, 1e-12);
  for (double x = w_start; x < W; x *= std::pow(10.0, 1.0 / 30.0)) seeds.push_back(x);
  if (tau > 0)
    for (double x = (kPi / 4) / tau; x < W; x += (kPi / 4) / tau) seeds.push_back(x);
  const auto& pl = plant.poles();
  for (size_t i = 0; i < pl.mode_frequencies.size(); ++i) {
    const double w0 = pl.mode_frequencies[i], bw = std::max(pl.mode_bandwidths[i], 1e-9 * w0);
    seeds.push_back(w0);
    for (double k : {0.25, 0.5, 1.0, 2.0, 4.0, 8.0}) {
      seeds.push_back(w0 - k * bw);
      seeds.push_back(w0 + k * bw);
    }
  }
  if (origin_indentation_)
    for (double d = eps0; d < w_start; d *= 2.0) seeds.push_back(d);
  for (double wp : axis) {
    const double eps = eps0 * std::max(1.0, wp);
    for (double d = eps; d < 0.5 * wp; d *= 2.0) {
      seeds.push_back(wp - d);
      seeds.push_back(wp + d);
    }
  }

  struct Seg {
    double a, b;
  };
  std::vector<Seg> segs;
  double a = origin_indentation_ ? eps0 : 0.0;
  for (double wp : axis) {
    const double eps = eps0 * std::max(1.0, wp);
    segs.push_back({a, wp - eps});
    a = wp + eps;
  }
  segs.push_back({a, W});

  std::vector<Eigen::VectorXcd> rows;
  std::vector<Eigen::VectorXcd> probes;
  for (size_t si = 0; si < segs.size(); ++si) {
    std::vector<double> ws{segs[si].a, segs[si].b};
    for (double x : seeds)
      if (x > segs[si].a && x < segs[si].b) ws.push_back(x);
    std::sort(ws.begin(), ws.end());
    ws.erase(std::unique(ws.begin(), ws.end()), ws.end());
    std::vector<std::pair<double, Eigen::VectorXcd>> s;
    for (double x : ws) s.push_back({x, phi_at(x)});
    for (int pass = 0; pass < 40; ++pass) {
      std::vector<std::pair<double, Eigen::VectorXcd>> next;
      bool split = false;
      for (size_t i = 0; i + 1 < s.size(); ++i) {
        next.push_back(s[i]);
        const double wa = s[i].first, wb = s[i + 1].first;
        if (wb - wa > 1e-13 * std::max(1.0, wb) &&
            static_cast<int>(rows.size() + s.size() + next.size()) < 4 * o.max_points &&
            rough(s[i].second, s[i + 1].second, scale, max_angle, o.nyquist.max_relative_step)) {
          const double wm = 0.5 * (wa + wb);
          next.push_back({wm, phi_at(wm)});
          split = true;
        }
      }
      next.push_back(s.back());
      s.swap(next);
      if (!split) break;
    }
    const int first = static_cast<int>(w_.size());
    for (auto& [x, r] : s) {
      w_.push_back(x);
      rows.push_back(r);
    }
    segment_end_.push_back(static_cast<int>(w_.size()) - 1);
    // Indentation at the start of this segment (origin for the first, the axis pole otherwise).
    if (si == 0 && origin_indentation_) {
      probes.push_back(phi_at(2 * eps0));
      probe_w_.push_back(2 * eps0);
      indentations_.push_back({-1, first, static_cast<int>(probes.size()) - 1});
    } else if (si > 0) {
      const double wp = axis[si - 1];
      const double eps = eps0 * std::max(1.0, wp);
      probes.push_back(phi_at(wp + 2 * eps));
      probe_w_.push_back(wp + 2 * eps);
      indentations_.push_back({first - 1, first, static_cast<int>(probes.size()) - 1});
    }
  }
  if (!linear_) return;  // no regressor: assess() evaluates L itself
  phi_.resize(static_cast<Eigen::Index>(rows.size()), p_);
  for (size_t i = 0; i < rows.size(); ++i) phi_.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
  phi_probe_.resize(static_cast<Eigen::Index>(probes.size()), p_);
  for (size_t i = 0; i < probes.size(); ++i) phi_probe_.row(static_cast<Eigen::Index>(i)) = probes[i].transpose();
}

LoopGrid::Workspace LoopGrid::make_workspace() const {
  Workspace ws;
  ws.L.resize(static_cast<Eigen::Index>(w_.size()));
  ws.theta.resize(p_);
  return ws;
}

bool LoopGrid::crosses_indentation(Eigen::Index first, Eigen::Index last) const {
  for (int e : segment_end_)
    if (e >= first && e < last) return true;
  return false;
}

void LoopGrid::assess(const Eigen::VectorXd& theta, Workspace& ws, GridAssessment& out) const {
  ws.theta = theta.cast<cplx>();  // preallocated: no allocation
  if (linear_) {
    ws.L.noalias() = phi_ * ws.theta;
  } else {
    const Loop& L = *loop_;
    const double lo = L.plant().min_frequency(), hi = L.plant().max_frequency();
    for (size_t i = 0; i < w_.size(); ++i) {
      const double wc = std::min(std::max(w_[i], lo), hi);
      ws.L[static_cast<Eigen::Index>(i)] = L.L(cplx(0.0, wc), theta) * std::exp(cplx(0.0, -(w_[i] - wc) * L.delay()));
    }
  }
  const Eigen::Index N = ws.L.size();
  double total = 0.0, dmin = std::numeric_limits<double>::infinity(), left = std::numeric_limits<double>::infinity();
  double nearest = std::numeric_limits<double>::infinity();  // crossing nearest to -1
  int imin = -1;
  size_t seg = 0;
  for (Eigen::Index i = 0; i < N; ++i) {
    const cplx Li = ws.L[i];
    const double d = std::abs(1.0 + Li);
    if (d < dmin) {
      dmin = d;
      imin = static_cast<int>(i);
    }
    if (i == segment_end_[seg]) {
      ++seg;
      continue;  // no step across an indentation
    }
    const cplx Lj = ws.L[i + 1];
    total += 2.0 * step_angle(1.0 + Li, 1.0 + Lj);
    if ((Li.imag() < 0) != (Lj.imag() < 0)) {
      // crossing of the real axis: linear interpolation of Re L at Im L = 0
      const double t = Li.imag() / (Li.imag() - Lj.imag());
      const double re = Li.real() + t * (Lj.real() - Li.real());
      if (re < left) left = re;
      if (std::abs(re + 1.0) < std::abs(nearest + 1.0)) nearest = re;
    }
  }
  if (w_.front() == 0.0 && ws.L[0].real() < left) left = ws.L[0].real();
  if (w_.front() == 0.0 && std::abs(ws.L[0].real() + 1.0) < std::abs(nearest + 1.0)) nearest = ws.L[0].real();
  for (size_t k = 0; k < indentations_.size(); ++k) {
    const Indentation& ind = indentations_[k];
    const cplx after = ws.L[ind.after];
    const cplx before = ind.before < 0 ? std::conj(after) : ws.L[ind.before];
    const cplx probe = linear_ ? phi_probe_.row(ind.order_probe).transpose().cwiseProduct(ws.theta).sum()
                               : loop_->L(cplx(0.0, probe_w_[static_cast<size_t>(ind.order_probe)]), theta);
    const int order = local_pole_order(std::abs(after), std::abs(probe));
    const double weight = ind.before < 0 ? 1.0 : 2.0;  // poles at +-j w0 are both indented
    total += weight * indentation_winding(1.0 + before, 1.0 + after, order);
  }
  total += -2.0 * std::arg(1.0 + ws.L[N - 1]);
  const double turns = total / (2 * kPi);
  // NaN gains or samples: no encirclement count (lround(NaN) is unspecified); unstable below.
  out.encirclements_ccw = std::isfinite(turns) ? static_cast<int>(std::lround(turns)) : 0;
  out.winding_residual = std::isfinite(turns) ? std::abs(turns - out.encirclements_ccw) : std::numeric_limits<double>::infinity();
  // The grid minimum overestimates min |1 + L| by O(h^2). Near each near-minimal sample, L is
  // interpolated by the cubic through four neighbouring samples (L is smooth on the resolved
  // grid, error O(h^4)) and |1 + L| minimised on it by golden section: no plant evaluation.
  const double dgrid = dmin;
  for (Eigen::Index i = 1; i + 1 < N; ++i) {
    const double d1 = std::abs(1.0 + ws.L[i]);
    if (d1 > 1.05 * dgrid) continue;
    if (d1 > std::abs(1.0 + ws.L[i - 1]) || d1 > std::abs(1.0 + ws.L[i + 1])) continue;
    for (int side = -1; side <= 0; ++side) {
      const Eigen::Index j0 = i + side - 1;  // stencil j0..j0+3 around the interval [i+side, i+side+1]
      if (j0 < 0 || j0 + 3 >= N) continue;
      if (crosses_indentation(j0, j0 + 3)) continue;
      const double* wj = &w_[static_cast<size_t>(j0)];
      const cplx* Lj = &ws.L[j0];
      const double dv = detail::golden_section_min(
          [&](double x) { return std::abs(1.0 + detail::cubic_through(wj, Lj, x)); },
          w_[static_cast<size_t>(i + side)], w_[static_cast<size_t>(i + side + 1)]);
      if (dv < dmin) {
        dmin = dv;
        imin = static_cast<int>(i);
      }
    }
  }
  out.high_frequency_gain = !neutral_ ? 0.0
                            : linear_ ? std::abs(phi_inf_.dot(ws.theta))
                                      : loop_->high_frequency_gain(theta).value_or(0.0);
  if (neutral_ && 1.0 - out.high_frequency_gain < dmin) {
    dmin = std::max(0.0, 1.0 - out.high_frequency_gain);
    imin = -1;
  }
  out.min_distance = dmin;
  out.argmin = imin;
  out.leftmost_real_crossing = left;
  out.nearest_real_crossing = nearest;
  out.stable = out.encirclements_ccw == rhp_ && out.winding_residual < 0.05 && out.high_frequency_gain < 1.0 &&
               dmin > 1e-12;
}

}  // namespace receptune
