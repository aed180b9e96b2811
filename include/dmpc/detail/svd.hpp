#pragma once
/// \file
/// \brief The singular value decompositions dmpc computes at build time (pole placement, the
/// Gauss–Newton steps of equilibrium_input, the SQP's second-order correction), all from one
/// Eigen class.
///
/// Why: Eigen's preconditioned JacobiSVD, ColPivHouseholderQR, CompleteOrthogonalDecomposition
/// and EigenSolver are excellent, but each instantiates its own blocked Householder machinery —
/// seconds of compile time and hundreds of MB of compiler memory in every translation unit that
/// calls them (docs/performance.md, "Compile cost"). The unpreconditioned Jacobi SVD of a square
/// matrix is a fraction of that, and an SVD answers everything these callers ask: ranks,
/// orthonormal bases, null spaces, |det|, least-squares and minimum-norm solutions.
/// tests/place_observer_test.cpp checks full_svd and least_squares against their definitions and
/// Eigen's preconditioned SVD.

#include <Eigen/Core>
#include <Eigen/SVD>
#include <algorithm>
#include <limits>

#include "dmpc/detail/linalg.hpp"
#include "dmpc/types.hpp"

namespace dmpc {
namespace detail {

/// \brief The one SVD class dmpc instantiates (per real or complex scalar): Eigen's two-sided
/// Jacobi SVD without QR preconditioner, which takes square matrices only. The preconditioned
/// default instantiates ColPivHouseholderQR and HouseholderQR for the matrix and its transpose —
/// several seconds of every user translation unit that uses it (docs/performance.md,
/// "Compile cost"); everything place() needs (ranks, orthonormal bases, null spaces, |det|, a
/// solve, the Tits–Yang pair update) is computed from square SVDs instead.
template <typename Matrix>
using SquareSvd = Eigen::JacobiSVD<Matrix, Eigen::NoQRPreconditioner>;

/// Square SVD of M (rows >= cols) padded with zero columns to rows x rows: U is orthogonal and its
/// first cols columns span range(M) (the padding only adds zero singular values).
template <typename Matrix>
SquareSvd<Matrix> left_svd(const Matrix& M) {
  const Index r = M.rows(), c = M.cols();
  Matrix P = Matrix::Zero(r, r);
  P.leftCols(c) = M;
  return SquareSvd<Matrix>(P, Eigen::ComputeFullU);
}

/// Number of leading entries of the decreasing singular values s above tol (a numerical rank).
template <typename Scalar>
Index count_above(const VectorX<Scalar>& s, Scalar tol) {
  Index r = 0;
  while (r < s.size() && s(r) > tol) ++r;
  return r;
}

/// M = U diag(s) V' with U (rows x rows) orthogonal, s the min(rows, cols) singular values in
/// decreasing order and V (cols x min(rows, cols)) with orthonormal columns.
template <typename Scalar>
struct FullSvd {
  MatrixX<Scalar> U;
  VectorX<Scalar> s;
  MatrixX<Scalar> V;
};

/// FullSvd of any real M from square SVDs, as a QR-preconditioned SVD does with the Q of a QR
/// step: for rows > cols, Q = the first cols left singular vectors of M padded to a square (an
/// orthonormal basis of a space containing range(M)), then the square SVD of Q'M; a wide M through
/// its transpose. Every factor is orthogonal to working precision (no padded dimension is cut).
template <typename Scalar>
FullSvd<Scalar> full_svd(const MatrixX<Scalar>& M) {
  using Matrix = MatrixX<Scalar>;
  const Index r = M.rows(), c = M.cols();
  FullSvd<Scalar> out;
  if (r < c) {
    const FullSvd<Scalar> t = full_svd<Scalar>(M.transpose());  // M' = t.U diag(s) t.V'
    out.U = t.V;
    out.s = t.s;
    out.V = t.U.leftCols(r);
    return out;
  }
  const int both = Eigen::ComputeFullU | Eigen::ComputeFullV;
  if (r == c) {
    const SquareSvd<Matrix> svd(M, both);
    out.U = svd.matrixU();
    out.s = svd.singularValues();
    out.V = svd.matrixV();
    return out;
  }
  out.U = left_svd<Matrix>(M).matrixU();
  const Matrix R = multiply<Scalar>(out.U.leftCols(c).transpose(), M);  // c x c, M = U_c R
  const SquareSvd<Matrix> svd(R, both);
  out.U.leftCols(c) = multiply<Scalar>(out.U.leftCols(c), svd.matrixU());
  out.s = svd.singularValues();
  out.V = svd.matrixV();
  return out;
}

/// \brief Minimum-norm least-squares solution of min ‖A x − b‖₂ (A of any shape) from full_svd:
/// singular values at or below max(rows, cols) · eps · σ_max count as zero (MATLAB's pinv
/// tolerance), as a rank-revealing QR's solve drops its negligible pivots. `rank`, when given,
/// receives the numerical rank.
template <typename Scalar>
VectorX<Scalar> least_squares(const MatrixX<Scalar>& A, const VectorX<Scalar>& b,
                              Index* rank = nullptr) {
  const FullSvd<Scalar> f = full_svd<Scalar>(A);
  const Scalar tol = Scalar(std::max(A.rows(), A.cols())) * std::numeric_limits<Scalar>::epsilon() *
                     (f.s.size() > 0 ? f.s(0) : Scalar(0));
  const Index r = count_above<Scalar>(f.s, tol);
  if (rank != nullptr) *rank = r;
  VectorX<Scalar> c = multiply<Scalar>(f.U.leftCols(r).transpose(), b);  // U_r' b
  for (Index i = 0; i < r; ++i) c(i) /= f.s(i);
  return multiply<Scalar>(f.V.leftCols(r), c);
}

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(FullSvd<double> full_svd<double>(const MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(VectorX<double> least_squares<double>(const MatrixX<double>&, const VectorX<double>&, Index*))
// clang-format on

}  // namespace detail
}  // namespace dmpc
