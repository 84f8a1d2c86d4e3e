// Exact Nyquist analysis (method.md section 3). See nyquist.hpp for the contract.
//
// Contour: up the imaginary axis from -j inf to +j inf, indented to the right around every pole
// of L on the axis (radius eps), closed by a large right half-circle: clockwise around the right
// half-plane. By the argument principle the total change of arg(1 + L) along it is
// -2 pi (Z - P), so  encirclements_ccw := (total change) / (2 pi) = P - Z  and the closed loop is
// stable iff encirclements_ccw == P (and, for neutral loops, |L(j inf)| < 1).
// Conjugate symmetry (L(-jw) = conj L(jw)) gives the negative half from the positive one.
#include <receptune/nyquist.hpp>

#include <algorithm>
#include <boost/math/tools/minima.hpp>
#include <boost/math/tools/roots.hpp>
#include <cmath>
#include <limits>
#include <sstream>

#include <receptune/error.hpp>

#include "batch_pool.hpp"
#include "complex_exp.hpp"
#include "interval_search.hpp"

namespace receptune {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Sample {
  double w;
  cplx L;
};

double step_angle(cplx a, cplx b) { return std::arg(b * std::conj(a)); }

bool finite(cplx z) { return std::isfinite(z.real()) && std::isfinite(z.imag()); }

// Sorts v ascending. The frequency lists here are a few ascending runs (log grid, delay grid,
// points around each mode) put one after the other: merged run by run, in linear time per merge,
// instead of a general sort of the thousands of points on the serial path of an exact re-check.
// (Sorted doubles are one sequence whichever way they were sorted; these are > 0 and not NaN.)
void sort_runs(std::vector<double>& v) {
  std::vector<std::size_t> start{0};
  for (std::size_t i = 1; i < v.size(); ++i)
    if (v[i] < v[i - 1]) start.push_back(i);
  if (start.size() > 64) {
    std::sort(v.begin(), v.end());
    return;
  }
  start.push_back(v.size());
  while (start.size() > 2) {  // merge neighbouring runs pairwise until one is left
    std::vector<std::size_t> merged{0};
    for (std::size_t r = 0; r + 2 < start.size(); r += 2) {
      std::inplace_merge(v.begin() + static_cast<long>(start[r]), v.begin() + static_cast<long>(start[r + 1]),
                         v.begin() + static_cast<long>(start[r + 2]));
      merged.push_back(start[r + 2]);
    }
    if (start.size() % 2 == 0) merged.push_back(start.back());  // an odd run left over
    start.swap(merged);
  }
}

// Sample storage kept by each thread between analyses: a search runs thousands of them, and
// vectors of a few hundred kB given back to the system and taken again each time cost page
// faults (about 8000 in a 4000-evaluation run). Taken by swapping, so a nested use is safe.
struct SampleScratch {
  std::vector<Sample> a, b;
  std::vector<char> settled_a, settled_b;
  std::vector<std::vector<Sample>> curves;
  std::vector<Sample> seed_values;
};
thread_local SampleScratch scratch;

// A bracketed root of g on [a, b] (ga, gb of opposite signs); if the solver gives up (values
// overflowing to inf at absurd gains), the midpoint: a margin frequency to the bracket's width.
template <typename G>
double bracketed_root(G&& g, double a, double b, double ga, double gb) {
  try {
    boost::math::tools::eps_tolerance<double> tol(48);
    std::uintmax_t it = 60;
    const auto root = boost::math::tools::toms748_solve(g, a, b, ga, gb, tol, it);
    return 0.5 * (root.first + root.second);
  } catch (const std::exception&) {
    return 0.5 * (a + b);
  }
}

struct StepTests {
  static constexpr double kMargin = 1e-9;
  static constexpr double kTiny = 1e-150, kHuge = 1e150;  // squared moduli resolved relatively
  StepTests(double max_angle, double max_relative_step);
  /// |arg(b conj a)| > max angle.
  bool angle_exceeds(cplx a, cplx b) const;
  /// |zb - za| > max_relative_step max(|za|, |zb|).
  bool difference_exceeds(cplx za, cplx zb) const;
  /// ||b| - |a|| > max_relative_step max(|a|, |b|), given |a|^2 and |b|^2 too.
  bool magnitude_step_exceeds(cplx a, cplx b, double a2, double b2) const;
  double angle, step;
  bool fast_angle = false, fast_magnitude = false;
  double tan_lo = 0, tan_hi = 0, step2_lo = 0, step2_hi = 0, keep2_lo = 0, keep2_hi = 0;
};

class Analyzer {
 public:
  Analyzer(const LoopFunction& f, const NyquistOptions& o)
      : f_(f), o_(o), max_angle_(o.max_angle_deg * kPi / 180.0), tests_(max_angle_, o.max_relative_step) {}

  NyquistReport run();

 private:
  cplx L(double w) const {
    const cplx v = f_.L(cplx(0.0, w));
    // At w = 0 (no pole there, or the sweep would start at eps), a structure written as
    // k1 + k2/s gives 0 * inf = NaN when k2 = 0. L is continuous at 0 then: take the value an
    // infinitesimal step up the axis, if L is continuous there (an unreported pole at the origin
    // would double |L| from 2e-12 to 1e-12): otherwise the NaN stays and the verdict says so.
    if (w == 0.0 && !finite(v)) {
      const cplx a = f_.L(cplx(0.0, 1e-12 * unit_)), b = f_.L(cplx(0.0, 2e-12 * unit_));
      if (finite(a) && finite(b) && std::abs(a - b) <= 1e-6 * (1.0 + std::abs(a))) return a;
    }
    return v;
  }
  double mag(double w) const { return f_.magnitude ? f_.magnitude(w) : std::abs(L(w)); }
  /// L(w) at a sample of the sampling: the value computed for the delay's seeds (seed_values_)
  /// when w is one of them, else L(w) itself. `k` is the caller's cursor into seed_values_, its
  /// calls in ascending w.
  cplx sample_L(double w, std::size_t& k) const;
  bool needs_split(const Sample& a, const Sample& b) const;
  void sample_segment(double a, double b, const std::vector<double>& seeds, bool& capped, std::vector<Sample>& out);
  void bisect(const double* w, std::size_t n, int& points, bool& capped, std::vector<Sample>& out) const;
  void bisect_sweep(const double* w, std::size_t n, int& points, bool& capped, std::vector<Sample>& out) const;
  void split_down(const Sample& a, const Sample& b, int depth, int& points, std::vector<Sample>& out) const;
  std::vector<double> magnitudes(const std::vector<double>& w) const;
  void delay_seeds(double W, std::vector<double>& seeds);
  struct Crossings {
    std::vector<std::pair<double, double>> gain;  ///< (dB, w) where L crosses the negative real axis
    std::vector<double> phase, phase_w;           ///< phase margins (deg) where |L| crosses 1
  };
  void crossings(const std::vector<Sample>& c, std::size_t i0, std::size_t i1, Crossings& out) const;
  double indentation(double w0, int order_hint, const Sample& before, const Sample& after) const;
  /// An indentation's winding to compute (turn) from the samples on either side of it.
  struct Indentation {
    double w0;
    int order_hint;
    Sample before, after;
    double weight;  ///< 1 at the origin (its half-circle is the whole detour), 2 at a pole +-j w0
    double turn = 0.0;
  };
  static constexpr std::size_t kCrossingChunk = 256;
  struct CurvePasses;
  void curve_passes(const std::vector<std::vector<Sample>>& curves, std::vector<CurvePasses>& out,
                    std::vector<Indentation>& indentations) const;
  void refine_minima(const std::vector<std::vector<Sample>>& curves, const std::vector<CurvePasses>& passes,
                     double& best, double& wbest) const;
  double choose_upper_frequency(double low, double scale, std::vector<std::string>& warnings, double& tail_sup);

  const LoopFunction& f_;
  const NyquistOptions& o_;
  double max_angle_;
  StepTests tests_;
  int points_ = 0;
  // L at the delay's seeds kept (ascending w): each is sampled again by bisect, which takes the
  // value from here instead of evaluating L twice (the storage is the thread's scratch).
  std::vector<Sample> seed_values_;
  // Frequency unit: 1 rad/s, or the lowest feature of a loop whose features all lie far below it,
  // so that every tolerance written as "relative to max(unit, w)" is relative at any scale.
  double unit_ = 1.0;
};

// needs_split's four tests, each first decided without transcendental functions where that is
// certain: from squared moduli, and from |Im p| against tan(max angle) Re p for the angle of
// p = b conj(a), each with a relative margin of 1e-9 (far above the few units in the last place
// that separate these from hypot, atan2 and the products in the exact test). Only inside the
// margin (or for zero, non-finite or extreme values) the exact test runs; so the answer is the
// exact test's to the bit, and the grid the same as without the shortcut.
StepTests::StepTests(double max_angle, double max_relative_step)
    : angle(max_angle), step(max_relative_step) {
  fast_angle = max_angle > 0 && max_angle < 1.4;  // below 80 degrees: |arg p| > angle needs Re p > 0
  tan_lo = std::tan(max_angle * (1 - kMargin));
  tan_hi = std::tan(max_angle * (1 + kMargin));
  step2_lo = step * step * (1 - kMargin);
  step2_hi = step * step * (1 + kMargin);
  fast_magnitude = step < 0.5;
  keep2_lo = (1 - step) * (1 - step) * (1 - kMargin);
  keep2_hi = (1 - step) * (1 - step) * (1 + kMargin);
}

bool StepTests::angle_exceeds(cplx a, cplx b) const {
  if (fast_angle) {
    const cplx p = b * std::conj(a);  // as step_angle forms it
    const double x = p.real(), y = std::abs(p.imag());
    if (x < 0) return true;  // |arg p| > 90 degrees
    if (x > 0) {
      if (y < tan_lo * x) return false;
      if (y > tan_hi * x) return true;
    }
  }
  return std::abs(step_angle(a, b)) > angle;
}

bool StepTests::difference_exceeds(cplx za, cplx zb) const {
  const cplx d = zb - za;
  const double d2 = d.real() * d.real() + d.imag() * d.imag();
  const double m2 = std::max(std::norm(za), std::norm(zb));
  if (m2 > kTiny && m2 < kHuge) {
    if (d2 > step2_hi * m2) return true;
    if (d2 < step2_lo * m2) return false;
  }
  return std::abs(d) > step * std::max(std::abs(za), std::abs(zb));
}

bool StepTests::magnitude_step_exceeds(cplx a, cplx b, double a2, double b2) const {
  // |lb - la| > step max(la, lb)  <=>  min < (1 - step) max  <=>  min^2 < (1 - step)^2 max^2.
  const double lo = std::min(a2, b2), hi = std::max(a2, b2);
  if (fast_magnitude && hi > kTiny && hi < kHuge) {
    if (lo < keep2_lo * hi) return true;
    if (lo > keep2_hi * hi) return false;
  }
  const double la = std::abs(a), lb = std::abs(b);
  return std::abs(lb - la) > step * std::max(la, lb);
}

bool Analyzer::needs_split(const Sample& a, const Sample& b) const {
  const cplx za = 1.0 + a.L, zb = 1.0 + b.L;
  if (tests_.angle_exceeds(za, zb)) return true;
  if (tests_.difference_exceeds(za, zb)) return true;
  // L itself where it matters for margins (crossings of the negative real axis and of |L| = 1).
  const double la2 = std::norm(a.L), lb2 = std::norm(b.L), big2 = std::max(la2, lb2);
  bool matters;
  if (big2 > 1e-4 * (1 + StepTests::kMargin) && big2 < StepTests::kHuge) matters = true;
  else if (big2 < 1e-4 * (1 - StepTests::kMargin) && big2 > StepTests::kTiny) matters = false;
  else matters = std::max(std::abs(a.L), std::abs(b.L)) > 1e-2;
  if (matters) {
    if (tests_.angle_exceeds(a.L, b.L)) return true;
    if (tests_.magnitude_step_exceeds(a.L, b.L, la2, lb2)) return true;
  }
  return false;
}

// The samples of [a, b] (into out): a, b and the seeds between them, each interval bisected until
// it is smooth (at most max_points in all, counted in points_).
void Analyzer::sample_segment(double a, double b, const std::vector<double>& seeds, bool& capped,
                              std::vector<Sample>& out) {
  std::vector<double> w;
  w.push_back(a);
  for (double x : seeds)
    if (x > a && x < b) w.push_back(x);
  w.push_back(b);
  sort_runs(w);
  w.erase(std::unique(w.begin(), w.end()), w.end());
  // Each interval is bisected on its own, so parts of the seed grid (in_parts: run by the batch's
  // threads, batch_pool.hpp) give the samples of the whole, unless the point cap binds: then the
  // whole is sampled again in one sweep, the cap counted as one sweep does. Part k takes the
  // intervals [e_k, e_k+1) of the seed grid, so its last seed is the next part's first.
  // Up to kSampleParts parts: the intervals near a resonance or a fast turn of the curve take
  // many more bisections than the rest, so finer parts than in_parts' end closer together.
  constexpr std::size_t kSampleParts = 64;
  const std::size_t intervals = w.empty() ? 0 : w.size() - 1;
  const std::size_t p = part_count(intervals, 8, kSampleParts);
  if (p >= 2) {
    std::vector<std::vector<Sample>> piece(p);
    std::vector<int> points(p, 0);
    points[0] = points_;
    run_parts(p, [&](std::size_t k) {
      const std::size_t e0 = k * intervals / p, e1 = (k + 1) * intervals / p;
      bool part_capped = false;  // then the total reaches the cap too (below)
      bisect(w.data() + e0, e1 - e0 + 1, points[k], part_capped, piece[k]);
    });
    long total = -static_cast<long>(p - 1);  // the p - 1 shared seeds were sampled twice
    for (int n : points) total += n;
    if (total < o_.max_points) {
      points_ = static_cast<int>(total);
      out.clear();
      out.reserve(static_cast<std::size_t>(total));
      for (std::size_t k = 0; k < p; ++k) out.insert(out.end(), piece[k].begin() + (k == 0 ? 0 : 1), piece[k].end());
      return;
    }
  }
  bisect(w.data(), w.size(), points_, capped, out);
}

// The interval's depth limit: the sweep's passes (an interval made by d halvings is tested in pass d).
constexpr int kBisectPasses = 60;

// Samples at w[0..n-1] (ascending), then every interval that fails the smoothness test
// bisected, pass after pass, while points < max_points (points counts every sample); into out.
// Each interval's halvings depend on that interval alone (its two samples and its depth), so
// unless the cap binds the samples are those of each interval split depth-first in turn
// (split_down): one sample written per sample made, where the sweep copies every sample in every
// pass. When the depth-first count reaches the cap, the cap may have bound: the sweep itself
// (bisect_sweep) gives the samples then. The count is kept in a local and stored once at the end:
// the callers' counts of the parts of one sweep (sample_segment) are neighbours in memory, and a
// count updated in place at every interval would bounce their cache line between the threads
// running the parts.
void Analyzer::bisect(const double* w, std::size_t n, int& points_out, bool& capped, std::vector<Sample>& out) const {
  int points = points_out + static_cast<int>(n);
  // Made in this thread's scratch (its capacity kept from call to call: no allocation as it grows),
  // then copied into out at its size, as the sweep does.
  std::vector<Sample> s;
  s.swap(scratch.a);
  s.clear();
  std::size_t k = n > 0 ? static_cast<std::size_t>(
                              std::lower_bound(seed_values_.begin(), seed_values_.end(), w[0],
                                               [](const Sample& x, double v) { return x.w < v; }) -
                              seed_values_.begin())
                        : 0;
  if (n > 0) s.push_back({w[0], sample_L(w[0], k)});
  for (std::size_t i = 1; i < n && points < o_.max_points; ++i) {
    const Sample b{w[i], sample_L(w[i], k)};
    const Sample a = s.back();
    split_down(a, b, 0, points, s);
    s.push_back(b);
  }
  const bool whole = points < o_.max_points;
  if (whole) out.assign(s.begin(), s.end());
  s.swap(scratch.a);
  if (whole) {
    points_out = points;
    return;
  }
  bisect_sweep(w, n, points_out, capped, out);
}

// The halvings of the interval (a, b) made `depth` halvings ago, depth-first: its inner samples
// in order, into out (points counts them).
void Analyzer::split_down(const Sample& a, const Sample& b, int depth, int& points, std::vector<Sample>& out) const {
  if (depth >= kBisectPasses || points >= o_.max_points) return;
  if (!((b.w - a.w) > 1e-13 * std::max(unit_, b.w)) || !needs_split(a, b)) return;
  const double wm = 0.5 * (a.w + b.w);
  const Sample m{wm, L(wm)};
  ++points;
  split_down(a, m, depth + 1, points, out);
  out.push_back(m);
  split_down(m, b, depth + 1, points, out);
}

// The pass-after-pass sweep of bisect, the cap counted in the sweep's order.
void Analyzer::bisect_sweep(const double* w, std::size_t n, int& points_out, bool& capped,
                            std::vector<Sample>& out) const {
  int points = points_out;
  std::vector<Sample> s, next;
  std::vector<char> settled, next_settled;
  s.swap(scratch.a);
  next.swap(scratch.b);
  settled.swap(scratch.settled_a);
  next_settled.swap(scratch.settled_b);
  s.clear();
  for (std::size_t i = 0; i < n; ++i) s.push_back({w[i], L(w[i])});
  points += static_cast<int>(s.size());
  // An interval that passed (or cannot be resolved) keeps its two samples, so it passes again:
  // only the halves made in the last pass are tested (settled[i]: the interval s[i], s[i + 1]).
  settled.assign(s.size(), 0);
  for (int pass = 0; pass < kBisectPasses; ++pass) {
    next.clear();
    next.reserve(s.size() * 2);
    next_settled.clear();
    next_settled.reserve(s.size() * 2);
    bool split_any = false;
    for (size_t i = 0; i + 1 < s.size(); ++i) {
      next.push_back(s[i]);
      const double wa = s[i].w, wb = s[i + 1].w;
      const bool resolvable = !settled[i] && (wb - wa) > 1e-13 * std::max(unit_, wb);
      if (resolvable && points < o_.max_points && needs_split(s[i], s[i + 1])) {
        const double wm = 0.5 * (wa + wb);
        next.push_back({wm, L(wm)});
        ++points;
        split_any = true;
        next_settled.push_back(0);
        next_settled.push_back(0);
      } else {
        next_settled.push_back(1);
      }
    }
    next.push_back(s.back());
    next_settled.push_back(1);
    s.swap(next);
    settled.swap(next_settled);
    if (!split_any) break;
    if (points >= o_.max_points) {
      capped = true;
      break;
    }
  }
  out.assign(s.begin(), s.end());
  points_out = points;
  s.swap(scratch.a);
  next.swap(scratch.b);
  settled.swap(scratch.settled_a);
  next_settled.swap(scratch.settled_b);
}

// Winding of 1 + L along the right half-circle s = j w0 + eps e^{j phi}, phi: -pi/2 -> pi/2.
double Analyzer::indentation(double w0, int order_hint, const Sample& before, const Sample& after) const {
  const double eps = o_.indentation_radius * std::max(unit_, w0);
  if (!f_.off_axis) {
    // Data known only on the axis: the exact eps -> 0 limit from the local pole order.
    const int k = order_hint >= 0 ? order_hint : local_pole_order(std::abs(after.L), std::abs(L(w0 + 2 * eps)));
    return indentation_winding(1.0 + before.L, 1.0 + after.L, k);
  }
  auto z = [&](double phi) { return 1.0 + f_.L(cplx(0.0, w0) + eps * std::exp(cplx(0.0, phi))); };
  std::vector<std::pair<double, cplx>> pts;
  const int n0 = 64;
  for (int i = 0; i <= n0; ++i) {
    double phi = -kPi / 2 + kPi * i / n0;
    pts.push_back({phi, z(phi)});
  }
  for (int pass = 0; pass < 30; ++pass) {
    std::vector<std::pair<double, cplx>> next;
    bool split = false;
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
      next.push_back(pts[i]);
      if (std::abs(step_angle(pts[i].second, pts[i + 1].second)) > max_angle_ &&
          pts[i + 1].first - pts[i].first > 1e-12) {
        double pm = 0.5 * (pts[i].first + pts[i + 1].first);
        next.push_back({pm, z(pm)});
        split = true;
      }
    }
    next.push_back(pts.back());
    pts.swap(next);
    if (!split) break;
  }
  double total = 0.0;
  // Connect the axis samples to the arc ends (identical points up to rounding).
  total += step_angle(1.0 + before.L, pts.front().second);
  for (size_t i = 0; i + 1 < pts.size(); ++i) total += step_angle(pts[i].second, pts[i + 1].second);
  total += step_angle(pts.back().second, 1.0 + after.L);
  return total;
}

// Upper end W of the sampled band: beyond it |L| stays below tail_level (strictly proper loops)
// or within a small margin of its limit |L(j inf)| < 1 (neutral loops), judged on the delay-free
// magnitude, which is smooth (the delay only rotates L).
double Analyzer::choose_upper_frequency(double low, double scale, std::vector<std::string>& warnings, double& tail_sup) {
  const double hf = f_.high_frequency_gain.value_or(0.0);
  const bool neutral = f_.neutral;
  const double top = std::min(f_.band_hi, scale * 1e9);
  // The scan covers every frequency scale of the loop, from below the lowest feature (mode, axis
  // pole, 1/tau) to far above the highest, and visits each lightly damped peak and each axis pole
  // explicitly: a 40-per-decade log grid steps over a peak whose width is 1e-14 of its frequency,
  // and the tail bound below must not miss it.
  std::vector<double> w;
  for (double x = std::min(low, scale) * 1e-3; x <= top * 1.0000001; x *= std::pow(10.0, 1.0 / 40.0)) w.push_back(x);
  for (size_t i = 0; i < f_.hint_frequencies.size(); ++i) {
    const double w0 = f_.hint_frequencies[i];
    const double bw = i < f_.hint_bandwidths.size() ? f_.hint_bandwidths[i] : 0.0;
    for (double k : {-2.0, -1.0, 0.0, 1.0, 2.0})
      if (w0 + k * bw > 0) w.push_back(w0 + k * bw);
  }
  for (double wp : f_.axis_poles)
    for (double r : {1.0 - 1e-6, 1.0 + 1e-6}) w.push_back(wp * r);
  sort_runs(w);
  w.erase(std::remove_if(w.begin(), w.end(), [&](double x) { return !(x > 0) || x > top * 1.0000001; }), w.end());
  w.erase(std::unique(w.begin(), w.end()), w.end());
  const std::vector<double> m = magnitudes(w);
  if (w.empty()) return std::min(scale, f_.band_hi);
  // suffix sup of the magnitude
  std::vector<double> sup(m.size());
  double run = neutral ? hf : 0.0;
  for (size_t i = m.size(); i-- > 0;) {
    if (std::isfinite(m[i])) run = std::max(run, m[i]);
    sup[i] = run;
  }
  const double need_hi = std::max(scale * 10.0, unit_);
  const double level = neutral ? hf + std::max(1e-6, 1e-4 * hf) : o_.tail_level;
  size_t idx = w.size() - 1;
  for (size_t i = 0; i < w.size(); ++i)
    if (w[i] >= need_hi && sup[i] <= level) {
      idx = i;
      break;
    }
  double W = w[idx];
  // Cap the delay-resolving sample count (about 360/max_angle points per 2 pi of w tau).
  if (f_.delay > 0) {
    const double per_rad = 1.0 / max_angle_;
    const double wcap = 0.5 * o_.max_points / (per_rad * f_.delay);
    if (W > wcap) {
      // Every loop, neutral or not: resolving the delay's rotation up to W would take more than
      // max_points samples (a huge gain, a huge delay, a loop that never rolls off). The band
      // stops at wcap; the tail bound below (tail_sup) then decides what may be concluded.
      std::ostringstream os;
      if (neutral)
        os << "neutral tail truncated at w = " << wcap << " (|L| there within " << (sup[idx] - hf)
           << " of its limit would need w = " << W << ")";
      else
        os << "band truncated at w = " << wcap << " (max_points " << o_.max_points << " with the delay " << f_.delay
           << " s); |L| rolls off below " << o_.tail_level << " only at w = " << W;
      W = wcap;
      warnings.push_back(os.str());
    }
  }
  if (W >= f_.band_hi) {
    W = f_.band_hi;
    if (!neutral && mag(W) > o_.tail_level) {
      std::ostringstream os;
      os << "|L| = " << mag(W) << " at the top of the known band (w = " << W
         << "): the curve above it is extrapolated";
      warnings.push_back(os.str());
    }
  }
  // sup of |L| over [W, inf)
  tail_sup = neutral ? hf : 0.0;
  for (size_t i = 0; i < w.size(); ++i)
    if (w[i] >= W && std::isfinite(m[i])) tail_sup = std::max(tail_sup, m[i]);
  return W;
}

std::vector<double> Analyzer::magnitudes(const std::vector<double>& w) const {
  std::vector<double> m(w.size());
  in_parts(w.size(), 128, [&](std::size_t i0, std::size_t i1, std::size_t) {
    for (std::size_t i = i0; i < i1; ++i) m[i] = mag(w[i]);
  });
  return m;
}

// The delay's seeds (the rotation, pi/4 per step), only where L is not negligible (|L| >
// 1e-3 tail_level) to keep the sampling cheap. At most max_points of them: an axis pole far above
// the delay-resolved band (W >= 2 w_pole) would otherwise ask for w_pole tau / (pi/4) seeds. L
// at each is computed here (in parts) and kept in seed_values_ for bisect.
void Analyzer::delay_seeds(double W, std::vector<double>& seeds) {
  const double dw = (kPi / 4) / f_.delay / std::max(0.1, o_.density);
  const double w_seed_end = std::min(W, dw * o_.max_points);
  std::vector<double> xs;
  for (double x = dw; x < w_seed_end; x += dw) xs.push_back(x);
  if (f_.neutral) {  // |L| tends to |L(j inf)|: every seed
    seeds.insert(seeds.end(), xs.begin(), xs.end());
    return;
  }
  seed_values_.resize(xs.size());
  in_parts(xs.size(), 128, [&](std::size_t i0, std::size_t i1, std::size_t) {
    for (std::size_t i = i0; i < i1; ++i) seed_values_[i] = {xs[i], L(xs[i])};
  });
  std::size_t kept = 0;
  for (std::size_t i = 0; i < xs.size(); ++i)
    if (std::abs(seed_values_[i].L) > 1e-3 * o_.tail_level) {
      seeds.push_back(xs[i]);
      seed_values_[kept++] = seed_values_[i];
    }
  seed_values_.resize(kept);
}

cplx Analyzer::sample_L(double w, std::size_t& k) const {
  while (k < seed_values_.size() && seed_values_[k].w < w) ++k;
  if (k < seed_values_.size() && seed_values_[k].w == w) return seed_values_[k].L;
  return L(w);
}

// The passes over the sampled curves that need only the samples: the change of arg(1 + L) step
// by step (the winding number), |1 + L| at each sample (the minimum's candidates), the margin
// crossings interval by interval, and the indentations' windings. They are independent, so all
// of them are cut into one set of parts (run_parts: on the batch's threads inside one, in turn
// otherwise): one round of parts rather than one per pass, so a thread that ends its share of one
// pass takes another pass's parts instead of waiting for the slowest part of its own. Every part
// writes its own elements; the results are put together afterwards in the order of a sweep, so
// the figures do not depend on how the parts ran.
struct Analyzer::CurvePasses {
  std::vector<double> step;          ///< arg change from sample i to i + 1
  std::vector<double> dist;          ///< |1 + L| at sample i
  std::vector<Crossings> crossings;  ///< per chunk of kCrossingChunk intervals, in order
};

void Analyzer::curve_passes(const std::vector<std::vector<Sample>>& curves, std::vector<CurvePasses>& out,
                            std::vector<Indentation>& indentations) const {
  constexpr std::size_t kStepChunk = 1024, kDistChunk = 512;
  struct Part {
    int kind;  // 0 steps, 1 distances, 2 crossings, 3 an indentation
    std::size_t curve, i0, i1;
  };
  std::vector<Part> parts;
  out.resize(curves.size());
  auto chunks = [&](int kind, std::size_t k, std::size_t n, std::size_t size) {
    for (std::size_t i0 = 0; i0 < n; i0 += size) parts.push_back({kind, k, i0, std::min(n, i0 + size)});
    return (n + size - 1) / size;
  };
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const std::vector<Sample>& c = curves[k];
    const std::size_t intervals = c.empty() ? 0 : c.size() - 1;
    out[k].step.assign(intervals, 0.0);
    out[k].dist.assign(c.size(), 0.0);
    out[k].crossings.assign(chunks(2, k, intervals, kCrossingChunk), Crossings{});
    chunks(0, k, intervals, kStepChunk);
    chunks(1, k, c.size(), kDistChunk);
  }
  for (std::size_t j = 0; j < indentations.size(); ++j) parts.push_back({3, j, 0, 0});
  run_parts(parts.size(), [&](std::size_t p) {
    const Part& q = parts[p];
    if (q.kind == 3) {
      Indentation& d = indentations[q.curve];
      d.turn = indentation(d.w0, d.order_hint, d.before, d.after);
      return;
    }
    const std::vector<Sample>& c = curves[q.curve];
    CurvePasses& o = out[q.curve];
    if (q.kind == 0) {
      for (std::size_t i = q.i0; i < q.i1; ++i) o.step[i] = step_angle(1.0 + c[i].L, 1.0 + c[i + 1].L);
    } else if (q.kind == 1) {
      for (std::size_t i = q.i0; i < q.i1; ++i) o.dist[i] = std::abs(1.0 + c[i].L);
    } else {
      Crossings mine;  // filled here, stored once: neighbouring chunks share cache lines
      crossings(c, q.i0, q.i1, mine);
      o.crossings[q.i0 / kCrossingChunk] = std::move(mine);
    }
  });
}

// The 40 deepest local minima of |1 + L| on each curve (dist: |1 + L| at its samples), each
// refined (Brent) between its neighbours, all curves' refinements as one set of parts; best /
// wbest take the smallest found where it is below them, curve by curve, deepest first.
void Analyzer::refine_minima(const std::vector<std::vector<Sample>>& curves, const std::vector<CurvePasses>& passes,
                             double& best, double& wbest) const {
  struct Minimum {
    double d;
    std::size_t i;
    double w_refined, d_refined;
  };
  std::vector<std::vector<Minimum>> minima(curves.size());
  std::vector<std::pair<std::size_t, std::size_t>> parts;  // (curve, first minimum), 3 minima each
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const std::vector<double>& dist_at = passes[k].dist;
    std::vector<std::pair<double, size_t>> found;
    for (size_t i = 0; i < dist_at.size(); ++i) {
      const double d = dist_at[i];
      const bool left = i == 0 || d <= dist_at[i - 1];
      const bool right = i + 1 == dist_at.size() || d <= dist_at[i + 1];
      if (left && right) found.push_back({d, i});
    }
    std::sort(found.begin(), found.end());
    if (found.size() > 40) found.resize(40);
    for (const auto& [d, i] : found) minima[k].push_back({d, i, 0.0, 0.0});
    for (std::size_t m = 0; m < found.size(); m += 3) parts.push_back({k, m});
  }
  auto dist = [&](double w) { return std::abs(1.0 + L(w)); };
  run_parts(parts.size(), [&](std::size_t p) {
    const auto [k, m0] = parts[p];
    const std::vector<Sample>& c = curves[k];
    for (std::size_t m = m0; m < std::min(minima[k].size(), m0 + 3); ++m) {
      Minimum& x = minima[k][m];
      x.w_refined = c[x.i].w;
      x.d_refined = x.d;
      if (x.i > 0 && x.i + 1 < c.size()) {
        auto res = detail::brent_min_frequency(dist, c[x.i - 1].w, c[x.i + 1].w);
        if (res.second < x.d) {
          x.w_refined = res.first;
          x.d_refined = res.second;
        }
      }
    }
  });
  for (const std::vector<Minimum>& curve : minima)
    for (const Minimum& x : curve)
      if (x.d_refined < best) {
        best = x.d_refined;
        wbest = x.w_refined;
      }
}

// Gain-margin crossings of the negative real axis and phase-margin crossings of |L| = 1 in the
// intervals i0..i1-1 of a curve, appended in order.
void Analyzer::crossings(const std::vector<Sample>& c, std::size_t i0, std::size_t i1, Crossings& out) const {
  auto im_at = [&](double w) { return L(w).imag(); };
  auto mag1_at = [&](double w) { return std::abs(L(w)) - 1.0; };
  // |L| - 1 at each sample once: an interval's end is the next interval's start.
  double m_next = 0.0;
  bool have_next = false;
  for (std::size_t i = i0; i < i1; ++i) {
    const Sample &p = c[i], &q = c[i + 1];
    if (p.w == 0.0) {
      have_next = false;
      continue;
    }
    const double ip = p.L.imag(), iq = q.L.imag();
    if ((ip < 0) != (iq < 0) && (p.L.real() < 0 || q.L.real() < 0)) {
      const double w = bracketed_root(im_at, p.w, q.w, ip, iq);
      const cplx Lw = L(w);
      if (Lw.real() < 0) out.gain.push_back({-20 * std::log10(std::abs(Lw)), w});
    }
    const double mp = have_next ? m_next : std::abs(p.L) - 1.0, mq = std::abs(q.L) - 1.0;
    m_next = mq;
    have_next = true;
    if ((mp < 0) != (mq < 0)) {
      const double w = bracketed_root(mag1_at, p.w, q.w, mp, mq);
      double pm = 180.0 + std::arg(L(w)) * 180.0 / kPi;
      if (pm > 180.0) pm -= 360.0;
      out.phase.push_back(pm);
      out.phase_w.push_back(w);
    }
  }
}

NyquistReport Analyzer::run() {
  NyquistReport r;
  r.rhp_poles = f_.rhp_poles;
  r.high_frequency_gain = f_.neutral ? f_.high_frequency_gain : std::nullopt;
  if (f_.neutral && !f_.high_frequency_gain)
    r.warnings.push_back("neutral loop with unknown |L(j inf)|: estimated from the top of the band");

  // Characteristic frequency scale of the loop.
  double scale = 1.0;
  for (double w : f_.hint_frequencies) scale = std::max(scale, w);
  for (double w : f_.axis_poles) scale = std::max(scale, w);
  if (f_.delay > 0) scale = std::max(scale, 1.0 / f_.delay);
  double low = scale;
  for (double w : f_.hint_frequencies)
    if (w > 0) low = std::min(low, w);
  for (double w : f_.axis_poles) low = std::min(low, w);
  if (f_.delay > 0) low = std::min(low, 1.0 / f_.delay);
  if (low > 0 && low < 1e-3) unit_ = low;

  double tail_sup = 0.0;
  double W = choose_upper_frequency(low, scale, r.warnings, tail_sup);
  std::optional<double> hf = f_.high_frequency_gain;
  if (f_.neutral && !hf) {
    hf = mag(W);
    r.high_frequency_gain = hf;
    tail_sup = std::max(tail_sup, *hf);
  }
  for (double w : f_.axis_poles) W = std::max(W, 2.0 * w);

  // Seed points: a log grid, the delay rotation (pi/4 per step), and every lightly damped mode
  // with points at fractions of its half-power width (a 2000-point log grid misses such peaks).
  std::vector<double> seeds;
  const double dens = std::max(0.1, o_.density);
  const double w_start = std::max(low * 1e-4, 1e-12 * unit_);
  const int per_decade = static_cast<int>(std::ceil(40 * dens));
  for (double x = w_start; x < W; x *= std::pow(10.0, 1.0 / per_decade)) seeds.push_back(x);
  seed_values_.swap(scratch.seed_values);
  seed_values_.clear();
  if (f_.delay > 0) delay_seeds(W, seeds);
  for (size_t i = 0; i < f_.hint_frequencies.size(); ++i) {
    const double w0 = f_.hint_frequencies[i];
    const double bw = i < f_.hint_bandwidths.size() ? std::max(f_.hint_bandwidths[i], 1e-9 * w0) : 1e-3 * w0;
    seeds.push_back(w0);
    for (double k : {0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0}) {
      seeds.push_back(w0 - k * bw / dens);
      seeds.push_back(w0 + k * bw / dens);
    }
  }

  // Segments of the positive axis between the indentations.
  std::vector<double> poles = f_.axis_poles;
  std::sort(poles.begin(), poles.end());
  const double eps0 = o_.indentation_radius * unit_;
  struct Segment {
    double a, b;
  };
  std::vector<Segment> segs;
  double a = f_.poles_at_origin > 0 ? eps0 : 0.0;
  for (double wp : poles) {
    const double eps = o_.indentation_radius * std::max(unit_, wp);
    segs.push_back({a, wp - eps});
    a = wp + eps;
  }
  segs.push_back({a, W});

  bool capped = false;
  std::vector<std::vector<Sample>> curves;
  curves.swap(scratch.curves);
  curves.resize(segs.size());
  for (std::size_t k = 0; k < segs.size(); ++k) {
    const Segment& sg = segs[k];
    // Near an indentation |L| blows up: add log-spaced points approaching the pole.
    std::vector<double> sd = seeds;
    for (double wp : poles) {
      const double eps = o_.indentation_radius * std::max(unit_, wp);
      for (double d = eps; d < 0.5 * wp; d *= 2.0) {
        sd.push_back(wp - d);
        sd.push_back(wp + d);
      }
    }
    if (f_.poles_at_origin > 0)
      for (double d = eps0; d < w_start; d *= 2.0) sd.push_back(d);
    sample_segment(sg.a, sg.b, sd, capped, curves[k]);
  }
  if (capped) r.warnings.push_back("grid capped at " + std::to_string(o_.max_points) + " points");

  // The passes over the samples (winding steps, distances, crossings, indentations), together.
  std::vector<Indentation> dents;
  if (f_.poles_at_origin > 0) {
    const Sample& after = curves.front().front();
    dents.push_back({0.0, f_.off_axis ? -1 : f_.poles_at_origin, Sample{-after.w, std::conj(after.L)}, after, 1.0});
  }
  for (size_t k = 0; k < poles.size(); ++k)
    dents.push_back({poles[k], -1, curves[k].back(), curves[k + 1].front(), 2.0});
  std::vector<CurvePasses> passes;
  curve_passes(curves, passes, dents);

  // ---- winding number ----
  double total = 0.0;
  for (const CurvePasses& p : passes)
    for (double a : p.step) total += 2.0 * a;
  for (const Indentation& d : dents) {
    total += d.weight * d.turn;
    r.indentations.push_back({d.w0, d.before.L, d.after.L, d.turn});
  }
  // Closing: from +jW through the right half-plane to -jW. Beyond W, |L| < 1, so 1 + L stays in
  // the open right half-plane and the change is the difference of principal arguments.
  const cplx zW = 1.0 + curves.back().back().L;
  // Without a delay a neutral L tends to a constant c = L(j inf): beyond W, 1 + L stays near
  // 1 + c (the large arc maps to that point), so the closing change is 2 arg((1 + c) / zW), which
  // is -2 arg(zW) when c = 0. With a delay the rotating tail needs |L| < 1 (checked in the verdict).
  const bool constant_limit = f_.neutral && f_.delay == 0.0;
  const cplx c_inf = constant_limit ? f_.L(cplx(0.0, 1e6 * std::max(W, 1.0))) : cplx(0.0);
  if (constant_limit) {
    total += 2.0 * std::arg((1.0 + c_inf) / zW);
  } else {
    if (tail_sup >= 1.0) r.warnings.push_back("|L| >= 1 beyond the sampled band: winding number not defined by the tail");
    total += -2.0 * std::arg(zW);
  }
  // A non-finite sample (a pole on the axis that the plant did not report, or bad data) makes
  // the winding number meaningless: say where, never round a NaN into an encirclement count.
  double nonfinite_w = std::numeric_limits<double>::quiet_NaN();
  for (const auto& c : curves)
    for (const Sample& smp : c)
      if (std::isnan(nonfinite_w) && !finite(smp.L)) nonfinite_w = smp.w;
  const double turns = total / (2 * kPi);
  const bool winding_defined = std::isfinite(turns) && std::isnan(nonfinite_w);
  r.encirclements_ccw = winding_defined ? static_cast<int>(std::lround(turns)) : 0;
  r.winding_residual = winding_defined ? std::abs(turns - r.encirclements_ccw) : std::numeric_limits<double>::infinity();
  r.closed_loop_rhp = r.rhp_poles - r.encirclements_ccw;

  // ---- minimum distance to -1 (refined) ----
  double best = std::numeric_limits<double>::infinity(), wbest = 0.0;
  refine_minima(curves, passes, best, wbest);
  const bool sampled_through_minus_one = best <= 1e-12;
  if (constant_limit) {
    // No rotation: the tail stays at 1 + c.
    if (std::abs(1.0 + c_inf) < best) {
      best = std::abs(1.0 + c_inf);
      wbest = std::numeric_limits<double>::infinity();
    }
  } else if ((f_.neutral && hf) || tail_sup > o_.tail_level) {
    // Over the unsampled tail the rotating e^{-jw tau} brings L as close to -|L| as we like, for
    // every |L| between the limit |L(j inf)| and sup |L|: inf |1 + L| = distance of 1 from that
    // range (conservative where the band stopped before the roll-off, exact in the neutral limit).
    const double lo_m = f_.neutral && hf ? std::min(*hf, tail_sup) : 0.0, hi_m = tail_sup;
    const double tail_min = (lo_m <= 1.0 && 1.0 <= hi_m) ? 0.0 : std::min(std::abs(1.0 - lo_m), std::abs(1.0 - hi_m));
    if (tail_min < best) {
      best = tail_min;
      wbest = std::numeric_limits<double>::infinity();
    }
  }
  r.min_distance = best;
  r.ms = best > 0 ? 1.0 / best : std::numeric_limits<double>::infinity();
  r.w_min_distance = wbest;

  // ---- gain and phase margins ----
  std::vector<std::pair<double, double>> gms;  // (dB, w)
  for (std::size_t k = 0; k < curves.size(); ++k) {
    const std::vector<Sample>& c = curves[k];
    if (k == 0 && c.front().w == 0.0 && c.front().L.real() < 0 &&
        std::abs(c.front().L.imag()) <= 1e-12 * std::abs(c.front().L))
      gms.push_back({-20 * std::log10(std::abs(c.front().L)), 0.0});
    for (const Crossings& x : passes[k].crossings) {
      gms.insert(gms.end(), x.gain.begin(), x.gain.end());
      r.phase_margins_deg.insert(r.phase_margins_deg.end(), x.phase.begin(), x.phase.end());
      r.phase_margin_frequencies.insert(r.phase_margin_frequencies.end(), x.phase_w.begin(), x.phase_w.end());
    }
  }
  std::sort(gms.begin(), gms.end());
  for (auto [db, w] : gms) {
    r.gain_margins_db.push_back(db);
    r.gain_margin_frequencies.push_back(w);
  }

  // ---- verdict ----
  r.stable = true;
  r.winding_determined = winding_defined;
  std::ostringstream why;
  if (!std::isnan(nonfinite_w)) {
    r.stable = false;
    why << "L(jw) is not finite at w = " << nonfinite_w << " rad/s: winding number undefined; ";
  } else if (r.winding_residual > 0.05) {
    r.stable = false;
    r.winding_determined = false;
    why << "winding number not resolved (residual " << r.winding_residual << " turns); ";
  }
  if (constant_limit) {
    // Without a delay only 1 + L(inf) = 0 is degenerate (a closed-loop root at infinity).
    if (std::abs(1.0 + c_inf) <= 1e-12) {
      r.stable = false;
      why << "1 + L(j inf) = 0 without a delay (closed-loop root at infinity); ";
    }
  } else if (f_.neutral && hf && *hf >= 1.0) {
    r.stable = false;
    r.winding_determined = false;
    why << "neutral loop with |L(j inf)| = " << *hf << " >= 1 (infinitely many roots near or right of the axis); ";
  } else if (tail_sup >= 1.0) {
    // |L| does not fall below 1 within the band that could be resolved: the winding beyond it
    // is unknown (with a delay, no roll-off means infinitely many roots near the axis).
    r.stable = false;
    r.winding_determined = false;
    why << "|L| >= 1 beyond the resolved band (w > " << W << "): the winding number is not determined; ";
  }
  const double top_gain = std::isfinite(f_.band_hi) ? std::abs(L(f_.band_hi)) : 0.0;
  if (!f_.neutral && top_gain > kCertifiableTopGain) {
    // Measured data that stops before the loop has rolled off by 20 dB: beyond the band the
    // curve could still reach the Ms circle or encircle -1, so no verdict is given. (A neutral
    // loop tends to its |L(j inf)| instead, which the neutral rule above judges.)
    r.stable = false;
    r.certified = false;
    r.winding_determined = false;
    why << "|L| = " << top_gain << " > " << kCertifiableTopGain << " at the top of the measured band (w = " << f_.band_hi
        << "): the data stop before the loop rolls off, no verdict; ";
  }
  if (r.winding_determined && r.encirclements_ccw != r.rhp_poles) {
    // Only a determined winding counts roots: an undetermined one says nothing about Z.
    r.stable = false;
    why << "N_ccw = " << r.encirclements_ccw << " but P = " << r.rhp_poles << ": Z = " << r.closed_loop_rhp
        << " closed-loop poles in the right half-plane; ";
  }
  if (sampled_through_minus_one) {
    r.stable = false;
    why << "the curve passes through -1 (closed-loop pole on the imaginary axis); ";
  }
  r.reason = why.str();
  if (!r.reason.empty()) r.reason.resize(r.reason.size() - 2);

  for (const auto& c : curves) r.grid_points += static_cast<int>(c.size());
  if (o_.keep_curve)
    for (const auto& c : curves)
      for (const auto& s : c) {
        r.w.push_back(s.w);
        r.curve.push_back(s.L);
      }
  curves.swap(scratch.curves);  // the storage, for the next analysis on this thread
  seed_values_.swap(scratch.seed_values);
  if (f_.band_lo > 0) {
    std::ostringstream os;
    os << "below the measured band (w < " << f_.band_lo << ") the plant is held at its value at the band edge";
    r.warnings.push_back(os.str());
  }
  if (std::isfinite(f_.band_hi)) {
    std::ostringstream os;
    os << "above the measured band (w > " << f_.band_hi << ") the plant is extrapolated as a mass line (1/w^2)";
    r.warnings.push_back(os.str());
  }
  // A stable verdict on measured data rests on what lies beyond the band: say so. (An instability
  // found inside the band needs no such assumption.)
  if (!f_.off_axis && r.stable) r.verdict_scope = measured_band_scope(f_.band_lo, f_.band_hi, r.min_distance);
  return r;
}

}  // namespace

std::string measured_band_scope(double band_lo, double band_hi, double min_distance) {
  // Beyond the band the data say nothing: the winding and the distance to -1 found inside it
  // stand if |L| stays below 1 - min|1 + L| there (then |1 + L| >= min|1 + L| and 1 + L cannot
  // circle -1). The bound is below 1 always, so the winding part of the assumption is implied.
  std::ostringstream os;
  os << "within the measured band [" << band_lo << ", " << band_hi << "] rad/s, assuming |L| stays below "
     << std::max(0.0, std::min(1.0, 1.0 - min_distance)) << " beyond it";
  return os.str();
}

double indentation_winding(cplx z0, cplx z1, int order) {
  const double d = step_angle(z0, z1);
  const double target = -order * kPi;
  return d + 2 * kPi * std::round((target - d) / (2 * kPi));
}

int local_pole_order(double mag_eps, double mag_2eps) {
  if (!(mag_eps > 0) || !(mag_2eps > 0)) return 0;
  return std::max(0, static_cast<int>(std::lround(std::log2(mag_eps / mag_2eps))));
}

NyquistReport analyze_nyquist(const LoopFunction& loop, const NyquistOptions& options) {
  if (!loop.L) throw Error("Nyquist analysis without a loop function");
  if (!(options.max_angle_deg > 0) || !(options.max_relative_step > 0) || !(options.indentation_radius > 0))
    throw Error("Nyquist options must be positive");
  Analyzer a(loop, options);
  NyquistReport rr = a.run();
  return rr;
}

LoopFunction make_loop_function(const Loop& loop, const Eigen::VectorXd& theta) {
  loop.check_gains(theta);
  LoopFunction f;
  const Plant& plant = loop.plant();
  const double lo = plant.min_frequency(), hi = plant.max_frequency();
  const bool measured = !plant.evaluates_off_axis();
  const double tau = loop.delay();
  // Measured data: outside the band the plant is held (below) or extrapolated as a mass line
  // (above); the report says so. Matrix plants are exact everywhere.
  const bool output = loop.controller().feedback() == Feedback::Output;
  const double hf_power = loop.controller().neutral() ? 0.0 : 1.0;
  auto plant_point = [&loop, theta, lo, hi, measured, output, hf_power](cplx s) -> cplx {
    if (!measured) return loop.L_undelayed(s, theta);
    const double w = s.imag();
    if (w >= lo && w <= hi) return loop.L_undelayed(s, theta);
    const double we = w < lo ? lo : hi;
    const cplx edge = loop.L_undelayed(cplx(0, we), theta);
    if (output) {
      // Plant part held (below) or continued as a mass line 1/w^2 (above); controller exact.
      const cplx c_edge = loop.controller_transfer(cplx(0, we), theta)(0);
      const cplx c_here = loop.controller_transfer(s, theta)(0);
      const double plant_scale = w < lo ? 1.0 : (hi * hi) / (w * w);
      return c_edge == cplx(0.0) ? cplx(0.0) : edge / c_edge * c_here * plant_scale;
    }
    // State feedback on measured columns: the loop held below, decaying like its structure above.
    return w < lo ? edge : edge * std::pow(hi / w, hf_power);
  };
  f.L = [plant_point, tau](cplx s) { return plant_point(s) * detail::complex_exp(-s * tau); };
  f.magnitude = [plant_point](double w) { return std::abs(plant_point(cplx(0.0, w))); };
  f.off_axis = !measured;
  f.poles_at_origin = loop.poles_at_origin(theta);
  f.axis_poles = loop.axis_poles_positive();
  f.hint_frequencies = plant.poles().mode_frequencies;
  f.hint_bandwidths = plant.poles().mode_bandwidths;
  f.rhp_poles = plant.poles().rhp_count;
  f.neutral = loop.controller().neutral();
  f.high_frequency_gain = loop.high_frequency_gain(theta);
  f.delay = tau;
  if (measured) {
    f.band_lo = lo;
    f.band_hi = hi;
  }
  return f;
}

NyquistReport analyze_nyquist(const Loop& loop, const Eigen::VectorXd& theta, const NyquistOptions& options) {
  return analyze_nyquist(make_loop_function(loop, theta), options);
}

}  // namespace receptune
