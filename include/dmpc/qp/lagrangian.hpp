#pragma once
/// \file
/// \brief The seed's first-order Lagrangian algorithm (SPP 6; Example 4's constrained loops) for
/// the dense QP  min 1/2 U'HU + f'U  s.t.  A U <= b,  A_eq U = b_eq, and a step-size rule with a
/// convergence guarantee.
///
/// Iteration (exactly the seed's loop body; g and the constraint values use the same, old U):
///
///     U_new  = U - alpha (H U + f + A' mu + A_eq' lambda)     gradient step on the Lagrangian
///     mu     = max(mu + beta (A U - b), 0)                     projected dual ascent
///     lambda = lambda + beta (A_eq U - b_eq)
///     stop if tolerance > 0 and max|U_new - U| < tolerance      (SPP 6; U keeps its value)
///     U      = U_new
///
/// \section lagr_steps Step sizes: derivation and guarantee
///
/// Write C = [A; A_eq], y = (mu, lambda), Lambda = lambda_max(C H^{-1} C') and
/// h_min, h_max the extreme eigenvalues of H.
///
/// (1) Linear iteration map. With the set of rows at which mu > 0 fixed (the projection inactive),
/// the errors e = (U - U*, y - y*) obey e+ = M e with M = [[I - alpha H, -alpha C'], [beta C, I]].
/// For an eigenpair M (u, y) = sigma (u, y) with u != 0 (u = 0 forces C'y = 0, sigma = 1: a
/// neutral direction of redundant rows that never moves), eliminating y = beta C u / (sigma - 1)
/// and multiplying by u* gives the real scalar equation
///     sigma^2 - (2 - alpha h) sigma + (1 - alpha h + alpha beta c) = 0,
///     h = u*Hu / u*u in [h_min, h_max],   c = u*C'Cu / u*u in [0, Lambda h].
/// By the Jury criterion both roots satisfy |sigma| < 1 iff alpha h < 2 and beta c < h, which
/// holds for all admissible (h, c) when  alpha < 2 / h_max  and  beta < 1 / Lambda. The rule is
/// sufficient (sharp when H and C'C commute, e.g. H = hI). So under it the iteration with a
/// fixed active pattern converges linearly, in particular near a solution with strict
/// complementarity (local linear convergence).
///
/// (2) Why (1) is not yet a proof with the projection. The projection onto mu >= 0 is
/// nonexpansive only in norms that do not couple U and y, and M is never a contraction in such a
/// norm: for e = (0, y) with C'y != 0 the y part is unchanged while U moves by -alpha C'y. A
/// spectral radius < 1 of each linear piece does not bound the switched (projected) system.
///
/// (3) A guarantee that survives the projection. Let U(y) = -H^{-1}(f + C'y) (the minimiser of
/// the Lagrangian), d(y) the concave dual function (gradient C U(y) - [b; b_eq], Lipschitz with
/// constant Lambda) and e = U - U(y). The seed's update reads exactly
///     y+ = P(y + beta (grad d(y) + C e)),     e+ = (I - alpha H) e + H^{-1} C' (y+ - y).
/// With rho = max|1 - alpha h_i| < 1, ||.||_H the H-norm, ||C e|| <= sqrt(Lambda) ||e||_H and
/// ||H^{-1}C' dy||_H <= sqrt(Lambda) ||dy||: the descent lemma plus the projection inequality give
/// d* - d(y+) <= d* - d(y) - (1/beta - Lambda/2 - eps/2)||dy||^2 + (Lambda/(2 eps))||e||_H^2, and
/// ||e+||_H^2 <= rho ||e||_H^2 + Lambda/(1 - rho) ||dy||^2. With eps = Lambda/(1 - rho),
/// V = d* - d(y) + w ||e||_H^2 (w slightly above 1/2) strictly decreases unless
/// e = 0 and dy = 0, whenever
///     0 < alpha < 2 / h_max      and      0 < beta < 2 (1 - rho) / (Lambda (3 - rho)).
/// Hence e -> 0 and y+ - y -> 0. If the QP is feasible and its multiplier set is bounded (MFCQ,
/// e.g. a strictly feasible point and independent equality rows), the multipliers stay bounded,
/// every limit point is dual optimal, d(y_k) -> d*, and U_k -> U* because
/// d* - d(y) >= 1/2 ||U(y) - U*||_H^2 (strong convexity) and U_k = U(y_k) + e_k. (Start with
/// mu >= 0.) safe_settings() uses alpha = 2 / (h_min + h_max), the alpha with the smallest
/// rho = (kappa - 1)/(kappa + 1), kappa = h_max / h_min, and
/// beta = safety * 2 (1 - rho) / (Lambda (3 - rho)) = safety * 2 / (Lambda (kappa + 2)).
/// This needs h_min as well: the error of U relative to U(y) contracts at rate rho, which only
/// h_min bounds. The price is speed on ill-conditioned H. The rule of (1) (alpha = 1/h_max,
/// beta < 1/Lambda) converged in every random test as well and is much faster, but it is not
/// proven for the projected iteration.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/qp/kkt.hpp"
#include "dmpc/qp/status.hpp"

namespace dmpc {

/// \brief Settings of LagrangianSolver. Defaults follow the seed: alpha = beta = 0.005
/// (Example 2), 200 iterations per solve (Example 4's `for i = 1:200`), no early stop.
template <typename Scalar>
struct LagrangianSettings {
  Scalar alpha = Scalar(0.005);  ///< primal step (alpha_i of SPP 6, constant)
  Scalar beta = Scalar(0.005);   ///< dual step (beta_i of SPP 6, constant)
  int max_iterations = 200;      ///< iterations per solve (0 returns the start point)
  /// 0: always run max_iterations; > 0: stop when max|U_new - U| < tolerance (SPP 6).
  Scalar tolerance = Scalar(0);
  /// true: start from the previous solve's (U, mu, lambda); false: from zero every solve.
  bool warm_start = true;
  /// status() is `optimal` iff the relative KKT residual (kkt_residuals_relative().max()) after
  /// the iterations is <= kkt_tolerance; otherwise `max_iterations`.
  Scalar kkt_tolerance = Scalar(1e-6);
};

/// \brief Spectral data that fixes the admissible step sizes (see the file comment):
/// extreme eigenvalues of H and Lambda = lambda_max([A; A_eq] H^{-1} [A; A_eq]').
template <typename Scalar>
struct LagrangianSpectrum {
  Scalar h_min = Scalar(0);           ///< smallest eigenvalue of H (> 0 for a strictly convex QP)
  Scalar h_max = Scalar(0);           ///< largest eigenvalue of H (α < 2/h_max is necessary)
  Scalar constraint_max = Scalar(0);  ///< Lambda

  /// Largest beta of the proven rule (3) for a given alpha in (0, 2/h_max); +inf if Lambda = 0.
  Scalar max_safe_beta(Scalar alpha) const {
    const Scalar rho =
        std::max(std::abs(Scalar(1) - alpha * h_min), std::abs(Scalar(1) - alpha * h_max));
    if (!(rho < Scalar(1))) return Scalar(0);
    if (constraint_max <= Scalar(0)) return std::numeric_limits<Scalar>::infinity();
    return Scalar(2) * (Scalar(1) - rho) / (constraint_max * (Scalar(3) - rho));
  }
  /// Bound of the linear analysis (1): beta < 1/Lambda (with alpha < 2/h_max).
  Scalar linear_beta_bound() const {
    return constraint_max > Scalar(0) ? Scalar(1) / constraint_max
                                      : std::numeric_limits<Scalar>::infinity();
  }
};

/// \brief First-order Lagrangian (Arrow–Hurwicz, simultaneous primal-dual) iteration of the
/// seed, for a QP with fixed H, A, A_eq and per-solve f, b, b_eq.
///
/// solve() runs the loop of the file comment from the start point (warm: the previous result;
/// or set_start()), then reports the iterations run and the KKT residuals of the result.
/// It does not allocate and never throws. Rows with b_i = +inf get mu_i = 0 (ignored).
/// \tparam Scalar float or double
template <typename Scalar = double>
class LagrangianSolver {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;  ///< H, A, A_eq
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;               ///< U, f, b, μ, λ
  using Settings = LagrangianSettings<Scalar>;  ///< α, β, iteration count, stopping test
  using Spectrum = LagrangianSpectrum<Scalar>;  ///< eigenvalue data of the step-size rule

  /// \brief Stores H (n x n symmetric positive definite), A (m x n) and A_eq (m_eq x n).
  /// \throws std::invalid_argument naming H, A, A_eq or the setting at fault.
  template <typename DH, typename DA, typename DE>
  LagrangianSolver(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                   const Eigen::MatrixBase<DE>& A_eq, const Settings& settings = Settings()) {
    init(detail::dynamic_copy(H), detail::dynamic_copy(A), detail::dynamic_copy(A_eq),
         settings);  // one instantiation of init
  }

  /// Solver for a QP without equality constraints.
  template <typename DH, typename DA>
  LagrangianSolver(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                   const Settings& settings = Settings()) {
    init(detail::dynamic_copy(H), detail::dynamic_copy(A), Matrix(0, H.cols()), settings);
  }

  /// \brief lambda_min(H), lambda_max(H) and lambda_max(C H^{-1} C'), C = [A; A_eq] (O(n^3)).
  /// \throws std::invalid_argument if H is not symmetric positive definite or sizes differ.
  template <typename DH, typename DA, typename DE>
  static Spectrum spectrum(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                           const Eigen::MatrixBase<DE>& A_eq) {
    const std::string who = "LagrangianSolver::spectrum: ";
    const Eigen::LLT<Matrix> llt = validate(H, A, A_eq, who);
    const Eigen::Index n = H.rows();
    Spectrum sp;
    Eigen::SelfAdjointEigenSolver<Matrix> eh(Matrix(H), Eigen::EigenvaluesOnly);
    sp.h_min = eh.eigenvalues()(0);
    sp.h_max = eh.eigenvalues()(n - 1);
    const Eigen::Index mc = A.rows() + A_eq.rows();
    if (mc > 0) {
      // Copy through run-time sized matrices: g++ 12 reports a false stringop-overflow for
      // fixed-size transposes assigned into blocks.
      const Matrix Ad = A, Ed = A_eq;
      Matrix Ct(n, mc);
      if (Ad.rows() > 0) Ct.leftCols(Ad.rows()) = Ad.transpose();
      if (Ed.rows() > 0) Ct.rightCols(Ed.rows()) = Ed.transpose();
      llt.matrixL().solveInPlace(Ct);  // L^{-1} C':  C H^{-1} C' = (L^{-1}C')'(L^{-1}C')
      const Matrix G = mc <= n ? Matrix(Ct.transpose() * Ct) : Matrix(Ct * Ct.transpose());
      Eigen::SelfAdjointEigenSolver<Matrix> eg(G, Eigen::EigenvaluesOnly);
      sp.constraint_max = std::max(Scalar(0), eg.eigenvalues()(G.rows() - 1));
    }
    return sp;
  }

  /// \brief Settings `base` with the proven step sizes of the file comment, rule (3):
  /// alpha = 2/(h_min + h_max), beta = safety * 2(1 - rho)/(Lambda (3 - rho)) (beta = 1 when there
  /// are no constraint rows). safety in (0, 1).
  template <typename DH, typename DA, typename DE>
  static Settings safe_settings(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                                const Eigen::MatrixBase<DE>& A_eq,
                                const Settings& base = Settings(), Scalar safety = Scalar(0.9)) {
    detail::require(
        safety > Scalar(0) && safety < Scalar(1),
        detail::cat("LagrangianSolver::safe_settings: safety: must be in (0, 1), got ", safety));
    const Spectrum sp = spectrum(H, A, A_eq);
    Settings s = base;
    s.alpha = Scalar(2) / (sp.h_min + sp.h_max);
    const Scalar bmax = sp.max_safe_beta(s.alpha);
    s.beta = std::isinf(static_cast<double>(bmax)) ? Scalar(1) : safety * bmax;
    return s;
  }

  /// safe_settings for a QP without equality constraints.
  template <typename DH, typename DA>
  static Settings safe_settings(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                                const Settings& base = Settings(), Scalar safety = Scalar(0.9)) {
    return safe_settings(H, A, Matrix(0, H.cols()), base, safety);
  }

  /// \brief Runs the seed iteration for data f (n), b (m, +inf allowed), b_eq (m_eq).
  /// \return optimal (relative KKT residual <= settings.kkt_tolerance), max_iterations
  /// (otherwise, including divergence: the next solve then restarts from zero), or invalid_input
  /// (wrong size or non-finite data; state unchanged). Does not allocate.
  QpStatus solve(const Eigen::Ref<const Vector>& f, const Eigen::Ref<const Vector>& b,
                 const Eigen::Ref<const Vector>& b_eq) {
    iterations_ = 0;
    if (f.size() != n_ || b.size() != m_ || b_eq.size() != me_ || !detail::all_finite(f) ||
        !detail::all_finite(b_eq) || b.hasNaN() || (m_ > 0 && b.minCoeff() == -inf()))
      return status_ = QpStatus::invalid_input;
    if (!settings_.warm_start && !start_set_) {
      U_.setZero();
      mu_.setZero();
      lambda_.setZero();
    }
    start_set_ = false;
    const Scalar alpha = settings_.alpha, beta = settings_.beta, tol = settings_.tolerance;
    for (int i = 1; i <= settings_.max_iterations; ++i) {
      iterations_ = i;
      // gf = HU + f + A'mu + A_eq'lambda at the current U (with the current multipliers).
      g_.noalias() = H_ * U_;
      g_ += f;
      if (m_ > 0) g_.noalias() += A_.transpose() * mu_;
      if (me_ > 0) g_.noalias() += Aeq_.transpose() * lambda_;
      // g_con = AU - b, also at the current (old) U.
      if (m_ > 0) {
        gc_.noalias() = A_ * U_;
        for (Eigen::Index r = 0; r < m_; ++r)
          mu_(r) = b(r) == inf() ? Scalar(0) : std::max(mu_(r) + beta * (gc_(r) - b(r)), Scalar(0));
      }
      if (me_ > 0) {
        ge_.noalias() = Aeq_ * U_;
        lambda_.noalias() += beta * (ge_ - b_eq);
      }
      Unew_ = U_ - alpha * g_;
      if (tol > Scalar(0) && (Unew_ - U_).cwiseAbs().maxCoeff() < tol) break;
      U_.swap(Unew_);
    }
    detail::kkt_evaluate(H_, f, A_, b, Aeq_, b_eq, U_, mu_, lambda_, kkt_, kkt_rel_);
    kkt_rel_.stationarity = kkt_.stationarity / kkt_rel_.stationarity;
    kkt_rel_.primal_infeasibility = kkt_.primal_infeasibility / kkt_rel_.primal_infeasibility;
    kkt_rel_.dual_infeasibility = kkt_.dual_infeasibility / kkt_rel_.dual_infeasibility;
    kkt_rel_.complementarity = kkt_.complementarity / kkt_rel_.complementarity;
    const bool finite =
        detail::all_finite(U_) && detail::all_finite(mu_) && detail::all_finite(lambda_);
    if (!finite) {
      // Diverged (steps too large): report it and restart from zero next time.
      U_.setZero();
      mu_.setZero();
      lambda_.setZero();
      kkt_.stationarity = kkt_rel_.stationarity = inf();
      return status_ = QpStatus::max_iterations;
    }
    return status_ = kkt_rel_.max() <= settings_.kkt_tolerance ? QpStatus::optimal
                                                               : QpStatus::max_iterations;
  }

  /// Solves a QP without equality constraints (m_eq must be 0, otherwise invalid_input).
  QpStatus solve(const Eigen::Ref<const Vector>& f, const Eigen::Ref<const Vector>& b) {
    return solve(f, b, Eigen::Map<const Vector>(static_cast<const Scalar*>(nullptr), 0));
  }

  /// \brief Start point (U0 n, mu0 m, lambda0 m_eq) for the next solve only (then warm-start
  /// rules apply again). The guarantee of the file comment assumes mu0 >= 0.
  /// \throws std::invalid_argument naming the argument on a wrong size or non-finite entry.
  void set_start(const Eigen::Ref<const Vector>& U0, const Eigen::Ref<const Vector>& mu0,
                 const Eigen::Ref<const Vector>& lambda0) {
    const std::string who = "LagrangianSolver::set_start: ";
    detail::check_size(U0, n_, 1, who + "U0");
    detail::check_finite(U0, who + "U0");
    detail::check_size(mu0, m_, 1, who + "mu0");
    detail::check_finite(mu0, who + "mu0");
    detail::check_size(lambda0, me_, 1, who + "lambda0");
    detail::check_finite(lambda0, who + "lambda0");
    U_ = U0;
    mu_ = mu0;
    lambda_ = lambda0;
    start_set_ = true;
  }
  /// Start point for a QP without equality constraints.
  void set_start(const Eigen::Ref<const Vector>& U0, const Eigen::Ref<const Vector>& mu0) {
    set_start(U0, mu0, Eigen::Map<const Vector>(static_cast<const Scalar*>(nullptr), 0));
  }
  /// Next solve starts from U = 0, mu = 0, lambda = 0.
  void reset_warm_start() {
    U_.setZero();
    mu_.setZero();
    lambda_.setZero();
  }

  /// U after the last solve (n).
  const Vector& solution() const { return U_; }
  /// mu after the last solve (m).
  const Vector& multipliers() const { return mu_; }
  /// lambda after the last solve (m_eq).
  const Vector& eq_multipliers() const { return lambda_; }
  /// Status of the last solve (not_run before the first).
  QpStatus status() const { return status_; }
  /// Iterations run by the last solve (<= max_iterations; fewer only with a tolerance).
  int iterations() const { return iterations_; }
  /// max( max(AU - b)+, |A_eq U - b_eq|inf ) at the result (absolute).
  Scalar primal_infeasibility() const { return kkt_.primal_infeasibility; }
  /// Absolute KKT residuals of the result (kkt_residuals).
  const KktResiduals<Scalar>& kkt() const { return kkt_; }
  /// Relative KKT residuals of the result (kkt_residuals_relative); status uses their max.
  const KktResiduals<Scalar>& kkt_relative() const { return kkt_rel_; }
  /// Largest relative KKT residual of the result.
  Scalar kkt_residual() const { return kkt_rel_.max(); }
  /// Settings in use.
  const Settings& settings() const { return settings_; }
  /// Bytes of heap memory held by the solver's matrices and workspaces.
  std::size_t memory_bytes() const {
    const Eigen::Index coefficients = H_.size() + A_.size() + Aeq_.size() + U_.size() +
                                      Unew_.size() + g_.size() + mu_.size() + gc_.size() +
                                      lambda_.size() + ge_.size();
    return static_cast<std::size_t>(coefficients) * sizeof(Scalar);
  }

 private:
  static Scalar inf() { return std::numeric_limits<Scalar>::infinity(); }

  template <typename DH, typename DA, typename DE>
  static Eigen::LLT<Matrix> validate(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                                     const Eigen::MatrixBase<DE>& A_eq, const std::string& who) {
    detail::require(H.rows() >= 1, who + "H: must have at least one row");
    detail::check_symmetric(H, who + "H");
    const Eigen::Index n = H.rows();
    if (A.rows() > 0) detail::check_size(A, -1, n, who + "A");
    detail::check_finite(A, who + "A");
    if (A_eq.rows() > 0) detail::check_size(A_eq, -1, n, who + "A_eq");
    detail::check_finite(A_eq, who + "A_eq");
    Eigen::LLT<Matrix> llt{Matrix(H)};
    detail::require(
        llt.info() == Eigen::Success && llt.matrixLLT().diagonal().minCoeff() > Scalar(0),
        who + "H: not positive definite (Cholesky factorization failed)");
    return llt;
  }

  template <typename DH, typename DA, typename DE>
  void init(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
            const Eigen::MatrixBase<DE>& A_eq, const Settings& settings) {
    const std::string who = "LagrangianSolver: ";
    validate(H, A, A_eq, who);
    auto finite = [](Scalar v) { return std::isfinite(static_cast<double>(v)); };
    detail::require(
        settings.alpha > Scalar(0) && finite(settings.alpha),
        detail::cat(who, "settings.alpha: must be positive and finite, got ", settings.alpha));
    detail::require(
        settings.beta > Scalar(0) && finite(settings.beta),
        detail::cat(who, "settings.beta: must be positive and finite, got ", settings.beta));
    detail::require(
        settings.max_iterations >= 0,
        detail::cat(who, "settings.max_iterations: must be >= 0, got ", settings.max_iterations));
    detail::require(
        settings.tolerance >= Scalar(0) && finite(settings.tolerance),
        detail::cat(who, "settings.tolerance: must be >= 0 and finite, got ", settings.tolerance));
    detail::require(settings.kkt_tolerance > Scalar(0) && std::isfinite(settings.kkt_tolerance),
                    detail::cat(who, "settings.kkt_tolerance: must be positive and finite, got ",
                                settings.kkt_tolerance));
    settings_ = settings;
    n_ = H.rows();
    m_ = A.rows();
    me_ = A_eq.rows();
    H_ = H;
    A_.resize(m_, n_);
    if (m_ > 0) A_ = A;
    Aeq_.resize(me_, n_);
    if (me_ > 0) Aeq_ = A_eq;
    U_.setZero(n_);
    Unew_.setZero(n_);
    g_.setZero(n_);
    mu_.setZero(m_);
    gc_.setZero(m_);
    lambda_.setZero(me_);
    ge_.setZero(me_);
  }

  Settings settings_;
  Eigen::Index n_ = 0, m_ = 0, me_ = 0;
  Matrix H_, A_, Aeq_;
  Vector U_, Unew_, g_, mu_, gc_, lambda_, ge_;
  KktResiduals<Scalar> kkt_, kkt_rel_;
  QpStatus status_ = QpStatus::not_run;
  int iterations_ = 0;
  bool start_set_ = false;
};

}  // namespace dmpc
