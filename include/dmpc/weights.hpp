#pragma once
/// \file
/// \brief Weight matrices of the cost (10)/(34): per-step Q (p x p) and R (m x m) expanded to
/// I_Np ⊗ Q and I_Nu ⊗ R, or full stacked matrices, with the checks Q = Q' ⪰ 0, R = R' ≻ 0.

#include <Eigen/Core>
#include <string>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// Smallest eigenvalue of a symmetric (square) matrix S, by the cyclic Jacobi method: the
/// quantity the Q ⪰ 0 and R ≻ 0 checks of eq. (10) test. O(n³); for build time only.
template <typename Derived>
typename Derived::Scalar smallest_eigenvalue(const Eigen::MatrixBase<Derived>& S) {
  using Scalar = typename Derived::Scalar;
  if (S.rows() == 0) return Scalar(0);
  return detail::symmetric_eigenvalues<Scalar>(detail::dynamic_copy(S))(0);
}

namespace detail {
/// The checks of stack_weight on a run-time sized matrix (one instantiation per scalar type):
/// block x block or (count·block)-square, symmetric, ⪰ 0 (or ≻ 0 when `positive_definite`).
template <typename Scalar>
void check_weight_impl(const MatrixX<Scalar>& W, Index block, Index count, const std::string& name,
                       bool positive_definite) {
  const Index full = block * count;
  require((W.rows() == block && W.cols() == block) || (W.rows() == full && W.cols() == full),
          cat(name, ": wrong size: expected ", block, "x", block, " (per step) or ", full, "x",
              full, " (stacked), got ", W.rows(), "x", W.cols()));
  check_symmetric(W, name);
  const Scalar lmin = smallest_eigenvalue(W);
  const Scalar scale = std::max(Scalar(1), max_abs(W));
  const Scalar tol = Scalar(W.rows()) * Eigen::NumTraits<Scalar>::epsilon() * scale;
  if (positive_definite)
    require(lmin > tol, cat(name, ": not positive definite (smallest eigenvalue ", lmin, ")"));
  else
    require(lmin >= -tol,
            cat(name, ": not positive semidefinite (smallest eigenvalue ", lmin, ")"));
}
/// stack_weight on a run-time sized matrix: one instantiation per scalar type, whatever the
/// sizes or expression types the caller passes.
template <typename Scalar>
MatrixX<Scalar> stack_weight_impl(const MatrixX<Scalar>& W, Index block, Index count,
                                  const std::string& name, bool positive_definite) {
  check_weight_impl(W, block, count, name, positive_definite);
  const Index full = block * count;
  if (W.rows() == full) return W;
  MatrixX<Scalar> S = MatrixX<Scalar>::Zero(full, full);
  for (Index i = 0; i < count; ++i) S.block(i * block, i * block, block, block) = W;
  return S;
}
}  // namespace detail

/// \brief Stacks a weight for `count` horizon steps: a block x block matrix becomes
/// I_count ⊗ W (SPP10's Q_p = I ⊗ Q); a (count·block)-square matrix is taken as it is.
///
/// Checks symmetry and finiteness; `positive_definite` selects R's test (≻ 0) instead of Q's
/// (⪰ 0). Throws std::invalid_argument naming `name` and the fault.
template <typename Derived>
MatrixX<typename Derived::Scalar> stack_weight(const Eigen::MatrixBase<Derived>& W, Index block,
                                               Index count, const std::string& name,
                                               bool positive_definite) {
  using Scalar = typename Derived::Scalar;
  return detail::stack_weight_impl<Scalar>(detail::dynamic_copy(W), block, count, name,
                                           positive_definite);
}

/// \brief The checks of stack_weight without the expansion: returns W as given, a block x block
/// matrix (standing for I_count ⊗ W) or the (count·block)-square stacked weight. The controller
/// keeps its weights in this form, so that a per-step weight costs block² entries instead of
/// (count·block)² and the condensed products run block by block (condensed_cost's overload).
template <typename Derived>
MatrixX<typename Derived::Scalar> checked_weight(const Eigen::MatrixBase<Derived>& W, Index block,
                                                 Index count, const std::string& name,
                                                 bool positive_definite) {
  using Scalar = typename Derived::Scalar;
  MatrixX<Scalar> copy = detail::dynamic_copy(W);
  detail::check_weight_impl<Scalar>(copy, block, count, name, positive_definite);
  return copy;
}

/// Q_p = I_Np ⊗ Q (or the stacked Q as given), Q = Q' ⪰ 0 — the output weight of eq. (10).
template <typename Derived>
MatrixX<typename Derived::Scalar> output_weight(const Eigen::MatrixBase<Derived>& Q, Index p,
                                                Index Np) {
  return stack_weight(Q, p, Np, "Q", false);
}

/// R_u = I_Nu ⊗ R (or the stacked R as given), R = R' ≻ 0 — the input weight of eq. (10)/(34).
template <typename Derived>
MatrixX<typename Derived::Scalar> input_weight(const Eigen::MatrixBase<Derived>& R, Index m,
                                               Index Nu) {
  return stack_weight(R, m, Nu, "R", true);
}

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(void detail::check_weight_impl<double>(const MatrixX<double>&, Index, Index, const std::string&, bool))
DMPC_EXTERN_TEMPLATE(MatrixX<double> detail::stack_weight_impl<double>(const MatrixX<double>&, Index, Index, const std::string&, bool))
// clang-format on

}  // namespace dmpc
