// The assessment kernel of the certified grid (loop_grid.hpp): its winding count from real-axis
// crossings against the angle sum it replaced (kept here as the oracle), on synthetic polylines
// and on many random gain vectors of every reference problem x controller; its verdicts against
// the exact analysis.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include <receptune/design.hpp>
#include <receptune/loop_grid.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

// The oracle: sum of the principal step angles arg(z_{i+1} / z_i), z = 1 + L, in turns.
double angle_sum_turns(const double* re, const double* im, int first, int last) {
  double total = 0.0;
  for (int i = first; i < last; ++i) {
    const cplx a(1.0 + re[i], im[i]), b(1.0 + re[i + 1], im[i + 1]);
    total += std::arg(b * std::conj(a));
  }
  return total / (2 * kPi);
}

// z = 1 + L on a circle of radius rho around c, k turns, n samples per turn (steps of 2 pi / n).
void circle(cplx c, double rho, int k, int n, std::vector<double>& re, std::vector<double>& im) {
  re.clear();
  im.clear();
  for (int i = 0; i <= k * n; ++i) {
    const cplx z = c + std::polar(rho, 2 * kPi * i / n + 0.1);
    re.push_back(z.real() - 1.0);
    im.push_back(z.imag());
  }
}

}  // namespace

TEST(LoopGridKernel, CrossingCountOnCircles) {
  std::vector<double> re, im;
  for (int k : {1, 2, 3}) {
    circle(cplx(0.3, -0.2), 1.0, k, 24, re, im);  // around the origin: k turns, counted exactly
    const int last = static_cast<int>(re.size()) - 1;
    EXPECT_NEAR(polyline_turns(re.data(), im.data(), 0, last), k, 1e-12);
    EXPECT_NEAR(polyline_turns(re.data(), im.data(), 0, last), angle_sum_turns(re.data(), im.data(), 0, last), 1e-12);
    circle(cplx(2.0, 0.0), 1.0, k, 24, re, im);  // not around it: no net turn
    EXPECT_NEAR(polyline_turns(re.data(), im.data(), 0, last), 0.0, 1e-12);
  }
  // Clockwise half-turn from angle 0.1 ... and a partial arc: the ends' arguments count.
  circle(cplx(0.0, 0.0), 2.0, 1, 8, re, im);
  std::vector<double> rr(re.rbegin(), re.rbegin() + 6), ii(im.rbegin(), im.rbegin() + 6);
  EXPECT_NEAR(polyline_turns(rr.data(), ii.data(), 0, 5), -5.0 / 8.0, 1e-12);
}

// A chord through (or within rounding of) the origin: the crossing side is not certain, and the
// kernel falls back to the angle sum, giving the same figure as the oracle.
TEST(LoopGridKernel, AmbiguousChordFallsBackToTheAngle) {
  for (double eps : {0.0, 1e-18, -1e-18, 1e-13}) {
    // z: 1 + 1i  ->  -1 - (1 - eps) i  (a half-turn step) -> -1 + 0.5i
    const double re[] = {0.0, -2.0, -2.0}, im[] = {1.0, -1.0 + eps, 0.5};
    EXPECT_NEAR(polyline_turns(re, im, 0, 2), angle_sum_turns(re, im, 0, 2), 1e-12) << eps;
  }
}

// Every reference problem x controller: on many random gain vectors (the search box, and three
// times beyond it so that encirclements occur), each segment's turns equal the oracle's, so the
// encirclement count is that of the angle sum it replaced; and the verdicts agree with the exact
// analysis away from grazing curves (the fast path's contract, method.md section 8).
TEST(LoopGridKernel, SameWindingAsTheAngleSumOnEveryReferenceProblem) {
  struct Pair {
    const char *problem, *controller;
  };
  const Pair pairs[] = {{"mass_spring_1dof", "RE"},         {"mass_spring_1dof", "RD"},
                        {"mass_spring_1dof", "PID"},        {"three_dof_tau07", "RE"},
                        {"three_dof_tau07", "RD"},          {"two_dof_colocated_tau5", "PID"},
                        {"two_dof_noncolocated_tau5", "PID"}, {"unstable_two_dof_tau05", "PID"},
                        {"two_dof_tau5", "PID"},            {"two_dof_tau05", "PID"},
                        {"two_dof_tau05", "PIDA"},          {"unstable_1dof_tau015", "PID"}};
  std::mt19937_64 rng(11);
  long vectors = 0, encircling = 0, exact_compared = 0;
  for (const Pair& pr : pairs) {
    const Problem problem = load_problem(pr.problem);
    auto loop = std::make_shared<Loop>(problem.plant, ctrl(pr.controller), problem.delay);
    LoopGridOptions go;
    search_box(problem, *loop, DesignSpec{}, go.lower, go.upper);
    LoopGrid grid(loop, go);
    auto ws = grid.make_workspace();
    const Eigen::VectorXd mid = 0.5 * (go.lower + go.upper), half = 0.5 * (go.upper - go.lower);
    for (int t = 0; t < 700; ++t) {
      const double stretch = t % 2 == 0 ? 1.0 : 3.0;
      Eigen::VectorXd g(mid.size());
      for (Eigen::Index k = 0; k < g.size(); ++k)
        g[k] = mid[k] + stretch * half[k] * std::uniform_real_distribution<double>(-1, 1)(rng);
      GridAssessment a;
      grid.assess(g, ws, a);
      ++vectors;
      if (a.encirclements_ccw != 0) ++encircling;
      int first = 0;
      double left = kInf, nearest = kInf;  // the crossings, scanned step by step
      for (int last : grid.segment_ends()) {
        const double oracle = angle_sum_turns(ws.re.data(), ws.im.data(), first, last);
        ASSERT_NEAR(polyline_turns(ws.re.data(), ws.im.data(), first, last), oracle, 1e-9)
            << pr.problem << " " << pr.controller << " " << g.transpose();
        for (int i = first; i < last; ++i) {
          const double a = ws.im[i], b = ws.im[i + 1];
          if ((a < 0) == (b < 0)) continue;
          const double x = ws.re[i] + a / (a - b) * (ws.re[i + 1] - ws.re[i]);
          left = std::min(left, x);
          if (std::abs(x + 1.0) < std::abs(nearest + 1.0)) nearest = x;
        }
        first = last + 1;
      }
      if (grid.frequencies().front() == 0.0) {
        left = std::min(left, ws.re[0]);
        if (std::abs(ws.re[0] + 1.0) < std::abs(nearest + 1.0)) nearest = ws.re[0];
      }
      ASSERT_EQ(a.leftmost_real_crossing, left);
      ASSERT_EQ(std::abs(a.nearest_real_crossing + 1.0), std::abs(nearest + 1.0));
      // ws.L (used for gradients and the closed-loop gains) is the same loop.
      for (Eigen::Index i = 0; i < ws.L().size(); i += 97) {
        ASSERT_EQ(ws.L()[i].real(), ws.re[i]);
        ASSERT_EQ(ws.L()[i].imag(), ws.im[i]);
      }
      if (t % 24 == 0) {  // the exact analysis is ~1000x slower: a sample of the vectors
        const NyquistReport exact = analyze_nyquist(*loop, g);
        if (exact.min_distance < 1e-3) continue;  // grazing: only the exact analysis decides
        ++exact_compared;
        EXPECT_EQ(a.stable, exact.stable) << pr.problem << " " << pr.controller << " " << g.transpose();
        EXPECT_EQ(a.encirclements_ccw, exact.encirclements_ccw) << pr.problem << " " << g.transpose();
      }
    }
  }
  EXPECT_EQ(vectors, 8400);
  EXPECT_GT(encircling, 500);  // the comparison covers curves that do encircle -1
  EXPECT_GT(exact_compared, 250);
}
