#pragma once
/// \file
/// \brief Accelerated dual gradient projection (GPAD) of Patrinos & Bemporad, "An accelerated
/// dual gradient-projection algorithm for embedded linear model predictive control", IEEE TAC
/// 59(1), 2014, for the dense strictly convex QP
///
///     min V(U) = 1/2 U'HU + f'U   s.t.   g(U) = A U - b <= 0,   A_eq U = b_eq.
///
/// It belongs to the seed's family (SPP 6: gradient steps on the Lagrangian, projected dual
/// ascent), but minimises the Lagrangian exactly in U (H is factored once) and applies Nesterov's
/// extrapolation to the multipliers, which gives a convergence guarantee and an a-priori bound on
/// the number of iterations.
///
/// \section gpad_method Method (the paper's Algorithm 1, condensed form)
/// Write C = [A; A_eq], d = [b; b_eq], y = (mu, lambda) and Y = {y : mu >= 0}. The dual function
/// Psi(y) = min_U V(U) + y'(C U - d) is concave, attained at U(y) = -H^{-1}(f + C'y), with gradient
/// C U(y) - d, Lipschitz with constant L = ||C H^{-1} C'||_2 (the paper's L_Psi for the condensed
/// problem; computed once at construction). From y^0 = y^{-1} in Y, theta_0 = theta_{-1} = 1:
///
///     w^v      = y^v + theta_v (1/theta_{v-1} - 1)(y^v - y^{v-1})       Nesterov extrapolation
///     Uh^v     = U(w^v) = -H^{-1}(f + C'w^v)                            exact inner minimisation
///     Ub^v     = (1 - theta_v) Ub^{v-1} + theta_v Uh^v                  primal averaging
///     y^{v+1}  = P_Y(w^v + (1/L)(C Uh^v - d))                           projected dual gradient
///     theta_{v+1} = (sqrt(theta_v^4 + 4 theta_v^2) - theta_v^2) / 2
///
/// \section gpad_bound Convergence and the certified bound
/// The paper's convergence result for the averaged iterate and its iteration bound, derived here
/// in the form the code uses. With theta_v <= 2/(v+2), for every y in Y (Tseng's estimate for
/// the accelerated projected gradient step, summed with the weights 1/theta_k, which telescope
/// because (1 - theta_{k+1})/theta_{k+1}^2 = 1/theta_k^2; convexity of V, linearity of g):
///
///     Psi(y^{v+1}) >= V(Ub^v) + y'(C Ub^v - d) - (L theta_v^2 / 2) ||y - y^0||^2.       (E)
///
/// With y = 0 and Psi <= V*: V(Ub^v) - V* <= L theta_v^2 ||y^0||^2 / 2 (<= 0 when y^0 = 0).
/// With y = y* + D e, D = ||y* - y^0||, e the unit vector along the violation, and the saddle
/// inequality V(U) + y*'g(U) >= V*: ||violation of Ub^v||_2 <= 2 L theta_v^2 D
/// (<= 8 L D / (v+2)^2). Hence Ub^v meets  max violation <= eps_g  and  V(Ub^v) - V* <= eps_V  as
/// soon as  theta_v^2 <= min(2 eps_V / (L ||y^0||^2), eps_g / (2 L D)):  certified_iterations()
/// returns that v plus one (iterations count inner minimisations), computed from the theta
/// recursion itself. A bound on D needs a bound on ||y*||: slater_dual_bound() gives one from a
/// strictly feasible point (||mu*||_2 <= ||mu*||_1 <= (V(U_s) - Psi(0)) / min_i(b - A U_s)_i),
/// or the user supplies it (e.g. from a known worst case over the operating region).
///
/// \section gpad_stop Termination (computable certificates, never using y*)
/// After each iteration the solver accepts
/// - the averaged iterate Ub^v when its max violation (inequalities: max (A U - b)^+, equalities:
///   |A_eq U - b_eq|inf) is <= primal_tolerance and min(L theta_v^2 ||y^0||^2 / 2,
///   V(Ub^v) - Psi_lb) <= suboptimality_tolerance: this is exactly the condition the bound
///   certifies, so a solve never needs more than certified_iterations();
/// - or the last iterate Uh^v under the same two tests with the duality gap V(Uh^v) - Psi_lb.
/// Psi_lb is the best lower bound on V* seen so far: Psi(w^v) when w^v is in Y, otherwise the
/// lower bound Psi(w^v) + grad'(P(w^v) - w^v) - L/2 ||P(w^v) - w^v||^2 <= Psi(P(w^v)) <= V*
/// (the extrapolated w^v may leave Y). Both tolerances are absolute.
///
/// Row scaling (Settings::scale_rows, default off; not in the paper): the solver runs the method on
/// the equivalent QP with rows c_i'U <= d_i divided by s_i = sqrt(c_i'H^{-1}c_i), so that
/// C H^{-1} C' has a unit diagonal (Jacobi preconditioning of the dual). Everything above holds
/// for the scaled problem; the tolerances are applied in the original units and
/// iteration_bound() converts (||y_s*|| <= s_max ||y*||, violation <= s_max * scaled violation).
///
/// Warm start: y^0 = the previous solve's y (rows now at b = +inf set to 0); the momentum restarts.
/// The solver does not detect infeasible QPs (its multipliers then grow without bound): it
/// reports `max_iterations`.
///
/// Cost per iteration: two dense products with the k distinct row directions of C (k x n; rows
/// that differ only in sign, like the two sides of a bound, share one; m_c = m + m_eq >= k) and
/// O(m_c) vector work; H^{-1} D' is precomputed. solve() does not allocate and never throws.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/qp/status.hpp"

namespace dmpc {

namespace detail {
/// Default absolute tolerances of the dual gradient solver: 1e-6 in double, 1e-3 in float.
template <typename Scalar>
constexpr Scalar default_dual_gradient_tolerance() {
  return sizeof(Scalar) >= 8 ? Scalar(1e-6) : Scalar(1e-3);
}
}  // namespace detail

/// \brief Settings of DualGradientSolver.
template <typename Scalar>
struct DualGradientSettings {
  /// Budget of iterations (inner minimisations U(w^v)) per solve.
  int max_iterations = 5000;
  /// eps_g: a returned iterate has max(A U - b)^+ <= primal_tolerance and
  /// |A_eq U - b_eq|inf <= primal_tolerance (absolute).
  Scalar primal_tolerance = detail::default_dual_gradient_tolerance<Scalar>();
  /// eps_V: a returned iterate has V(U) - V* <= suboptimality_tolerance (absolute), certified by
  /// weak duality or by the bound (E) of the file comment.
  Scalar suboptimality_tolerance = detail::default_dual_gradient_tolerance<Scalar>();
  /// Start each solve from the previous solve's multipliers (y^0 = y_prev) instead of y^0 = 0.
  bool warm_start = true;
  /// Also accept the last (non-averaged) iterate Uh^v when its own certificate holds; it usually
  /// converges much faster than the average. false: only the averaged iterate (the paper's
  /// certified output) is tested.
  bool accept_last_iterate = true;
  /// Scale every row of C = [A; A_eq] to unit H^{-1}-norm (c_i / s_i, s_i = sqrt(c_i'H^{-1}c_i)):
  /// the same QP, whose dual Hessian C H^{-1} C' then has a unit diagonal (Jacobi
  /// preconditioning of the dual, not in the paper). Problem dependent: on P2 (rows of very
  /// different norms) it cut the worst case 2.5x, on P3 it made GPAD 5x slower. The tolerances
  /// stay in the original units (see iteration_bound()). Off by default (the paper's method).
  bool scale_rows = false;
};

/// \brief Accelerated dual gradient-projection QP solver (GPAD, Patrinos & Bemporad 2014):
/// first-order, allocation-free, with a certified iteration bound; see the file comment.
/// \tparam Scalar float or double
template <typename Scalar = double>
class DualGradientSolver {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;  ///< dense matrix
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;               ///< dense vector
  using Settings = DualGradientSettings<Scalar>;                         ///< solver settings

  /// \brief Builds the solver for fixed H (n x n, symmetric positive definite), A (m x n, m >= 0)
  /// and A_eq (m_eq x n, m_eq >= 0): factors H = LL', precomputes H^{-1}[A; A_eq]' and the step
  /// 1/L, L = ||C H^{-1} C'||_2 (the Lipschitz constant of the dual gradient).
  /// \throws std::invalid_argument naming H, A, A_eq or the setting at fault.
  template <typename DH, typename DA, typename DE>
  DualGradientSolver(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                     const Eigen::MatrixBase<DE>& A_eq, const Settings& settings = Settings()) {
    init(detail::dynamic_copy(H), detail::dynamic_copy(A), detail::dynamic_copy(A_eq),
         settings);  // one instantiation of init
  }

  /// Builds the solver for a QP without equality constraints (see the main constructor).
  template <typename DH, typename DA>
  DualGradientSolver(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                     const Settings& settings = Settings()) {
    init(detail::dynamic_copy(H), detail::dynamic_copy(A), Matrix(0, H.cols()), settings);
  }

  /// \brief Runs GPAD (Algorithm 1 of the file comment) for f (n), b (m; +inf entries: row
  /// ignored) and b_eq (m_eq) until the termination test of the file comment holds.
  /// Does not allocate, never throws.
  /// \return optimal (certificate met: violation <= primal_tolerance and V - V* <=
  /// suboptimality_tolerance), max_iterations (budget spent; solution() is the last iterate
  /// Uh, not certified), or invalid_input (wrong size, NaN or infinite f / b_eq, NaN or -inf in
  /// b; previous results and warm start kept).
  QpStatus solve(const Eigen::Ref<const Vector>& f, const Eigen::Ref<const Vector>& b,
                 const Eigen::Ref<const Vector>& b_eq) {
    iterations_ = 0;
    if (!valid_input(f, b, b_eq)) return status_ = QpStatus::invalid_input;
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    // d = [b; b_eq] with +inf rows replaced by 0 (their multiplier is held at 0).
    for (Eigen::Index i = 0; i < m_; ++i) {
      finite_[static_cast<std::size_t>(i)] = b(i) < inf ? 1 : 0;
      d_(i) = b(i) < inf ? b(i) * inv_scale_(i) : Scalar(0);
    }
    d_.tail(me_) = b_eq.cwiseProduct(inv_scale_.tail(me_));
    // Unconstrained minimiser U(0) = -H^{-1} f.
    z0_ = -f;
    llt_.solveInPlace(z0_);
    if (mc_ == 0) {
      U_ = z0_;
      Ubar_ = z0_;
      used_average_ = false;
      return status_ = QpStatus::optimal;
    }
    if (!settings_.warm_start || !warm_valid_) y_.setZero();
    for (Eigen::Index i = 0; i < m_; ++i)
      if (!finite_[static_cast<std::size_t>(i)]) y_(i) = Scalar(0);
    y0_norm_ = y_.norm();
    yprev_ = y_;
    const Scalar invL = Scalar(1) / lipschitz_;
    const Scalar eps_g = settings_.primal_tolerance, eps_v = settings_.suboptimality_tolerance;
    const Scalar y0sq = y0_norm_ * y0_norm_;
    Scalar theta = 1, theta_prev = 1;
    Scalar psi_lb = -inf;
    QpStatus result = QpStatus::max_iterations;
    for (int it = 0; it < settings_.max_iterations; ++it) {
      iterations_ = it + 1;
      // w^v = y^v + theta_v (1/theta_{v-1} - 1)(y^v - y^{v-1})
      const Scalar beta = theta * (Scalar(1) / theta_prev - Scalar(1));
      w_ = y_ + beta * (y_ - yprev_);
      // Uh^v = -H^{-1}(f + C'w) = U(0) - (H^{-1}C') w;  g = C Uh - d. Rows of C that differ
      // only in sign share one stored direction: C'w = D'c with c_k = sum of +-w_i on k.
      cw_.setZero();
      for (Eigen::Index i = 0; i < mc_; ++i) cw_(dir_(i)) += sign_(i) * w_(i);
      zh_.noalias() = -Minv_ * cw_;
      zh_ += z0_;
      e_.noalias() = D_ * zh_;
      // V(Uh) = 1/2 f'Uh - 1/2 w'C Uh (from H Uh = -(f + C'w)); Psi(w) = V(Uh) + w'g.
      const Scalar fz = f.dot(zh_);
      const Scalar wCz = cw_.dot(e_);
      for (Eigen::Index i = 0; i < mc_; ++i) g_(i) = sign_(i) * e_(dir_(i)) - d_(i);
      const Scalar v_hat = Scalar(0.5) * (fz - wCz);
      Scalar psi = v_hat + w_.dot(g_);
      // If w leaves Y, lower-bound Psi(P(w)) by the descent lemma (concave Psi, constant L).
      Scalar corr = 0, dist2 = 0;
      for (Eigen::Index i = 0; i < m_; ++i) {
        if (w_(i) < Scalar(0)) {
          corr -= w_(i) * g_(i);
          dist2 += w_(i) * w_(i);
        }
      }
      psi += corr - Scalar(0.5) * lipschitz_ * dist2;
      if (psi > psi_lb) psi_lb = psi;
      // Averages Ub^v, C Ub^v - d and wb^v (H Ub = -(f + C'wb) since the weights sum to one).
      if (it == 0) {
        zb_ = zh_;
        gb_ = g_;
        wb_ = w_;
      } else {
        const Scalar keep = Scalar(1) - theta;
        zb_ = keep * zb_ + theta * zh_;
        gb_ = keep * gb_ + theta * g_;
        wb_ = keep * wb_ + theta * w_;
      }
      // y^{v+1} = P_Y(w^v + g/L).
      yprev_.swap(y_);
      y_ = w_ + invL * g_;
      for (Eigen::Index i = 0; i < m_; ++i)
        y_(i) = finite_[static_cast<std::size_t>(i)] ? std::max(y_(i), Scalar(0)) : Scalar(0);
      // Termination: last iterate (duality gap) or average (gap or the bound of (E), y = 0).
      if (settings_.accept_last_iterate && violation(g_) <= eps_g && v_hat - psi_lb <= eps_v) {
        U_ = zh_;
        used_average_ = false;
        result = QpStatus::optimal;
        break;
      }
      if (violation(gb_) <= eps_g) {
        const Scalar v_bar = Scalar(0.5) * (f.dot(zb_) - wb_.dot(gb_ + d_));
        const Scalar a_priori = Scalar(0.5) * lipschitz_ * (theta * theta) * y0sq;
        if (std::min(a_priori, v_bar - psi_lb) <= eps_v) {
          U_ = zb_;
          used_average_ = true;
          result = QpStatus::optimal;
          break;
        }
      }
      theta_prev = theta;
      theta = next_theta(theta);
    }
    if (result != QpStatus::optimal) {
      U_ = zh_;
      used_average_ = false;
    }
    Ubar_ = zb_;
    mu_ = y_.head(m_).cwiseProduct(inv_scale_.head(m_));
    lambda_ = y_.tail(me_).cwiseProduct(inv_scale_.tail(me_));
    warm_valid_ = detail::all_finite(y_);
    if (!warm_valid_) y_.setZero();
    return status_ = result;
  }

  /// Solves a QP without equality constraints (m_eq must be 0, otherwise invalid_input).
  QpStatus solve(const Eigen::Ref<const Vector>& f, const Eigen::Ref<const Vector>& b) {
    return solve(f, b, Eigen::Map<const Vector>(static_cast<const Scalar*>(nullptr), 0));
  }

  /// Primal iterate U (n) returned by the last solve: the certified one when status() is
  /// optimal (the last iterate Uh or the average Ub, see used_average()), else the last Uh.
  const Vector& solution() const { return U_; }
  /// Averaged primal iterate Ub^v (n) of the last solve (the iterate the bound (E) certifies).
  const Vector& averaged_solution() const { return Ubar_; }
  /// Whether solution() is the averaged iterate Ub (true) or the last iterate Uh (false).
  bool used_average() const { return used_average_; }
  /// Inequality multipliers mu = y^{v+1} restricted to the rows of A (m, >= 0, zero on +inf rows).
  const Vector& multipliers() const { return mu_; }
  /// Equality multipliers lambda (m_eq) from y^{v+1}.
  const Vector& eq_multipliers() const { return lambda_; }
  /// Status of the last solve (not_run before the first).
  QpStatus status() const { return status_; }
  /// Iterations (inner minimisations U(w^v)) of the last solve.
  int iterations() const { return iterations_; }
  /// Forget the stored multipliers: the next solve starts from y^0 = 0.
  void reset_warm_start() { warm_valid_ = false; }
  /// Settings in use.
  const Settings& settings() const { return settings_; }
  /// Number of variables n, inequality rows m, equality rows m_eq.
  Eigen::Index num_variables() const { return n_; }
  /// Rows of A (inequalities), as given to the constructor.
  Eigen::Index num_inequalities() const { return m_; }
  /// Rows of A_eq (equalities).
  Eigen::Index num_equalities() const { return me_; }
  /// Step constant L >= ||C_s H^{-1} C_s'||_2 of the (row-scaled, see Settings::scale_rows)
  /// C_s = diag(1/s) [A; A_eq] (1 when it is 0).
  Scalar lipschitz() const { return lipschitz_; }
  /// Row scales s (m + m_eq; all 1 without scale_rows): row i of the solver's problem is
  /// (c_i'U <= d_i) / s_i, its multiplier s_i y_i.
  const Vector& row_scales() const { return scale_; }
  /// ||y_s^0|| of the last solve in the solver's (scaled) units (0 on a cold start).
  Scalar start_norm() const { return y0_norm_; }
  /// ||y_s^0|| that the next solve would start from (0 if it will start cold), scaled units.
  Scalar next_start_norm() const {
    return settings_.warm_start && warm_valid_ ? y_.norm() : Scalar(0);
  }
  /// Bytes of the solver's matrices and workspaces (heap storage owned by the object).
  std::size_t memory_bytes() const {
    const std::size_t entries =
        static_cast<std::size_t>(D_.size() + Minv_.size() + llt_.matrixLLT().size() + cw_.size() +
                                 e_.size() + sign_.size()) +
        static_cast<std::size_t>(z0_.size() + zh_.size() + zb_.size() + U_.size() + Ubar_.size()) +
        static_cast<std::size_t>(d_.size() + g_.size() + gb_.size() + w_.size() + wb_.size() +
                                 y_.size() + yprev_.size() + mu_.size() + lambda_.size() +
                                 scale_.size() + inv_scale_.size());
    return entries * sizeof(Scalar) + finite_.size() +
           static_cast<std::size_t>(dir_.size()) * sizeof(int);
  }

  /// \brief Certified iteration count (the Corollary of the file comment): the number of
  /// iterations after which the averaged iterate has max violation <= eps_g and V - V* <= eps_V,
  /// for step constant L, a bound D >= ||y* - y^0|| and the start norm ||y^0||. Uses the theta
  /// recursion exactly (so it matches the solver's test) and theta_v <= 2/(v+2) beyond 10^7.
  /// Returns 1 when the thresholds are met at v = 0; -1 if an argument is not positive / finite.
  static long long certified_iterations(Scalar L, Scalar eps_g, Scalar eps_V, Scalar D,
                                        Scalar y0_norm = Scalar(0)) {
    auto ok = [](Scalar v) { return std::isfinite(static_cast<double>(v)); };
    if (!(L > Scalar(0)) || !(eps_g > Scalar(0)) || !(eps_V > Scalar(0)) || !(D >= Scalar(0)) ||
        !(y0_norm >= Scalar(0)) || !ok(L) || !ok(D) || !ok(y0_norm) || !ok(eps_g) || !ok(eps_V))
      return -1;
    // theta_v^2 must not exceed t = min(2 eps_V / (L |y0|^2), eps_g / (2 L D)); the tests in
    // solve() are  2 L theta^2 D <= eps_g  (via (E))  and  L theta^2 |y0|^2 / 2 <= eps_V.
    auto met = [&](Scalar th) {
      const Scalar t2 = th * th;
      return Scalar(2) * L * t2 * D <= eps_g && Scalar(0.5) * L * t2 * (y0_norm * y0_norm) <= eps_V;
    };
    Scalar theta = 1;
    const long long cap = 10000000;
    for (long long v = 0; v < cap; ++v) {
      if (met(theta)) return v + 1;
      theta = next_theta(theta);
    }
    // Beyond the cap use theta_v <= 2/(v+2): v + 2 >= 2 / sqrt(t).
    const double t = std::min(
        y0_norm > Scalar(0) ? 2.0 * double(eps_V) / (double(L) * double(y0_norm) * double(y0_norm))
                            : std::numeric_limits<double>::infinity(),
        D > Scalar(0) ? double(eps_g) / (2.0 * double(L) * double(D))
                      : std::numeric_limits<double>::infinity());
    return static_cast<long long>(std::ceil(2.0 / std::sqrt(t))) - 1;
  }

  /// \brief Certified iterations of the next solve for this solver's L and tolerances, given
  /// dual_norm_bound >= ||y*||_2 (original units, all rows): certified_iterations() of the
  /// scaled problem with D = s_max dual_norm_bound + ||y_s^0|| (||y_s*|| <= s_max ||y*||) and
  /// eps_g / s_max (a scaled violation v_s gives an original one s_i v_s <= s_max v_s).
  /// -1 if the bound is not finite and >= 0.
  long long iteration_bound(Scalar dual_norm_bound) const {
    return iteration_bound(dual_norm_bound, settings_.primal_tolerance,
                           settings_.suboptimality_tolerance);
  }
  /// iteration_bound() for tolerances eps_g, eps_V other than the settings'.
  long long iteration_bound(Scalar dual_norm_bound, Scalar eps_g, Scalar eps_V) const {
    if (!(dual_norm_bound >= Scalar(0))) return -1;
    const Scalar y0 = next_start_norm();
    return certified_iterations(lipschitz_, eps_g / max_scale_, eps_V,
                                max_scale_ * dual_norm_bound + y0, y0);
  }

  /// \brief Bound on ||mu*||_2 from a Slater point U_s (A U_s < b on every finite row):
  /// ||mu*||_2 <= ||mu*||_1 <= (V(U_s) - Psi(0)) / min_i (b - A U_s)_i, with
  /// Psi(0) = -1/2 f'H^{-1}f <= V*. Returns +inf when U_s is not strictly feasible or when
  /// there are equality rows (their multipliers are not bounded this way: supply a bound).
  /// Sizes f n, b m, U_s n. Not for the control loop (allocates); does not change the state.
  /// \throws std::invalid_argument naming f, b or U_s on a wrong size or NaN.
  Scalar slater_dual_bound(const Eigen::Ref<const Vector>& f, const Eigen::Ref<const Vector>& b,
                           const Eigen::Ref<const Vector>& U_s) const {
    const std::string who = "DualGradientSolver::slater_dual_bound: ";
    detail::check_size(f, n_, 1, who + "f");
    detail::check_finite(f, who + "f");
    detail::check_size(b, m_, 1, who + "b");
    detail::check_not_nan(b, who + "b");
    detail::check_size(U_s, n_, 1, who + "U_s");
    detail::check_finite(U_s, who + "U_s");
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    if (me_ > 0) return inf;
    Scalar gap = inf;
    bool any = false;
    for (Eigen::Index i = 0; i < m_; ++i) {
      if (b(i) == inf) continue;
      any = true;
      gap = std::min(gap, Scalar(b(i) - scale_(i) * sign_(i) * D_.row(dir_(i)).dot(U_s)));
    }
    if (!any) return Scalar(0);
    if (!(gap > Scalar(0))) return inf;
    Vector hf = f;
    llt_.solveInPlace(hf);
    const Vector HU = llt_.matrixL() * (llt_.matrixU() * U_s);
    const Scalar v_s = Scalar(0.5) * U_s.dot(HU) + f.dot(U_s);
    const Scalar psi0 = Scalar(-0.5) * f.dot(hf);
    return std::max(Scalar(0), v_s - psi0) / gap;
  }

 private:
  static Scalar next_theta(Scalar th) {
    const Scalar t2 = th * th;
    return Scalar(0.5) * (std::sqrt(t2 * t2 + Scalar(4) * t2) - t2);
  }

  // In the original units (row i of the scaled g times s_i): max( max over finite inequality
  // rows of g_i^+, max over equality rows of |g_i| ).
  Scalar violation(const Vector& g) const {
    Scalar v = 0;
    for (Eigen::Index i = 0; i < m_; ++i)
      if (finite_[static_cast<std::size_t>(i)]) v = std::max(v, g(i) * scale_(i));
    for (Eigen::Index i = m_; i < mc_; ++i) v = std::max(v, Scalar(std::abs(g(i)) * scale_(i)));
    return v;
  }

  bool valid_input(const Eigen::Ref<const Vector>& f, const Eigen::Ref<const Vector>& b,
                   const Eigen::Ref<const Vector>& b_eq) const {
    if (f.size() != n_ || b.size() != m_ || b_eq.size() != me_) return false;
    for (Eigen::Index i = 0; i < n_; ++i)
      if (!std::isfinite(f(i))) return false;
    for (Eigen::Index i = 0; i < m_; ++i)
      if (std::isnan(b(i)) || b(i) == -std::numeric_limits<Scalar>::infinity()) return false;
    for (Eigen::Index i = 0; i < me_; ++i)
      if (!std::isfinite(b_eq(i))) return false;
    return true;
  }

  template <typename DH, typename DA, typename DE>
  void init(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
            const Eigen::MatrixBase<DE>& A_eq, const Settings& settings) {
    const std::string who = "DualGradientSolver: ";
    detail::require(H.rows() >= 1, who + "H: must have at least one row");
    detail::check_symmetric(H, who + "H");
    n_ = H.rows();
    if (A.rows() > 0) detail::check_size(A, -1, n_, who + "A");
    detail::check_finite(A, who + "A");
    if (A_eq.rows() > 0) detail::check_size(A_eq, -1, n_, who + "A_eq");
    detail::check_finite(A_eq, who + "A_eq");
    auto finite = [](Scalar v) { return std::isfinite(static_cast<double>(v)); };
    detail::require(
        settings.max_iterations >= 1,
        detail::cat(who, "settings.max_iterations: must be >= 1, got ", settings.max_iterations));
    detail::require(settings.primal_tolerance > Scalar(0) && finite(settings.primal_tolerance),
                    detail::cat(who, "settings.primal_tolerance: must be positive and finite, got ",
                                settings.primal_tolerance));
    detail::require(
        settings.suboptimality_tolerance > Scalar(0) && finite(settings.suboptimality_tolerance),
        detail::cat(who,
                    "settings.suboptimality_tolerance: must be positive and finite, "
                    "got ",
                    settings.suboptimality_tolerance));
    settings_ = settings;
    m_ = A.rows();
    me_ = A_eq.rows();
    mc_ = m_ + me_;
    llt_.compute(Matrix(H));
    bool pd = llt_.info() == Eigen::Success;
    if (pd) {
      const Scalar hmax = H.diagonal().cwiseAbs().maxCoeff();
      const Scalar lmin = llt_.matrixLLT().diagonal().minCoeff();
      pd =
          lmin > Scalar(0) && lmin * lmin > Scalar(n_) * Eigen::NumTraits<Scalar>::epsilon() * hmax;
    }
    detail::require(pd, who +
                            "H: not positive definite (Cholesky factorization failed or H is "
                            "numerically singular)");
    // C = [A; A_eq] through run-time sized copies (fixed-size inputs are allowed).
    Matrix C(mc_, n_);
    if (m_ > 0) C.topRows(m_) = Matrix(A);
    if (me_ > 0) C.bottomRows(me_) = Matrix(A_eq);
    // Minv = H^{-1} C' (n x m_c); L = lambda_max(C H^{-1} C') from the Gram matrix of
    // L^{-1}C' of size min(n, m_c).
    // (Eigen's triangular solve touches coefficient (0,0) even for an empty right-hand side.)
    Matrix S = C.transpose();
    if (mc_ > 0) llt_.matrixL().solveInPlace(S);
    // Row scaling s_i = |L^{-1} c_i| = sqrt(c_i'H^{-1}c_i) (1 for zero rows or when disabled).
    scale_.setOnes(mc_);
    if (settings_.scale_rows) {
      for (Eigen::Index i = 0; i < mc_; ++i) {
        const Scalar si = S.col(i).norm();
        if (si > Scalar(0)) scale_(i) = si;
      }
    }
    inv_scale_ = scale_.cwiseInverse();
    C = inv_scale_.asDiagonal() * C;
    S = S * inv_scale_.asDiagonal();
    max_scale_ = mc_ > 0 ? scale_.maxCoeff() : Scalar(1);
    // Distinct directions of the scaled rows: row i = sign_i * D.row(dir_i) (exact +- copies,
    // like [-Z; Z] of eq. (23), share one).
    dir_.setZero(mc_);
    sign_.setOnes(mc_);
    Eigen::Index kd = 0;
    Matrix Dt(n_, mc_);  // directions as columns, first kd used
    for (Eigen::Index i = 0; i < mc_; ++i) {
      Eigen::Index found = -1;
      Scalar sg = 1;
      for (Eigen::Index k = 0; k < kd && found < 0; ++k) {
        if (C.row(i).transpose() == Dt.col(k)) {
          found = k;
        } else if (C.row(i).transpose() == -Dt.col(k)) {
          found = k;
          sg = -1;
        }
      }
      if (found < 0) {
        Dt.col(kd) = C.row(i).transpose();
        found = kd++;
      }
      dir_(i) = static_cast<int>(found);
      sign_(i) = sg;
    }
    D_ = Dt.leftCols(kd).transpose();
    Minv_ = Dt.leftCols(kd);
    if (kd > 0) llt_.solveInPlace(Minv_);
    cw_.setZero(kd);
    e_.setZero(kd);
    Scalar lam = 0;
    if (mc_ > 0) {
      const Matrix G = mc_ <= n_ ? Matrix(S.transpose() * S) : Matrix(S * S.transpose());
      Eigen::SelfAdjointEigenSolver<Matrix> es(G, Eigen::EigenvaluesOnly);
      lam = std::max(Scalar(0), es.eigenvalues()(G.rows() - 1));
    }
    // A small relative margin covers the rounding of the eigenvalue computation.
    lipschitz_ = lam > Scalar(0)
                     ? lam * (Scalar(1) + std::sqrt(Eigen::NumTraits<Scalar>::epsilon()))
                     : Scalar(1);
    z0_.setZero(n_);
    zh_.setZero(n_);
    zb_.setZero(n_);
    U_.setZero(n_);
    Ubar_.setZero(n_);
    d_.setZero(mc_);
    g_.setZero(mc_);
    gb_.setZero(mc_);
    w_.setZero(mc_);
    wb_.setZero(mc_);
    y_.setZero(mc_);
    yprev_.setZero(mc_);
    mu_.setZero(m_);
    lambda_.setZero(me_);
    finite_.assign(static_cast<std::size_t>(m_), 1);
    warm_valid_ = false;
    status_ = QpStatus::not_run;
    iterations_ = 0;
  }

  Settings settings_;
  Eigen::Index n_ = 0, m_ = 0, me_ = 0, mc_ = 0;
  Eigen::LLT<Matrix> llt_;
  Matrix D_, Minv_;  // distinct scaled directions (k x n), H^{-1} D' (n x k)
  Eigen::Matrix<int, Eigen::Dynamic, 1> dir_;  // row i of C_s is sign_(i) * D_.row(dir_(i))
  Vector sign_, cw_, e_;
  Scalar lipschitz_ = 1;
  Scalar max_scale_ = 1;
  Vector scale_, inv_scale_;  // s_i and 1/s_i of the row scaling
  Scalar y0_norm_ = 0;
  Vector z0_, zh_, zb_, U_, Ubar_;
  Vector d_, g_, gb_, w_, wb_, y_, yprev_, mu_, lambda_;
  std::vector<unsigned char> finite_;
  QpStatus status_ = QpStatus::not_run;
  int iterations_ = 0;
  bool warm_valid_ = false;
  bool used_average_ = false;
};

}  // namespace dmpc
