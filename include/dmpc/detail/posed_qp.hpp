#pragma once
/// \file
/// \brief The scaling of the QP a Controller poses to its solver (TrackingDesign::scale_factors,
/// MATLAB's ScaleFactor): the change of variables [Ũ; ε] = diag(col)⁻¹ [U; ε] and the row
/// scaling diag(row) A, so that the solver sees S H S, D A S, A_eq S, S f and D b.

#include <Eigen/Core>
#include <vector>

#include "dmpc/constraints.hpp"
#include "dmpc/types.hpp"

namespace dmpc {
namespace detail {

/// col: one factor per QP variable (s_u per step of U, 1 per slack); row: one per inequality
/// row. Both empty: no scaling.
template <typename Scalar>
struct QpScaling {
  VectorX<Scalar> col;                        ///< [U; ε] = diag(col) [Ũ; ε]
  VectorX<Scalar> row;                        ///< the solver's rows are diag(row) A
  bool on() const { return col.size() > 0; }  ///< whether the QP is posed scaled
};

/// The scaling of the stacked QP `cons` (Nu steps of m inputs): U's columns by input_scale
/// (empty: none), input and rate rows divided by their channel's s_u, and the rows of limit
/// declaration g divided by group_scale[g] of their channel (missing or empty: 1).
template <typename Scalar, int N, int M>
QpScaling<Scalar> qp_scaling(const VectorX<Scalar>& input_scale,
                             const std::vector<VectorX<Scalar>>& group_scale,
                             const StackedConstraints<Scalar, N, M>& cons, Index m, Index Nu) {
  QpScaling<Scalar> sc;
  if (input_scale.size() == 0) return sc;
  sc.col = VectorX<Scalar>::Ones(cons.decision_size + cons.slacks());
  for (Index j = 0; j < Nu; ++j) sc.col.segment(j * m, m) = input_scale;
  sc.row = VectorX<Scalar>::Ones(cons.A.rows());
  for (std::size_t i = 0; i < cons.rows.size(); ++i) {
    const ConstraintRow& r = cons.rows[i];
    const auto g = static_cast<std::size_t>(r.group);
    if (r.kind == ConstraintKind::input || r.kind == ConstraintKind::input_rate)
      sc.row(Index(i)) = Scalar(1) / input_scale(r.channel);
    else if (r.kind != ConstraintKind::slack && r.group >= 0 && g < group_scale.size() &&
             group_scale[g].size() > 0)
      sc.row(Index(i)) = Scalar(1) / group_scale[g](r.channel);
  }
  return sc;
}

/// A as the solver sees it: diag(row) A diag(col) (an empty row: no row scaling); a copy of A
/// without scaling (empty col).
template <typename Scalar>
MatrixX<Scalar> posed(const MatrixX<Scalar>& A, const VectorX<Scalar>& row,
                      const VectorX<Scalar>& col) {
  MatrixX<Scalar> S = A;
  if (col.size() == 0) return S;
  if (row.size() > 0) S = row.asDiagonal() * S;
  S = S * col.asDiagonal();
  return S;
}

}  // namespace detail
}  // namespace dmpc
