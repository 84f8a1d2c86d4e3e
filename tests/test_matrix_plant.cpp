// Matrix plants: receptance evaluation paths and open-loop poles (method.md section 1).
#include <gtest/gtest.h>

#include <receptune/matrix_plant.hpp>
#include <receptune/problem.hpp>

using namespace receptune;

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
