#pragma once
/// \file
/// \brief The unconstrained MPC law: U* of eq. (11)/(35) and the gains K_r, K_x of eq. (12)/(36),
/// with a stability report of the unconstrained closed loop.

#include <Eigen/Core>
#include <complex>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/model.hpp"
#include "dmpc/prediction.hpp"
#include "dmpc/types.hpp"
#include "dmpc/weights.hpp"

namespace dmpc {

/// Eigen-structure of a closed loop x[k+1] = A_cl x[k] + (reference terms).
template <typename Scalar, int N = Dynamic>
struct StabilityReport {
  Eigen::Matrix<Scalar, N, N> closed_loop;                     ///< Φ − Γ K_x
  Eigen::Matrix<std::complex<Scalar>, N, 1> eigenvalues;       ///< eig(Φ − Γ K_x)
  Scalar spectral_radius = Scalar(0);                          ///< max |λ|
  bool stable() const { return spectral_radius < Scalar(1); }  ///< all |λ| < 1
};

/// Eigenvalues and spectral radius of a square matrix.
template <typename Derived>
StabilityReport<typename Derived::Scalar, Derived::RowsAtCompileTime> stability_report(
    const Eigen::MatrixBase<Derived>& A_cl) {
  using Scalar = typename Derived::Scalar;
  StabilityReport<Scalar, Derived::RowsAtCompileTime> rep;
  rep.closed_loop = A_cl;
  rep.eigenvalues = detail::general_eigenvalues<Scalar>(detail::dynamic_copy(A_cl));
  rep.spectral_radius =
      rep.eigenvalues.size() > 0 ? rep.eigenvalues.cwiseAbs().maxCoeff() : Scalar(0);
  return rep;
}

/// \brief The cost (10)/(34) written as a QP in U: J = ½ U'HU + f'U + const with
/// H = R + Z'QZ and f = F_x x[k] + F_r r_p, F_x = Z'QW, F_r = −Z'Q (from ∂J/∂U, §1).
template <typename Scalar, int N = Dynamic>
struct CondensedCost {
  MatrixX<Scalar> H;                      ///< R + Z'QZ, (Nu m)-square, eq. (11)
  Eigen::Matrix<Scalar, Dynamic, N> F_x;  ///< Z'QW, (Nu m) x n
  MatrixX<Scalar> F_r;                    ///< −Z'Q, (Nu m) x (Np p)
};

/// H, F_x and F_r of the condensed cost for prediction `pr` and stacked weights Q_p, R_u.
template <typename Scalar, int N>
CondensedCost<Scalar, N> condensed_cost(const Prediction<Scalar, N>& pr, const MatrixX<Scalar>& Qp,
                                        const MatrixX<Scalar>& Ru) {
  CondensedCost<Scalar, N> c;
  const MatrixX<Scalar> ZtQ = detail::multiply<Scalar>(pr.Z.transpose(), Qp);  // Z'Q
  c.F_r = -ZtQ;
  c.H = Ru + detail::multiply<Scalar>(ZtQ, pr.Z);                // R + Z'QZ
  c.F_x = detail::multiply<Scalar>(ZtQ, MatrixX<Scalar>(pr.W));  // Z'QW
  return c;
}

namespace detail {
/// C = Z'Q_p (the −F_r of eq. (35)) into preallocated C (Nu m x Np q) for the output weight per
/// step (Q is q x q: Q_p = I_Np ⊗ Q, taken block by block: Np q² Nu m products instead of
/// (Np q)² Nu m) or stacked (Np q square). Column by column through detail::gemv_t (the kernels
/// the solvers instantiate anyway: no new product instantiations in a user's translation unit),
/// no allocation.
template <typename Scalar>
void weighted_transpose_into(const MatrixX<Scalar>& Z, const MatrixX<Scalar>& Q, Index q,
                             MatrixX<Scalar>& C) {
  const Index rows = Z.rows(), nU = Z.cols();
  if (Q.rows() != q || q == 0) {  // C(:, c) = Z' Q(:, c)
    for (Index c = 0; c < Q.cols(); ++c)
      gemv_t<Scalar>(rows, nU, Z.data(), Z.rows(), Q.data() + c * Q.rows(), C.data() + c * C.rows(),
                     Scalar(1), false);
    return;
  }
  for (Index j = 0; j < rows / q; ++j)  // C(:, jq + c) = Z_j' Q(:, c)
    for (Index c = 0; c < q; ++c)
      gemv_t<Scalar>(q, nU, Z.data() + j * q, Z.rows(), Q.data() + c * Q.rows(),
                     C.data() + (j * q + c) * C.rows(), Scalar(1), false);
}
/// H = R_u (eq. (10)'s input weight) into preallocated H (Nu m square) for R per step (m x m:
/// R_u = I_Nu ⊗ R) or stacked. No allocation.
template <typename Scalar>
void stacked_weight_into(const MatrixX<Scalar>& R, Index m, MatrixX<Scalar>& H) {
  if (R.rows() == H.rows()) {
    H = R;
    return;
  }
  H.setZero();
  for (Index j = 0; j < H.rows() / m; ++j) H.block(j * m, j * m, m, m) = R;
}
}  // namespace detail

/// \brief H, F_x and F_r of the condensed cost (eq. (11), §1) with the weights as checked_weight
/// keeps them: Q per step (q x q, Q_p = I_Np ⊗ Q) or stacked (Np q square), R per step (m x m)
/// or stacked. The same matrices as the overload with the expanded weights, without forming
/// them: Z'Q_p block by block, and Z'Q_p Z over the columns each row block of Z reaches (Z is
/// block lower triangular, eq. (9): step j's prediction sees the inputs up to step j), so a
/// long horizon costs about a third of the dense product.
template <typename Scalar, int N>
CondensedCost<Scalar, N> condensed_cost(const Prediction<Scalar, N>& pr, const MatrixX<Scalar>& Q,
                                        const MatrixX<Scalar>& R, Index m) {
  CondensedCost<Scalar, N> c;
  const Index q = pr.q, nU = pr.Z.cols(), rows = pr.Z.rows();
  MatrixX<Scalar> ZtQ(nU, rows);  // Z'Q_p
  if (Q.rows() == q && q > 0)
    detail::weighted_transpose_into<Scalar>(pr.Z, Q, q, ZtQ);
  else
    ZtQ = detail::multiply<Scalar>(pr.Z.transpose(), Q);
  c.F_r = -ZtQ;
  c.H.resize(nU, nU);
  detail::stacked_weight_into<Scalar>(R, m, c.H);
  if (Q.rows() == q && q > 0) {
    // H += Σ_j (Z_j'Q) Z_j over the leading columns of row block j that hold a nonzero (found
    // from the data, not assumed: the rest of Z_j, and so of the rows of Z_j'Q, is zero),
    // column by column through detail::gemv.
    const Index ldz = pr.Z.rows();
    for (Index j = 0; j < rows / q; ++j) {
      Index reach = nU;
      while (reach > 0) {
        const Scalar* col = pr.Z.data() + (reach - 1) * ldz + j * q;
        bool zero = true;
        for (Index i = 0; i < q; ++i) zero = zero && col[i] == Scalar(0);
        if (!zero) break;
        --reach;
      }
      for (Index k = 0; k < reach; ++k)
        detail::gemv<Scalar>(reach, q, ZtQ.data() + j * q * nU, nU, pr.Z.data() + k * ldz + j * q,
                             c.H.data() + k * nU, Scalar(1), true);
    }
  } else {
    c.H += detail::multiply<Scalar>(ZtQ, pr.Z);
  }
  c.F_x = detail::multiply<Scalar>(ZtQ, MatrixX<Scalar>(pr.W));  // Z'Q_p W
  return c;
}

namespace detail {
/// Throws unless `L` (the Cholesky factor of H = R + Z'QZ, `factored` = the factorisation
/// succeeded) is numerically nonsingular: smallest pivot² > n·eps·max H_ii, the test the QP
/// solvers apply. The message is in terms of the weights, since R too small against Z'QZ is what
/// makes H singular.
template <typename Scalar>
void check_condensed_hessian(bool factored, const MatrixX<Scalar>& L, const MatrixX<Scalar>& H,
                             const char* who,
                             const char* hint =
                                 "R is too small relative to Z'QZ; increase R or "
                                 "rescale the inputs and outputs") {
  const Index n = H.rows();
  require(detail::all_finite(H),
          cat(who, ": H = R + Z'QZ (eq. (11)) overflows (non-finite entries): ",
              "Z'QZ exceeds the floating-point range (an unstable plant over a long "
              "horizon, or Q and the units badly scaled); shorten Np or rescale"));
  const Scalar eps = Eigen::NumTraits<Scalar>::epsilon();
  const Scalar hmax = n > 0 ? detail::max_abs(H.diagonal()) : Scalar(0);
  const Scalar lmin = factored && n > 0 ? L.diagonal().minCoeff() : Scalar(0);
  if (factored && lmin > Scalar(0) && lmin * lmin > Scalar(n) * eps * hmax) return;
  require(false, cat(who, ": H = R + Z'QZ (eq. (11)) is ",
                     factored ? "numerically singular (smallest Cholesky pivot^2 "
                              : "not positive "
                                "definite (Cholesky factorisation failed",
                     factored ? cat(lmin * lmin, " <= n*eps*max H_ii = ", Scalar(n) * eps * hmax)
                              : std::string(),
                     "): ", hint));
}

/// Factors H = L L' and checks it as check_condensed_hessian does; returns L (lower triangle).
template <typename Scalar>
MatrixX<Scalar> checked_condensed_factor(const MatrixX<Scalar>& H, const char* who,
                                         const char* hint = nullptr) {
  MatrixX<Scalar> L = H;
  const bool ok = cholesky_in_place(L);
  if (hint)
    check_condensed_hessian(ok, L, H, who, hint);
  else
    check_condensed_hessian(ok, L, H, who);
  L.template triangularView<Eigen::StrictlyUpper>().setZero();
  return L;
}
}  // namespace detail

/// \brief Unconstrained receding-horizon MPC: minimises the cost (10)/(34)
/// J = ½ (r_p − Y)' Q (r_p − Y) + ½ U' R U with Y = W x + Z U.
///
/// At construction: W, Z (eq. (9), control horizon Nu per SPP10), the Hessian
/// H = R + Z'QZ and its Cholesky factor (once), the gain K_U = H⁻¹Z'Q by triangular solves (never
/// an explicit inverse), K_r (its first m rows) and K_x = K_r W. Each control step is then two
/// matrix–vector products and allocates nothing.
/// \tparam N, M, P state, input and output counts (or Dynamic), as in DiscreteModel.
template <typename Scalar = double, int N = Dynamic, int M = Dynamic, int P = Dynamic>
class UnconstrainedMpc {
 public:
  using Model = DiscreteModel<Scalar, N, M, P>;     ///< the plant model type
  using StateVector = typename Model::StateVector;  ///< x, n entries
  using InputVector = typename Model::InputVector;  ///< u, m entries
  using Vector = VectorX<Scalar>;                   ///< run-time sized vector (U, r_p)
  using Matrix = MatrixX<Scalar>;                   ///< run-time sized matrix (Z, H, gains)

  /// Builds the gains of eqs. (11)–(12) / (35)–(36); throws std::invalid_argument on a bad size,
  /// Q not ⪰ 0, R not ≻ 0 or Nu outside 1..Np.
  /// \param model discrete plant (Φ, Γ, C)
  /// \param Np prediction horizon, ≥ 1
  /// \param Nu control horizon, 1 ≤ Nu ≤ Np (inputs after step Nu repeat u[k+Nu−1], SPP10)
  /// \param Q output weight: p x p (expanded to I_Np ⊗ Q) or (Np p)-square; symmetric ⪰ 0
  /// \param R input weight: m x m (expanded to I_Nu ⊗ R) or (Nu m)-square; symmetric ≻ 0
  template <typename DQ, typename DR>
  UnconstrainedMpc(const Model& model, Index Np, Index Nu, const Eigen::MatrixBase<DQ>& Q,
                   const Eigen::MatrixBase<DR>& R)
      : UnconstrainedMpc(model, Np, Nu, detail::dynamic_copy(Q), detail::dynamic_copy(R),
                         Weights{}) {}

  /// Nu = Np (eqs. (11)–(12)).
  template <typename DQ, typename DR>
  UnconstrainedMpc(const Model& model, Index Np, const Eigen::MatrixBase<DQ>& Q,
                   const Eigen::MatrixBase<DR>& R)
      : UnconstrainedMpc(model, Np, Np, Q, R) {}

  const Model& model() const { return model_; }                      ///< the plant model
  const Prediction<Scalar, N>& prediction() const { return pred_; }  ///< W, Z, Np, Nu (eq. (9))
  Index Np() const { return pred_.Np; }                              ///< prediction horizon
  Index Nu() const { return pred_.Nu; }                              ///< control horizon
  const Eigen::Matrix<Scalar, Dynamic, N>& W() const { return pred_.W; }  ///< eq. (9)
  const Matrix& Z() const { return pred_.Z; }                             ///< eq. (9)
  const Matrix& Q() const { return Qp_; }                                 ///< stacked output weight
  const Matrix& R() const { return Ru_; }                                 ///< stacked input weight
  const Matrix& H() const { return H_; }                                  ///< R + Z'QZ
  const Matrix& H_factor() const { return L_; }  ///< L of the Cholesky factorisation H = L L'
  const Matrix& K_U() const { return K_U_; }     ///< H⁻¹ Z'Q (U* = K_U (r_p − W x))
  const Eigen::Matrix<Scalar, M, Dynamic>& K_r() const { return K_r_; }  ///< eq. (12)
  const Eigen::Matrix<Scalar, M, N>& K_x() const { return K_x_; }        ///< eq. (12)
  /// K_r (1_Np ⊗ I_p): the reference gain for a constant target r (r_p = 1 ⊗ r).
  const Eigen::Matrix<Scalar, M, P>& K_r_target() const { return K_r_target_; }

  /// \brief U* of eq. (11)/(35) for state x and reference `r` (p: constant target, or Np·p:
  /// preview r_p), written into U (size Nu·m). Allocation-free.
  /// \return false, leaving U unchanged, if x is not n x 1, r is neither p x 1 nor Np·p x 1, U is
  /// not Nu·m, or x or r has a NaN/Inf entry
  template <typename DX, typename DRef>
  bool optimal_sequence(const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DRef>& r,
                        Eigen::Ref<Vector> U) {
    if (!valid_step_input(x, r) || U.size() != K_U_.rows()) return false;
    stack_reference(r);
    e_.noalias() -= pred_.W * x;  // r_p − W x
    U.noalias() = K_U_ * e_;
    return true;
  }

  /// \brief u[k] = K_r r_p − K_x x[k], eq. (12)/(36); `r` is a constant target (size p) or a
  /// preview r_p (size Np·p). Allocation-free; the status a control loop checks.
  /// \return false, leaving u unchanged, if x is not n x 1, r is neither p x 1 nor Np·p x 1, u
  /// is not m x 1, or x or r has a NaN/Inf entry (keep the previous input, or use Controller,
  /// whose fallback policy decides)
  template <typename DX, typename DRef>
  bool control(const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DRef>& r,
               Eigen::Ref<InputVector> u) const {
    if (!valid_step_input(x, r) || u.size() != model_.inputs()) return false;
    if (r.rows() == model_.outputs())
      u.noalias() = K_r_target_ * r;
    else
      u.noalias() = K_r_ * r;
    u.noalias() -= K_x_ * x;
    return true;
  }

  /// u[k] of eq. (12) by value (allocates the result for dynamic sizes).
  /// \throws std::invalid_argument naming x or r if it has the wrong size or a NaN/Inf entry
  template <typename DX, typename DRef>
  InputVector control(const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DRef>& r) const {
    InputVector u(model_.inputs());
    if (!control(x, r, Eigen::Ref<InputVector>(u))) throw_bad_step_input(x, r);
    return u;
  }

  /// The unconstrained closed loop x[k+1] = (Φ − Γ K_x) x[k] + Γ K_r r_p: eigenvalues and
  /// spectral radius of Φ − Γ K_x.
  StabilityReport<Scalar, N> stability() const {
    return stability_report(model_.Phi() - model_.Gamma() * K_x_);
  }

 private:
  struct Weights {};  // selects the constructor below: one instantiation whatever Q's, R's types
  UnconstrainedMpc(const Model& model, Index Np, Index Nu, const Matrix& Q, const Matrix& R,
                   Weights)
      : model_(model), pred_(predict_outputs(model, Np, Nu)) {
    const Index m = model.inputs(), p = model.outputs();
    Qp_ = output_weight(Q, p, Np);
    Ru_ = input_weight(R, m, Nu);
    const Matrix ZtQ = detail::multiply<Scalar>(pred_.Z.transpose(), Qp_);
    H_ = Ru_ + detail::multiply<Scalar>(ZtQ, pred_.Z);  // eq. (11): R + Z'QZ
    L_ = detail::checked_condensed_factor<Scalar>(H_, "UnconstrainedMpc");
    K_U_ = ZtQ;  // H⁻¹ Z'Q by two triangular solves with the Cholesky factor
    detail::solve_lower_in_place<Scalar>(L_, K_U_);
    detail::solve_lower_transpose_in_place<Scalar>(L_, K_U_);
    K_r_ = K_U_.topRows(m);                                                      // eq. (12)
    K_x_ = detail::multiply<Scalar>(K_U_.topRows(m), MatrixX<Scalar>(pred_.W));  // K_x = K_r W
    K_r_target_ = Eigen::Matrix<Scalar, M, P>::Zero(m, p);
    for (Index i = 0; i < Np; ++i) K_r_target_ += K_r_.middleCols(i * p, p);  // K_r (1 ⊗ I_p)
    e_.resize(Np * p);
  }

  // The message for a rejected x or r (formatted only on this failure path).
  template <typename DX, typename DRef>
  void throw_bad_step_input(const Eigen::MatrixBase<DX>& x,
                            const Eigen::MatrixBase<DRef>& r) const {
    const Index p = model_.outputs();
    detail::check_size(x, model_.states(), 1, "UnconstrainedMpc::control: x");
    detail::check_finite(x, "UnconstrainedMpc::control: x");
    if (!(r.cols() == 1 && (r.rows() == p || r.rows() == pred_.Np * p)))
      detail::require(false, detail::cat("UnconstrainedMpc::control: r: wrong size: expected ", p,
                                         "x1 (target) or ", pred_.Np * p, "x1 (preview r_p), got ",
                                         r.rows(), "x", r.cols()));
    detail::check_finite(r, "UnconstrainedMpc::control: r");
    detail::require(false, "UnconstrainedMpc::control: x, r: rejected");
  }

  // Sizes and finiteness of one step's x and r (allocation-free reductions).
  template <typename DX, typename DRef>
  bool valid_step_input(const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DRef>& r) const {
    const Index p = model_.outputs();
    if (x.rows() != model_.states() || x.cols() != 1 || r.cols() != 1) return false;
    if (r.rows() != p && r.rows() != pred_.Np * p) return false;
    return detail::all_finite(x) && detail::all_finite(r);
  }

  template <typename DRef>
  void stack_reference(const Eigen::MatrixBase<DRef>& r) {
    const Index p = model_.outputs();
    if (r.size() == p)
      for (Index i = 0; i < pred_.Np; ++i) e_.segment(i * p, p) = r;
    else
      e_ = r;
  }

  Model model_;
  Prediction<Scalar, N> pred_;
  Matrix Qp_, Ru_, H_, K_U_;
  Matrix L_;  // Cholesky factor of H (lower triangular)
  Eigen::Matrix<Scalar, M, Dynamic> K_r_;
  Eigen::Matrix<Scalar, M, N> K_x_;
  Eigen::Matrix<Scalar, M, P> K_r_target_;
  Vector e_;
};

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(void detail::weighted_transpose_into<double>(const MatrixX<double>&, const MatrixX<double>&, Index, MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(void detail::stacked_weight_into<double>(const MatrixX<double>&, Index, MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(void detail::check_condensed_hessian<double>(bool, const MatrixX<double>&, const MatrixX<double>&, const char*, const char*))
DMPC_EXTERN_TEMPLATE(MatrixX<double> detail::checked_condensed_factor<double>(const MatrixX<double>&, const char*, const char*))
// clang-format on

}  // namespace dmpc
