#include <receptune/bench/statistics.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include <receptune/error.hpp>

namespace receptune::bench {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

/// Mid-ranks (1-based) of `v` in the pooled sample, ties sharing their average rank.
std::vector<double> mid_ranks(const std::vector<double>& v) {
  std::vector<size_t> idx(v.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (size_t i = 0; i < idx.size();) {
    size_t j = i;
    while (j + 1 < idx.size() && v[idx[j + 1]] == v[idx[i]]) ++j;
    const double rank = 0.5 * static_cast<double>(i + j) + 1.0;
    for (size_t k = i; k <= j; ++k) r[idx[k]] = rank;
    i = j + 1;
  }
  return r;
}

double normal_sf(double z) { return 0.5 * std::erfc(z / std::sqrt(2.0)); }

}  // namespace

Interval wilson_interval(long successes, long n, double z) {
  if (n <= 0) return {0.0, 1.0};
  const double nn = static_cast<double>(n), p = static_cast<double>(successes) / nn, z2 = z * z;
  const double centre = (p + z2 / (2 * nn)) / (1 + z2 / nn);
  const double half = z / (1 + z2 / nn) * std::sqrt(p * (1 - p) / nn + z2 / (4 * nn * nn));
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

std::vector<double> tie_within(const std::vector<double>& x, const std::vector<double>& all, double tol) {
  std::vector<double> s = all;
  std::sort(s.begin(), s.end());
  std::vector<double> out;
  for (double v : x) {
    if (std::isinf(v)) {
      out.push_back(v);
      continue;
    }
    // The representative of v: the first value of the run of sorted values it belongs to.
    double rep = s.front();
    for (double w : s) {
      if (std::isinf(w) || w > v) break;
      if (w - rep > tol) rep = w;
    }
    out.push_back(rep);
  }
  return out;
}

MannWhitney mann_whitney_u(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t nx = x.size(), ny = y.size(), n = nx + ny;
  if (nx == 0 || ny == 0) throw Error("Mann-Whitney U needs two non-empty samples");
  std::vector<double> pooled = x;
  pooled.insert(pooled.end(), y.begin(), y.end());
  const std::vector<double> r = mid_ranks(pooled);
  double rx = 0;
  for (size_t i = 0; i < nx; ++i) rx += r[i];
  MannWhitney m;
  m.u = rx - static_cast<double>(nx * (nx + 1)) / 2.0;
  const double mean = static_cast<double>(nx * ny) / 2.0;
  if (std::min(nx, ny) <= 20 && n <= 60) {
    // Exact: the number of ways nx of the n mid-ranks (doubled, so whole numbers) sum to each s.
    std::vector<long> twice(n);
    long total = 0;
    for (size_t i = 0; i < n; ++i) total += (twice[i] = std::lround(2 * r[i]));
    std::vector<std::vector<double>> ways(nx + 1, std::vector<double>(static_cast<size_t>(total) + 1, 0.0));
    ways[0][0] = 1;
    for (size_t i = 0; i < n; ++i)
      for (size_t k = std::min(i + 1, nx); k >= 1; --k)
        for (long s = total; s >= twice[i]; --s) ways[k][static_cast<size_t>(s)] += ways[k - 1][static_cast<size_t>(s - twice[i])];
    const long obs = std::lround(2 * rx);
    double le = 0, ge = 0, all = 0;
    for (long s = 0; s <= total; ++s) {
      const double w = ways[nx][static_cast<size_t>(s)];
      all += w;
      if (s <= obs) le += w;
      if (s >= obs) ge += w;
    }
    m.p = std::min(1.0, 2 * std::min(le, ge) / all);
    m.exact = true;
    return m;
  }
  // Normal approximation with the tie correction (scipy: use_continuity=True).
  std::vector<double> s = pooled;
  std::sort(s.begin(), s.end());
  double tie_term = 0;
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j + 1 < n && s[j + 1] == s[i]) ++j;
    const double t = static_cast<double>(j - i + 1);
    tie_term += t * t * t - t;
    i = j + 1;
  }
  const double nn = static_cast<double>(n);
  const double sd = std::sqrt(static_cast<double>(nx * ny) / 12.0 * ((nn + 1) - tie_term / (nn * (nn - 1))));
  if (sd == 0) {
    m.p = 1;
    return m;
  }
  const double z = (std::fabs(m.u - mean) - 0.5) / sd;
  m.p = std::min(1.0, 2 * normal_sf(std::max(z, 0.0)));
  return m;
}

double vargha_delaney_a12(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.empty() || y.empty()) throw Error("A12 needs two non-empty samples");
  double wins = 0;
  for (double a : x)
    for (double b : y) wins += a < b ? 1.0 : a == b ? 0.5 : 0.0;
  return wins / static_cast<double>(x.size() * y.size());
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
  const size_t m = p.size();
  std::vector<size_t> idx(m);
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return p[a] < p[b]; });
  std::vector<double> adj(m);
  double running = 0;
  for (size_t k = 0; k < m; ++k) {
    running = std::max(running, std::min(1.0, static_cast<double>(m - k) * p[idx[k]]));
    adj[idx[k]] = running;
  }
  return adj;
}

double expected_running_time(const std::vector<double>& to_target, const std::vector<double>& evaluations) {
  double sum = 0;
  long successes = 0;
  for (size_t i = 0; i < to_target.size(); ++i) {
    if (std::isfinite(to_target[i])) {
      sum += to_target[i];
      ++successes;
    } else {
      sum += evaluations[i];
    }
  }
  return successes ? sum / static_cast<double>(successes) : kInf;
}

Interval bootstrap_ert(const std::vector<double>& to_target, const std::vector<double>& evaluations, int resamples,
                       std::uint64_t seed) {
  const size_t n = to_target.size();
  if (n == 0 || resamples < 1) return {kInf, kInf};
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  std::vector<double> erts;
  std::vector<double> t(n), e(n);
  for (int b = 0; b < resamples; ++b) {
    for (size_t i = 0; i < n; ++i) {
      const size_t j = pick(rng);
      t[i] = to_target[j];
      e[i] = evaluations[j];
    }
    erts.push_back(expected_running_time(t, e));
  }
  std::sort(erts.begin(), erts.end());
  auto pct = [&](double q) {
    const double at = q * static_cast<double>(erts.size() - 1);
    const size_t lo = static_cast<size_t>(std::floor(at)), hi = std::min(lo + 1, erts.size() - 1);
    const double frac = at - static_cast<double>(lo);
    if (frac == 0) return erts[lo];
    if (std::isinf(erts[hi])) return kInf;  // sorted: erts[lo] <= erts[hi]
    return erts[lo] + frac * (erts[hi] - erts[lo]);
  };
  return {pct(0.1), pct(0.9)};
}

}  // namespace receptune::bench
