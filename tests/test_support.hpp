#pragma once
// Small helpers shared by the test executables (header-only: each test_*.cpp is its own binary).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <memory>
#include <string>

#include <sys/wait.h>

#include <Eigen/Dense>

#include <receptune/controller.hpp>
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
