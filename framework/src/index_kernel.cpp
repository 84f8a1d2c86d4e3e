// The time-domain index kernel (index_kernel.hpp; docs/method.md section 6).
//
// A step is "regular" when e is monotone and of one sign on it: the Bernstein coefficients of
// p'(s) = m0, 3 (e1 - e0) - m0 - m1, m1 (m = h e') share a sign (convex-hull property) and
// e0, e1 share a strict sign. Then |e| = +-e on the whole step, its extremes are the end values,
// and every integral is a fixed linear or quadratic form in the Hermite data (e0, m0, e1, m1),
// the moments of the Hermite basis h00 = 1 - 3s^2 + 2s^3, h10 = s - 2s^2 + s^3, h01 = 3s^2 - 2s^3,
// h11 = s^3 - s^2 on [0, 1]:
//     int p      = (e0 + e1)/2 + (m0 - m1)/12
//     int s p    = 3/20 e0 + 7/20 e1 + m0/30 - m1/20
//     int p^2    = 13/35 (e0^2 + e1^2) + 9/35 e0 e1 + 11/105 (e0 m0 - e1 m1) + 13/210 (e1 m0 - e0 m1)
//                  + (m0^2 + m1^2)/105 - m0 m1/70
//     int s p^2  = 3/35 e0^2 + 2/7 e1^2 + 9/70 e0 e1 + (e0 m0 + e1 m0)/30 - e0 m1/35 - e1 m1/14
//                  + m0^2/280 + m1^2/168 - m0 m1/140
// (the squares hold on every full step, regular or not), or in the sums and differences
// S = e0 + e1, D = e0 - e1, M- = m0 - m1, M+ = m0 + m1, with A = S/2 + M-/12 (= int p) and
// B = D/10 + M+/120 (fewer products, the same values up to rounding):
//     int s p    = A/2 - B
//     int p^2    = A^2 + M-^2/720 + D (17 D + 3 M+)/140 + M+^2/840
//     int s p^2  = (int p^2)/2 - S B - M- (3 D/280 + M+/840).
// These are computed for a whole chunk of
// steps lane by lane (a loop the compiler vectorises, with no reduction), then summed in a fixed order;
// the other steps (a sign change or an interior extremum, about one in twenty on a lightly damped
// response, and the last, partial step) go through the general path: the cubic in monomial form,
// split at its critical points and roots.
#include "index_kernel.hpp"

#include <algorithm>
#include <cmath>

namespace receptune::detail {

int critical_points(const Cubic& p, double lo, double hi, double out[2]) {
  const double A = 3.0 * p.d, B = 2.0 * p.c, C = p.b;
  int k = 0;
  double r[2];
  const double scale = std::abs(A) + std::abs(B) + std::abs(C);
  if (scale == 0.0) return 0;
  if (std::abs(A) <= 1e-14 * scale) {
    if (B != 0.0) r[k++] = -C / B;
  } else {
    const double disc = B * B - 4.0 * A * C;
    if (disc < 0.0) return 0;
    const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
    r[k++] = q / A;
    if (q != 0.0) r[k++] = C / q;
  }
  int m = 0;
  for (int i = 0; i < k; ++i)
    if (r[i] > lo && r[i] < hi) out[m++] = r[i];
  if (m == 2 && out[0] > out[1]) std::swap(out[0], out[1]);
  return m;
}

double bracketed_root(const Cubic& p, double lo, double hi, double plo, double phi) {
  // Start at the secant point of the bracket (a few Newton steps from there, not from the middle).
  double x = lo + (hi - lo) * (plo / (plo - phi));
  if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
  for (int it = 0; it < 60; ++it) {
    const double fx = p(x);
    if (fx == 0.0) return x;
    if ((fx < 0.0) == (plo < 0.0)) lo = x; else hi = x;
    const double dfx = p.slope(x);
    double xn = dfx != 0.0 ? x - fx / dfx : 0.5 * (lo + hi);
    if (!(xn > lo && xn < hi)) xn = 0.5 * (lo + hi);
    if (std::abs(xn - x) <= 1e-15 * (1.0 + std::abs(x))) return xn;
    x = xn;
  }
  return x;
}

void set_settling_time(TimeIndices& ix, const double* trace, long last, double h, double se_last, double band,
                       double T) {
  ix.settling_time = 0.0;
  ix.settled = true;
  const double third = h / 3.0;
  // |e| <= the largest Bezier control point of the step's cubic (convex hull): when that is inside
  // the band, so is the whole step (nearly every step of a settled response).
  auto hull = [third](const double* tr) {
    return std::max(std::max(std::abs(tr[0]), std::abs(tr[2])),
                    std::max(std::abs(tr[0] + third * tr[1]), std::abs(tr[2] - third * tr[3])));
  };
  constexpr int kBlock = 16;
  for (long j = last; j >= 0; --j) {
    // Whole blocks of steps inside the band first (one vectorised max; the same test per step).
    while (j + 1 >= kBlock) {
      const double* tb = trace + 4 * (j + 1 - kBlock);
      double m = 0.0;
#pragma omp simd reduction(max : m)
      for (int i = 0; i < kBlock; ++i) {
        const double a = hull(tb + 4 * i);
        m = a > m ? a : m;
      }
      if (!(m <= band)) break;
      j -= kBlock;
    }
    if (j < 0) break;
    const double* tr = trace + 4 * j;
    const double e0 = tr[0], d0 = tr[1], e1 = tr[2], d1 = tr[3];
    if (hull(tr) <= band) continue;
    const double sej = j == last ? se_last : 1.0;
    const Cubic c = hermite(e0, d0, e1, d1, h);
    double pts[4];
    int np = 0;
    pts[np++] = 0.0;
    double cp[2];
    const int ncp = critical_points(c, 0.0, sej, cp);
    for (int i = 0; i < ncp; ++i) pts[np++] = cp[i];
    pts[np++] = sej;
    bool exceeds = false;
    for (int i = 0; i < np; ++i) exceeds = exceeds || std::abs(c(pts[i])) > band;
    if (!exceeds) continue;
    if (j == last && std::abs(c(sej)) > band) {
      ix.settling_time = T;
      ix.settled = false;
      return;
    }
    // Last crossing of |e| = band inside this step: search the monotone pieces from the right.
    double tcross = j * h;
    for (int i = np - 2; i >= 0; --i) {
      const double u0 = pts[i], u1 = pts[i + 1];
      const double p0 = std::abs(c(u0)), p1 = std::abs(c(u1));
      if (p1 > band) {
        tcross = j * h + u1 * h;
        break;
      }
      if (p0 > band) {
        const double sg = c(u0) > 0 ? 1.0 : -1.0;
        Cubic shifted = c;
        shifted.a -= sg * band;
        tcross = j * h + h * bracketed_root(shifted, u0, u1, shifted(u0), shifted(u1));
        break;
      }
    }
    ix.settling_time = std::min(T, tcross);
    return;
  }
}

namespace {

/// int_0^se |p| ds, int_0^se s |p| ds (when Moment) and the extremes of p on [0, se]: p split at
/// its critical points, and each monotone piece at its sign change.
template <bool Moment>
void absolute_terms(const Cubic& p, double se, double& a1, double& a2, double& hi, double& lo) {
  double split[4];
  int ns = 0;
  split[ns++] = 0.0;
  double cp[2];
  const int nc = critical_points(p, 0.0, se, cp);
  for (int i = 0; i < nc; ++i) split[ns++] = cp[i];
  split[ns++] = se;
  double val[4];
  hi = -std::numeric_limits<double>::infinity();
  lo = std::numeric_limits<double>::infinity();
  for (int i = 0; i < ns; ++i) {
    val[i] = p(split[i]);
    hi = std::max(hi, val[i]);
    lo = std::min(lo, val[i]);
  }
  a1 = 0;
  a2 = 0;
  for (int i = 0; i + 1 < ns; ++i) {
    const double u0 = split[i], u1 = split[i + 1], p0 = val[i], p1 = val[i + 1];
    if ((p0 < 0.0 && p1 > 0.0) || (p0 > 0.0 && p1 < 0.0)) {
      const double rho = bracketed_root(p, u0, u1, p0, p1);
      const double sg0 = p0 > 0 ? 1.0 : -1.0;
      a1 += sg0 * (p.P1(rho) - p.P1(u0)) - sg0 * (p.P1(u1) - p.P1(rho));
      if constexpr (Moment) a2 += sg0 * (p.P2(rho) - p.P2(u0)) - sg0 * (p.P2(u1) - p.P2(rho));
    } else {
      const double sg = (p0 + p1) >= 0.0 ? 1.0 : -1.0;
      a1 += sg * (p.P1(u1) - p.P1(u0));
      if constexpr (Moment) a2 += sg * (p.P2(u1) - p.P2(u0));
    }
  }
}

/// int_0^se p^2 ds and int_0^se s p^2 ds (exact polynomial integrals).
void square_terms(const Cubic& p, double se, double& i0, double& i1) {
  const double q[7] = {p.a * p.a,
                       2 * p.a * p.b,
                       p.b * p.b + 2 * p.a * p.c,
                       2 * p.a * p.d + 2 * p.b * p.c,
                       p.c * p.c + 2 * p.b * p.d,
                       2 * p.c * p.d,
                       p.d * p.d};
  static constexpr double inv[9] = {1.0, 1.0 / 2, 1.0 / 3, 1.0 / 4, 1.0 / 5, 1.0 / 6, 1.0 / 7, 1.0 / 8, 1.0 / 9};
  i0 = 0;
  i1 = 0;
  double sp = se;  // se^(i+1)
  for (int i = 0; i < 7; ++i) {
    i0 += q[i] * sp * inv[i];
    i1 += q[i] * sp * se * inv[i + 1];
    sp *= se;
  }
}

/// Peak |v| over [0, se] of a step from its Hermite data (interior extremum where v' vanishes).
double control_peak(const double* v, double h, double se) {
  const Cubic c = hermite(v[0], v[1], v[2], v[3], h);
  double m = std::max(std::abs(v[0]), se < 1.0 ? std::abs(c(se)) : std::abs(v[2]));
  double cp[2];
  const int k = critical_points(c, 0.0, se, cp);
  for (int i = 0; i < k; ++i) m = std::max(m, std::abs(c(cp[i])));
  return m;
}

using Chunk = double[Accumulator::kMaxSteps];
using Request = SimulationFigures;

/// The figures of a kernel variant F (Request bits; Extremes and ControlPeak included).
constexpr bool has(unsigned F, unsigned figure) { return (F & figure) != 0; }
constexpr bool has_square(unsigned F) { return has(F, Request::ISE | Request::ITSE); }

/// The regular-step contributions of every step of a chunk to the integrals of F (h and the step's
/// start time t0 = (k0 + j) h folded in), its extremes, and the control's end-value peak, lane by
/// lane: no reduction, so the same bits for any vector width, and no fused multiply-add in either
/// clone; each value by the same operations in every variant F. `regular[j]` > 0 marks a regular
/// step, `vregular[j]` > 0 one where v is monotone.
template <unsigned F>
__attribute__((target_clones("avx2", "default"))) void regular_terms(
    const double* e, const double* v, long k0, int count, double h, Chunk regular, Chunk c_iae, Chunk c_itae,
    Chunk c_ise, Chunk c_itse, Chunk hi, Chunk lo, Chunk vregular, Chunk vm) {
#pragma omp simd
  for (int j = 0; j < count; ++j) {
    const double e0 = e[4 * j], m0 = h * e[4 * j + 1], e1 = e[4 * j + 2], m1 = h * e[4 * j + 3];
    const double sum = e0 + e1, dif = e0 - e1, mdif = m0 - m1, msum = m0 + m1;
    const double b1 = -3.0 * dif - msum;
    // (selects on doubles, no bool logic: the loop stays branch-free and vectorises)
    const double b_lo = std::min(std::min(m0, b1), m1), b_hi = std::max(std::max(m0, b1), m1);
    const double monotone = (b_lo >= 0.0 ? 1.0 : 0.0) + (b_hi <= 0.0 ? 1.0 : 0.0);
    const double one_sign = (std::min(e0, e1) > 0.0 ? 1.0 : 0.0) + (std::max(e0, e1) < 0.0 ? 1.0 : 0.0);
    regular[j] = monotone * one_sign;
    const double sg = e0 > 0.0 ? 1.0 : -1.0;
    // (the moments in sums and differences of the Hermite data: see the file's header)
    const double mean = 0.5 * sum + mdif * (1.0 / 12), odd = dif * 0.1 + msum * (1.0 / 120);
    const double a1 = sg * mean, a2 = sg * (0.5 * mean - odd);
    const double i0 = mean * mean + mdif * mdif * (1.0 / 720) + dif * (17.0 * dif + 3.0 * msum) * (1.0 / 140) +
                      msum * msum * (1.0 / 840);
    const double i1 = 0.5 * i0 - sum * odd - mdif * (dif * (3.0 / 280) + msum * (1.0 / 840));
    const double t0 = (static_cast<double>(k0) + j) * h;  // = (k0 + j) h exactly; int -> double packs
    if constexpr (has(F, Request::IAE)) c_iae[j] = h * a1;
    if constexpr (has(F, Request::ITAE)) c_itae[j] = h * (t0 * a1 + h * a2);
    if constexpr (has(F, Request::ISE)) c_ise[j] = h * i0;
    if constexpr (has(F, Request::ITSE)) c_itse[j] = h * (t0 * i0 + h * i1);
    if constexpr (has(F, Request::Extremes)) {
      hi[j] = std::max(e0, e1);
      lo[j] = std::min(e0, e1);
    }
  }
  if (!has(F, Request::ControlPeak) || !v) return;
#pragma omp simd
  for (int j = 0; j < count; ++j) {
    // v monotone on the step (the Bernstein coefficients of v' share a sign, as e's above): its
    // peak is at an end. (v' of one sign at both ends is not enough: v' may dip in between.)
    const double m0 = h * v[4 * j + 1], m1 = h * v[4 * j + 3];
    const double b1 = 3.0 * (v[4 * j + 2] - v[4 * j]) - m0 - m1;
    const double b_lo = std::min(std::min(m0, b1), m1), b_hi = std::max(std::max(m0, b1), m1);
    vregular[j] = (b_lo >= 0.0 ? 1.0 : 0.0) + (b_hi <= 0.0 ? 1.0 : 0.0);
    vm[j] = std::max(std::abs(v[4 * j]), std::abs(v[4 * j + 2]));
  }
}

}  // namespace

// The variants of the kernel (every figure, or one integral with or without the control peak);
// any other request runs the full kernel (a run computes at least what it is asked for).
void Accumulator::add_steps(const double* e, const double* v, long k0, int count, double h, double se_last) {
  constexpr unsigned C = Request::ControlPeak;
  switch (figures & (Request::IAE | Request::ISE | Request::ITAE | Request::ITSE | Request::Extremes | C)) {
    case Request::IAE: return add_steps_of<Request::IAE>(e, v, k0, count, h, se_last);
    case Request::ISE: return add_steps_of<Request::ISE>(e, v, k0, count, h, se_last);
    case Request::ITAE: return add_steps_of<Request::ITAE>(e, v, k0, count, h, se_last);
    case Request::ITSE: return add_steps_of<Request::ITSE>(e, v, k0, count, h, se_last);
    case Request::IAE | C: return add_steps_of<Request::IAE | C>(e, v, k0, count, h, se_last);
    case Request::ISE | C: return add_steps_of<Request::ISE | C>(e, v, k0, count, h, se_last);
    case Request::ITAE | C: return add_steps_of<Request::ITAE | C>(e, v, k0, count, h, se_last);
    case Request::ITSE | C: return add_steps_of<Request::ITSE | C>(e, v, k0, count, h, se_last);
    default: return add_steps_of<Request::All>(e, v, k0, count, h, se_last);
  }
}

template <unsigned F>
void Accumulator::add_steps_of(const double* e, const double* v, long k0, int count, double h, double se_last) {
  constexpr bool control = has(F, Request::ControlPeak), extremes = has(F, Request::Extremes);
  Chunk regular, c_iae, c_itae, c_ise, c_itse, hi, lo, vregular, vm;
  regular_terms<F>(e, v, k0, count, h, regular, c_iae, c_itae, c_ise, c_itse, hi, lo, vregular, vm);
  // The other steps: the general path (the same contributions, formed the same way).
  if (se_last != 1.0) regular[count - 1] = vregular[count - 1] = 0.0;
  for (int j = 0; j < count; ++j) {
    if (regular[j] == 0.0) {
      const double se = j + 1 == count ? se_last : 1.0;
      const double* ej = e + 4 * j;
      const Cubic p = hermite(ej[0], ej[1], ej[2], ej[3], h);
      double a1, a2 = 0.0, top, bottom;
      absolute_terms<has(F, Request::ITAE)>(p, se, a1, a2, top, bottom);
      if constexpr (extremes) hi[j] = top, lo[j] = bottom;
      const double t0 = static_cast<double>(k0 + j) * h;
      if constexpr (has(F, Request::IAE)) c_iae[j] = h * a1;
      if constexpr (has(F, Request::ITAE)) c_itae[j] = h * (t0 * a1 + h * a2);
      if (has_square(F) && se != 1.0) {
        double i0, i1;
        square_terms(p, se, i0, i1);
        if constexpr (has(F, Request::ISE)) c_ise[j] = h * i0;
        if constexpr (has(F, Request::ITSE)) c_itse[j] = h * (t0 * i0 + h * i1);
      }
    }
    if (control && v && vregular[j] == 0.0) vm[j] = control_peak(v + 4 * j, h, j + 1 == count ? se_last : 1.0);
  }
  // Sums in a fixed order: four partial sums by step j mod 4, combined as (p0 + p1) + (p2 + p3) at
  // the end of the chunk (their rounding does not depend on the vector width, and the four chains of
  // additions run side by side); extremes as reductions.
  auto add = [count](double& total, const Chunk c) {
    double s[4] = {};
    int j = 0;
    for (; j + 4 <= count; j += 4)
      for (int l = 0; l < 4; ++l) s[l] += c[j + l];
    for (int l = 0; j < count; ++j, ++l) s[l] += c[j];
    total += (s[0] + s[1]) + (s[2] + s[3]);
  };
  if constexpr (has(F, Request::IAE)) add(iae, c_iae);
  if constexpr (has(F, Request::ITAE)) add(itae, c_itae);
  if constexpr (has(F, Request::ISE)) add(ise, c_ise);
  if constexpr (has(F, Request::ITSE)) add(itse, c_itse);
  if constexpr (extremes) {
    double top = emax, bottom = emin;
#pragma omp simd reduction(max : top) reduction(min : bottom)
    for (int j = 0; j < count; ++j) {
      top = hi[j] > top ? hi[j] : top;
      bottom = lo[j] < bottom ? lo[j] : bottom;
    }
    emax = top;
    emin = bottom;
  }
  if (control && v) {
    double peak = vmax;
#pragma omp simd reduction(max : peak)
    for (int j = 0; j < count; ++j) peak = vm[j] > peak ? vm[j] : peak;
    vmax = peak;
  }
}

void set_integrals(TimeIndices& ix, const Accumulator& acc, unsigned figures) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  ix.iae = figures & Request::IAE ? acc.iae : nan;
  ix.ise = figures & Request::ISE ? acc.ise : nan;
  ix.itae = figures & Request::ITAE ? acc.itae : nan;
  ix.itse = figures & Request::ITSE ? acc.itse : nan;
}

void set_run_indices(TimeIndices& ix, const Accumulator& acc, const double* trace, long last, double h,
                     double se_last, double e_first, double r, double y_target, double T, double settling_band,
                     bool tracking, unsigned figures) {
  const double* trl = trace + 4 * last;
  const double eT = hermite(trl[0], trl[1], trl[2], trl[3], h)(se_last);
  set_end_indices(ix, acc.emin, acc.emax, acc.vmax, eT, e_first, r, y_target, T);
  if (figures & Request::Settling)
    set_settling_time(ix, trace, last, h, se_last, settling_band * (tracking ? std::abs(r) : ix.peak_output), T);
  set_integrals(ix, acc, figures);
  // The figures not asked for: NaN, never a plausible number.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto unless = [figures, nan](unsigned figure, double& field) {
    if (!(figures & figure)) field = nan;
  };
  unless(Request::Extremes, ix.overshoot);
  unless(Request::Extremes, ix.peak_output);
  unless(Request::Extremes, ix.peak_y);
  unless(Request::ControlPeak, ix.peak_control);
  if (!(figures & Request::Settling)) {
    ix.settling_time = nan;
    ix.settled = false;
  }
}

}  // namespace receptune::detail
