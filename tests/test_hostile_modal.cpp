// The chain's modal paths (docs/problem-format.md, type = "chain"): poles, closed-loop roots and the
// exact time-domain simulation mode by mode. Each is checked against the dense path on the same
// plant with its DOFs shuffled, which is no longer tridiagonal and so takes the dense companion
// pencil, the dense discretisation of the roots and the dense simulator.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include <receptune/loop.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/problem.hpp>
#include <receptune/roots.hpp>
#include <receptune/simulation.hpp>

#include "test_support.hpp"

using namespace receptune;
using receptune::testing_support::ctrl;
using receptune::testing_support::vec;

namespace {

// chain_200.toml with n DOFs instead of 200.
Problem chain_problem(int n) {
  std::ifstream in(std::string(RECEPTUNE_SOURCE_DIR) + "/benchmarks/problems/chain_200.toml");
  std::stringstream text;
  text << in.rdbuf();
  std::string toml = text.str();
  toml.replace(toml.find("\nn = 200"), 8, "\nn = " + std::to_string(n));
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("receptune_chain" + std::to_string(n) + "_" + std::to_string(getpid()) + ".toml"))
                               .string();
  std::ofstream(path) << toml;
  Problem p = load_problem(path);
  std::filesystem::remove(path);
  return p;
}

// Relative agreement of two figures (absolute below 1).
void expect_close(double a, double b, double tol, const std::string& what) {
  EXPECT_LE(std::abs(a - b), tol * std::max(1.0, std::max(std::abs(a), std::abs(b)))) << what << ": " << a << " vs " << b;
}

void expect_same_indices(const TimeIndices& m, const TimeIndices& d, const std::string& what) {
  // The two paths integrate the same cubic steps from the same exponentials, in a different
  // basis (modes vs DOFs): they agree to rounding amplified by the step count (1e4 steps); 1e-8
  // relative is far below the O(h^4) discretisation error (~5e-6, simulation.hpp).
  EXPECT_EQ(m.diverged, d.diverged) << what;
  expect_close(m.iae, d.iae, 1e-8, what + " IAE");
  expect_close(m.ise, d.ise, 1e-8, what + " ISE");
  expect_close(m.itae, d.itae, 1e-8, what + " ITAE");
  expect_close(m.itse, d.itse, 1e-8, what + " ITSE");
  expect_close(m.overshoot, d.overshoot, 1e-6, what + " overshoot");
  expect_close(m.settling_time, d.settling_time, 1e-6, what + " settling");
  EXPECT_EQ(m.settled, d.settled) << what;
  expect_close(m.peak_control, d.peak_control, 1e-8, what + " peak u");
  expect_close(m.peak_output, d.peak_output, 1e-8, what + " peak output");
  expect_close(m.final_value, d.final_value, 1e-8, what + " final value");
}

}  // namespace

TEST(HostileModal, ModalPolesAgreeWithTheCompanionPencil) {
  const Problem p = load_problem("chain_20");
  const auto& mp = dynamic_cast<const MatrixPlant&>(*p.plant);
  ASSERT_NE(mp.modes(), nullptr);
  Eigen::PermutationMatrix<Eigen::Dynamic> P;
  const auto dense = testing_support::shuffled_plant(mp, 5, P);
  EXPECT_EQ(dense->modes(), nullptr);
  const std::vector<cplx>& a = mp.poles().all;
  const std::vector<cplx>& b = dense->poles().all;
  ASSERT_EQ(a.size(), b.size());
  for (const cplx& s : a) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const cplx& t : b) nearest = std::min(nearest, std::abs(s - t));
    // QZ on the scaled pencil: backward stable, ~1e-14 relative for these well-separated modes.
    EXPECT_LE(nearest, 1e-10 * std::abs(s)) << s;
  }
  // l H(s) b by the modal sum against the banded/dense solve, on and off the axis.
  for (cplx s : {cplx(0.0, 0.37), cplx(0.0, 3.0), cplx(-0.2, 7.1), cplx(0.5, 19.0)})
    EXPECT_LE(std::abs(mp.output_receptance(s) - dense->output_receptance(s)), 1e-10 * std::abs(dense->output_receptance(s)))
        << s;
}

TEST(HostileModal, ModalSimulationAgreesWithTheDenseSimulation) {
  // The modal simulation applies above 40 DOFs (ModalSimulation::kDenseSimulationDofs).
  const Problem p = chain_problem(45);
  const auto& mp = dynamic_cast<const MatrixPlant&>(*p.plant);
  Eigen::PermutationMatrix<Eigen::Dynamic> P;
  const auto dense = testing_support::shuffled_plant(mp, 9, P);
  const int n = mp.dofs();
  struct Case {
    const char* controller;
    Eigen::VectorXd gains;
    Scenario scenario;
    DerivativeOn on;
  };
  Eigen::VectorXd re = Eigen::VectorXd::Zero(2 * n);
  re[n - 1] = -2.0;       // displacement of the free end
  re[2 * n - 1] = -1.5;   // its velocity
  const std::vector<Case> cases = {
      {"PID", vec({1.0, 0.05, 1.0}), Scenario::Tracking, DerivativeOn::Measurement},
      {"PID", vec({1.0, 0.05, 1.0}), Scenario::Tracking, DerivativeOn::Error},  // impulses at t = j tau
      {"PID", vec({1.0, 0.05, 1.0}), Scenario::Load, DerivativeOn::Measurement},
      {"PIDA", vec({1.0, 0.05, 1.0, 0.3}), Scenario::Tracking, DerivativeOn::Measurement},  // neutral (J != 0)
      {"RE", re, Scenario::Regulation, DerivativeOn::Measurement},
      {"PID", vec({200.0, 100.0, 0.0}), Scenario::Tracking, DerivativeOn::Measurement},  // diverges at 6.2 s
  };
  for (const Case& c : cases) {
    const std::string what = std::string(c.controller) + " " + to_string(c.scenario) +
                             (c.on == DerivativeOn::Error ? " (derivative on e)" : "");
    SimulationOptions o = simulation_options_for(p, c.scenario);
    o.setpoint = SetpointWeights::derivative_on(c.on);
    o.record = true;
    o.record_every = 50;
    SimulationOptions od = o;
    if (od.x0.size()) od.x0 = P * od.x0;
    if (od.v0.size()) od.v0 = P * od.v0;
    Eigen::VectorXd gd = c.gains;
    if (std::string(c.controller) == "RE") gd << P * c.gains.head(n), P * c.gains.tail(n);
    Simulator modal(Loop(p.plant, ctrl(c.controller), p.delay), o);
    Simulator dsim(Loop(dense, ctrl(c.controller), p.delay), od);
    const SimulationResult a = modal.simulate(c.gains), b = dsim.simulate(gd);
    EXPECT_EQ(a.step, b.step) << what;
    EXPECT_EQ(a.indices.diverged, &c == &cases.back()) << what;
    expect_same_indices(a.indices, b.indices, what);
    ASSERT_TRUE(a.series && b.series) << what;
    ASSERT_EQ(a.series->t.size(), b.series->t.size()) << what;
    for (size_t i = 0; i < a.series->t.size(); ++i) {
      expect_close(a.series->y[i], b.series->y[i], 1e-8, what + " y(t)");
      const Eigen::VectorXd xd = P.transpose() * b.series->x[i];
      EXPECT_LE((a.series->x[i] - xd).cwiseAbs().maxCoeff(), 1e-8 * std::max(1.0, xd.cwiseAbs().maxCoeff())) << what;
    }
    EXPECT_EQ(a.series->impulses.size(), b.series->impulses.size()) << what;
  }
}

// A chain above the dense start-point limit (40 DOFs): its roots start from a reduced modal loop
// and from every open-loop pole; the shuffled copy takes the dense (2n + nc + P) discretisation.
TEST(HostileModal, LargeChainRootsFromModesAgreeWithTheDenseRoots) {
  const Problem p = chain_problem(70);
  const auto& mp = dynamic_cast<const MatrixPlant&>(*p.plant);
  ASSERT_EQ(mp.dofs(), 70);
  Eigen::PermutationMatrix<Eigen::Dynamic> P;
  const auto dense = testing_support::shuffled_plant(mp, 3, P);
  for (const char* c : {"PID", "PIDA"}) {
    const Eigen::VectorXd g = std::string(c) == "PID" ? vec({1.0, 0.1, 1.0}) : vec({1.0, 0.1, 1.0, 0.3});
    RootOptions ro;
    ro.max_roots = 40;
    const RootReport modal = closed_loop_roots(Loop(p.plant, ctrl(c), p.delay), g, ro);
    const RootReport full = closed_loop_roots(Loop(dense, ctrl(c), p.delay), g, ro);
    EXPECT_EQ(modal.stable, full.stable) << c;
    ASSERT_EQ(modal.roots.size(), full.roots.size()) << c;
    // Same tolerance as the banded-Newton test (test_hostile.cpp): both polish to ~1e-13.
    for (size_t i = 0; i < full.roots.size(); ++i)
      EXPECT_LE(std::abs(modal.roots[i] - full.roots[i]), 1e-8 * std::max(1.0, std::abs(full.roots[i])))
          << c << " root " << i << ": " << modal.roots[i] << " vs " << full.roots[i];
    EXPECT_NEAR(modal.spectral_abscissa, full.spectral_abscissa, 1e-8) << c;
  }
}
