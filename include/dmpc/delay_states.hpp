#pragma once
/// \file
/// \brief The states of a discrete model that are exact by construction: shift registers
/// (delay lines) that copy another state or an input one sample later, as c2d with input or
/// output delays and hand-built dead-time models produce. TrackingMpc's default estimator gives
/// them no process noise.

#include <Eigen/Core>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// \brief The shift-register states of x⁺ = Φ x + Γ u: the states i whose row of [Φ Γ] has
/// exactly one nonzero entry and that entry is exactly 1 — x_i⁺ = x_l (l ≠ i) or x_i⁺ = u_j —
/// and whose chain of such copies ends at an input or at a state that is not a copy (a ring
/// of copies, x_1⁺ = x_2, x_2⁺ = x_1, or a held state x_i⁺ = x_i is not a delay line and is not
/// returned). Such a state is an exact delayed copy: the model has no uncertainty of its own
/// there, so a Kalman filter needs no process noise on it (the modes of the copies alone are
/// at z = 0, so the filter stays stabilisable without it).
///
/// Φ is n x n, Γ is n x m (any Eigen expressions, compared exactly: a 1 computed as 0.9999…
/// is not a copy). Returns the indices in increasing order (empty if there are none).
/// \throws std::invalid_argument if Φ is not square or Γ has another number of rows
template <typename DPhi, typename DGamma>
std::vector<Index> shift_register_states(const Eigen::MatrixBase<DPhi>& Phi,
                                         const Eigen::MatrixBase<DGamma>& Gamma) {
  using Scalar = typename DPhi::Scalar;
  const Index n = Phi.rows(), m = Gamma.cols();
  detail::require(Phi.cols() == n,
                  detail::cat("shift_register_states: Phi: expected a square matrix, got ", n,
                              " x ", Phi.cols()));
  detail::check_size(Gamma, n, m, "shift_register_states: Gamma");
  // source[i]: the state a copy reads (0 … n−1), n + j for input j, −1 for not a copy.
  std::vector<Index> source(static_cast<std::size_t>(n), -1);
  for (Index i = 0; i < n; ++i) {
    Index nonzeros = 0, at = -1;
    bool unit = false;
    for (Index c = 0; c < n + m; ++c) {
      const Scalar a = c < n ? Scalar(Phi(i, c)) : Scalar(Gamma(i, c - n));
      if (a == Scalar(0)) continue;
      ++nonzeros;
      at = c;
      unit = a == Scalar(1);
    }
    if (nonzeros == 1 && unit && at != i) source[static_cast<std::size_t>(i)] = at;
  }
  // A copy counts if following its sources reaches an input or a state that is not a copy
  // within n steps (otherwise it is on a ring of copies).
  std::vector<Index> states;
  for (Index i = 0; i < n; ++i) {
    Index at = i;
    for (Index hops = 0; hops <= n && at < n && source[static_cast<std::size_t>(at)] >= 0; ++hops)
      at = source[static_cast<std::size_t>(at)];
    const bool ends = at >= n || source[static_cast<std::size_t>(at)] < 0;
    if (source[static_cast<std::size_t>(i)] >= 0 && ends) states.push_back(i);
  }
  return states;
}

}  // namespace dmpc
