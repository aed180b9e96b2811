#pragma once
/// \file
/// \brief The discrete linear model x[k+1] = Φ x[k] + Γ u[k], y[k] = C x[k] (eqs. (1)–(2)),
/// its zero-order-hold discretisation c2d, and the augmented incremental (Δu) model of Example 4.

#include <Eigen/Core>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

namespace detail {
/// Replaces the model matrices (Phi, Gamma, C) by new ones of the same sizes; false, nothing
/// changed, on a wrong size or a non-finite entry. Never allocates (DiscreteModel::assign, the
/// estimators' update_model).
template <typename TPhi, typename TGamma, typename TC, typename DPhi, typename DGamma, typename DC>
bool assign_model_matrices(TPhi& Phi, TGamma& Gamma, TC& C, const Eigen::MatrixBase<DPhi>& nPhi,
                           const Eigen::MatrixBase<DGamma>& nGamma,
                           const Eigen::MatrixBase<DC>& nC) {
  if (nPhi.rows() != Phi.rows() || nPhi.cols() != Phi.cols() || nGamma.rows() != Gamma.rows() ||
      nGamma.cols() != Gamma.cols() || nC.rows() != C.rows() || nC.cols() != C.cols())
    return false;
  if (!detail::all_finite(nPhi) || !detail::all_finite(nGamma) || !detail::all_finite(nC))
    return false;
  Phi = nPhi;
  Gamma = nGamma;
  C = nC;
  return true;
}
}  // namespace detail

/// \brief Discrete linear time-invariant model, eqs. (1)–(2).
///
/// \tparam Scalar float or double
/// \tparam N number of states n (or Dynamic)
/// \tparam M number of inputs m (or Dynamic)
/// \tparam P number of outputs p (or Dynamic)
template <typename Scalar = double, int N = Dynamic, int M = Dynamic, int P = Dynamic>
class DiscreteModel {
 public:
  using StateMatrix = Eigen::Matrix<Scalar, N, N>;   ///< Φ, n x n
  using InputMatrix = Eigen::Matrix<Scalar, N, M>;   ///< Γ, n x m
  using OutputMatrix = Eigen::Matrix<Scalar, P, N>;  ///< C, p x n
  using StateVector = Eigen::Matrix<Scalar, N, 1>;   ///< x, n entries
  using InputVector = Eigen::Matrix<Scalar, M, 1>;   ///< u, m entries
  using OutputVector = Eigen::Matrix<Scalar, P, 1>;  ///< y, p entries
  static constexpr int states_at_compile_time = N;   ///< n, or Dynamic
  static constexpr int inputs_at_compile_time = M;   ///< m, or Dynamic
  static constexpr int outputs_at_compile_time = P;  ///< p, or Dynamic

  /// Validates sizes (Φ square, Γ with n rows, C with n columns) and finiteness; throws
  /// std::invalid_argument naming the matrix. `h` is the sampling time in seconds (0 = none).
  template <typename DPhi, typename DGamma, typename DC>
  DiscreteModel(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
                const Eigen::MatrixBase<DC>& C, Scalar h = Scalar(0)) {
    detail::check_square(Phi, "DiscreteModel: Phi");
    const Index n = Phi.rows();
    detail::require(n >= 1, "DiscreteModel: Phi: must have at least one state");
    detail::require(Gamma.rows() == n,
                    detail::cat("DiscreteModel: Gamma: wrong number of rows: expected ", n,
                                " (rows of Phi), got ", Gamma.rows()));
    detail::require(Gamma.cols() >= 1, "DiscreteModel: Gamma: must have at least one input");
    detail::require(C.cols() == n,
                    detail::cat("DiscreteModel: C: wrong number of columns: expected ", n,
                                " (rows of Phi), got ", C.cols()));
    detail::require(C.rows() >= 1, "DiscreteModel: C: must have at least one output");
    check_fixed(N, n, "Phi", "states");
    check_fixed(M, Gamma.cols(), "Gamma", "inputs");
    check_fixed(P, C.rows(), "C", "outputs");
    detail::check_finite(Phi, "DiscreteModel: Phi");
    detail::check_finite(Gamma, "DiscreteModel: Gamma");
    detail::check_finite(C, "DiscreteModel: C");
    detail::require(
        std::isfinite(double(h)) && h >= Scalar(0),
        detail::cat("DiscreteModel: h: sampling time must be finite and >= 0, got ", h));
    Phi_ = Phi;
    Gamma_ = Gamma;
    C_ = C;
    h_ = h;
  }

  const StateMatrix& Phi() const { return Phi_; }      ///< Φ, eq. (1)
  const InputMatrix& Gamma() const { return Gamma_; }  ///< Γ, eq. (1)
  const OutputMatrix& C() const { return C_; }         ///< C, eq. (2)
  Scalar sample_time() const { return h_; }            ///< h in seconds (0 if not given)
  Index states() const { return Phi_.rows(); }         ///< n
  Index inputs() const { return Gamma_.cols(); }       ///< m
  Index outputs() const { return C_.rows(); }          ///< p

  /// \brief Replaces Φ, Γ, C by matrices of the same sizes (an LTV or re-linearised model).
  /// Never throws, never allocates; false (nothing changed) on a wrong size or a non-finite
  /// entry.
  template <typename DPhi, typename DGamma, typename DC>
  bool assign(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
              const Eigen::MatrixBase<DC>& C) {
    return detail::assign_model_matrices(Phi_, Gamma_, C_, Phi, Gamma, C);
  }

  /// One step of eq. (1): x[k+1] = Φ x[k] + Γ u[k].
  template <typename DX, typename DU>
  StateVector next_state(const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DU>& u) const {
    return Phi_ * x + Gamma_ * u;
  }
  /// Eq. (2): y[k] = C x[k].
  template <typename DX>
  OutputVector output(const Eigen::MatrixBase<DX>& x) const {
    return C_ * x;
  }

 private:
  static void check_fixed(int fixed, Index got, const char* name, const char* what) {
    detail::require(fixed == Dynamic || fixed == got,
                    detail::cat("DiscreteModel: ", name, ": this model type has ", fixed, " ", what,
                                " at compile time, got ", got));
  }

  StateMatrix Phi_;
  InputMatrix Gamma_;
  OutputMatrix C_;
  Scalar h_ = Scalar(0);
};

/// Φ and Γ of a zero-order-hold discretisation.
template <typename Scalar, int N = Dynamic, int M = Dynamic>
struct ZohDiscretisation {
  Eigen::Matrix<Scalar, N, N> Phi;    ///< e^{A h}
  Eigen::Matrix<Scalar, N, M> Gamma;  ///< ∫_0^h e^{A s} ds B
};

namespace detail {
/// exp([[A, B], [0, 0]] h) on run-time sized matrices: one instantiation per scalar type,
/// whatever the model's sizes (detail::expm, scaling and squaring with Padé 13).
template <typename Scalar>
MatrixX<Scalar> zoh_exponential(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B, Scalar h) {
  const Index n = A.rows(), m = B.cols();
  MatrixX<Scalar> blk = MatrixX<Scalar>::Zero(n + m, n + m);
  blk.topLeftCorner(n, n) = A * h;
  blk.topRightCorner(n, m) = B * h;
  return expm(blk);
}
}  // namespace detail

/// \brief Zero-order-hold discretisation of x' = A x + B u with sampling time h (MATLAB's
/// `[phi, gamma] = c2d(A, B, h)`).
///
/// Computes exp([[A, B], [0, 0]] h) = [[Φ, Γ], [0, I]] by scaling and squaring with the [13/13]
/// Padé approximant (Higham 2005, detail::expm; checked against Eigen's MatrixFunctions in the
/// tests), so Γ needs no inverse of A (A may be singular).
template <typename DA, typename DB>
ZohDiscretisation<typename DA::Scalar, DA::RowsAtCompileTime, DB::ColsAtCompileTime> c2d(
    const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B, typename DA::Scalar h) {
  using Scalar = typename DA::Scalar;
  constexpr int N = DA::RowsAtCompileTime;
  constexpr int M = DB::ColsAtCompileTime;
  detail::check_square(A, "c2d: A");
  detail::require(B.rows() == A.rows(), detail::cat("c2d: B: wrong number of rows: expected ",
                                                    A.rows(), " (rows of A), got ", B.rows()));
  detail::check_finite(A, "c2d: A");
  detail::check_finite(B, "c2d: B");
  detail::require(std::isfinite(double(h)) && h > Scalar(0),
                  detail::cat("c2d: h: sampling time must be finite and > 0, got ", h));
  const Index n = A.rows(), m = B.cols();
  const MatrixX<Scalar> E =
      detail::zoh_exponential<Scalar>(detail::dynamic_copy(A), detail::dynamic_copy(B), h);
  ZohDiscretisation<Scalar, N, M> d;
  d.Phi = E.topLeftCorner(n, n);
  d.Gamma = E.topRightCorner(n, m);
  return d;
}

/// \brief Continuous model (A, B, C) to a DiscreteModel through c2d with sampling time h.
template <typename DA, typename DB, typename DC>
DiscreteModel<typename DA::Scalar, DA::RowsAtCompileTime, DB::ColsAtCompileTime,
              DC::RowsAtCompileTime>
c2d(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B, const Eigen::MatrixBase<DC>& C,
    typename DA::Scalar h) {
  const auto d = c2d(A, B, h);
  return {d.Phi, d.Gamma, C, h};
}

/// The augmented incremental model of a DiscreteModel<Scalar, N, M, P>: state [Δx; y].
template <typename Model>
using AugmentedModel =
    DiscreteModel<typename Model::StateMatrix::Scalar,
                  detail::add_sizes(Model::states_at_compile_time, Model::outputs_at_compile_time),
                  Model::inputs_at_compile_time, Model::outputs_at_compile_time>;

/// \brief The augmented incremental model of Example 4, with state x_a[k] = [Δx[k]; y[k]] and
/// input Δu[k] = u[k] − u[k−1]:
/// Φ_a = [[Φ, 0], [CΦ, I]], Γ_a = [Γ; CΓ], C_a = [0, I].
///
/// An MPC designed on it computes Δu and has integral action; it uses the same prediction code
/// as any other model (W, Z of eq. (9) for (Φ_a, Γ_a, C_a)).
template <typename Scalar, int N, int M, int P>
AugmentedModel<DiscreteModel<Scalar, N, M, P>> augment_incremental(
    const DiscreteModel<Scalar, N, M, P>& model) {
  const Index n = model.states(), m = model.inputs(), p = model.outputs();
  using Aug = AugmentedModel<DiscreteModel<Scalar, N, M, P>>;
  typename Aug::StateMatrix Pa = Aug::StateMatrix::Zero(n + p, n + p);
  typename Aug::InputMatrix Ga(n + p, m);
  typename Aug::OutputMatrix Ca = Aug::OutputMatrix::Zero(p, n + p);
  Pa.topLeftCorner(n, n) = model.Phi();
  Pa.bottomLeftCorner(p, n) = model.C() * model.Phi();
  Pa.bottomRightCorner(p, p).setIdentity();
  Ga.topRows(n) = model.Gamma();
  Ga.bottomRows(p) = model.C() * model.Gamma();
  Ca.rightCols(p).setIdentity();
  return Aug(Pa, Ga, Ca, model.sample_time());
}

/// Builds the augmented state x_a = [x[k] − x[k−1]; C x[k]] of Example 4's loop.
template <typename Scalar, int N, int M, int P, typename DX, typename DXP>
Eigen::Matrix<Scalar, detail::add_sizes(N, P), 1> augmented_state(
    const DiscreteModel<Scalar, N, M, P>& model, const Eigen::MatrixBase<DX>& x,
    const Eigen::MatrixBase<DXP>& x_prev) {
  Eigen::Matrix<Scalar, detail::add_sizes(N, P), 1> xa(model.states() + model.outputs());
  xa.head(model.states()) = x - x_prev;
  xa.tail(model.outputs()) = model.C() * x;
  return xa;
}

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(MatrixX<double> detail::zoh_exponential<double>(const MatrixX<double>&, const MatrixX<double>&, double))
// clang-format on

}  // namespace dmpc
