#pragma once
// Small helpers shared by the test executables (header-only: each test_*.cpp is its own binary).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <memory>
#include <random>
#include <string>

#include <sys/wait.h>

#include <Eigen/Dense>

#include <receptune/controller.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/optimizer.hpp>
#include <receptune/registry.hpp>

namespace receptune::testing_support {

/// What a shell command printed on stdout and its exit code (-1 when it could not run or did
/// not exit normally).
struct CliRun {
  int code = -1;
  std::string out;
};

inline CliRun run_shell(const std::string& command) {
  CliRun r;
  FILE* p = popen(command.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  for (size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

/// The small 2-DOF plant of the time-law realisation tests: M = I, C = [1 -1; -1 1],
/// K = [3 -2; -2 3], b = (1, 0), l = (0.6, 0.4).
inline MatrixPlantData two_dof_test_plant() {
  MatrixPlantData d;
  d.M = Eigen::Matrix2d::Identity();
  d.C = (Eigen::Matrix2d() << 1, -1, -1, 1).finished();
  d.K = (Eigen::Matrix2d() << 3, -2, -2, 3).finished();
  d.b = Eigen::Vector2d(1, 0);
  d.l = Eigen::Vector2d(0.6, 0.4);
  return d;
}

/// The plant p with its DOFs permuted by a seeded random P (M -> P M P^T, b -> P b, ...): the
/// same system, no longer banded, so it takes the dense paths.
inline std::shared_ptr<MatrixPlant> shuffled_plant(const MatrixPlant& p, unsigned seed,
                                                   Eigen::PermutationMatrix<Eigen::Dynamic>& P) {
  const MatrixPlantData& d = p.data();
  const Eigen::Index n = d.M.rows();
  P.resize(n);
  P.setIdentity();
  std::mt19937_64 rng(seed);
  std::shuffle(P.indices().data(), P.indices().data() + n, rng);
  MatrixPlantData q;
  q.M = P * d.M * P.transpose();
  q.C = P * d.C * P.transpose();
  q.K = P * d.K * P.transpose();
  q.b = P * d.b;
  q.l = P * d.l;
  return std::make_shared<MatrixPlant>(q);
}

/// The frame of the tests' toy objectives: the box [lo, hi]^dimension and `inequalities`
/// constraints c <= 0; fitness (and any capability) is the test's own.
class BoxObjective : public Objective {
 public:
  BoxObjective(int dimension, double lo, double hi, int inequalities)
      : dimension_(dimension), lo_(lo), hi_(hi), inequalities_(inequalities) {}
  int dimension() const override { return dimension_; }
  void bounds(Eigen::VectorXd& lower, Eigen::VectorXd& upper) const override {
    lower = Eigen::VectorXd::Constant(dimension_, lo_);
    upper = Eigen::VectorXd::Constant(dimension_, hi_);
  }
  int inequality_count() const override { return inequalities_; }

 private:
  int dimension_;
  double lo_, hi_;
  int inequalities_;
};

/// A registered controller structure by name (RE, RD, PID, PIDA or a loaded plugin's).
inline std::shared_ptr<const Controller> ctrl(const std::string& name) {
  return std::shared_ptr<const Controller>(controller_registry().create(name));
}

/// A gain vector as it is written in the papers: vec({-4.4787, -3.3738, -11.1194}).
inline Eigen::VectorXd vec(std::initializer_list<double> x) {
  Eigen::VectorXd r(static_cast<Eigen::Index>(x.size()));
  Eigen::Index i = 0;
  for (double d : x) r[i++] = d;
  return r;
}

/// Derivative along x_k of an objective's value and constraints (Objective::evaluate_constrained)
/// by central differences with h = 1e-6 max(1, |x_k|): truncation O(h^2) ~ 1e-12, round-off
/// ~ eps/h ~ 1e-10, far below the 1e-5 relative tolerances the gradient tests use.
struct CentralDifference {
  double value;
  Eigen::VectorXd constraints;
};
template <class Objective>
CentralDifference central_difference(Objective& obj, const Eigen::VectorXd& x, Eigen::Index k) {
  const double h = 1e-6 * std::max(1.0, std::abs(x[k]));
  Eigen::VectorXd xp = x, xm = x, cp, cm;
  xp[k] += h;
  xm[k] -= h;
  double fp, fm;
  obj.evaluate_constrained(xp, fp, nullptr, cp, nullptr);
  obj.evaluate_constrained(xm, fm, nullptr, cm, nullptr);
  return {(fp - fm) / (2 * h), (cp - cm) / (2 * h)};
}

}  // namespace receptune::testing_support
