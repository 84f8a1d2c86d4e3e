#pragma once
// Internal (the matrix plant's solve for plants up to 6 DOFs): H(s) b = (M s^2 + C s + K)^-1 b by
// a partial-pivot LU in fixed storage, without heap allocation.
#include <Eigen/Dense>

#include <receptune/plant.hpp>

namespace receptune {

inline constexpr Eigen::Index kSmallDofs = 6;
using SmallVector = Eigen::Matrix<cplx, Eigen::Dynamic, 1, Eigen::ColMajor, kSmallDofs, 1>;

/// x = (M s^2 + C s + K)^-1 b for n = M.rows() <= kSmallDofs. The values are those of Eigen's
/// D.partialPivLu().solve(b) to the bit (same pivots, same operations in the same order).
void small_solve(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C, const Eigen::MatrixXd& K,
                 const Eigen::VectorXd& b, cplx s, SmallVector& x);

}  // namespace receptune
