#include <receptune/loop_grid.hpp>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include <receptune/error.hpp>
#include <receptune/sdk/sampling.hpp>

#include "batch_pool.hpp"
#include "interval_search.hpp"
#include "simd_clones.hpp"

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

// L at w for measured data, extended beyond the band as the exact analysis extends it
// (make_loop_function, nyquist.cpp): below the band an output-feedback loop keeps its plant part
// at the band edge and its controller exact (an integrator still grows like 1/w, which the origin
// indentation's order relies on); otherwise the loop is held at the edge. The delay is exact.
cplx extended_L(const Loop& loop, double w, const Eigen::VectorXd& theta) {
  const double lo = loop.plant().min_frequency(), hi = loop.plant().max_frequency();
  const double wc = std::min(std::max(w, lo), hi);
  cplx v = loop.L(cplx(0.0, wc), theta);
  if (wc == w) return v;
  v *= std::exp(cplx(0.0, -(w - wc) * loop.delay()));
  if (w < lo && loop.controller().feedback() == Feedback::Output) {
    const cplx c_edge = loop.controller_transfer(cplx(0.0, wc), theta)(0);
    v = c_edge == cplx(0.0) ? cplx(0.0) : v / c_edge * loop.controller_transfer(cplx(0.0, w), theta)(0);
  }
  return v;
}

// -(c g), written out: std::complex's product checks for inf/NaN (a library call per point).
inline void minus_product(double cr, double ci, double gr, double gi, double& re, double& im) {
  re = -(cr * gr - ci * gi);
  im = -(cr * gi + ci * gr);
}

using GridRow = std::pair<double, Eigen::VectorXcd>;

// A refinement's depth limit: the sweep's passes (an interval made by d halvings is tested in pass d).
constexpr int kRefinePasses = 40;

// The halvings of the interval (a, b) made `depth` halvings ago, depth-first: its inner samples in
// order, into out, while out holds fewer than `limit` rows (false once it reached them: the
// refinement was cut short).
template <typename Phi, typename Split>
bool split_rows(const GridRow& a, const GridRow& b, int depth, const Phi& phi_at, const Split& split,
                std::size_t limit, std::vector<GridRow>& out) {
  if (depth >= kRefinePasses || !split(a.second, b.second, a.first, b.first)) return true;
  if (out.size() >= limit) return false;
  GridRow m{0.5 * (a.first + b.first), Eigen::VectorXcd()};
  m.second = phi_at(m.first);
  if (!split_rows(a, m, depth + 1, phi_at, split, limit, out)) return false;
  const std::size_t slot = out.size();
  out.emplace_back();
  const bool whole = split_rows(m, b, depth + 1, phi_at, split, limit, out);
  out[slot] = std::move(m);
  return whole;
}

// A grid segment's samples s (the seeds, phi known) refined: every interval whose ends split(a,
// b, wa, wb) finds too far apart gets its midpoint, pass after pass, until none splits (40 at
// most), while the rows so far (`rows` before this segment) stay below `cap` (counted as one
// sweep over the whole segment counts them).
// Each interval's halvings depend on that interval alone, so unless the cap binds the samples are
// those of each interval split depth-first in turn (split_rows: each sample made once, where the
// sweep copies every row in every pass), in parts of the seed intervals (on the pool's threads
// when the grid is built inside one, batch_pool.hpp). The sweep's test counts at most rows plus
// twice the segment's final samples, so below the cap it never bound; otherwise (a part stops
// once it alone reaches half the room below the cap: the rest would be dropped) the segment is
// swept again as a whole, the new samples of a pass computed in parts. Part k takes the intervals
// [e_k, e_k+1), so its last sample is the next part's first.
template <typename Phi, typename Split>
void refine_segment(std::vector<GridRow>& s, const Phi& phi_at, std::size_t rows, int cap, const Split& split) {
  if (s.empty()) return;
  const std::size_t intervals = s.size() - 1;
  const std::size_t parts = std::max<std::size_t>(1, part_count(intervals, 2, 64));
  const std::size_t room = static_cast<long>(rows) < cap ? (static_cast<std::size_t>(cap) - rows) / 2 : 0;
  std::vector<std::vector<GridRow>> piece(parts);
  std::vector<char> cut(parts, 0);
  run_parts(parts, [&](std::size_t k) {
    const std::size_t e0 = k * intervals / parts, e1 = (k + 1) * intervals / parts;
    std::vector<GridRow>& q = piece[k];
    q.push_back(s[e0]);
    for (std::size_t i = e0; i < e1; ++i) {
      if (!split_rows(s[i], s[i + 1], 0, phi_at, split, room, q)) {
        cut[k] = 1;
        return;
      }
      q.push_back(s[i + 1]);
    }
  });
  std::size_t total = 1;
  for (const std::vector<GridRow>& q : piece) total += q.size() - 1;
  const bool complete = std::find(cut.begin(), cut.end(), 1) == cut.end();
  if (complete && static_cast<long>(rows + 2 * total) < static_cast<long>(cap)) {
    std::vector<GridRow> whole;
    whole.reserve(total);
    for (std::size_t k = 0; k < parts; ++k)
      whole.insert(whole.end(), std::make_move_iterator(piece[k].begin() + (k == 0 ? 0 : 1)),
                   std::make_move_iterator(piece[k].end()));
    s.swap(whole);
    return;
  }
  // The sweep, the cap counted.
  std::vector<std::size_t> added;  // indices of a pass's new samples in `next`
  for (int pass = 0; pass < kRefinePasses; ++pass) {
    std::vector<GridRow> next;
    added.clear();
    for (size_t i = 0; i + 1 < s.size(); ++i) {
      next.push_back(s[i]);
      const double wa = s[i].first, wb = s[i + 1].first;
      if (static_cast<int>(rows + s.size() + next.size()) < cap && split(s[i].second, s[i + 1].second, wa, wb)) {
        added.push_back(next.size());
        next.push_back({0.5 * (wa + wb), Eigen::VectorXcd()});
      }
    }
    next.push_back(s.back());
    in_parts(added.size(), 16, [&](std::size_t i0, std::size_t i1, std::size_t) {
      for (std::size_t k = i0; k < i1; ++k) next[added[k]].second = phi_at(next[added[k]].first);
    });
    s.swap(next);
    if (added.empty()) break;
  }
}

}  // namespace

LoopGrid::LoopGrid(std::shared_ptr<const Loop> loop, const LoopGridOptions& o) : loop_(std::move(loop)) {
  const Loop& L = *loop_;
  linear_ = L.controller().linear_in_gains();
  p_ = L.gains();
  p_dofs_ = L.plant().dofs();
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
      probes_theta.push_back(sdk::halton_point(i, o.lower, o.upper));
    }
    L.controller().validate(o.lower);  // a box reaching inadmissible gains is refused here
    L.controller().validate(o.upper);
    for (auto& t : probes_theta) L.controller().validate(t);
  }
  auto raw_at = [&](cplx s) -> Eigen::VectorXcd {
    if (linear_) return L.regressor(s);
    Eigen::VectorXcd r(static_cast<Eigen::Index>(probes_theta.size()));
    for (size_t j = 0; j < probes_theta.size(); ++j) r[static_cast<Eigen::Index>(j)] = L.L(s, probes_theta[j]);
    return r;
  };
  auto phi_at = [&](double w) {
    const double wc = std::min(std::max(w, lo_band), hi_band);
    if (wc == w) return raw_at(cplx(0.0, w));
    // Measured data beyond the band: as the exact analysis (extended_L), component by component.
    Eigen::VectorXcd r(linear_ ? p_ : static_cast<Eigen::Index>(probes_theta.size()));
    for (Eigen::Index k = 0; k < r.size(); ++k)
      r[k] = extended_L(L, w, linear_ ? Eigen::VectorXd(Eigen::VectorXd::Unit(p_, k)) : probes_theta[static_cast<size_t>(k)]);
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
  const double w_rolloff = W;
  if (tau > 0) W = std::min(W, 0.5 * o.max_points * max_angle / tau);  // keep the delay resolvable
  std::vector<double> axis = L.axis_poles_positive();
  std::sort(axis.begin(), axis.end());
  if (W < w_rolloff) {
    // The delay's rotation cannot be resolved up to the roll-off (a huge delay, or modes far above
    // 1/tau): the winding above W is not determined, and a candidate whose |L| there reaches 1 is
    // not stable -- the exact analysis' rule (nyquist.cpp, tail_sup), so that the search does not
    // believe what the verification refuses. |L| is sampled there as the exact analysis samples
    // it: a log grid, each lightly damped peak and each axis pole.
    for (double x = W; x <= w_rolloff; x *= std::pow(10.0, 1.0 / 40.0)) tail_w_.push_back(x);
    const auto& pl = plant.poles();
    for (size_t i = 0; i < pl.mode_frequencies.size(); ++i)
      for (double k : {-2.0, -1.0, 0.0, 1.0, 2.0}) tail_w_.push_back(pl.mode_frequencies[i] + k * pl.mode_bandwidths[i]);
    for (double wp : axis)
      for (double r : {1.0 - 1e-6, 1.0 + 1e-6}) tail_w_.push_back(wp * r);
    tail_w_.erase(std::remove_if(tail_w_.begin(), tail_w_.end(), [&](double x) { return !(x > W) || x > w_rolloff; }),
                  tail_w_.end());
    std::sort(tail_w_.begin(), tail_w_.end());
    tail_w_.erase(std::unique(tail_w_.begin(), tail_w_.end()), tail_w_.end());
    if (linear_) {
      tail_phi_.resize(static_cast<Eigen::Index>(tail_w_.size()), p_);
      for (size_t i = 0; i < tail_w_.size(); ++i) tail_phi_.row(static_cast<Eigen::Index>(i)) = phi_at(tail_w_[i]).transpose();
    }
  }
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
  // Frequency unit (as the exact analysis' unit_): 1 rad/s, or the lowest feature of a loop whose
  // features all lie far below it, so that "relative to max(unit, w)" is relative at any scale.
  double unit = 1.0;
  {
    double lowest = std::numeric_limits<double>::infinity();
    for (double w : plant.poles().mode_frequencies)
      if (w > 0) lowest = std::min(lowest, w);
    for (double wp : axis) lowest = std::min(lowest, wp);
    if (tau > 0) lowest = std::min(lowest, 1.0 / tau);
    if (lowest > 0 && lowest < 1e-3) unit = lowest;
  }
  const double eps0 = o.nyquist.indentation_radius * unit;

  // Seeds: log grid, delay rotation, modes (as in the exact analysis).
  std::vector<double> seeds;
  const double low = std::min(scale_w, plant.poles().mode_frequencies.empty()
                                           ? scale_w
                                           : *std::min_element(plant.poles().mode_frequencies.begin(),
                                                               plant.poles().mode_frequencies.end()));
  const double w_start = std::max(low * 1e-4, 1e-12 * unit);
  for (double x = w_start; x < W; x *= std::pow(10.0, 1.0 / 30.0)) seeds.push_back(x);
  if (tau > 0) {
    // At most max_points of them: an axis pole far above the delay-resolved band (W >= 2 w_pole)
    // would otherwise ask for w_pole tau / (pi/4) seeds.
    const double dw = (kPi / 4) / tau, w_seed_end = std::min(W, dw * o.max_points);
    for (double x = dw; x < w_seed_end; x += dw) seeds.push_back(x);
  }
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
    const double eps = o.nyquist.indentation_radius * std::max(unit, wp);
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
    const double eps = o.nyquist.indentation_radius * std::max(unit, wp);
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
    // The seeds' samples as parts (on the pool's threads when the grid is built inside one), then
    // the segment refined (refine_segment): the grid is the same however the parts ran.
    std::vector<std::pair<double, Eigen::VectorXcd>> s(ws.size());
    for (size_t i = 0; i < ws.size(); ++i) s[i].first = ws[i];
    in_parts(s.size(), 16, [&](std::size_t i0, std::size_t i1, std::size_t) {
      for (std::size_t i = i0; i < i1; ++i) s[i].second = phi_at(s[i].first);
    });
    refine_segment(s, phi_at, rows.size(), 4 * o.max_points,
                   [&](const Eigen::VectorXcd& a, const Eigen::VectorXcd& b, double wa, double wb) {
                     return wb - wa > 1e-13 * std::max(unit, wb) &&
                            rough(a, b, scale, max_angle, o.nyquist.max_relative_step);
                   });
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
      const double eps = o.nyquist.indentation_radius * std::max(unit, wp);
      probes.push_back(phi_at(wp + 2 * eps));
      probe_w_.push_back(wp + 2 * eps);
      indentations_.push_back({first - 1, first, static_cast<int>(probes.size()) - 1});
    }
  }
  if (!linear_) {  // no regressor: assess() evaluates L itself, on the cached plant part if it can
    if (L.controller().feedback() == Feedback::Output) {
      cache_plant_part(w_, plant_part_, controller_w_);
      cache_plant_part(probe_w_, probe_plant_part_, probe_controller_w_);
    }
    return;
  }
  phi_.resize(static_cast<Eigen::Index>(rows.size()), p_);
  for (size_t i = 0; i < rows.size(); ++i) phi_.row(static_cast<Eigen::Index>(i)) = rows[i].transpose();
  const size_t N = rows.size();
  phi_re_.resize(N * static_cast<size_t>(p_));
  phi_im_.resize(N * static_cast<size_t>(p_));
  for (int k = 0; k < p_; ++k)
    for (size_t i = 0; i < N; ++i) {
      phi_re_[static_cast<size_t>(k) * N + i] = rows[i][k].real();
      phi_im_[static_cast<size_t>(k) * N + i] = rows[i][k].imag();
    }
  phi_probe_.resize(static_cast<Eigen::Index>(probes.size()), p_);
  for (size_t i = 0; i < probes.size(); ++i) phi_probe_.row(static_cast<Eigen::Index>(i)) = probes[i].transpose();
}

// Output feedback: L(jw; theta) = -C(j wc; theta) g(w), g the plant part with the delay, as
// extended_L extends measured data (wc = w in and below the band, the band top above it).
void LoopGrid::cache_plant_part(const std::vector<double>& ws, std::vector<cplx>& g, std::vector<double>& wc) const {
  const Plant& plant = loop_->plant();
  const double lo = plant.min_frequency(), hi = plant.max_frequency();
  g.clear();
  wc.clear();
  for (double w : ws) {
    const double wp = std::min(std::max(w, lo), hi);
    g.push_back(plant.output_receptance(cplx(0.0, wp)) * std::exp(cplx(0.0, -w * loop_->delay())));
    wc.push_back(std::min(w, hi));
  }
}

cplx LoopGrid::nonlinear_L(int i, const Eigen::VectorXd& theta, bool probe) const {
  const auto& g = probe ? probe_plant_part_ : plant_part_;
  const auto& wc = probe ? probe_controller_w_ : controller_w_;
  const size_t k = static_cast<size_t>(i);
  if (g.empty()) return extended_L(*loop_, probe ? probe_w_[k] : w_[k], theta);
  const cplx c = loop_->controller().output_transfer(cplx(0.0, wc[k]), theta, p_dofs_);
  double re, im;
  minus_product(c.real(), c.imag(), g[k].real(), g[k].imag(), re, im);
  return {re, im};
}

LoopGrid::Workspace LoopGrid::make_workspace() const {
  Workspace ws;
  const Eigen::Index N = static_cast<Eigen::Index>(w_.size());
  ws.L_.resize(N);
  ws.re.resize(N);
  ws.im.resize(N);
  ws.d2.resize(N);
  ws.theta.resize(p_);
  return ws;
}

const Eigen::VectorXcd& LoopGrid::Workspace::L() {
  if (!L_current_)
    for (Eigen::Index i = 0; i < L_.size(); ++i) L_[i] = cplx(re[i], im[i]);
  L_current_ = true;
  return L_;
}

bool LoopGrid::crosses_indentation(Eigen::Index first, Eigen::Index last) const {
  for (int e : segment_end_)
    if (e >= first && e < last) return true;
  return false;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The grid passes below are written for the auto-vectoriser: `omp simd` reductions
// (-fopenmp-simd, min and sums that may be reordered: exact here, every sum is of small whole
// numbers and min is order-free), counts and selections in doubles (same lane width as the data),
// and -fno-trapping-math (loop_grid.cpp only) so the crossing division may be computed on every
// lane. Each pass also has an AVX2 clone (simd_clones.hpp) with the same bits.

// |1 + L|^2 of one sample (the one formula of every pass and of the refinement's scan).
RECEPTUNE_INLINE double squared_distance(double re, double im) {
  const double x = 1.0 + re;
  return x * x + im * im;
}

// The grid passes store Re L and Im L, and instead of |1 + L|^2 per sample only its minimum over
// each block of kMinBlock samples (bmin[i / kMinBlock]): the refinement's scan reads those and
// recomputes |1 + L|^2 in the few blocks near the minimum. value(i, a, b) gives L_i = a + jb.
// Returns the count of non-finite samples (infinite or NaN |1 + L|^2); dmin = the minimum of the
// finite ones (+inf when none). The pass itself takes a non-finite sample as -1 in the minimum (a
// sum per block would chain its additions from block to block): a negative minimum sends the
// samples, as stored, to `finite_blocks`, which gives the minima and the count (rare: NaN gains).
constexpr int kMinBlock = 16;
double finite_blocks(int N, const double* re, const double* im, double* bmin, double& dmin);
template <class Value>
RECEPTUNE_INLINE double distance_blocks(int N, double* re, double* im, double* bmin, double& dmin, Value value) {
  double all = kInf;
  auto block = [&](int b, int n) RECEPTUNE_LAMBDA_INLINE {
    double m = kInf;
#pragma omp simd reduction(min : m)
    for (int i = b; i < b + n; ++i) {
      double a, c;
      value(i, a, c);
      re[i] = a;
      im[i] = c;
      const double d = squared_distance(a, c);
      m = std::min(m, d < kInf ? d : -1.0);
    }
    bmin[b / kMinBlock] = m;
    all = std::min(all, m);
  };
  int b = 0;
  for (; b + kMinBlock <= N; b += kMinBlock) block(b, kMinBlock);
  if (b < N) block(b, N - b);
  dmin = all;
  return all < 0.0 ? finite_blocks(N, re, im, bmin, dmin) : 0.0;
}

// The block minima of the finite |1 + L|^2 and the count of the others (a NaN is ignored by the
// minimum: min(m, NaN) = m).
double finite_blocks(int N, const double* re, const double* im, double* bmin, double& dmin) {
  double bad = 0.0, all = kInf;
  for (int b = 0; b < N; b += kMinBlock) {
    double m = kInf;
    for (int i = b; i < std::min(N, b + kMinBlock); ++i) {
      const double d = squared_distance(re[i], im[i]);
      m = std::min(m, d);
      bad += d < kInf ? 0.0 : 1.0;
    }
    bmin[b / kMinBlock] = m;
    all = std::min(all, m);
  }
  dmin = all;
  return bad;
}

// Output feedback, not linear in the gains: L_i = -C_i g_i (re, im hold C on entry, g is the plant
// part, interleaved), then the distances.
RECEPTUNE_SIMD_CLONES
double output_loop_values(const double* g, int N, double* re, double* im, double* bmin, double& dmin) {
  return distance_blocks(N, re, im, bmin, dmin, [&](int i, double& a, double& b) RECEPTUNE_LAMBDA_INLINE {
    minus_product(re[i], im[i], g[2 * i], g[2 * i + 1], a, b);
  });
}

// The distances of L given in re, im.
RECEPTUNE_SIMD_CLONES
double squared_distances(int N, double* re, double* im, double* bmin, double& dmin) {
  return distance_blocks(N, re, im, bmin, dmin, [&](int i, double& a, double& b) RECEPTUNE_LAMBDA_INLINE {
    a = re[i];
    b = im[i];
  });
}

// Pass 1 of the assessment: L = phi theta (theta real, phi by columns), and the distances, fused.
// P > 0 fixes the number of gains at compile time (the loop over the gains unrolls); P = 0 reads
// it at run time.
template <int P>
RECEPTUNE_SIMD_CLONES double loop_values(const double* pr, const double* pi, const double* theta, int N, int p,
                                         double* re, double* im, double* bmin, double& dmin) {
  if constexpr (P == 0) {
    for (int i = 0; i < N; ++i) re[i] = im[i] = 0.0;
    for (int k = 0; k < p; ++k) {
      const double tk = theta[k];
      const double *ck = pr + static_cast<long>(k) * N, *sk = pi + static_cast<long>(k) * N;
#pragma omp simd
      for (int i = 0; i < N; ++i) {
        re[i] += ck[i] * tk;
        im[i] += sk[i] * tk;
      }
    }
    return squared_distances(N, re, im, bmin, dmin);
  } else {
    double t[P];
    for (int k = 0; k < P; ++k) t[k] = theta[k];
    return distance_blocks(N, re, im, bmin, dmin, [&](int i, double& a, double& b) RECEPTUNE_LAMBDA_INLINE {
      a = 0.0;
      b = 0.0;
      for (int k = 0; k < P; ++k) {
        a += pr[k * N + i] * t[k];
        b += pi[k * N + i] * t[k];
      }
    });
  }
}

// Steps i -> i + 1 (first <= i < last) of one segment, z = 1 + L:
//  - cuts: chords crossing the negative real axis of z, +1 downwards (Im from >= 0 to < 0, a
//    counter-clockwise passage), -1 upwards. A chord z_i z_{i+1} crossing Im = 0 (a = Im z_i,
//    b = Im z_{i+1} of opposite signs) meets it at Re = c / (a - b), c = a Re z_{i+1} - b Re z_i;
//  - ambiguous: crossings within 1e-9 of the origin relative to the real parts (rounding of c is
//    ~1e-16 of that scale, so every other sign is certain);
//  - left: the leftmost crossing Re L (linear interpolation of Re L at Im L = 0); right_of and
//    left_of: the crossings closest to -1 on its right (>= -1) and on its left (< -1).
struct StepScan {
  double cuts = 0.0, ambiguous = 0.0;
  double left = kInf, right_of = kInf, left_of = -kInf;
};

// The terms above for the steps b..e-1, added to `out` (every lane computes them; the sums are
// of small whole numbers and the rest are min/max, so the order of the lanes does not matter).
RECEPTUNE_INLINE void crossing_terms(const double* re, const double* im, int b, int e, StepScan& out) {
  constexpr double kAmbiguous = 1e-9;
  double cuts = 0.0, ambiguous = 0.0, left = kInf, right_of = kInf, left_of = -kInf;
#pragma omp simd reduction(+ : cuts, ambiguous) reduction(min : left, right_of) reduction(max : left_of)
  for (int i = b; i < e; ++i) {
    const double a = im[i], bb = im[i + 1];
    const double x0 = 1.0 + re[i], x1 = 1.0 + re[i + 1];
    const bool s = (a < 0) != (bb < 0);
    const double dab = a - bb;
    const double c = a * x1 - bb * x0;  // (a - b) Re z at the crossing; a - b has the sign of a
    const double cut = a >= 0 ? (c < 0 ? 1.0 : 0.0) : (c > 0 ? -1.0 : 0.0);
    cuts += s ? cut : 0.0;
    ambiguous += s && std::abs(c) <= kAmbiguous * std::abs(dab) * (std::abs(x0) + std::abs(x1)) ? 1.0 : 0.0;
    const double x = re[i] + (a / dab) * (re[i + 1] - re[i]);
    left = std::min(left, s ? x : kInf);
    right_of = std::min(right_of, s && x >= -1.0 ? x : kInf);
    left_of = std::max(left_of, s && x < -1.0 ? x : -kInf);
  }
  out.cuts += cuts;
  out.ambiguous += ambiguous;
  out.left = std::min(out.left, left);
  out.right_of = std::min(out.right_of, right_of);
  out.left_of = std::max(out.left_of, left_of);
}

// crossing_terms, skipping a block that cannot change `out`. If every sample b..e has |Re L| <= r
// <= 0.5, 1 + L stays in the right half-plane (Re >= 0.5): no cut, no ambiguous step, no
// crossing left of -1; its crossings lie in [-r, r] (up to 5 roundings of the interpolation:
// the margin 1e-12), so they lower neither `left` nor `right_of` once both are <= -r. Both only
// decrease and min is order-free, so the skip changes nothing. It drops most blocks of a long
// delay's spiral around the origin at high frequency. Only for finite samples (a NaN would be
// ignored by the maximum).
RECEPTUNE_INLINE void block_terms(const double* re, const double* im, int b, int e, StepScan& out) {
  if (out.left <= 0.0 && out.right_of <= 0.0) {
    double r = 0.0;
#pragma omp simd reduction(max : r)
    for (int i = b; i <= e; ++i) r = std::max(r, std::abs(re[i]));
    const double bound = -r * (1.0 + 1e-12);
    if (r <= 0.5 && out.left <= bound && out.right_of <= bound) return;
  }
  crossing_terms(re, im, b, e, out);
}

// Number of sign changes of Im among the steps b..e-1.
RECEPTUNE_INLINE double sign_changes(const double* im, int b, int e) {
  double n = 0.0;
#pragma omp simd reduction(+ : n)
  for (int i = b; i < e; ++i) n += (im[i] < 0) != (im[i + 1] < 0) ? 1.0 : 0.0;
  return n;
}

// Crossings are rare on most curves (a few dozen): blocks of kScanBlock steps without a sign
// change of Im are skipped after one vectorised test, and only the others pay for the terms; with
// `finite` samples (the grid's pass counted no other) they go through block_terms' skip.
RECEPTUNE_SIMD_CLONES
StepScan scan_steps(const double* re, const double* im, int first, int last, bool finite = false) {
  constexpr int kScanBlock = 16;
  StepScan out;
  int b = first;
  for (; b + kScanBlock <= last; b += kScanBlock)
    if (sign_changes(im, b, b + kScanBlock) > 0.0) {
      if (finite)
        block_terms(re, im, b, b + kScanBlock, out);
      else
        crossing_terms(re, im, b, b + kScanBlock, out);
    }
  if (b < last && sign_changes(im, b, last) > 0.0) crossing_terms(re, im, b, last, out);
  return out;
}

// Principal argument of z = 1 + L in (-pi, pi], with Im = -0 on the upper side (the side the
// crossing count puts it on).
double arg_of(double re, double im) { return std::atan2(im == 0.0 ? 0.0 : im, 1.0 + re); }

double angle_sum(const double* re, const double* im, int first, int last) {
  double total = 0.0;
  for (int i = first; i < last; ++i) total += step_angle(cplx(1.0 + re[i], im[i]), cplx(1.0 + re[i + 1], im[i + 1]));
  return total;
}

// min over u in [0, 1] of |q(u)|, q the cubic through (u_k, z_k), k = 0..3, with u_1 = 0 and
// u_2 = 1 (the interval between the two middle samples). q is expanded in monomials, and the
// minimum of |q|^2 found from g = Re(conj(q) q') by Newton steps safeguarded by bisection of the
// bracket g(lo) < 0 < g(hi). Without that bracket |q|^2 has no interior minimum (it is
// unimodal on a resolved grid) and the smaller end value is returned.
double cubic_min_modulus(const double u[4], const cplx z[4]) {
  cplx f[4] = {z[0], z[1], z[2], z[3]};  // Newton divided differences
  for (int j = 1; j < 4; ++j)
    for (int k = 3; k >= j; --k) f[k] = (f[k] - f[k - 1]) / (u[k] - u[k - j]);
  cplx c[4] = {f[3], 0.0, 0.0, 0.0};  // monomial coefficients
  for (int j = 2, deg = 0; j >= 0; --j, ++deg) {
    for (int m = deg + 1; m >= 1; --m) c[m] = c[m - 1] - u[j] * c[m];
    c[0] = f[j] - u[j] * c[0];
  }
  auto q = [&](double x) { return c[0] + x * (c[1] + x * (c[2] + x * c[3])); };
  auto dq = [&](double x) { return c[1] + x * (2.0 * c[2] + x * 3.0 * c[3]); };
  const double end = std::min(std::abs(c[0]), std::abs(c[0] + c[1] + c[2] + c[3]));
  auto g = [&](double x) { return (std::conj(q(x)) * dq(x)).real(); };
  if (!(g(0.0) < 0.0 && g(1.0) > 0.0)) return end;
  double lo = 0.0, hi = 1.0, x = 0.5;
  for (int it = 0; it < 60; ++it) {
    const cplx qx = q(x), dx = dq(x), ddx = 2.0 * c[2] + 6.0 * c[3] * x;
    const double gx = (std::conj(qx) * dx).real(), dgx = std::norm(dx) + (std::conj(qx) * ddx).real();
    if (gx < 0.0) lo = x; else hi = x;
    double xn = dgx > 0.0 ? x - gx / dgx : 0.5 * (lo + hi);
    if (!(xn > lo && xn < hi)) xn = 0.5 * (lo + hi);
    const bool done = std::abs(xn - x) <= 1e-14 || hi - lo <= 1e-14;
    x = xn;
    if (done) break;
  }
  return std::min(end, std::abs(q(x)));
}

// Samples i-2..i+2 all equal (L constant there: theta = 0 makes every sample such a local
// minimum). Both cubics of refine_min are then constant: their minimum is |z_i|, exactly the end
// value cubic_min_modulus returns (the divided differences are zeros). The modulus is kept for the
// run of equal samples, so a flat curve costs one hypot instead of two cubics per sample.
struct FlatRun {
  double re = std::numeric_limits<double>::quiet_NaN(), im = re, modulus = 0.0;
  bool at(const double* r, const double* m, int i, int N) {
    if (i < 2 || i + 2 >= N) return false;
    for (int k = i - 2; k <= i + 2; ++k)
      if (!(r[k] == r[i] && m[k] == m[i])) return false;
    if (!(r[i] == re && m[i] == im)) {
      re = r[i];
      im = m[i];
      modulus = std::abs(cplx(1.0 + re, im));
    }
    return true;
  }
};

}  // namespace

double polyline_turns(const double* re, const double* im, int first, int last) {
  const StepScan s = scan_steps(re, im, first, last);
  const double angle = s.ambiguous > 0.0 ? angle_sum(re, im, first, last)
                                   : arg_of(re[last], im[last]) - arg_of(re[first], im[first]) + 2 * kPi * s.cuts;
  return angle / (2 * kPi);
}

// The grid minimum overestimates min |1 + L| by O(h^2). Around a near-minimal sample i, L is
// interpolated by the cubic through four neighbouring samples on each adjacent interval (L is
// smooth on the resolved grid, error O(h^4)) and |1 + L| minimised on it: no plant evaluation.
double LoopGrid::refine_min(const Workspace& ws, int i, double dmin) const {
  const int N = size();
  for (int side = -1; side <= 0; ++side) {
    const int j0 = i + side - 1;  // stencil j0..j0+3 around the interval [i+side, i+side+1]
    if (j0 < 0 || j0 + 3 >= N) continue;
    if (crosses_indentation(j0, j0 + 3)) continue;
    const double wa = w_[static_cast<size_t>(j0 + 1)], width = w_[static_cast<size_t>(j0 + 2)] - wa;
    double u[4];
    cplx z[4];
    for (int k = 0; k < 4; ++k) {
      u[k] = (w_[static_cast<size_t>(j0 + k)] - wa) / width;
      z[k] = cplx(1.0 + ws.re[j0 + k], ws.im[j0 + k]);
    }
    dmin = std::min(dmin, cubic_min_modulus(u, z));
  }
  return dmin;
}

double LoopGrid::unresolved_gain(const Eigen::VectorXd& theta, const Workspace& ws) const {
  double m = 0.0;
  for (size_t i = 0; i < tail_w_.size(); ++i) {
    cplx v(0.0);
    if (linear_)
      for (int k = 0; k < p_; ++k) v += tail_phi_(static_cast<Eigen::Index>(i), k) * ws.theta[k];
    else
      v = extended_L(*loop_, tail_w_[i], theta);
    const double a = std::abs(v);
    if (!(a <= kInf)) return kInf;  // NaN: nothing is known there
    m = std::max(m, a);
  }
  return m;
}

void LoopGrid::assess(const Eigen::VectorXd& theta, Workspace& ws, GridAssessment& out) const {
  ws.theta = theta.cast<cplx>();  // preallocated: no allocation
  ws.L_current_ = false;
  const int N = size();
  double* re = ws.re.data();
  double* im = ws.im.data();
  double d2min = kInf;
  double bad = 0.0;
  if (linear_) {
    const double *pr = phi_re_.data(), *pi = phi_im_.data(), *t = theta.data();
    switch (p_) {
      case 1: bad = loop_values<1>(pr, pi, t, N, p_, re, im, ws.d2.data(), d2min); break;
      case 2: bad = loop_values<2>(pr, pi, t, N, p_, re, im, ws.d2.data(), d2min); break;
      case 3: bad = loop_values<3>(pr, pi, t, N, p_, re, im, ws.d2.data(), d2min); break;
      case 4: bad = loop_values<4>(pr, pi, t, N, p_, re, im, ws.d2.data(), d2min); break;
      case 5: bad = loop_values<5>(pr, pi, t, N, p_, re, im, ws.d2.data(), d2min); break;
      case 6: bad = loop_values<6>(pr, pi, t, N, p_, re, im, ws.d2.data(), d2min); break;
      default: bad = loop_values<0>(pr, pi, t, N, p_, re, im, ws.d2.data(), d2min); break;
    }
  } else {
    if (!plant_part_.empty()) {  // C on the whole grid in one call, then the plant part
      loop_->controller().output_transfer_on_axis(controller_w_.data(), N, theta, p_dofs_, re, im);
      bad = output_loop_values(reinterpret_cast<const double*>(plant_part_.data()), N, re, im, ws.d2.data(), d2min);
    } else {
      for (int i = 0; i < N; ++i) {
        const cplx Li = nonlinear_L(i, theta, false);
        re[i] = Li.real();
        im[i] = Li.imag();
      }
      bad = squared_distances(N, re, im, ws.d2.data(), d2min);
    }
  }
  // Winding: per segment, the turns between its ends (2x: the mirror image w < 0 too), the
  // indentations, and the closing arc at infinity, -2 arg(1 + L(jW)). The end of the last
  // segment and the closing arc cancel exactly.
  double total = 0.0, left = kInf, right_of = kInf, left_of = -kInf;
  int first = 0;
  for (size_t sg = 0; sg < segment_end_.size(); ++sg) {
    const int last = segment_end_[sg];
    const StepScan s = scan_steps(re, im, first, last, bad == 0.0);
    left = std::min(left, s.left);
    right_of = std::min(right_of, s.right_of);
    left_of = std::max(left_of, s.left_of);
    if (s.ambiguous > 0.0) {
      total += 2.0 * angle_sum(re, im, first, last);
      if (sg + 1 == segment_end_.size()) total -= 2.0 * arg_of(re[last], im[last]);
    } else {
      total += 2.0 * (2 * kPi * s.cuts - arg_of(re[first], im[first]));
      if (sg + 1 < segment_end_.size()) total += 2.0 * arg_of(re[last], im[last]);
    }
    first = last + 1;
  }
  // Crossing nearest to -1: the nearer of the closest ones on each side (+inf when none).
  double nearest = std::abs(left_of + 1.0) < std::abs(right_of + 1.0) ? left_of : right_of;
  if (w_.front() == 0.0 && re[0] < left) left = re[0];
  if (w_.front() == 0.0 && std::abs(re[0] + 1.0) < std::abs(nearest + 1.0)) nearest = re[0];
  for (size_t k = 0; k < indentations_.size(); ++k) {
    const Indentation& ind = indentations_[k];
    const cplx after(re[ind.after], im[ind.after]);
    const cplx before = ind.before < 0 ? std::conj(after) : cplx(re[ind.before], im[ind.before]);
    const cplx probe = linear_ ? phi_probe_.row(ind.order_probe).transpose().cwiseProduct(ws.theta).sum()
                               : nonlinear_L(ind.order_probe, theta, true);
    const int order = local_pole_order(std::abs(after), std::abs(probe));
    const double weight = ind.before < 0 ? 1.0 : 2.0;  // poles at +-j w0 are both indented
    total += weight * indentation_winding(1.0 + before, 1.0 + after, order);
  }
  const double turns = bad > 0.0 ? std::numeric_limits<double>::quiet_NaN() : total / (2 * kPi);
  // NaN gains or samples: no encirclement count (lround(NaN) is unspecified); unstable below.
  out.encirclements_ccw = std::isfinite(turns) ? static_cast<int>(std::lround(turns)) : 0;
  out.winding_residual = std::isfinite(turns) ? std::abs(turns - out.encirclements_ccw) : std::numeric_limits<double>::infinity();
  // Minimum: the first grid minimum, then the refinement around every local grid minimum within
  // 5% of it (in squared distances: 1.05^2). Blocks of kMinBlock samples are skipped by one
  // vectorised test when none is below the threshold (almost all of them).
  const double* bmin = ws.d2.data();
  const double threshold = 1.1025 * d2min, dgrid = std::sqrt(d2min);
  auto d2 = [&](int i) { return squared_distance(re[i], im[i]); };
  double dmin = dgrid;
  int igrid = -1, irefined = -1;
  FlatRun flat;
  auto flat_refined = [&](int i) {  // refine_min's two sides (stencils i-2..i+1, i-1..i+2) on a flat run
    double dv = dgrid;
    if (!crosses_indentation(i - 2, i + 1)) dv = std::min(dv, flat.modulus);
    if (!crosses_indentation(i - 1, i + 2)) dv = std::min(dv, flat.modulus);
    return dv;
  };
  for (int b = 0; b < N; b += kMinBlock) {
    if (!(bmin[b / kMinBlock] <= threshold)) continue;
    const int e = std::min(N, b + kMinBlock);
    for (int i = b; i < e; ++i) {
      const double di = d2(i);
      if (igrid < 0 && di == d2min) igrid = i;
      if (i == 0 || i + 1 == N || di > threshold || di > d2(i - 1) || di > d2(i + 1)) continue;
      const double dv = flat.at(re, im, i, N) ? flat_refined(i) : refine_min(ws, i, dgrid);
      if (dv < dmin) {
        dmin = dv;
        irefined = i;
      }
    }
  }
  int imin = irefined >= 0 ? irefined : igrid;
  out.high_frequency_gain = !neutral_ ? 0.0
                            : linear_ ? std::abs(phi_inf_.dot(ws.theta))
                                      : loop_->high_frequency_gain(theta).value_or(0.0);
  if (neutral_ && 1.0 - out.high_frequency_gain < dmin) {
    dmin = std::max(0.0, 1.0 - out.high_frequency_gain);
    imin = -1;
  }
  // Above the delay-resolved band: |1 + L| >= 1 - sup |L| there, and no verdict once sup |L| >= 1.
  out.unresolved_gain = tail_w_.empty() ? 0.0 : unresolved_gain(theta, ws);
  if (1.0 - out.unresolved_gain < dmin) {
    dmin = std::max(0.0, 1.0 - out.unresolved_gain);
    imin = -1;
  }
  out.min_distance = dmin;
  out.argmin = imin;
  out.leftmost_real_crossing = left;
  out.nearest_real_crossing = nearest;
  out.stable = out.encirclements_ccw == rhp_ && out.winding_residual < 0.05 && out.high_frequency_gain < 1.0 &&
               out.unresolved_gain < 1.0 && dmin > 1e-12;
}

}  // namespace receptune
