#pragma once
// Internal (not installed; shared by the matrix plant and the closed-loop roots): the chain's
// tridiagonal path (TridiagonalForm, matrix_plant.hpp).
#include <optional>

#include <receptune/matrix_plant.hpp>

namespace receptune {

/// The tridiagonal form when M is diagonal positive and K, C symmetric tridiagonal with
/// C = alpha K + beta M, or all three diagonal; nullopt otherwise (n < 2 included).
std::optional<TridiagonalForm> tridiagonal_proportional(const MatrixPlantData& d);

/// (M s^2 + C s + K) x = b in O(n): Gaussian elimination with partial pivoting between adjacent
/// rows (LAPACK zgtsv).
Eigen::VectorXcd tridiagonal_solve(const TridiagonalForm& t, cplx s, const Eigen::VectorXcd& b);

}  // namespace receptune
