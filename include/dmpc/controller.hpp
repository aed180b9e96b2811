#pragma once
/// \file
/// \brief The receding-horizon controller (the seed's Algorithm 1): prediction, weights,
/// constraints and a QP solver meet here. Each step(x[k], r) updates only f and b, solves, and
/// applies the first block of U.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

#include "dmpc/constraints.hpp"
#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/detail/posed_qp.hpp"
#include "dmpc/gains.hpp"
#include "dmpc/model.hpp"
#include "dmpc/prediction.hpp"
#include "dmpc/qp/qp.hpp"
#include "dmpc/types.hpp"
#include "dmpc/weights.hpp"

namespace dmpc {

namespace detail {
/// Whether a solver's iterate is worth applying when its budget runs out (`max_iterations`):
/// true for the seed's first-order iteration (a fixed budget is how the seed uses it), false for
/// the exact active-set solver (its iterate is then not primal feasible: use the fallback).
template <typename Solver>
struct usable_at_budget : std::false_type {};
template <typename Scalar>
struct usable_at_budget<LagrangianSolver<Scalar>> : std::true_type {};
/// Whether a solver's budget iterate has diverged (its relative KKT residual is at least as large
/// as the data: the iterate means nothing). Only the seed's iteration, with step sizes too
/// large for its problem, does that; the controller then applies the fallback instead.
template <typename Solver>
bool diverged(const Solver&) {
  return false;
}
template <typename Scalar>
bool diverged(const LagrangianSolver<Scalar>& s) {
  return !(s.kkt_residual() < Scalar(1));
}
/// GPAD's last iterate at its budget is an approximate, not certified, solution: a first-order
/// method with a fixed budget is used that way (its iteration bound says how large to make it).
template <typename Scalar>
struct usable_at_budget<DualGradientSolver<Scalar>> : std::true_type {};

/// Heap bytes held by an Eigen matrix or vector: its coefficients if it has a dynamic size,
/// 0 for fixed sizes (stored inside the object).
template <typename D>
std::size_t bytes_of(const Eigen::DenseBase<D>& m) {
  if (D::SizeAtCompileTime != Eigen::Dynamic) return 0;
  return static_cast<std::size_t>(m.size()) * sizeof(typename D::Scalar);
}
}  // namespace detail

/// \brief What Controller::step applies when the QP gives no usable solution: the hard problem
/// is infeasible, x or r is not finite, or the exact solver ran out of iterations.
///
/// Whatever the policy, the input applied is then clipped to the first-step input-rate limits
/// (relative to u[k−1]) and to the first-step input-magnitude limits of the constraint builder
/// (magnitude wins where the two conflict), so the fallback never commands an input the
/// constraints forbid outright and never contains NaN.
enum class FallbackPolicy {
  shifted_plan,  ///< the previous plan shifted one step (Δu = 0 / last input repeated beyond it)
  hold_input,    ///< u[k] = u[k−1]: hold the input applied at the previous step
  zero_input     ///< u[k] = 0 (a plant whose safe state is "actuators off")
};

/// Lower-case name of a fallback policy, for logs.
inline const char* to_string(FallbackPolicy p) {
  switch (p) {
    case FallbackPolicy::shifted_plan:
      return "shifted_plan";
    case FallbackPolicy::hold_input:
      return "hold_input";
    case FallbackPolicy::zero_input:
      return "zero_input";
  }
  return "unknown";
}

/// \brief Constrained receding-horizon MPC on a DiscreteModel.
///
/// Solves at each step min ½ (r_p − Y)'Q(r_p − Y) + ½ U'RU + Σ (l1 ε + ½ l2 ε²) subject to the
/// stacked constraints A [U; ε] ≤ b0 + B_x x + B_u u[k−1], A_eq [U; ε] = b_eq0 + B_eq_x x,
/// with Y = W x + Z U (eq. (8)). Built once: W, Z, H = R + Z'QZ (with the slack block),
/// F_x = Z'QW, F_r = −Z'Q, the constraint matrices and the solver (which factors H). A step:
/// f = F_x x + F_r r_p, b and b_eq by matrix–vector products, one solve — no allocation.
///
/// With DecisionVariable::increment (the augmented Δu model of Example 4) U holds Δu and the
/// controller applies u[k] = u[k−1] + Δu[k]; `input()` is always the input to apply.
///
/// If the solver reports `infeasible` or `invalid_input` (non-finite x or r), or the exact
/// solver runs out of iterations, the controller applies the fallback of its FallbackPolicy
/// (default: the previous plan shifted by one step, Δu = 0 beyond it), clipped to the first-step
/// input and rate limits, reports the status and sets `used_fallback()`. The seed's iteration at
/// its budget (`max_iterations`) is applied as the seed does, unless it has diverged (relative
/// KKT residual ≥ 1, step sizes too large): then the fallback is applied.
/// \tparam Solver DualActiveSetSolver (exact, default), LagrangianSolver (the seed's iteration)
/// or DualGradientSolver (accelerated dual gradient projection, certified iteration bound)
template <typename Scalar = double, int N = Dynamic, int M = Dynamic, int P = Dynamic,
          typename Solver = DualActiveSetSolver<Scalar>>
class Controller {
 public:
  using Model = DiscreteModel<Scalar, N, M, P>;        ///< the prediction model's type
  using Builder = ConstraintBuilder<Scalar, N, M, P>;  ///< what the controller is built from
  using StateVector = typename Model::StateVector;     ///< x[k], size n
  using InputVector = typename Model::InputVector;     ///< u[k], size m
  using Vector = VectorX<Scalar>;                      ///< dynamic-size vector
  using Matrix = MatrixX<Scalar>;                      ///< dynamic-size matrix
  using SolverSettings = typename Solver::Settings;    ///< the QP solver's settings

  /// \param constraints the model, horizons, decision variable and constraints
  /// \param Q output weight (p x p or stacked), symmetric ⪰ 0; \param R input weight, ≻ 0
  /// \param settings the QP solver's settings (iteration budget, tolerances, warm start)
  /// \throws std::invalid_argument naming the argument on wrong sizes, non-finite entries,
  /// Q not symmetric ⪰ 0, R not ≻ 0, invalid solver settings, or linearly dependent equality
  /// rows (e.g. terminal_state() with Nu·m < n: every step would be infeasible)
  template <typename DQ, typename DR>
  Controller(const Builder& constraints, const Eigen::MatrixBase<DQ>& Q,
             const Eigen::MatrixBase<DR>& R, const SolverSettings& settings = SolverSettings())
      : Controller(constraints, detail::dynamic_copy(Q), detail::dynamic_copy(R), settings,
                   Weights{}) {}

 private:
  template <typename, typename>
  friend class TrackingMpc;
  // Selects the constructor below (one instantiation whatever Q's, R's types). TrackingMpc,
  // whose R weighs Δu and may be zero, asks for R ⪰ 0 and its own hint when H is singular, and
  // for its scale factors (TrackingDesign::scale_factors): the QP is then posed in ũ = u / s_u
  // (columns of H, A, A_eq and f scaled by s_u) with each row of an input or rate limit divided
  // by its channel's s_u and each row of group g by group_scale[g] of its channel (empty: 1).
  struct Weights {
    bool semidefinite_R = false;
    const char* hint = nullptr;
    Vector input_scale;               // m entries > 0, or empty: no scaling
    std::vector<Vector> group_scale;  // per limit declaration: its channels' scales, or empty
  };
  Controller(const Builder& constraints, const Matrix& Q, const Matrix& R,
             const SolverSettings& settings, Weights w)
      : model_(constraints.model()),
        decision_(constraints.decision()),
        pred_(predict_outputs(constraints.model(), constraints.Np(), constraints.Nu())),
        Q_(checked_weight(Q, model_.outputs(), constraints.Np(), "Q", false)),
        R_(checked_weight(R, model_.inputs(), constraints.Nu(), "R", !w.semidefinite_R)),
        cost_(checked(condensed_cost(pred_, Q_, R_, model_.inputs()), w.hint)),
        cons_(constraints.build()),
        scale_(detail::qp_scaling(w.input_scale, w.group_scale, cons_, constraints.model().inputs(),
                                  constraints.Nu())),
        solver_(detail::posed(qp_hessian(), scale_.col, scale_.col),
                detail::posed(cons_.A, scale_.row, scale_.col),
                detail::posed(cons_.A_eq, Vector(), scale_.col), settings) {
    const Index m = model_.inputs(), p = model_.outputs(), Np = pred_.Np;
    F_r_target_ = Matrix::Zero(cost_.F_r.rows(), p);
    for (Index i = 0; i < Np; ++i) F_r_target_ += cost_.F_r.middleCols(i * p, p);
    f_ = Vector::Zero(cons_.variables());
    f_.tail(cons_.slacks()) = cons_.slack_l1;
    b_.resize(cons_.A.rows());
    beq_.resize(cons_.A_eq.rows());
    U_ = Vector::Zero(cons_.decision_size);
    plan_ = Vector::Zero(cons_.decision_size);
    slack_ = Vector::Zero(cons_.slacks());
    Y_ = Vector::Zero(Np * p);
    x_last_ = StateVector::Zero(model_.states());
    xk_ = StateVector::Zero(model_.states());
    rk_ = Vector::Zero(Np * p);
    u_ = InputVector::Zero(m);
    du_ = InputVector::Zero(m);
    u_prev_ = InputVector::Zero(m);
    active_ = Eigen::Matrix<int, Dynamic, 1>::Zero(cons_.A.rows());
    first_step_limits(m);
    check_equalities();
    used_.refresh(cost_, cons_);
    semidefinite_R_ = w.semidefinite_R;
    if constexpr (std::is_same_v<Solver, DualActiveSetSolver<Scalar>>) {  // update_weights()
      ws_Q_.resize(p, p);
      ws_Qc_.resize(p, p);
      ws_R_.resize(m, m);
      ws_Rc_.resize(m, m);
      ws_ZtQ_.resize(cons_.decision_size, p);
      ws_H_.resize(cons_.variables(), cons_.variables());
      if (scale_.on()) ws_Hs_.resize(cons_.variables(), cons_.variables());
    }
    if (scale_.on()) {
      f_s_ = Vector::Zero(cons_.variables());
      b_s_ = Vector::Zero(cons_.A.rows());
    }
  }

 public:
  /// \brief One receding-horizon step: solve for x[k] and reference `r` (size p: constant target,
  /// or Np·p: preview r_p) and return the status. `input()` is then u[k]. Never throws, never
  /// allocates.
  template <typename DX, typename DRef>
  QpStatus step(const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DRef>& r) {
    const Index m = model_.inputs(), nU = cons_.decision_size;
    const bool ok_size = x.size() == model_.states() &&
                         (r.size() == model_.outputs() || r.size() == pred_.Np * model_.outputs());
    if (!ok_size || !detail::all_finite(x) || !detail::all_finite(r))
      return fallback(QpStatus::invalid_input);
    // The data of the QP through the raw kernels (plain loops at small sizes, P1): x and r are
    // copied once so that any expression type is read as contiguous storage.
    const Index nr = r.size();
    xk_ = x;
    rk_.head(nr) = r;
    // f = Z'Q W x − Z'Q r_p (§1): F_x x + F_r r_p, or the target's summed columns of F_r.
    detail::gemv(nU, used_.F_x, cost_.F_x.data(), cost_.F_x.rows(), xk_.data(), f_.data(),
                 Scalar(1), false);
    const Matrix& Fr = nr == model_.outputs() ? F_r_target_ : cost_.F_r;
    detail::gemv(nU, nr, Fr.data(), Fr.rows(), rk_.data(), f_.data(), Scalar(1), true);
    return solve_formed(nU, m);
  }

 private:
  // The rest of a step once x[k] is in xk_ and f in f_: b and b_eq, the solve, the first block.
  QpStatus solve_formed(Index nU, Index m) {
    if (!detail::all_finite(f_.head(nU))) return fallback(QpStatus::invalid_input);  // overflowed
    // b = b0 + B_x x + B_u u[k−1], b_eq = b_eq0 + B_eq_x x.
    cons_.rhs_into(xk_.data(), u_prev_.data(), b_.data(), used_.B_x, used_.B_u);
    if (beq_.size() > 0) cons_.eq_rhs_into(xk_.data(), beq_.data(), used_.B_eq_x);
    if (!rhs_meaningful()) return fallback(QpStatus::invalid_input);
    if (scale_.on()) {  // the posed QP in ũ = u / s_u, scaled rows (Weights)
      f_s_ = f_.cwiseProduct(scale_.col);
      b_s_ = b_.cwiseProduct(scale_.row);
      status_ = solver_.solve(f_s_, b_s_, beq_);
    } else {
      status_ = solver_.solve(f_, b_, beq_);
    }
    const bool usable = status_ == QpStatus::optimal ||
                        (status_ == QpStatus::max_iterations &&
                         detail::usable_at_budget<Solver>::value && !detail::diverged(solver_));
    if (!usable || !detail::all_finite(solver_.solution()))
      return fallback(status_ == QpStatus::optimal ? QpStatus::invalid_input : status_);
    if (scale_.on())
      U_ = solver_.solution().head(nU).cwiseProduct(scale_.col.head(nU));
    else
      U_ = solver_.solution().head(nU);
    slack_ = solver_.solution().tail(cons_.slacks());
    const auto& mu = solver_.multipliers();
    for (Index i = 0; i < active_.size(); ++i) active_(i) = mu(i) > Scalar(0) ? 1 : 0;
    x_last_ = xk_;  // predicted_outputs() computes Y from it when asked
    Y_valid_ = false;
    plan_ = U_;
    apply_first_block(m);
    return status_;
  }
  // TrackingMpc's step when its layer is one affine map (see TrackingMpc::fused_maps): f =
  // G_z z + G_r r formed from precomputed maps instead of F_x z + F_r (r; u_s; 0; x_s), then as
  // step(). z has the model's size and r p entries, both finite (checked by the caller).
  QpStatus step_fused(const Vector& z, const Scalar* r, const Matrix& Gz, const Matrix& Gr) {
    const Index nU = cons_.decision_size;
    xk_ = z;
    detail::gemv(nU, Gz.cols(), Gz.data(), Gz.rows(), xk_.data(), f_.data(), Scalar(1), false);
    detail::gemv(nU, Gr.cols(), Gr.data(), Gr.rows(), r, f_.data(), Scalar(1), true);
    return solve_formed(nU, model_.inputs());
  }
  // As above with f formed by TrackingMpc (nU entries at f; TrackingMpc::gain_maps).
  QpStatus step_fused(const Vector& z, const Scalar* f) {
    const Index nU = cons_.decision_size;
    for (Index i = 0; i < z.size(); ++i) xk_(i) = z(i);
    for (Index i = 0; i < nU; ++i) f_(i) = f[i];
    return solve_formed(nU, model_.inputs());
  }

 public:
  /// Input to apply at step k (u[k] = u[k−1] + Δu[k] in increment mode).
  const InputVector& input() const { return u_; }
  /// Δu[k] = first block of U in increment mode, u[k] − u[k−1] otherwise.
  const InputVector& increment() const { return du_; }
  /// The optimal sequence U (or ΔU) of the last step, size Nu·m.
  const Vector& sequence() const { return U_; }
  /// Predicted outputs Y = W x + Z U of the last step, eq. (8).
  /// Computed on the first call after a step (a step does not pay for it); allocation-free.
  const Vector& predicted_outputs() const {
    if (!Y_valid_) {
      const Index rows = pred_.W.rows();  // the raw kernels: see step()
      detail::gemv(rows, pred_.W.cols(), pred_.W.data(), rows, x_last_.data(), Y_.data(), Scalar(1),
                   false);
      detail::gemv(rows, U_.size(), pred_.Z.data(), rows, U_.data(), Y_.data(), Scalar(1), true);
      Y_valid_ = true;
    }
    return Y_;
  }
  /// Slack values ε of the soft constraints (one per soft declaration).
  const Vector& slacks() const { return slack_; }
  /// 1 where the inequality row is active (positive multiplier) at the last solution.
  const Eigen::Matrix<int, Dynamic, 1>& active_constraints() const { return active_; }
  /// Number of active inequality rows at the last solution.
  Index num_active() const { return active_.sum(); }
  /// Status of the last step.
  QpStatus status() const { return status_; }
  /// \brief Largest |b_i| a step accepts in the constraint rows b = b0 + B_x x + B_u u[k−1]:
  /// (1e-6/ε) · L, with L the largest finite constant term |b0_i| (the limits). Beyond it the
  /// rounding of b (ε |b_i|) exceeds 1e-6 of the limits, so the QP can no longer resolve them —
  /// the state (or u[k−1]) is too large for the problem's scale and the prediction meaningless:
  /// step() then reports `invalid_input` and applies the fallback, as for a non-finite x.
  /// ≈ 4.5e9 L in double; +∞ when every limit is 0 (the rows are then homogeneous: only overflow,
  /// a non-finite b or b_eq, is rejected).
  Scalar rhs_limit() const { return b_limit_; }
  /// Whether the last step applied the fallback plan instead of a solution.
  bool used_fallback() const { return fallback_; }
  /// Solver iterations of the last step.
  int iterations() const { return solver_.iterations(); }
  /// Selects what step() applies when the QP has no usable solution (see FallbackPolicy).
  void set_fallback_policy(FallbackPolicy policy) { policy_ = policy; }
  /// The fallback policy in use (FallbackPolicy::shifted_plan unless set).
  FallbackPolicy fallback_policy() const { return policy_; }
  /// First-step input limits the fallback clips to, per channel (±∞ where none was declared).
  const InputVector& fallback_input_min() const { return u_lo_; }
  /// Upper counterpart of fallback_input_min().
  const InputVector& fallback_input_max() const { return u_hi_; }
  /// First-step input-rate limits the fallback clips Δu to, per channel (±∞ where none).
  const InputVector& fallback_rate_min() const { return du_lo_; }
  /// Upper counterpart of fallback_rate_min().
  const InputVector& fallback_rate_max() const { return du_hi_; }

  /// \brief Changes the limits of declaration `group` (0-based order of the ConstraintBuilder
  /// calls that declare limits: input, input-rate, output, auxiliary, state, linear) online, as
  /// MATLAB's mpcmove does with OutputMin/OutputMax: takes effect at the next step().
  ///
  /// `lo` and `hi` take the declaration's forms: size 1 (every channel and step), its channel
  /// count, or channels × steps (step-major). Only rows that exist can change: a side declared
  /// ±∞ has no row, and setting a side to ±∞ disables its rows until a finite value returns.
  /// Allocation-free and never throws: returns false, changing nothing, for an unknown group,
  /// a wrong size, NaN, lo > hi, lo = +∞ or hi = −∞.
  template <typename DL, typename DH>
  bool update_limits(Index group, const Eigen::MatrixBase<DL>& lo,
                     const Eigen::MatrixBase<DH>& hi) {
    if (group < 0 || group >= Index(cons_.group_channels.size())) return false;
    const Index q = cons_.group_channels[std::size_t(group)];
    const Index ns = cons_.group_steps[std::size_t(group)];
    auto fits = [&](Index size) { return size == 1 || size == q || size == q * ns; };
    if (!fits(lo.size()) || !fits(hi.size())) return false;
    auto at = [&](const auto& v, Index step, Index channel) {
      return v.size() == 1 ? v(0) : v.size() == q ? v(channel) : v(step * q + channel);
    };
    for (Index j = 0; j < ns; ++j)
      for (Index c = 0; c < q; ++c) {
        const Scalar l = at(lo, j, c), h = at(hi, j, c);
        if (std::isnan(l) || std::isnan(h) || l > h) return false;
        // A lower limit of +∞ or an upper limit of −∞ admits no point (the builder rejects it).
        if (l == std::numeric_limits<Scalar>::infinity() ||
            h == -std::numeric_limits<Scalar>::infinity())
          return false;
      }
    for (std::size_t i = 0; i < cons_.rows.size(); ++i) {
      const ConstraintRow& r = cons_.rows[i];
      if (r.kind == ConstraintKind::slack || r.group != group) continue;
      cons_.b0(Index(i)) = r.upper ? at(hi, r.step, r.channel) : -at(lo, r.step, r.channel);
    }
    first_step_limits(model_.inputs());
    return true;
  }

  /// \brief Changes the weights online (MATLAB's mpcmoveopt weights): Q (p x p) on the outputs
  /// and R (m x m) on U, each the same for every step (Q_p = I ⊗ Q, R_u = I ⊗ R). Rebuilds
  /// H = R_u + Z'Q_pZ, F_x, F_r and the solver's factorisation; takes effect at the next
  /// step(). Allocation-free, never throws; false (nothing changed) on a wrong size, a non-finite
  /// or non-symmetric entry, Q not ⪰ 0, R not ≻ 0, or H not positive definite.
  /// Needs the exact solver (DualActiveSetSolver); the first-order solvers' step sizes depend on
  /// H and are the caller's to re-tune (build a new Controller).
  template <typename DQ, typename DR>
  bool update_weights(const Eigen::MatrixBase<DQ>& Q, const Eigen::MatrixBase<DR>& R) {
    static_assert(std::is_same_v<Solver, DualActiveSetSolver<Scalar>>,
                  "Controller::update_weights needs the exact solver (DualActiveSetSolver)");
    const Index m = model_.inputs(), p = model_.outputs(), Np = pred_.Np, Nu = pred_.Nu;
    const Index nU = cons_.decision_size, ns = cons_.slacks();
    if (Q.rows() != p || Q.cols() != p || R.rows() != m || R.cols() != m) return false;
    if (!detail::all_finite(Q) || !detail::all_finite(R)) return false;
    ws_Q_ = Q;
    ws_R_ = R;
    if (!weight_ok(ws_Q_, ws_Qc_, false) || !weight_ok(ws_R_, ws_Rc_, !semidefinite_R_))
      return false;
    // H = R_u + Σ_j Z_j' Q Z_j over the Np row blocks Z_j of Z (lazy products: no allocation).
    ws_H_.setZero();
    auto Huu = ws_H_.topLeftCorner(nU, nU);
    for (Index j = 0; j < Nu; ++j) Huu.block(j * m, j * m, m, m) = ws_R_;
    for (Index j = 0; j < Np; ++j) {
      const auto Zj = pred_.Z.middleRows(j * p, p);
      ws_ZtQ_.noalias() = Zj.transpose().lazyProduct(ws_Q_);
      Huu.noalias() += ws_ZtQ_.lazyProduct(Zj);
    }
    ws_H_.bottomRightCorner(ns, ns) = cons_.slack_l2.asDiagonal();
    if (scale_.on()) {
      ws_Hs_ = scale_.col.asDiagonal() * ws_H_ * scale_.col.asDiagonal();
      if (!solver_.update_hessian(ws_Hs_)) return false;
    } else if (!solver_.update_hessian(ws_H_)) {
      return false;
    }
    // Accepted: the weights (kept per step, or stacked if they were given so), H,
    // F_r = −Z'Q_p, F_x = Z'Q_p W = −F_r W and the target form of F_r.
    detail::stacked_weight_into<Scalar>(ws_Q_, p, Q_);
    detail::stacked_weight_into<Scalar>(ws_R_, m, R_);
    cost_.H = Huu;
    detail::weighted_transpose_into<Scalar>(pred_.Z, ws_Q_, p, cost_.F_r);
    cost_.F_r = -cost_.F_r;
    cost_.F_x.noalias() = cost_.F_r.lazyProduct(pred_.W);
    cost_.F_x = -cost_.F_x;
    F_r_target_.setZero();
    for (Index i = 0; i < Np; ++i) F_r_target_ += cost_.F_r.middleCols(i * p, p);
    used_.refresh(cost_, cons_);
    return true;
  }

  /// \brief Allocates the workspaces update_model() needs (about one more copy of W, Z, A,
  /// B_x, H, F_x and F_r): a set-up call, so that update_model() itself never allocates.
  void enable_model_updates() {
    static_assert(std::is_same_v<Solver, DualActiveSetSolver<Scalar>>,
                  "Controller::update_model needs the exact solver (DualActiveSetSolver)");
    const Index n = model_.states(), m = model_.inputs(), Np = pred_.Np;
    Index qmax = model_.outputs();
    for (const auto& c : cons_.group_maps) qmax = std::max(qmax, c.rows());
    for (const auto& e : cons_.eq_blocks) qmax = std::max(qmax, e.map.rows());
    mu_W_.resize(pred_.W.rows(), pred_.W.cols());
    mu_Z_.resize(pred_.Z.rows(), pred_.Z.cols());
    mu_Wg_.resize(Np * qmax, n);
    mu_Zg_.resize(Np * qmax, pred_.Z.cols());
    mu_cPhi_.resize(qmax, n);
    mu_cPhi2_.resize(qmax, n);
    mu_markov_.resize(Np * qmax, m);
    mu_A_.resize(cons_.A.rows(), cons_.A.cols());
    mu_Bx_.resize(cons_.B_x.rows(), cons_.B_x.cols());
    mu_Aeq_.resize(cons_.A_eq.rows(), cons_.A_eq.cols());
    mu_Beqx_.resize(cons_.B_eq_x.rows(), cons_.B_eq_x.cols());
    mu_Hc_.resize(cost_.H.rows(), cost_.H.cols());
    mu_Fr_.resize(cost_.F_r.rows(), cost_.F_r.cols());
    mu_Fx_.resize(cost_.F_x.rows(), cost_.F_x.cols());
    mu_Phi_.resize(n, n);
    mu_Gamma_.resize(n, m);
    mu_C_.resize(model_.outputs(), n);
    if (scale_.on()) {
      mu_As_.resize(cons_.A.rows(), cons_.A.cols());
      mu_Aeqs_.resize(cons_.A_eq.rows(), cons_.A_eq.cols());
    }
  }

  /// \brief Replaces the prediction model online (LTV or adaptive MPC, a re-linearised plant):
  /// new Φ, Γ, C of the same sizes. Rebuilds W, Z (eq. (9)), the model-dependent stacked rows
  /// (output, auxiliary and state limits, state equalities), H = R + Z'QZ, F_x, F_r and the
  /// solver's factorisation; takes effect at the next step(). Needs enable_model_updates()
  /// first; then allocation-free and never throws. Returns false, changing nothing, if the
  /// workspaces are missing, a size or entry is bad, H is not positive definite, or the new
  /// rows change the stacked structure the solver compressed (a row that was a copy of another
  /// no longer is, or a Markov parameter that was exactly zero becomes nonzero: build a new
  /// Controller then).
  template <typename DPhi, typename DGamma, typename DC>
  bool update_model(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
                    const Eigen::MatrixBase<DC>& C) {
    static_assert(std::is_same_v<Solver, DualActiveSetSolver<Scalar>>,
                  "Controller::update_model needs the exact solver (DualActiveSetSolver)");
    const Index n = model_.states(), m = model_.inputs(), p = model_.outputs();
    const Index Np = pred_.Np, Nu = pred_.Nu, nU = cons_.decision_size, ns = cons_.slacks();
    if (mu_Phi_.rows() != n) return false;  // enable_model_updates() not called
    if (Phi.rows() != n || Phi.cols() != n || Gamma.rows() != n || Gamma.cols() != m ||
        C.rows() != p || C.cols() != n)
      return false;
    if (!detail::all_finite(Phi) || !detail::all_finite(Gamma) || !detail::all_finite(C))
      return false;
    mu_Phi_ = Phi;
    mu_Gamma_ = Gamma;
    mu_C_ = C;
    auto predict = [&](const auto& map, auto W, auto Z) {
      const Index q = map.rows();
      detail::predict_map_into<Scalar>(mu_Phi_, mu_Gamma_, map, Np, Nu, W, Z, mu_cPhi_.topRows(q),
                                       mu_cPhi2_.topRows(q), mu_markov_.topRows(Np * q));
    };
    predict(mu_C_, Eigen::Ref<Matrix>(mu_W_), Eigen::Ref<Matrix>(mu_Z_));
    // The stacked rows: copies of the current ones, the model-dependent rows restacked.
    mu_A_ = cons_.A;
    mu_Bx_ = cons_.B_x;
    mu_Aeq_ = cons_.A_eq;
    mu_Beqx_ = cons_.B_eq_x;
    for (Index g = 0; g < Index(cons_.group_maps.size()); ++g) {
      const Matrix& stored = cons_.group_maps[std::size_t(g)];
      if (stored.size() == 0) continue;
      const bool uses_C = cons_.group_uses_C[std::size_t(g)] != 0;
      const Index q = uses_C ? p : stored.rows();
      if (uses_C)
        predict(mu_C_, mu_Wg_.topRows(Np * q), mu_Zg_.topRows(Np * q));
      else
        predict(stored, mu_Wg_.topRows(Np * q), mu_Zg_.topRows(Np * q));
      for (std::size_t i = 0; i < cons_.rows.size(); ++i) {
        const ConstraintRow& r = cons_.rows[i];
        if (r.group != g || r.kind == ConstraintKind::slack) continue;
        const Index k = r.step * q + r.channel;
        const Scalar sign = r.upper ? Scalar(1) : Scalar(-1);  // a'U ≤ b or −a'U ≤ −b
        mu_A_.row(Index(i)).head(nU) = sign * mu_Zg_.row(k);
        mu_Bx_.row(Index(i)) = -sign * mu_Wg_.row(k);
      }
    }
    for (const auto& e : cons_.eq_blocks) {
      const Index q = e.map.rows();
      predict(e.map, mu_Wg_.topRows(Np * q), mu_Zg_.topRows(Np * q));
      for (Index i = 0; i < q; ++i) {
        mu_Aeq_.row(e.first_row + i).head(nU) = mu_Zg_.row((e.step - 1) * q + i);
        mu_Beqx_.row(e.first_row + i) = -mu_Wg_.row((e.step - 1) * q + i);
      }
    }
    // H = R_u + Z'Q_pZ, F_r = −Z'Q_p, F_x = Z'Q_pW with the new W, Z (lazy: no allocation).
    detail::weighted_transpose_into<Scalar>(mu_Z_, Q_, p, mu_Fr_);  // Z'Q_p for now
    detail::stacked_weight_into<Scalar>(R_, m, mu_Hc_);
    mu_Hc_.noalias() += mu_Fr_.lazyProduct(mu_Z_);
    mu_Fx_.noalias() = mu_Fr_.lazyProduct(mu_W_);
    mu_Fr_ = -mu_Fr_;
    ws_H_.setZero();
    ws_H_.topLeftCorner(nU, nU) = mu_Hc_;
    ws_H_.bottomRightCorner(ns, ns) = cons_.slack_l2.asDiagonal();
    if (scale_.on()) {
      ws_Hs_ = scale_.col.asDiagonal() * ws_H_ * scale_.col.asDiagonal();
      mu_As_ = scale_.row.asDiagonal() * mu_A_ * scale_.col.asDiagonal();
      mu_Aeqs_ = mu_Aeq_ * scale_.col.asDiagonal();
      if (!solver_.update_problem(ws_Hs_, mu_As_, mu_Aeqs_)) return false;
    } else if (!solver_.update_problem(ws_H_, mu_A_, mu_Aeq_)) {
      return false;
    }
    predicted_outputs();  // Y of the last step, with the model it was solved with
    model_.assign(mu_Phi_, mu_Gamma_, mu_C_);
    pred_.W.swap(mu_W_);
    pred_.Z.swap(mu_Z_);
    cons_.A.swap(mu_A_);
    cons_.B_x.swap(mu_Bx_);
    cons_.A_eq.swap(mu_Aeq_);
    cons_.B_eq_x.swap(mu_Beqx_);
    cost_.H.swap(mu_Hc_);
    cost_.F_r.swap(mu_Fr_);
    cost_.F_x.swap(mu_Fx_);
    F_r_target_.setZero();
    for (Index i = 0; i < Np; ++i) F_r_target_ += cost_.F_r.middleCols(i * p, p);
    used_.refresh(cost_, cons_);
    return true;
  }

  /// update_limits() for the declaration named by `handle` (ConstraintBuilder::last_limits()).
  template <typename DL, typename DH>
  bool update_limits(LimitHandle handle, const Eigen::MatrixBase<DL>& lo,
                     const Eigen::MatrixBase<DH>& hi) {
    return update_limits(handle.group, lo, hi);
  }

  /// Bytes of heap memory the controller holds: its matrices, vectors and workspaces, plus the
  /// solver's (`solver().memory_bytes()`); excludes the constant-size object itself.
  std::size_t memory_bytes() const {
    using detail::bytes_of;
    std::size_t s = bytes_of(model_.Phi()) + bytes_of(model_.Gamma()) + bytes_of(model_.C());
    s += bytes_of(pred_.W) + bytes_of(pred_.Z) + bytes_of(Q_) + bytes_of(R_);
    s += bytes_of(cost_.H) + bytes_of(cost_.F_x) + bytes_of(cost_.F_r);
    s += bytes_of(cons_.A) + bytes_of(cons_.b0) + bytes_of(cons_.B_x) + bytes_of(cons_.B_u);
    s += bytes_of(cons_.A_eq) + bytes_of(cons_.b_eq0) + bytes_of(cons_.B_eq_x);
    s += bytes_of(cons_.slack_l1) + bytes_of(cons_.slack_l2);
    s += cons_.rows.capacity() * sizeof(ConstraintRow);
    s += bytes_of(F_r_target_) + bytes_of(f_) + bytes_of(b_) + bytes_of(beq_) + bytes_of(U_);
    s += bytes_of(plan_) + bytes_of(slack_) + bytes_of(Y_) + bytes_of(active_) + bytes_of(x_last_) +
         bytes_of(xk_) + bytes_of(rk_);
    s += bytes_of(u_) + bytes_of(du_) + bytes_of(u_prev_) + bytes_of(u_lo_) + bytes_of(u_hi_);
    s += bytes_of(du_lo_) + bytes_of(du_hi_);
    s += bytes_of(ws_Q_) + bytes_of(ws_Qc_) + bytes_of(ws_R_) + bytes_of(ws_Rc_);
    s += bytes_of(ws_ZtQ_) + bytes_of(ws_H_);
    s += bytes_of(mu_W_) + bytes_of(mu_Bx_) + bytes_of(mu_Beqx_) + bytes_of(mu_Fx_);
    s += bytes_of(mu_Z_) + bytes_of(mu_Wg_) + bytes_of(mu_Zg_) + bytes_of(mu_cPhi_);
    s += bytes_of(mu_cPhi2_) + bytes_of(mu_markov_) + bytes_of(mu_A_) + bytes_of(mu_Aeq_);
    s += bytes_of(mu_Hc_) + bytes_of(mu_Fr_) + bytes_of(mu_Phi_) + bytes_of(mu_Gamma_);
    s += bytes_of(mu_C_) + bytes_of(ws_Hs_) + bytes_of(mu_As_) + bytes_of(mu_Aeqs_);
    s += bytes_of(f_s_) + bytes_of(b_s_) + bytes_of(scale_.col) + bytes_of(scale_.row);
    return s + solver_.memory_bytes();
  }

  /// The solver (its multipliers, settings and diagnostics). It solves the posed QP: with a
  /// scaling (see posed_hessian()) its solution is [Ũ; ε], Ũ = U / s_u per step.
  const Solver& solver() const { return solver_; }
  /// Mutable access to the solver (e.g. to reset its warm start).
  Solver& solver() { return solver_; }

  /// Sets u[k−1] (the input applied before the first step; zero by default).
  /// \throws std::invalid_argument if u is not m x 1 or not finite
  template <typename DU>
  void set_previous_input(const Eigen::MatrixBase<DU>& u) {
    detail::check_size(u, model_.inputs(), 1, "Controller: set_previous_input: u");
    detail::check_finite(u, "Controller: set_previous_input: u");
    u_prev_ = u;
    u_ = u;
  }
  /// u[k−1] used by the next step's Δu / increment constraints.
  const InputVector& previous_input() const { return u_prev_; }

  /// The prediction model.
  const Model& model() const { return model_; }
  /// Whether U stacks inputs or increments.
  DecisionVariable decision() const { return decision_; }
  /// W and Z of eq. (8), built once.
  const Prediction<Scalar, N>& prediction() const { return pred_; }
  /// H = R + Z'QZ, F_x = Z'QW, F_r = −Z'Q (eq. (35)), built once.
  const CondensedCost<Scalar, N>& cost() const { return cost_; }
  /// The stacked constraints A z ≤ b0 + B_x x + B_u u[k−1] (with update_limits applied).
  const StackedConstraints<Scalar, N, M>& constraints() const { return cons_; }
  /// The stacked right-hand side b of the last step (b0 + B_x x + B_u u[k−1]).
  const Vector& b() const { return b_; }
  /// The linear term f of the last step's QP, over [U; ε] (in the model's units also when the
  /// QP is posed scaled: the solver gets S f, see posed_hessian()).
  const Vector& f() const { return f_; }
  /// \brief The Hessian the QP solver factors: qp_hessian() in the posed variables [Ũ; ε],
  /// S H S with S = diag(s_u per step, 1 per slack) when the QP is posed in scaled inputs ũ = u /
  /// s_u (TrackingDesign::scale_factors, MATLAB's ScaleFactor); qp_hessian() itself otherwise.
  /// U, the limits and every other accessor stay in the model's units.
  Matrix posed_hessian() const { return detail::posed(qp_hessian(), scale_.col, scale_.col); }
  /// The QP Hessian: blkdiag(R + Z'QZ, diag(l2)) over [U; ε].
  Matrix qp_hessian() const {
    const Index nU = cons_.decision_size, ns = cons_.slacks();
    Matrix Hz = Matrix::Zero(nU + ns, nU + ns);
    Hz.topLeftCorner(nU, nU) = cost_.H;
    Hz.bottomRightCorner(ns, ns) = cons_.slack_l2.asDiagonal();
    return Hz;
  }

 private:
  // The fallback of policy_, clipped (see FallbackPolicy). The plan is shifted in every policy
  // so that a later shifted_plan fallback continues from the last solution in time.
  QpStatus fallback(QpStatus why) {
    const Index m = model_.inputs(), nU = cons_.decision_size;
    predicted_outputs();  // Y of the last solved step, before the plan is shifted
    if (nU > m) {
      for (Index i = 0; i + m < nU; ++i) plan_(i) = plan_(i + m);
    }
    if (decision_ == DecisionVariable::increment) plan_.tail(m).setZero();
    if (!detail::all_finite(plan_)) plan_.setZero();
    U_ = plan_;
    // Candidate input u and its increment from u[k−1].
    const bool inc = decision_ == DecisionVariable::increment;
    for (Index c = 0; c < m; ++c) {  // entry by entry: see apply_first_block
      if (policy_ == FallbackPolicy::shifted_plan)
        u_(c) = inc ? U_(c) + u_prev_(c) : U_(c);
      else if (policy_ == FallbackPolicy::hold_input)
        u_(c) = u_prev_(c);
      else
        u_(c) = Scalar(0);
    }
    for (Index c = 0; c < m; ++c) {
      Scalar v = u_(c);
      if (std::isfinite(u_prev_(c)))
        v = std::min(std::max(v, u_prev_(c) + du_lo_(c)), u_prev_(c) + du_hi_(c));
      v = std::min(std::max(v, u_lo_(c)), u_hi_(c));
      u_(c) = std::isfinite(v) ? v : Scalar(0);
    }
    // Keep the stored plan consistent with what is applied.
    for (Index c = 0; c < m; ++c) {
      du_(c) = u_(c) - u_prev_(c);
      plan_(c) = U_(c) = inc ? du_(c) : u_(c);
    }
    active_.setZero();
    status_ = why;
    u_prev_ = u_;
    fallback_ = true;
    return why;
  }

  // Symmetric and ⪰ 0 (or ≻ 0 when `definite`), by a Cholesky factorisation of W + τI (τ = 0
  // for ≻ 0) in the workspace `c`; no allocation.
  static bool weight_ok(const Matrix& W, Matrix& c, bool definite) {
    const Index k = W.rows();
    if (k == 0) return true;
    const Scalar scale = std::max(Scalar(1), detail::max_abs(W));
    const Scalar eps = Eigen::NumTraits<Scalar>::epsilon();
    if (!detail::is_symmetric(W)) return false;
    const Scalar tau = definite ? Scalar(0) : Scalar(10) * Scalar(k) * eps * scale;
    c = W;
    c.diagonal().array() += tau;
    if (!detail::cholesky_in_place(c)) return false;
    if (!definite) return true;
    const Scalar lmin = c.diagonal().minCoeff();
    return lmin * lmin > Scalar(k) * eps * scale;
  }

  // The condensed Hessian must be numerically positive definite; said in terms of Q and R here
  // rather than by the solver ("DualActiveSetSolver: H: ...").
  static CondensedCost<Scalar, N> checked(CondensedCost<Scalar, N> c, const char* hint) {
    detail::checked_condensed_factor<Scalar>(c.H, "Controller", hint);
    return c;
  }

  // Theorem 1's terminal condition (and any other A_eq) needs linearly independent rows: with
  // dependent rows b_eq0 + B_eq_x x[k] is outside the range of A_eq for almost every x[k], so
  // every step would be infeasible. The exact solver's own test (in its H^{-1} metric) decides
  // where it has one; otherwise a rank-revealing QR of A_eq.
  void check_equalities() const {
    const Index q = cons_.A_eq.rows();
    if (q == 0) return;
    const Index nU = cons_.decision_size;
    const Index rank =
        detail::row_rank<Scalar>(cons_.A_eq, Scalar(1e4) * Eigen::NumTraits<Scalar>::epsilon());
    bool dependent = rank < q;
    if constexpr (std::is_same_v<Solver, DualActiveSetSolver<Scalar>>)
      dependent = dependent || solver_.equalities_dependent();
    if (!dependent) return;
    const Index n = model_.states(), m = model_.inputs();
    std::string hint;
    if (q > nU)
      hint = detail::cat(": more equality rows than decision variables (Nu*m = ", nU, ")");
    if (m > 0 && nU < n)
      hint += detail::cat("; terminal_state() (x[k+Np] = 0) needs Nu*m >= n, here Nu*m = ", nU,
                          " and n = ", n, ": raise Nu or constrain fewer states");
    detail::require(
        false, detail::cat("Controller: equality constraints: the ", q,
                           " rows of A_eq are linearly dependent (numerical rank ", rank, ")", hint,
                           "; the QP would be infeasible at almost every x[k]"));
  }

  // Per-channel first-step bounds on u and Δu read off the stacked rows: an input row at step 0
  // is ±u_c ≤ ±limit (b0 holds the limit, with sign), an input-rate row at step 0 is ±Δu_c ≤
  // ±limit.
  void first_step_limits(Index m) {
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    set_rhs_limit();
    u_lo_ = InputVector::Constant(m, -inf);
    u_hi_ = InputVector::Constant(m, inf);
    du_lo_ = InputVector::Constant(m, -inf);
    du_hi_ = InputVector::Constant(m, inf);
    for (std::size_t i = 0; i < cons_.rows.size(); ++i) {
      const ConstraintRow& r = cons_.rows[i];
      if (r.step != 0 || r.soft ||
          (r.kind != ConstraintKind::input && r.kind != ConstraintKind::input_rate))
        continue;
      const Scalar v = cons_.b0(static_cast<Index>(i));
      InputVector& lo = r.kind == ConstraintKind::input ? u_lo_ : du_lo_;
      InputVector& hi = r.kind == ConstraintKind::input ? u_hi_ : du_hi_;
      if (r.upper)
        hi(r.channel) = std::min(hi(r.channel), v);
      else
        lo(r.channel) = std::max(lo(r.channel), -v);
    }
  }

  // rhs_limit(): (1e-6/ε) L (see its comment).
  void set_rhs_limit() {
    Scalar L = 0, L_posed = 0;
    for (Index i = 0; i < cons_.b0.size(); ++i)
      if (std::isfinite(cons_.b0(i))) {
        L = std::max(L, std::abs(cons_.b0(i)));
        if (scale_.on()) L_posed = std::max(L_posed, std::abs(scale_.row(i) * cons_.b0(i)));
      }
    b_limit_ = L > Scalar(0) ? Scalar(1e-6) / Eigen::NumTraits<Scalar>::epsilon() * L
                             : std::numeric_limits<Scalar>::infinity();
    // b = limits − B_x x − …: exact only to the limits' scale (the exact solver widens each row's
    // tolerance by primal_tolerance · L; see DualActiveSetSolver::set_rhs_scale), in the rows
    // the solver sees.
    if constexpr (std::is_same_v<Solver, DualActiveSetSolver<Scalar>>)
      solver_.set_rhs_scale(scale_.on() ? L_posed : L);
  }

  // Whether this step's b (rows that exist: finite b0) and b_eq are finite and within
  // rhs_limit() (O(rows), no allocation).
  bool rhs_meaningful() const {
    // One branch-free pass (the common case reads every row anyway; vectorises): a row counts
    // unless switched off (b0 not finite), and must then have |b| <= b_limit_.
    const Scalar* b0 = cons_.b0.data();
    const Scalar* b = b_.data();
    unsigned bad = 0;
    for (Index i = 0; i < b_.size(); ++i)
      bad |= static_cast<unsigned>(std::isfinite(b0[i])) &
             static_cast<unsigned>(!(std::abs(b[i]) <= b_limit_));
    return bad == 0 && detail::all_finite(beq_);
  }

  // Applies the first block of U. The applied input is kept inside the hard first-step input
  // and rate limits even if the solution misses them (rounding, or a first-order solver's
  // budget iterate): the plan's first block is then replaced by what is applied.
  void apply_first_block(Index m) {
    fallback_ = false;
    // Entry by entry (m is small; block expressions of the fixed-size input vectors would cost
    // every user TU their own instantiations).
    const bool inc = decision_ == DecisionVariable::increment;
    for (Index c = 0; c < m; ++c) u_(c) = inc ? u_prev_(c) + U_(c) : U_(c);
    bool clipped = false;
    for (Index c = 0; c < m; ++c) {
      Scalar v = u_(c);
      v = std::min(std::max(v, u_prev_(c) + du_lo_(c)), u_prev_(c) + du_hi_(c));
      v = std::min(std::max(v, u_lo_(c)), u_hi_(c));
      if (v != u_(c)) {
        u_(c) = v;
        clipped = true;
      }
    }
    for (Index c = 0; c < m; ++c) {
      du_(c) = u_(c) - u_prev_(c);
      if (clipped) plan_(c) = U_(c) = inc ? du_(c) : u_(c);
    }
    u_prev_ = u_;
  }

  Model model_;
  DecisionVariable decision_;
  Prediction<Scalar, N> pred_;
  Matrix Q_, R_;  // the weights as given: per step (p x p, m x m) or stacked (checked_weight)
  CondensedCost<Scalar, N> cost_;
  StackedConstraints<Scalar, N, M> cons_;
  detail::QpScaling<Scalar> scale_;  // the posed QP's scaling (empty: none)
  Solver solver_;
  Matrix F_r_target_;
  // Columns of F_x, B_x, B_u, B_eq_x after which all are zero (detail::used_cols): the step's
  // products skip them (an input-limited controller's B_x and B_u are zero; the tracking layer's
  // augmented state has entries that reach only some of them). Refreshed when they change.
  struct UsedColumns {
    Index F_x = 0, B_x = 0, B_u = 0, B_eq_x = 0;
    void refresh(const CondensedCost<Scalar, N>& c, const StackedConstraints<Scalar, N, M>& s) {
      F_x = detail::used_cols(c.F_x);
      B_x = detail::used_cols(s.B_x);
      B_u = detail::used_cols(s.B_u);
      B_eq_x = detail::used_cols(s.B_eq_x);
    }
  } used_;
  Vector f_, b_, beq_, U_, plan_, slack_;
  mutable Vector Y_;             // predicted outputs, computed on demand
  mutable bool Y_valid_ = true;  // Y_ holds W x_last_ + Z U_
  Scalar b_limit_ = std::numeric_limits<Scalar>::infinity();  // rhs_limit()
  StateVector x_last_;                                        // x[k] of the last solved step
  StateVector xk_;                                            // step(): x[k], contiguous
  Vector rk_;                                                 // step(): r (p or Np p), contiguous
  InputVector u_, du_, u_prev_;
  InputVector u_lo_, u_hi_, du_lo_, du_hi_;  // first-step limits the fallback clips to
  Eigen::Matrix<int, Dynamic, 1> active_;
  QpStatus status_ = QpStatus::not_run;
  FallbackPolicy policy_ = FallbackPolicy::shifted_plan;
  bool fallback_ = false;
  bool semidefinite_R_ = false;
  Matrix ws_Q_, ws_Qc_, ws_R_, ws_Rc_, ws_ZtQ_, ws_H_;  // update_weights() workspaces
  Matrix ws_Hs_, mu_As_, mu_Aeqs_;  // the posed S H S, D A S, A_eq S (with scaling only)
  Vector f_s_, b_s_;                // a step's f and b as posed (with scaling only)
  // update_model() workspaces (enable_model_updates()); swapped with the live matrices.
  Eigen::Matrix<Scalar, Dynamic, N> mu_W_, mu_Bx_, mu_Beqx_, mu_Fx_;
  Matrix mu_Z_, mu_Wg_, mu_Zg_, mu_cPhi_, mu_cPhi2_, mu_markov_, mu_A_, mu_Aeq_, mu_Hc_, mu_Fr_;
  Matrix mu_Phi_, mu_Gamma_, mu_C_;
};

}  // namespace dmpc
