// Matrix plants: receptance evaluation paths and open-loop poles (method.md section 1).
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>

#include <receptune/loop.hpp>
#include <receptune/matrix_plant.hpp>
#include <receptune/nyquist.hpp>
#include <receptune/problem.hpp>

#include "test_support.hpp"

using namespace receptune;
using testing_support::ctrl;

namespace {
cplx direct(const MatrixPlantData& d, cplx s) {
  Eigen::MatrixXcd D = d.M.cast<cplx>() * (s * s) + d.C.cast<cplx>() * s + d.K.cast<cplx>();
  return d.l.cast<cplx>().dot(D.fullPivLu().solve(d.b.cast<cplx>()));
}
}  // namespace

// Large plants use a modal expansion (or a Hessenberg solve): both must agree with a direct
// full-pivot LU of M s^2 + C s + K at arbitrary s, including right at the lightly damped modes.
TEST(MatrixPlant, FastReceptanceMatchesDirectSolve) {
  for (const char* name : {"chain_10", "chain_50", "chain_200"}) {
    Problem p = load_problem(name);
    auto mp = std::dynamic_pointer_cast<const MatrixPlant>(p.plant);
    ASSERT_TRUE(mp);
    std::vector<cplx> pts = {cplx(0, 0.3), cplx(0.2, 5.0), cplx(-0.1, 40.0), cplx(0, 1e3)};
    for (size_t i = 0; i < mp->poles().mode_frequencies.size(); i += 7)
      pts.push_back(cplx(0, mp->poles().mode_frequencies[i]));
    for (cplx s : pts) {
      const cplx ref = direct(mp->data(), s);
      EXPECT_NEAR(std::abs(mp->output_receptance(s) - ref) / std::abs(ref), 0.0, 1e-8) << name << " s=" << s;
      const cplx col = mp->data().l.cast<cplx>().dot(mp->receptance_column(s));
      EXPECT_NEAR(std::abs(col - ref) / std::abs(ref), 0.0, 1e-8) << name << " s=" << s;
    }
  }
}

TEST(MatrixPlant, PolesOfTheReferenceProblems) {
  // 1-DOF: s^2 + 0.01 s + 5 = 0 -> -0.005 +- j sqrt(5 - 0.005^2).
  Problem p = load_problem("mass_spring_1dof");
  ASSERT_EQ(p.plant->poles().all.size(), 2u);
  EXPECT_NEAR(p.plant->poles().all[0].real(), -0.005, 1e-12);
  EXPECT_NEAR(std::abs(p.plant->poles().all[0].imag()), std::sqrt(5 - 0.005 * 0.005), 1e-12);
  // Colocated 2-DOF: the exact singular C leaves the mode at w = 1 undamped (on the axis).
  Problem c = load_problem("two_dof_colocated_tau5");
  EXPECT_EQ(c.plant->poles().rhp_count, 0);
  ASSERT_EQ(c.plant->poles().imaginary_axis.size(), 1u);
  EXPECT_NEAR(c.plant->poles().imaginary_axis[0], 1.0, 1e-10);
  // Singular M (an RD-style model with a massless DOF) must not crash: finite poles only.
  MatrixPlantData d;
  d.M = Eigen::Matrix2d::Zero();
  d.M(0, 0) = 1.0;
  d.C = Eigen::Matrix2d::Identity() * 0.1;
  Eigen::Matrix2d K;
  K << 3, -1, -1, 2;
  d.K = K;
  d.b = Eigen::Vector2d(1, 0);
  d.l = Eigen::Vector2d(1, 0);
  MatrixPlant sing(d);
  EXPECT_EQ(sing.poles().all.size(), 3u);  // det is cubic: degree 2 + 1
  EXPECT_FALSE(sing.inverse_mass_times_b().has_value());
  const cplx s(0.1, 2.0);
  EXPECT_NEAR(std::abs(sing.output_receptance(s) - direct(d, s)), 0.0, 1e-12);
}

// ---- dense plants above 6 DOFs: the modal expansion / Hessenberg solve over the whole axis ----

namespace {

using cld = std::complex<long double>;

// A dense, non-proportionally damped plant (not tridiagonal, so it takes the dense paths): SPD M,
// K = M^1/2 U diag(w^2) U^T M^1/2 with modes log-spaced over [w_lo, w_hi], C = 0.02 K + 0.05 M plus
// a random SPD part (the modes are coupled by the damping).
MatrixPlantData dense_plant(int n, unsigned seed, double w_lo, double w_hi) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  auto random = [&](Eigen::Index r, Eigen::Index c) {
    Eigen::MatrixXd A(r, c);
    for (Eigen::Index j = 0; j < c; ++j)
      for (Eigen::Index i = 0; i < r; ++i) A(i, j) = normal(rng);
    return A;
  };
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n), G = random(n, n), R = random(n, n);
  MatrixPlantData d;
  d.M = G * G.transpose() / n + 0.5 * I;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> root(d.M);
  const Eigen::MatrixXd Mh = root.operatorSqrt();
  const Eigen::MatrixXd U = Eigen::HouseholderQR<Eigen::MatrixXd>(random(n, n)).householderQ();
  Eigen::VectorXd w2(n);
  for (int k = 0; k < n; ++k) w2[k] = std::pow(w_lo * std::pow(w_hi / w_lo, k / (n - 1.0)), 2);
  d.K = Mh * U * w2.asDiagonal() * U.transpose() * Mh;
  d.K = 0.5 * (d.K + d.K.transpose());
  d.C = 0.02 * d.K + 0.05 * d.M + 0.3 * w_lo * R * R.transpose() / n;
  d.b = random(n, 1);
  d.l = random(n, 1);
  return d;
}

// H(s) b by a full-pivot LU in long double (64-bit mantissa): the reference, accurate to about
// n kappa(M s^2 + C s + K) 1e-19.
Eigen::Matrix<cld, Eigen::Dynamic, 1> reference_column(const MatrixPlantData& d, cplx s0) {
  const cld s(s0.real(), s0.imag());
  const Eigen::Index n = d.M.rows();
  Eigen::Matrix<cld, Eigen::Dynamic, Eigen::Dynamic> D(n, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i)
      D(i, j) = (cld(d.M(i, j)) * s + cld(d.C(i, j))) * s + cld(d.K(i, j));
  return D.fullPivLu().solve(d.b.cast<long double>().cast<cld>());
}

cplx to_double(cld z) { return {static_cast<double>(z.real()), static_cast<double>(z.imag())}; }

// The same plant with H(s) b by a direct dense solve (partial-pivot LU of M s^2 + C s + K in double
// precision, backward stable at every s: the path of plants up to 6 DOFs).
class DirectSolvePlant final : public Plant {
 public:
  explicit DirectSolvePlant(std::shared_ptr<const MatrixPlant> p) : p_(std::move(p)) {}
  int dofs() const override { return p_->dofs(); }
  bool has_state_column() const override { return true; }
  Eigen::VectorXcd receptance_column(cplx s) const override {
    const MatrixPlantData& d = p_->data();
    Eigen::MatrixXcd D = d.M.cast<cplx>() * (s * s) + d.C.cast<cplx>() * s + d.K.cast<cplx>();
    return D.partialPivLu().solve(d.b.cast<cplx>());
  }
  cplx output_receptance(cplx s) const override { return p_->data().l.cast<cplx>().dot(receptance_column(s)); }
  bool evaluates_off_axis() const override { return true; }
  const OpenLoopPoles& poles() const override { return p_->poles(); }
  std::optional<Eigen::VectorXd> inverse_mass_times_b() const override { return p_->inverse_mass_times_b(); }
  std::optional<Eigen::VectorXd> sensor() const override { return p_->sensor(); }
  std::optional<Eigen::VectorXd> actuator() const override { return p_->actuator(); }
  std::string describe() const override { return "direct " + p_->describe(); }

 private:
  std::shared_ptr<const MatrixPlant> p_;
};

struct DenseCase {
  int n;
  unsigned seed;
  double w_lo, w_hi;
  double time_scale = 1.0;  ///< the plant in units of time time_scale times shorter (see below)
};

// dense_plant in units of time `time_scale` times shorter: s -> s / a scales K by a^2 and C by a,
// so every mode and pole is `a` times higher and H(a s) of the scaled plant is H(s) / a^2.
MatrixPlantData scaled_plant(const DenseCase& c) {
  MatrixPlantData d = dense_plant(c.n, c.seed, c.w_lo, c.w_hi);
  d.K *= c.time_scale * c.time_scale;
  d.C *= c.time_scale;
  return d;
}
const DenseCase kDenseCases[] = {{7, 1, 0.5, 20.0}, {8, 2, 0.5, 20.0}, {10, 3, 0.5, 20.0}, {9, 4, 0.05, 200.0}};
// The same kind of plants in other units of time: modes near 1e6 and 1e8 rad/s and near 1e-4 rad/s
// (the first-order form unbalanced by the frequency scale lost 1e-4 relative at 1e6 rad/s and every
// digit at 1e8 rad/s).
const DenseCase kScaledDenseCases[] = {{8, 2, 0.5, 20.0, 1e6}, {8, 5, 0.5, 20.0, 1e8}, {7, 1, 0.5, 20.0, 1e-4}};

}  // namespace

// From 1e-4 below the lowest mode to 1e13 rad/s, past where the analysis evaluates L (its
// magnitude scan reaches 1e9 x the highest mode, about 2e11 here), on and off the axis. The sum
// of residues over s - lambda_k used to cancel there: relative error 1e-4 at 1e11 rad/s on these
// plants. Tolerance 1e-10: the accuracy the plant requires of its modal expansion before using
// it (MatrixPlant::expansion_error); here it is checked between the points the plant checks too.
// The reference's own error, n kappa 1e-19 with kappa <= 1e5 on these lightly damped plants, is
// far below it; so is a backward-stable solve's (n kappa eps ~ 1e-10 at worst on the resonance of
// the 0.05 rad/s mode, where the error is measured relative to a peak |H| of 1e3).
// The plants in other units of time are checked on the same points relative to their modes.
TEST(MatrixPlant, DensePlantReceptanceAccurateOverTheWholeAxis) {
  int modal = 0;
  std::vector<DenseCase> cases(std::begin(kDenseCases), std::end(kDenseCases));
  cases.insert(cases.end(), std::begin(kScaledDenseCases), std::end(kScaledDenseCases));
  for (const DenseCase& c : cases) {
    const MatrixPlantData d = scaled_plant(c);
    const MatrixPlant p(d);
    const std::string method = p.receptance_method();
    modal += method == "modal";
    std::vector<cplx> pts;
    for (double w = 1e-4 * c.w_lo * c.time_scale; w <= 1e13 * c.time_scale; w *= 1.7) {
      pts.push_back(cplx(0.0, w));
      pts.push_back(cplx(0.3 * w, w));
      pts.push_back(cplx(-0.01 * w, w));
    }
    for (double w : p.poles().mode_frequencies) pts.push_back(cplx(0.0, w));
    double worst_out = 0.0, worst_col = 0.0;
    for (cplx s : pts) {
      const auto ref = reference_column(d, s);
      cld ref_out = 0;
      for (int i = 0; i < c.n; ++i) ref_out += static_cast<long double>(d.l[i]) * ref[i];
      const Eigen::VectorXcd col = p.receptance_column(s);
      double err = 0.0, size = 0.0;
      for (int i = 0; i < c.n; ++i) {
        err = std::max(err, std::abs(col[i] - to_double(ref[i])));
        size = std::max(size, std::abs(to_double(ref[i])));
      }
      worst_col = std::max(worst_col, err / size);
      worst_out = std::max(worst_out, std::abs(p.output_receptance(s) - to_double(ref_out)) / std::abs(to_double(ref_out)));
    }
    EXPECT_LE(worst_out, 1e-10) << "n = " << c.n << " seed " << c.seed << " x" << c.time_scale << " (" << method << ")";
    EXPECT_LE(worst_col, 1e-10) << "n = " << c.n << " seed " << c.seed << " x" << c.time_scale << " (" << method << ")";
  }
  EXPECT_GE(modal, 3);  // the modal expansion is what these well-conditioned plants use
}

// The verdict, N_ccw, min |1 + L| and |L(j inf)| of the exact analysis on the plant's own fast
// paths equal those on the direct solve. RD (state feedback, neutral: L tends to -f^T M^-1 b) with
// |L(j inf)| = 0.95, so that the magnitude scan far above the modes, which bounds |L| over the
// unsampled tail, decides min |1 + L| (about 1 - 0.95), and with 0.5; PID (output feedback).
// Tolerance 1e-8 relative: L differs by at most 1e-10 relative (the test above), the minimum is
// refined by Brent to 48 bits, and a grid that splits differently moves it by less than that.
TEST(MatrixPlant, DensePlantAnalysisEqualsTheDirectSolve) {
  for (const DenseCase& c : {kDenseCases[1], kDenseCases[3]}) {
    auto p = std::make_shared<const MatrixPlant>(dense_plant(c.n, c.seed, c.w_lo, c.w_hi));
    auto ref = std::make_shared<const DirectSolvePlant>(p);
    const Eigen::VectorXd minv_b = *p->inverse_mass_times_b();
    std::mt19937_64 rng(c.seed);
    std::normal_distribution<double> normal(0.0, 1.0);
    std::vector<std::pair<std::string, Eigen::VectorXd>> gains;
    for (double hf : {0.5, 0.95}) {
      Eigen::VectorXd g(2 * c.n);
      for (Eigen::Index k = 0; k < g.size(); ++k) g[k] = normal(rng);
      g.head(c.n) *= hf / std::abs(g.head(c.n).dot(minv_b));
      g.tail(c.n) *= 0.1 * c.w_lo / g.tail(c.n).norm();
      gains.push_back({"RD", g});
    }
    gains.push_back({"PID", Eigen::Vector3d(0.5, 0.05, 0.1)});
    for (const auto& [name, g] : gains) {
      const NyquistReport a = analyze_nyquist(Loop(p, ctrl(name), 0.2), g);
      const NyquistReport b = analyze_nyquist(Loop(ref, ctrl(name), 0.2), g);
      EXPECT_EQ(a.stable, b.stable) << name << " n = " << c.n;
      EXPECT_EQ(a.encirclements_ccw, b.encirclements_ccw) << name << " n = " << c.n;
      EXPECT_NEAR(a.min_distance, b.min_distance, 1e-8 * b.min_distance) << name << " n = " << c.n << " " << b.reason;
      if (b.high_frequency_gain) EXPECT_NEAR(*a.high_frequency_gain, *b.high_frequency_gain, 1e-12) << name;
    }
  }
}

// Plants up to 6 DOFs solve M s^2 + C s + K by a fixed-storage LU that claims the values of
// Eigen's PartialPivLU to the bit (framework/src/small_solve.cpp), so that designs do not change
// with it: checked exactly (==) on random dense plants, singular M included, and at s = 0, on
// the real axis and with signed zeros.
TEST(MatrixPlant, SmallPlantSolveEqualsPartialPivLuToTheBit) {
  for (int n = 1; n <= 6; ++n)
    for (unsigned seed = 1; seed <= 3; ++seed) {
      std::mt19937_64 rng(100 * seed + n);
      std::normal_distribution<double> normal(0.0, 1.0);
      MatrixPlantData d;
      d.M.resize(n, n);
      d.C.resize(n, n);
      d.K.resize(n, n);
      d.b.resize(n);
      d.l.resize(n);
      for (int i = 0; i < n; ++i) {
        d.b[i] = normal(rng);
        d.l[i] = normal(rng);
        for (int j = 0; j < n; ++j) {
          d.M(i, j) = normal(rng);
          d.C(i, j) = normal(rng);
          d.K(i, j) = 10 * normal(rng);
        }
      }
      if (seed == 3) d.M.row(0).setZero();
      const MatrixPlant p(d);
      ASSERT_STREQ(p.receptance_method(), "lu");
      std::uniform_real_distribution<double> u(-3.0, 3.0);
      int differ = 0;
      for (int i = 0; i < 2000; ++i) {
        const double re = i % 4 == 0 ? 0.0 : i % 4 == 1 ? -0.0 : std::pow(10.0, u(rng)) * (u(rng) > 0 ? 1 : -1);
        const double im = i % 7 == 0 ? 0.0 : std::pow(10.0, 2 * u(rng)) * (u(rng) > 0 ? 1 : -1);
        const cplx s(re, im);
        Eigen::MatrixXcd D = d.M.cast<cplx>() * (s * s) + d.C.cast<cplx>() * s + d.K.cast<cplx>();
        const Eigen::VectorXcd ref = D.partialPivLu().solve(d.b.cast<cplx>());
        const Eigen::VectorXcd x = p.receptance_column(s);
        for (int k = 0; k < n; ++k) differ += !(x[k] == ref[k] || (std::isnan(std::abs(x[k])) && std::isnan(std::abs(ref[k]))));
        const cplx out = p.output_receptance(s), ref_out = d.l.cast<cplx>().dot(ref);
        differ += !(out == ref_out || (std::isnan(std::abs(out)) && std::isnan(std::abs(ref_out))));
      }
      EXPECT_EQ(differ, 0) << "n = " << n << " seed " << seed;
    }
}
