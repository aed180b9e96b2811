#pragma once
/// \file
/// \brief Exact dense strictly convex QP solver: the dual active-set method of Goldfarb and
/// Idnani (1983), with warm start from the previous active set.
///
///     min 1/2 U'HU + f'U   s.t.   A U <= b,   A_eq U = b_eq        (H symmetric positive definite)
///
/// H, A and A_eq are fixed at construction (in MPC they are constant: H = R + Z'QZ of eq. (35),
/// A the stacked constraint rows of eqs. (16), (21)–(23)); f, b, b_eq change at every solve.
/// The KKT conditions it meets are eq. (32) (SPP 5).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/qp/status.hpp"

namespace dmpc {

namespace detail {
/// Default absolute primal tolerance of the exact solver: 1e-10 in double, 1e-4 in float.
template <typename Scalar>
constexpr Scalar default_primal_tolerance() {
  return sizeof(Scalar) >= 8 ? Scalar(1e-10) : Scalar(1e-4);
}
/// Default relative stationarity / dual-sign tolerance of the exact solver: 1e-9 in double,
/// 1e-3 in float.
template <typename Scalar>
constexpr Scalar default_kkt_tolerance() {
  return sizeof(Scalar) >= 8 ? Scalar(1e-9) : Scalar(1e-3);
}
}  // namespace detail

/// \brief Settings of DualActiveSetSolver.
template <typename Scalar>
struct DualActiveSetSettings {
  /// Budget of active-set changes (one constraint added or dropped = one iteration) per solve.
  int max_iterations = 1000;
  /// Relative primal tolerance: row i holds when (A U - b)_i <= primal_tolerance * (|a_i| |U| +
  /// |b_i| + beta) + 16 eps (|b|inf + |a_i| |f|inf / max H_ii) (Euclidean norms: the size of the
  /// rounding in a_i'U and b_i, so the test does not change when a row or the data is scaled;
  /// the last term is the rounding level of the data, over the finite entries of b, and of U,
  /// which is formed from terms of the size of H^{-1} f — it lets an optimum U = 0 on rows
  /// 0 <= 0 pass; beta is the scale of the data b was computed from, see
  /// DualActiveSetSolver::set_rhs_scale, 0 unless a caller sets it). An active row must meet it
  /// on both sides, |a_i'U - b_i| <= the same bound; equalities meet
  /// primal_tolerance * (|a_i| |U| + |b_eq,i|) + 16 eps |a_i| |f|inf / max H_ii on both sides.
  /// The term |a_i| |f|inf / max H_ii is global (the rounding of U along the steps from the
  /// unconstrained optimum); when a row passes only thanks to it, U is formed anew from the
  /// working set, and an inactive row must then pass with sum_j |a_ij| uf_j in its place,
  /// uf_j = 16 eps (|J1| |J1'HU| + |J| |J|'|f|)_j the size of the terms that form U_j there
  /// (J J' = H^{-1}; J1 spans the active normals): an entry of U decoupled from a huge one is
  /// held to its own scale.
  Scalar primal_tolerance = detail::default_primal_tolerance<Scalar>();
  /// Relative tolerance of the checks made before `optimal` is returned: stationarity
  /// |HU + f + A'mu + A_eq'lambda|inf <= kkt_tolerance * S (once refinement, refactoring and a
  /// cold restart cannot reach that: <= kkt_tolerance * S + 16 eps (|H|inf |U|inf +
  /// max_j (|A_eq|'|lambda|)_j), the rounding level of H U and of A_eq'lambda, whose terms
  /// cancel on nearly flat directions of H or on nearly dependent equality rows) and every
  /// multiplier
  /// mu_i |a_i| >= -kkt_tolerance * S, with S = max(|HU|inf, |f|inf, |A'mu|inf,
  /// |A_eq'lambda|inf) (the size of the terms that cancel, as in kkt_residuals_relative). Also the
  /// relative margin an infeasibility certificate must have (see infeasibility_certificate()).
  Scalar kkt_tolerance = detail::default_kkt_tolerance<Scalar>();
  /// A constraint normal a is treated as linearly dependent on the active normals when the part
  /// of d = L^{-1}a orthogonal to them is below dependency_tolerance * |d|. A row being added is
  /// also treated as dependent when that part is below both sqrt(dependency_tolerance) * |d| and
  /// dependency_tolerance * sum_k |c_k| |L^{-1}a_k| (c: the coefficients of d's projection on the
  /// active normals a_k; a combination with large, cancelling coefficients carries the factor's
  /// rounding times them) and the full step it implies is longer, in the H metric, than 1e4
  /// times |U|_H + |b_p| / |d| + |L^{-1} f| (equality rows at construction and the rows of a
  /// refactorization use the first test only).
  Scalar dependency_tolerance = Scalar(1e4) * Eigen::NumTraits<Scalar>::epsilon();
  /// Start each solve from the previous solve's active set (recomputing U and the multipliers
  /// for the new f, b, b_eq, and dropping rows whose multiplier turns negative).
  bool warm_start = true;
  /// The factor J is rebuilt from the current active set once this many elementary rotations
  /// (a reflection on k coordinates counts k) have updated it since the last rebuild or cold
  /// start; bounds the rounding drift of the updated factorization. 0 = never.
  long long refresh_rotations = 2000000;
};

/// \brief Dual active-set QP solver (Goldfarb–Idnani): exact solution of the strictly convex
/// dense QP in a finite number of active-set changes.
///
/// Method. With H = LL' (computed once) the solver keeps J = L^{-T}Q and an upper-triangular R
/// with L^{-1}N = Q[R; 0], where the columns of N are the q active normals (equalities first,
/// never dropped). Starting from a dual-feasible point (U minimises the objective with the active
/// rows held as equalities, every inequality multiplier >= 0), each iteration takes a violated
/// inactive row p (the most violated by (a_p'U - b_p)/|a_p|, see below) and moves along
///   z = -J2 J2' a_p (primal),  r = R^{-1} J1' a_p (dual, active multipliers change by -t r),
/// with the largest step t that keeps the multipliers >= 0 (dropping the row that blocks) or
/// makes row p active (adding it). Adding updates J by one Householder reflection, dropping
/// restores R's triangular form with Givens rotations: O(n^2) per change, no refactorization.
/// Infeasibility is detected when p is linearly dependent on the active rows and no active
/// multiplier can decrease: then a_p = N r with r <= 0 on the active inequalities, and
/// y = e_p - r is a Farkas certificate, reported only if it passes its relative test.
///
/// Verification. Before `optimal` is returned every condition is checked with tolerances
/// relative to the data (see DualActiveSetSettings): rows one-sided (inactive) or two-sided
/// (active, equalities), multiplier signs and stationarity; a failure is repaired (refinement,
/// dropping a negative multiplier, refactoring) and A U evaluated again, at most three times and
/// then once more from a cold start; what still fails is `inaccurate`.
///
/// Warm start. H, A, A_eq are constant, so the factorization of the final active set is kept:
/// the next solve recomputes U and the multipliers on that set for the new data in O(n^2),
/// drops the rows whose multiplier became negative (the start stays dual feasible, so the
/// result is the same optimum as a cold solve), and continues from there.
///
/// Cost per iteration. The rows of A are stored once per distinct direction (rows that differ
/// only in sign, like [-Z; Z] of eq. (23), share it; one-nonzero rows are bounds costing O(1)),
/// with structural trailing zeros skipped (Z is block lower triangular). After one full
/// evaluation of A U the rows it found violated are tried first (a dot product each); A U is
/// evaluated in full again only when none of them is violated, and optimality is declared only
/// after a full evaluation.
///
/// Real time: solve() does not allocate; workspaces are sized in the constructor (at most n
/// active rows). solve() never throws: it returns a QpStatus.
/// \tparam Scalar float or double
template <typename Scalar = double>
class DualActiveSetSolver {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;  ///< dense matrix
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;               ///< dense vector
  using IndexVector = Eigen::Matrix<int, Eigen::Dynamic, 1>;             ///< row indices
  using Settings = DualActiveSetSettings<Scalar>;                        ///< solver settings

  /// \brief Builds the solver for fixed H (n x n, symmetric positive definite), A (m x n, m >= 0)
  /// and A_eq (m_eq x n, m_eq >= 0): factors H and the equality rows.
  /// \throws std::invalid_argument naming H, A, A_eq or settings on a wrong size, a non-finite
  /// entry, an H that is not symmetric positive definite, or an invalid setting.
  /// Linearly dependent equality rows do not throw: a row implied by the others is ignored when
  /// b_eq is consistent with it, and the solve is `infeasible` (with a certificate) otherwise.
  template <typename DH, typename DA, typename DE>
  DualActiveSetSolver(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                      const Eigen::MatrixBase<DE>& A_eq, const Settings& settings = Settings()) {
    // One instantiation of init; a MatrixX argument is bound, not copied.
    init(detail::dynamic_view(H), detail::dynamic_view(A), detail::dynamic_view(A_eq), settings);
  }

  /// Builds the solver for a QP without equality constraints (see the main constructor).
  template <typename DH, typename DA>
  DualActiveSetSolver(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<DA>& A,
                      const Settings& settings = Settings()) {
    init(detail::dynamic_view(H), detail::dynamic_view(A), Matrix(0, H.cols()), settings);
  }

  /// \brief Solves the QP for new data f (n), b (m; entries may be +inf: row ignored) and
  /// b_eq (m_eq). Does not allocate, never throws.
  /// \return
  /// - optimal: verified before returning — every row within the relative primal tolerance
  ///   (inactive rows one-sided, active rows and equalities two-sided), every multiplier
  ///   nonnegative and the stationarity residual within kkt_tolerance (see Settings);
  /// - infeasible: only with a Farkas certificate that passes infeasibility_certificate()'s
  ///   relative test (also for inconsistent dependent equalities, see equalities_dependent());
  /// - inaccurate: the checks above still fail after iterative refinement, a refactorization
  ///   and a cold restart (rounding on extremely ill-conditioned data); solution() is the last
  ///   point, not certified;
  /// - max_iterations: the budget of active-set changes was used up;
  /// - invalid_input: wrong size, NaN or infinite f / b_eq, NaN or -inf in b (the previous
  ///   solution and warm start are kept).
  QpStatus solve(const Eigen::Ref<const Vector>& f, const Eigen::Ref<const Vector>& b,
                 const Eigen::Ref<const Vector>& b_eq);

  /// Solves a QP without equality constraints (m_eq must be 0, otherwise invalid_input).
  QpStatus solve(const Eigen::Ref<const Vector>& f, const Eigen::Ref<const Vector>& b) {
    return solve(f, b, Eigen::Map<const Vector>(static_cast<const Scalar*>(nullptr), 0));
  }

  /// Primal solution U (n) of the last solve (meaningful when status() is optimal).
  const Vector& solution() const { return U_; }
  /// Inequality multipliers mu (m, zero on inactive rows), HU + f + A'mu + A_eq'lambda = 0.
  const Vector& multipliers() const { return mu_; }
  /// Equality multipliers lambda (m_eq).
  const Vector& eq_multipliers() const { return lambda_; }
  /// \brief Farkas certificate of the last `infeasible` solve (zero after any other status):
  /// y >= 0 (m entries) with A'y + A_eq'y_eq = 0 and b'y + b_eq'y_eq < 0 to the relative test of
  /// farkas_residuals() (qp/kkt.hpp) with kkt_tolerance. No U can then be feasible: it would
  /// give 0 <= y'(b - AU) + y_eq'(b_eq - A_eq U) = b'y + b_eq'y_eq < 0. Every `infeasible`
  /// has one (for inconsistent dependent equalities y = 0 and y_eq = ±(e_i − c), see
  /// equalities_dependent()).
  const Vector& infeasibility_certificate() const { return y_; }
  /// Equality part y_eq (m_eq entries, any sign) of infeasibility_certificate().
  const Vector& eq_infeasibility_certificate() const { return yeq_; }
  /// Status of the last solve (not_run before the first).
  QpStatus status() const { return status_; }
  /// Active-set changes (rows added + rows dropped) in the last solve.
  int iterations() const { return iterations_; }
  /// Whether some equality rows were found linearly dependent on the ones before them (more rows
  /// than variables, or a row within dependency_tolerance of the span of the others in the
  /// H^{-1} metric). Such a row is implied by the others when b_eq is consistent with the
  /// dependency (it is then ignored, multiplier 0); otherwise the solve is `infeasible` with a
  /// certificate on the equalities.
  bool equalities_dependent() const { return eq_dependent_; }
  /// Objective 1/2 U'HU + f'U at the last solution (O(n^2), does not allocate).
  Scalar objective() const {
    Scalar v = 0;
    for (Eigen::Index j = 0; j < n_; ++j) v += U_(j) * (Scalar(0.5) * H_.col(j).dot(U_) + f_(j));
    return v;
  }
  /// Number of active inequality rows at the last solution.
  int num_active() const { return static_cast<int>(q_ - qe_); }
  /// Indices (into the rows of A) of the active inequality rows, in the order they were added.
  Eigen::VectorBlock<const IndexVector> active_set() const {
    return active_.segment(qe_, q_ - qe_);
  }
  /// Forget the stored active set: the next solve starts cold (equalities only).
  void reset_warm_start() { warm_valid_ = false; }

  /// \brief New H, A and A_eq of the same sizes for a QP with the same row structure: a model
  /// that changes (LTV or adaptive MPC) changes the predicted rows of A but not which rows are
  /// bounds, which rows are copies or negatives of one another (the [−G; G] stacking) or where a
  /// row's last nonzero can be. Refactors without allocating and drops the warm start. Never
  /// throws; false, keeping the old problem, on a size mismatch, a non-finite entry, a
  /// different structure (build a new solver then) or an H that is not positive definite.
  bool update_problem(const Eigen::Ref<const Matrix>& H, const Eigen::Ref<const Matrix>& A,
                      const Eigen::Ref<const Matrix>& A_eq);

  /// \brief Replaces H by a new symmetric positive definite matrix of the same size and
  /// refactors (H = L L', J = L^{-T}, the equality rows) without allocating: MPC whose weights
  /// change online. The warm start is dropped. Never throws; returns false and keeps the old H
  /// (refactored) on a wrong size, a non-finite or non-symmetric entry, or an H that is not
  /// numerically positive definite.
  bool update_hessian(const Eigen::Ref<const Matrix>& H);
  /// \brief Magnitude beta >= 0 of the constant data the right-hand sides b are formed from
  /// (0 by default): every row's tolerance gains primal_tolerance * beta. A caller whose b is
  /// computed by cancellation — the `Controller` forms b = limits − B_x x, and passes its largest
  /// finite limit — knows that b is exact only to that scale, so a row 0 <= 1e-14 (formed as
  /// 0.3 − 0.3) is not called violated, nor the QP infeasible. Ignored if negative or not finite.
  void set_rhs_scale(Scalar beta) {
    if (beta >= Scalar(0) && std::isfinite(static_cast<double>(beta))) rhs_scale_ = beta;
  }
  /// The beta of set_rhs_scale().
  Scalar rhs_scale() const { return rhs_scale_; }
  /// Settings in use.
  const Settings& settings() const { return settings_; }
  /// Number of variables n, inequality rows m, equality rows m_eq.
  Eigen::Index num_variables() const { return n_; }
  /// Rows of A (inequalities), as given to the constructor.
  Eigen::Index num_inequalities() const { return m_; }
  /// Rows of A_eq (equalities).
  Eigen::Index num_equalities() const { return me_; }
  /// Bytes of heap memory held by the solver: its matrices (H, the factors J and R, the
  /// compressed rows), vectors and workspaces, computed from their sizes.
  std::size_t memory_bytes() const {
    const Eigen::Index scalars =
        H_.size() + Aeq_.size() + Dt_.size() + D_.size() + J_.size() + Jeq_.size() + R_.size() +
        inv_norm_.size() + coef_.size() + v_.size() + d_.size() + z_.size() + r_.size() +
        rcn_.size() + uf_.size() + w_.size() + u_.size() + U_.size() + f_.size() + mu_.size() +
        lambda_.size() + b_.size() + bw_.size() + s_.size() + nrm_.size() + eq_nrm_.size() +
        g_.size() + y_.size() + yeq_.size() + eq_coef_.size();
    const Eigen::Index ints = idx_.size() + cand_.size() + len_.size() + start_.size() +
                              eq_dep_.size() + active_.size() + saved_.size() + rep_.size();
    return static_cast<std::size_t>(scalars) * sizeof(Scalar) +
           static_cast<std::size_t>(ints) * sizeof(int) + ref_.capacity() * sizeof(Eigen::Index) +
           is_active_.capacity();
  }

 private:
  void init(const Matrix& H, const Matrix& A, const Matrix& A_eq, const Settings& settings);

  // Factors H = L L' into J = L^{-T} (a triangular solve with the identity, never used to solve
  // with H) with the equality rows added (R_ is the workspace for L), sets q_ = m_eq, max H_ii
  // and |H|inf; false if H is not numerically positive definite. Does not allocate once the
  // workspaces have their sizes (init gives them).
  bool factor(const Eigen::Ref<const Matrix>& H) { return factor(H, Aeq_); }
  bool factor(const Eigen::Ref<const Matrix>& H, const Eigen::Ref<const Matrix>& A_eq) {
    R_ = H;
    const Scalar hmax = detail::max_abs(H.diagonal());
    bool pd = detail::cholesky_in_place(R_);
    if (pd) {
      const Scalar lmin = R_.diagonal().minCoeff();
      pd =
          lmin > Scalar(0) && lmin * lmin > Scalar(n_) * Eigen::NumTraits<Scalar>::epsilon() * hmax;
    }
    if (!pd) return false;
    hmax_ = hmax;
    hrow_ = detail::max_abs_row_sum<Scalar>(H);
    J_.setIdentity();
    detail::solve_lower_transpose_in_place(R_, J_);
    R_.setZero();
    add_equalities(A_eq);
    for (Eigen::Index k = q_; k < n_; ++k) active_(k) = -1;
    Jeq_ = J_;
    rotations_since_refresh_ = 0;
    warm_valid_ = false;
    status_ = QpStatus::not_run;
    return true;
  }

  // Adds the equality rows to the factor (R_ zero, J_ = L^{-T}, q_ = 0 on entry). A row within
  // dependency_tolerance of the span of the rows before it is not added: its coefficients c
  // (a_i = sum_k c_k a_{active k}) go to column i of eq_coef_, and every solve checks that b_eq
  // is consistent with them (otherwise: infeasible, with a certificate). Does not allocate.
  void add_equalities(const Eigen::Ref<const Matrix>& A_eq) {
    q_ = 0;
    eq_dependent_ = false;
    for (Eigen::Index i = 0; i < me_; ++i) {
      w_ = A_eq.row(i).transpose();
      detail::gemv_t(n_, n_, J_.data(), n_, w_.data(), d_.data(), Scalar(1), false);
      if (is_dependent() || q_ == n_) {  // is_dependent() sets r_ = R^{-1} d1
        eq_dependent_ = true;
        eq_dep_(i) = 1;
        eq_coef_.col(i).setZero();
        for (Eigen::Index k = 0; k < q_; ++k) eq_coef_(active_(k), i) = r_(k);
      } else {
        eq_dep_(i) = 0;
        add_factor(false);
        active_(q_) = static_cast<int>(i);
        ++q_;
      }
    }
    qe_ = q_;
  }

  // Dependent equality rows: b_eq,i must equal sum_k c_k b_eq,k (to the relative primal
  // tolerance); the first that does not gives the certificate y_eq = ±(e_i - c). False then.
  bool dependent_equalities_consistent(const Eigen::Ref<const Vector>& b_eq) {
    const Scalar ptol = settings_.primal_tolerance;
    for (Eigen::Index i = 0; i < me_; ++i) {
      if (!eq_dep_(i)) continue;
      Scalar rho = b_eq(i), scale = std::abs(b_eq(i));
      for (Eigen::Index k = 0; k < qe_; ++k) {
        const Eigen::Index j = active_(k);
        rho -= eq_coef_(j, i) * b_eq(j);
        scale += std::abs(eq_coef_(j, i) * b_eq(j));
      }
      if (std::abs(rho) <= ptol * scale) continue;
      y_.setZero();
      yeq_.setZero();
      const Scalar sign = rho > Scalar(0) ? Scalar(-1) : Scalar(1);  // gap = sign * rho < 0
      yeq_(i) = sign;
      for (Eigen::Index k = 0; k < qe_; ++k) yeq_(active_(k)) = -sign * eq_coef_(active_(k), i);
      certified_ = true;
      return false;
    }
    return true;
  }

  // Whether A has the structure the compressed rows describe (see update_problem); fills
  // rep_ with a representative row of each direction.
  bool same_structure(const Eigen::Ref<const Matrix>& A) {
    rep_.setConstant(-1);
    for (Eigen::Index i = 0; i < m_; ++i) {
      const Eigen::Index r = ref_[static_cast<std::size_t>(i)];
      if (r < 0) {  // a bound: one nonzero, in column -1 - r
        const Eigen::Index j = -1 - r;
        for (Eigen::Index c = 0; c < n_; ++c)
          if ((c == j) != (A(i, c) != Scalar(0))) return false;
        continue;
      }
      if (rep_(r) < 0) {
        for (Eigen::Index c = len_(r); c < n_; ++c)
          if (A(i, c) != Scalar(0)) return false;
        bool nonzero = false;
        for (Eigen::Index c = 0; c < len_(r) && !nonzero; ++c) nonzero = A(i, c) != Scalar(0);
        if (!nonzero) return false;
        rep_(r) = static_cast<int>(i);
        continue;
      }
      const Eigen::Index p = rep_(r);
      const Scalar sign = coef_(i) * coef_(p);  // ±1 for direction rows
      for (Eigen::Index c = 0; c < n_; ++c)
        if (A(i, c) != sign * A(p, c)) return false;
    }
    return true;
  }

  // Also sets floor_ = 16 eps |b|inf over the finite entries of b + ptol rhs_scale_, and
  // f_floor_ = 16 eps |f|inf / max H_ii (see u_tolerance()).
  bool valid_input(const Eigen::Ref<const Vector>& f, const Eigen::Ref<const Vector>& b,
                   const Eigen::Ref<const Vector>& b_eq) {
    if (f.size() != n_ || b.size() != m_ || b_eq.size() != me_) return false;
    Scalar fmax = 0;
    for (Eigen::Index i = 0; i < n_; ++i) {
      if (!std::isfinite(f(i))) return false;
      fmax = std::max(fmax, std::abs(f(i)));
    }
    f_floor_ = Scalar(16) * Eigen::NumTraits<Scalar>::epsilon() * fmax / hmax_;
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    Scalar bmax = 0;
    for (Eigen::Index i = 0; i < m_; ++i) {
      const Scalar bi = b(i);
      if (std::isnan(bi) || bi == -inf) return false;
      if (bi != inf) bmax = std::max(bmax, std::abs(bi));
    }
    floor_ = Scalar(16) * Eigen::NumTraits<Scalar>::epsilon() * bmax +
             settings_.primal_tolerance * rhs_scale_;
    for (Eigen::Index i = 0; i < me_; ++i)
      if (!std::isfinite(b_eq(i))) return false;
    return true;
  }

  // True when d = J'a has a negligible component d2 (entries q_..n-1) outside the span of the
  // active normals; sets r_ = R^{-1} d1, the coefficients c of d's projection on the active
  // normals (a = sum_k c_k a_k + J2 d2), and *d2_out = |d2|^2. Negligible: |d2| <= dep |d|
  // (dep = dependency_tolerance). *suspect (when asked): not negligible, but |d2| <= sqrt(dep)
  // |d| and |d2| <= dep sum_k |c_k| |R(:,k)|, where |R(:,k)| = |J'a_k| (kept in rcn_): d2 is
  // then at the rounding level of the combination (solve() decides by the step it would give). The
  // second term matters for rows that are combinations with large, cancelling coefficients (the
  // output rows of a long horizon, duplicated inputs): J2'a_k is zero only to the factor's
  // rounding, relative to |R(:,k)|, and enters d2 multiplied by c_k — a truly dependent row then
  // shows |d2| / |d| far above the rounding of one product (seen: 8e-10, with |c| up to 8e3), and
  // its "full step" sp / |d2|^2 throws U out by orders of magnitude.
  bool is_dependent(Scalar* d2_out = nullptr, bool* suspect = nullptr) {
    const Eigen::Index nq = n_ - q_;
    const Scalar d2 = detail::dot(d_.data() + q_, d_.data() + q_, nq);
    const Scalar dn = d2 + detail::dot(d_.data(), d_.data(), q_);
    r_.head(q_) = d_.head(q_);
    solve_R(r_);
    if (d2_out) *d2_out = d2;
    const Scalar dep = settings_.dependency_tolerance;
    const bool plain = dn == Scalar(0) || !(d2 > dep * dep * dn);
    if (suspect) {
      *suspect = false;
      if (!plain && !(d2 > dep * dn)) {  // the combination's size only for near rows
        Scalar cm = 0;
        for (Eigen::Index k = 0; k < q_; ++k) cm += std::abs(r_(k)) * rcn_(k);
        *suspect = !(d2 > dep * dep * cm * cm);
      }
    }
    return plain;
  }

  // Whether the full step for row p (violation sp, |d2|^2 = d2 with d_ = J'a_p) is longer, in
  // the H metric, than 1e4 (|U|_H + |b_p| / |d| + |L^{-1} f|) (see solve()). O(n^2); only for
  // suspect rows. Uses g_ (free inside an iteration).
  bool absurd_step(Eigen::Index p, Scalar sp, Scalar d2) {
    detail::gemv(n_, n_, H_.data(), n_, U_.data(), g_.data(), Scalar(1), false);
    Scalar uh = U_.dot(g_), fl = 0;
    for (Eigen::Index k = 0; k < n_; ++k) {
      const Scalar c = detail::dot(J_.col(k).data(), f_.data(), n_);
      fl += c * c;
    }
    const Scalar dn = detail::dot(d_.data(), d_.data(), n_);
    const Scalar scale =
        std::sqrt(std::max(uh, Scalar(0))) + std::abs(b_(p)) / std::sqrt(dn) + std::sqrt(fl);
    return sp > Scalar(1e4) * scale * std::sqrt(d2);
  }

  // Rotates columns i, k of J (J <- J G); c, s from make_givens.
  void rotate_J(Eigen::Index i, Eigen::Index k, Scalar c, Scalar s) {
    Scalar* a = J_.col(i).data();
    Scalar* e = J_.col(k).data();
    for (Eigen::Index r = 0; r < n_; ++r) {
      const Scalar x = a[r], y = e[r];
      a[r] = c * x + s * y;
      e[r] = c * y - s * x;
    }
    ++rotations_since_refresh_;
  }

  // Rotation with c x + s y = rho, c y - s x = 0 (y != 0); scaled so that tiny or huge
  // entries neither underflow nor overflow.
  static void make_givens(Scalar x, Scalar y, Scalar& c, Scalar& s, Scalar& rho) {
    const Scalar ax = std::abs(x), ay = std::abs(y);
    const Scalar big = std::max(ax, ay), small = std::min(ax, ay);
    const Scalar ratio = small / big;
    rho = big * std::sqrt(Scalar(1) + ratio * ratio);
    c = x / rho;
    s = y / rho;
  }

  // Appends the new row to the factorization at position q_ (d_ = J'a): a Householder
  // reflection P on coordinates q_..n-1 maps d2 = d(q_..n-1) to alpha e_1, J2 <- J2 P, and
  // R(:, q_) = (d1, alpha). When have_z, z_ already holds J2 d2 (the primal step direction), so
  // J2 v costs O(n). Does not change q_; overwrites z_.
  void add_factor(bool have_z) {
    const Eigen::Index nq = n_ - q_;
    rcn_(q_) = std::sqrt(detail::dot(d_.data(), d_.data(), n_));  // |R(:, q_)| = |d|
    if (nq > 1) {
      Scalar* v = d_.data() + q_;
      const Scalar norm = std::sqrt(detail::dot(v, v, nq));
      const Scalar alpha = v[0] >= Scalar(0) ? -norm : norm;
      if (!have_z) J2_times_d(nq);
      detail::axpy(n_, -alpha, J_.col(q_).data(), z_.data());  // J2 v with v = d2 - alpha e_1
      z_ *= Scalar(1) / (norm * (norm + std::abs(v[0])));      // 2 / v'v
      v[0] -= alpha;
      for (Eigen::Index j = 0; j < nq; ++j)  // J2 <- J2 - z v'
        if (v[j] != Scalar(0)) detail::axpy(n_, -v[j], z_.data(), J_.col(q_ + j).data());
      v[0] = alpha;
      for (Eigen::Index j = 1; j < nq; ++j) v[j] = Scalar(0);
      rotations_since_refresh_ += nq;
    }
    R_.col(q_).head(q_ + 1) = d_.head(q_ + 1);
  }

  // Adds inequality row p with multiplier up (d_ holds J'a_p; z_ holds J2 d2 when have_z).
  void add(Eigen::Index p, Scalar up, bool have_z) {
    add_factor(have_z);
    active_(q_) = static_cast<int>(p);
    u_(q_) = up;
    is_active_[static_cast<std::size_t>(p)] = 1;
    bw_(p) = std::numeric_limits<Scalar>::infinity();
    ++q_;
  }

  // Removes active position k (>= qe_) and retriangularizes R; when rotate_d, d_ = J'a is
  // carried through the same rotations so it stays J'a for the updated J.
  void drop(Eigen::Index k, bool rotate_d) {
    is_active_[static_cast<std::size_t>(active_(k))] = 0;
    bw_(active_(k)) = b_(active_(k));
    for (Eigen::Index j = k; j + 1 < q_; ++j) {
      R_.col(j).head(j + 2) = R_.col(j + 1).head(j + 2);
      active_(j) = active_(j + 1);
      u_(j) = u_(j + 1);
      rcn_(j) = rcn_(j + 1);  // the rotations below keep the norms of R's columns
    }
    R_.col(q_ - 1).head(q_).setZero();
    for (Eigen::Index j = k; j + 1 < q_; ++j) {
      const Scalar y = R_(j + 1, j);
      if (y == Scalar(0)) continue;
      Scalar c, s, rho;
      make_givens(R_(j, j), y, c, s, rho);
      R_(j, j) = rho;
      R_(j + 1, j) = 0;
      for (Eigen::Index col = j + 1; col + 1 < q_; ++col) {
        const Scalar x0 = R_(j, col), x1 = R_(j + 1, col);
        R_(j, col) = c * x0 + s * x1;
        R_(j + 1, col) = c * x1 - s * x0;
      }
      rotate_J(j, j + 1, c, s);
      if (rotate_d) {
        const Scalar x0 = d_(j), x1 = d_(j + 1);
        d_(j) = c * x0 + s * x1;
        d_(j + 1) = c * x1 - s * x0;
      }
    }
    --q_;
    active_(q_) = -1;
  }

  // Stores the rows of A compactly: a row with one nonzero is a bound coef * e_j; other rows
  // are kept once per direction up to sign (MPC stacks [-G; G], eqs. (21), (23)), so A U costs
  // one product with the distinct directions.
  // Whether row i of A equals s times row r (s = ±1), entry by entry (a loop: Eigen's row
  // comparison instantiates two expression types per sign in every user TU).
  static bool same_row(const Matrix& A, Eigen::Index i, Eigen::Index r, Scalar s) {
    for (Eigen::Index j = 0; j < A.cols(); ++j)
      if (!(A(i, j) == s * A(r, j))) return false;
    return true;
  }
  void compress_rows(const Matrix& A) {
    inv_norm_.resize(m_);
    nrm_.resize(m_);
    coef_.resize(m_);
    ref_.assign(static_cast<std::size_t>(m_), -1);
    // Per row: squared norm, nonzero count, last nonzero column and the sort key, in one pass
    // down the columns (A is column-major: a pass along the rows strides m entries per access,
    // which dominated the construction of long horizons).
    const std::size_t mz = static_cast<std::size_t>(m_);
    std::vector<Scalar> sq(mz, Scalar(0)), rkey(mz, Scalar(0));
    std::vector<Eigen::Index> nnz(mz, 0), lastc(mz, 0);
    for (Eigen::Index j = 0; j < n_; ++j) {
      const Scalar wj = Scalar(1) + Scalar(0.6180339887) * Scalar(j);
      const Scalar* a = A.col(j).data();
      for (std::size_t i = 0; i < mz; ++i) {
        const Scalar v = a[i];
        sq[i] += v * v;
        rkey[i] += std::abs(v) * wj;
        if (v != Scalar(0)) {
          ++nnz[i];
          lastc[i] = j;
        }
      }
    }
    std::vector<std::pair<Scalar, Eigen::Index>> keys;
    for (Eigen::Index i = 0; i < m_; ++i) {
      const std::size_t iz = static_cast<std::size_t>(i);
      const Scalar nrm = std::sqrt(sq[iz]);
      nrm_(i) = nrm;
      inv_norm_(i) = nrm > Scalar(0) ? Scalar(1) / nrm : Scalar(1);
      if (nnz[iz] <= 1) {
        ref_[iz] = -1 - lastc[iz];
        coef_(i) = A(i, lastc[iz]);
      } else {
        keys.emplace_back(rkey[iz], i);
      }
    }
    std::sort(keys.begin(), keys.end());
    std::vector<Eigen::Index> rep_row;  // representative row of each direction
    std::size_t group = 0;
    for (std::size_t g = 0; g < keys.size(); ++g) {
      if (g == 0 || keys[g].first != keys[g - 1].first) group = rep_row.size();
      const Eigen::Index i = keys[g].second;
      for (std::size_t dir = group; dir < rep_row.size(); ++dir) {
        const Eigen::Index r = rep_row[dir];
        if (same_row(A, i, r, Scalar(1))) {
          ref_[static_cast<std::size_t>(i)] = static_cast<Eigen::Index>(dir);
          coef_(i) = 1;
          break;
        }
        if (same_row(A, i, r, Scalar(-1))) {
          ref_[static_cast<std::size_t>(i)] = static_cast<Eigen::Index>(dir);
          coef_(i) = -1;
          break;
        }
      }
      if (ref_[static_cast<std::size_t>(i)] < 0) {
        ref_[static_cast<std::size_t>(i)] = static_cast<Eigen::Index>(rep_row.size());
        coef_(i) = 1;
        rep_row.push_back(i);
      }
    }
    k_ = static_cast<Eigen::Index>(rep_row.size());
    // Order the directions by their last nonzero column, so that column j of D = Dt_' is zero
    // above row start_j: the lower block-triangular Z of eq. (9) costs about half a product.
    // A stable counting sort on the last column (0 … n − 1).
    std::vector<Eigen::Index> last(rep_row.size(), 0), order(rep_row.size());
    std::vector<std::size_t> first(static_cast<std::size_t>(n_) + 1, 0);
    for (std::size_t dir = 0; dir < rep_row.size(); ++dir) {
      last[dir] = lastc[static_cast<std::size_t>(rep_row[dir])];
      ++first[static_cast<std::size_t>(last[dir]) + 1];
    }
    for (std::size_t c = 1; c < first.size(); ++c) first[c] += first[c - 1];
    for (std::size_t dir = 0; dir < rep_row.size(); ++dir)
      order[first[static_cast<std::size_t>(last[dir])]++] = static_cast<Eigen::Index>(dir);
    std::vector<Eigen::Index> new_of_old(rep_row.size());
    for (std::size_t pos = 0; pos < order.size(); ++pos)
      new_of_old[static_cast<std::size_t>(order[pos])] = static_cast<Eigen::Index>(pos);
    for (auto& r : ref_)
      if (r >= 0) r = new_of_old[static_cast<std::size_t>(r)];
    Dt_.resize(n_, k_);
    len_.resize(k_);
    for (Eigen::Index pos = 0; pos < k_; ++pos) {
      const std::size_t old = static_cast<std::size_t>(order[static_cast<std::size_t>(pos)]);
      for (Eigen::Index j = 0; j < n_; ++j) Dt_(j, pos) = A(rep_row[old], j);
      len_(pos) = static_cast<int>(last[old] + 1);
    }
    D_.resize(k_, n_);  // D = Dt_' (loops: see same_row)
    for (Eigen::Index j = 0; j < n_; ++j)
      for (Eigen::Index pos = 0; pos < k_; ++pos) D_(pos, j) = Dt_(j, pos);
    // Column j of D is zero above row start_(j) (directions are sorted by length).
    start_.resize(n_);
    Eigen::Index start = 0;
    for (Eigen::Index j = 0; j < n_; ++j) {
      while (start < k_ && len_(start) <= j) ++start;
      start_(j) = static_cast<int>(start);
    }
    rep_.setConstant(k_, -1);
    idx_.resize(m_);
    for (Eigen::Index i = 0; i < m_; ++i) {
      const Eigen::Index r = ref_[static_cast<std::size_t>(i)];
      idx_(i) = static_cast<int>(r >= 0 ? r : k_ + (-1 - r));
    }
  }

  // v_(0..k) = D U, skipping the structural zeros above start_j in each column of D. Columns
  // are taken four at a time (start_ is nondecreasing and the entries of a block's later
  // columns between the block's start and their own are zeros), so v is read and written once
  // per four columns.
  void directions_times_U() {
    Scalar* __restrict v = v_.data();
    for (Eigen::Index i = 0; i < k_; ++i) v[i] = Scalar(0);
    Eigen::Index j = 0;
    for (; j + 4 <= n_; j += 4) {
      const Eigen::Index start = start_(j);
      const Scalar u0 = U_(j), u1 = U_(j + 1), u2 = U_(j + 2), u3 = U_(j + 3);
      const Scalar* __restrict c0 = D_.col(j).data();
      const Scalar* __restrict c1 = D_.col(j + 1).data();
      const Scalar* __restrict c2 = D_.col(j + 2).data();
      const Scalar* __restrict c3 = D_.col(j + 3).data();
      for (Eigen::Index i = start; i < k_; ++i)
        v[i] += (u0 * c0[i] + u1 * c1[i]) + (u2 * c2[i] + u3 * c3[i]);
    }
    for (; j < n_; ++j) {
      const Eigen::Index start = start_(j);
      const Scalar uj = U_(j);
      const Scalar* __restrict col = D_.col(j).data();
      for (Eigen::Index i = start; i < k_; ++i) v[i] += uj * col[i];
    }
  }

  // s_ = A U - bw_ from v_ = [Dt_'U; U] (a gather) and, in the same pass, the most violated
  // row p by s_i / |a_i| among those where s_ exceeds the row's relative tolerance ptol |bw_i| +
  // tu |a_i| + floor_ (tu = u_tolerance(); active rows have bw_ = +inf: s_ = -inf); returns its
  // score (0 and p = -1 when no row is violated). The other violated rows, in increasing order,
  // become the candidates cand_(0..ncand) tried next (ncand = 0 when they are more than m/4:
  // a full evaluation is then cheaper than the candidates). One pass over the rows.
  Scalar gather_violations(Scalar tu, Eigen::Index& p, Eigen::Index& ncand) {
    const Scalar* __restrict src = v_.data();
    const int* __restrict idx = idx_.data();
    const Scalar* __restrict cf = coef_.data();
    const Scalar* __restrict bw = bw_.data();
    const Scalar* __restrict nrm = nrm_.data();
    const Scalar* __restrict inv = inv_norm_.data();
    Scalar* __restrict viol = s_.data();
    int* __restrict cand = cand_.data();
    const Scalar ptol = settings_.primal_tolerance, fl = floor_, ffl = f_floor_;
    const int m = static_cast<int>(m_);
    const int keep = static_cast<int>(std::max<Eigen::Index>(1, m_ / 4)) + 1;  // cap + row p
    Scalar best = 0;
    int at = -1, count = 0;
    bool have_uf = false;
    gray_seen_ = false;
    for (int i = 0; i < m; ++i) {
      const Scalar v = cf[i] * src[idx[i]] - bw[i];
      viol[i] = v;
      const Scalar thr = ptol * std::abs(bw[i]) + tu * nrm[i] + fl;
      bool violated = v > thr;
      if (!violated && v > Scalar(0) && ffl > Scalar(0)) {
        // Within thr only thanks to f_floor_ |a_i| (global: the rounding of the largest terms
        // any entry of U is formed from, e.g. along the steps from the unconstrained optimum)?
        // Once U is formed anew from the working set (fresh_), the row's own bound decides: the
        // terms that form the entries of U it reads (u_rounding_into_uf()); before that, verify()
        // forms it anew. Without this a variable decoupled from a huge one (|f_j| / H_jj = 1e2
        // beside 6e21: a soft slack next to a huge input, fuzz seed 7) could leave its bound by
        // 1e2, and rows that pin U exactly could stand off by the huge one's rounding.
        const Scalar base = thr - ffl * nrm[i];
        if (v > base) {
          if (!fresh_) {
            gray_seen_ = true;  // verify() forms U anew first (Check::recompute)
          } else {
            if (!have_uf) {
              u_rounding_into_uf();
              have_uf = true;
            }
            violated = v > base + row_rounding(i);
          }
        }
      }
      if (violated) {
        const Scalar score = v * inv[i];
        if (score > best) {
          best = score;
          at = i;
        }
        if (count < keep) cand[count] = i;
        ++count;
      }
    }
    p = at;
    ncand = 0;
    if (at < 0 || count > keep) return best;  // none violated, or too many candidates
    for (int c = 0; c < count; ++c)
      if (cand[c] != at) cand[ncand++] = cand[c];
    return best;
  }

  // uf_ = 16 eps (|J1| |w| + |J| (|J|'|f|)) with w = J1'H U: the size of the terms that form
  // each entry of U = J1 w - J2 J2'f (solve_working_set; J'HJ = I gives w = J1'HU) and of the
  // unconstrained optimum -J J'f, i.e. U's rounding level at this working set, entry by entry
  // (the f terms over all of J: an entry pinned by the active rows near 0 while the cost pulls
  // it to O(|f|/H) is at the rounding of that, fuzz seed 3). O(n^2); uses w_, g_ (free between
  // iterations).
  void u_rounding_into_uf() {
    detail::gemv(n_, n_, H_.data(), n_, U_.data(), g_.data(), Scalar(1), false);  // g = H U
    for (Eigen::Index k = 0; k < n_; ++k) {
      const Scalar* col = J_.col(k).data();
      Scalar c = 0;
      for (Eigen::Index j = 0; j < n_; ++j) c += std::abs(col[j]) * std::abs(f_(j));
      if (k < q_) c += std::abs(detail::dot(col, g_.data(), n_));
      w_(k) = c;
    }
    uf_.setZero();
    for (Eigen::Index k = 0; k < n_; ++k) {
      const Scalar* col = J_.col(k).data();
      const Scalar c = w_(k);
      if (c == Scalar(0)) continue;
      for (Eigen::Index j = 0; j < n_; ++j) uf_(j) += std::abs(col[j]) * c;
    }
    uf_ *= Scalar(16) * Eigen::NumTraits<Scalar>::epsilon();
  }

  // Rounding level of a_i'U from uf_ (u_rounding_into_uf): sum_j |a_ij| uf_j.
  Scalar row_rounding(Eigen::Index i) const {
    const Eigen::Index r = ref_[static_cast<std::size_t>(i)];
    if (r < 0) return std::abs(coef_(i)) * uf_(-1 - r);
    const Scalar* a = Dt_.col(r).data();
    Scalar s = 0;
    for (Eigen::Index c = 0; c < len_(r); ++c) s += std::abs(a[c]) * uf_(c);
    return std::abs(coef_(i)) * s;
  }

  // a_i'U by one (short) dot product.
  Scalar row_times_U(Eigen::Index i) const {
    const Eigen::Index r = ref_[static_cast<std::size_t>(i)];
    if (r < 0) return coef_(i) * U_(-1 - r);
    const Eigen::Index len = len_(r);
    return coef_(i) * detail::dot(Dt_.col(r).data(), U_.data(), len);
  }

  // z_ = J2 d2: J's columns q_..n-1 times d_'s entries q_..n-1 (the primal step direction).
  void J2_times_d(Eigen::Index nq) {
    detail::gemv(n_, nq, J_.data() + q_ * n_, n_, d_.data() + q_, z_.data(), Scalar(1), false);
  }

  // d_ = J' a_p.
  void J_times_row(Eigen::Index p) {
    const Eigen::Index r = ref_[static_cast<std::size_t>(p)];
    if (r >= 0) {
      const Eigen::Index len = len_(r);
      detail::gemv_t(len, n_, J_.data(), n_, Dt_.col(r).data(), d_.data(), Scalar(1), false);
      if (coef_(p) != Scalar(1)) d_ *= coef_(p);
    } else {
      d_ = coef_(p) * J_.row(-1 - r).transpose();
    }
  }

  // x(0..q) <- R^{-1} x(0..q), back substitution by columns of R (q = active count).
  void solve_R(Vector& x) const {
    for (Eigen::Index j = q_ - 1; j >= 0; --j) {
      const Scalar xj = x(j) / R_(j, j);
      x(j) = xj;
      const Scalar* col = R_.col(j).data();
      for (Eigen::Index i = 0; i < j; ++i) x(i) -= xj * col[i];
    }
  }

  // x(0..q) <- R^{-T} x(0..q), forward substitution with dot products of columns of R.
  void solve_Rt(Vector& x) const {
    for (Eigen::Index j = 0; j < q_; ++j) {
      const Scalar* col = R_.col(j).data();
      Scalar acc = x(j);
      for (Eigen::Index i = 0; i < j; ++i) acc -= col[i] * x(i);
      x(j) = acc / R_(j, j);
    }
  }

  // U and the active multipliers u_ for the working set held as equalities:
  //   R'w = b_W,  U = J1 w - J2 J2' f,  R u = -(w + J1' f).
  void solve_working_set(const Eigen::Ref<const Vector>& b_eq) {
    detail::gemv_t(n_, n_, J_.data(), n_, f_.data(), d_.data(), Scalar(1), false);  // d_ = J'f
    for (Eigen::Index k = 0; k < q_; ++k) w_(k) = k < qe_ ? b_eq(active_(k)) : b_(active_(k));
    solve_Rt(w_);
    const Eigen::Index nq = n_ - q_;
    detail::gemv(n_, q_, J_.data(), n_, w_.data(), U_.data(), Scalar(1), false);
    detail::gemv(n_, nq, J_.data() + q_ * n_, n_, d_.data() + q_, U_.data(), Scalar(-1), true);
    u_.head(q_) = -(w_.head(q_) + d_.head(q_));
    solve_R(u_);
    fresh_ = true;
  }

  // Dual-feasible start: U and multipliers for the working set held as equalities; rows whose
  // multiplier is negative are dropped (and the solve repeated) until all are >= 0.
  void start_from_working_set(const Eigen::Ref<const Vector>& b_eq) {
    solve_working_set(b_eq);
    bool dropped = q_ > qe_;
    while (dropped) {
      dropped = false;
      for (Eigen::Index k = q_ - 1; k >= qe_; --k) {
        if (u_(k) < Scalar(0)) {
          drop(k, false);
          ++iterations_;
          dropped = true;
        }
      }
      if (dropped) solve_working_set(b_eq);
    }
  }

  // One step of iterative refinement of (U, u_) on the working set: with rho = N'U - b_W,
  // U -= J1 R^{-T} rho and u_ += R^{-1} R^{-T} rho (keeps HU + f + N u = 0).
  void refine_working_set(const Eigen::Ref<const Vector>& b_eq) {
    for (Eigen::Index k = 0; k < q_; ++k) {
      const Eigen::Index i = active_(k);
      w_(k) = k < qe_ ? Aeq_.row(i).dot(U_) - b_eq(i) : row_times_U(i) - b_(i);
    }
    solve_Rt(w_);
    detail::gemv(n_, q_, J_.data(), n_, w_.data(), U_.data(), Scalar(-1), true);
    solve_R(w_);
    u_.head(q_) += w_.head(q_);
    // fresh_ is kept: refinement of a U formed from the working set keeps it so (clearing it
    // made verify() undo each refinement with a recompute, and the repairs ran out).
  }

  // Drops every inequality from the working set; J returns to the equality-only factor.
  void cold_reset() {
    for (Eigen::Index k = qe_; k < q_; ++k) {
      is_active_[static_cast<std::size_t>(active_(k))] = 0;
      active_(k) = -1;
    }
    q_ = qe_;
    if (rotations_since_refresh_ > 0) {
      J_ = Jeq_;
      rotations_since_refresh_ = 0;
    }
  }

  // Refactors the current working set from the equality-only factor (bounds rotation drift).
  void rebuild_factorization() {
    const Eigen::Index q_old = q_;
    for (Eigen::Index k = qe_; k < q_old; ++k) saved_(k) = active_(k);
    cold_reset();  // restores J_ = Jeq_ (rotations_since_refresh_ > 0 here)
    for (Eigen::Index k = qe_; k < q_old; ++k) {
      const Eigen::Index p = saved_(k);
      J_times_row(p);
      if (is_dependent()) continue;
      add(p, Scalar(0), false);
    }
  }

  // Drops the warm working set and starts again from the unconstrained (equality-only) point.
  void restart_cold(const Eigen::Ref<const Vector>& b_eq, bool& can_restart, bool& refined,
                    Eigen::Index& ncand) {
    can_restart = false;
    cold_reset();
    bw_ = b_;
    start_from_working_set(b_eq);
    refined = true;
    ncand = 0;
  }

  // The factor of |a_i| in the rows' tolerances: ptol |U| + 16 eps |f|inf / max H_ii. The
  // second term is the rounding level of U itself (U is formed from terms of the size of
  // H^{-1} f, which cancel when the optimum is U = 0, e.g. every input pinned at a zero limit):
  // without it a row 0 <= 0 at U ~ 1e-17 would need |a_i'U| <= ptol |a_i| |U|, which
  // refinement cannot reach (it only shrinks U, to 1e-48).
  Scalar u_tolerance() const {
    return settings_.primal_tolerance * std::sqrt(detail::dot(U_.data(), U_.data(), n_)) + f_floor_;
  }

  // Tolerance of inequality row i at a point with u_tolerance() = tu: ptol (|a_i| |U| + |b_i|) +
  // floor_, floor_ = 16 eps |b|inf + ptol rhs_scale_ (see DualActiveSetSettings). The same
  // threshold, in the loop over all rows, is in gather_violations().
  Scalar row_tolerance(Eigen::Index i, Scalar tu) const {
    return settings_.primal_tolerance * std::abs(b_(i)) + tu * nrm_(i) + floor_;
  }

  // bw_ = b_ with the active inequality rows at +inf (they are held by the factor).
  void reset_bw() {
    bw_ = b_;
    for (Eigen::Index k = qe_; k < q_; ++k)
      bw_(active_(k)) = std::numeric_limits<Scalar>::infinity();
  }

  // Euclidean norm of the row at active position k (equalities first).
  Scalar active_norm(Eigen::Index k) const {
    return k < qe_ ? eq_nrm_(active_(k)) : nrm_(active_(k));
  }

  // g += w * (row i of A), using the compressed storage (O(length of the row)).
  void add_row_to(Vector& g, Eigen::Index i, Scalar w) const {
    const Eigen::Index r = ref_[static_cast<std::size_t>(i)];
    if (r < 0) {
      g(-1 - r) += w * coef_(i);
    } else {
      detail::axpy(len_(r), w * coef_(i), Dt_.col(r).data(), g.data());
    }
  }

  enum class Check { ok, primal, dual, stationarity, recompute };

  // The checks behind `optimal` (the inactive rows were just evaluated at this U):
  // active rows and equalities two-sided within the relative primal tolerance, multipliers
  // nonnegative and stationarity within kkt_tolerance relative to S (see Settings).
  // `at_rounding_level` also accepts a stationarity residual up to the rounding level of H U
  // (used once the repairs are exhausted: refinement cannot go below what H U resolves).
  // Check::recompute: a row holds only thanks to the global term f_floor_ |a_i| at a U that
  // steps produced (not fresh_): U is to be formed anew from the working set first (skipped
  // with at_rounding_level).
  Check verify(const Eigen::Ref<const Vector>& b_eq, bool at_rounding_level = false) {
    const Scalar ptol = settings_.primal_tolerance, ktol = settings_.kkt_tolerance;
    const Scalar tu = u_tolerance();
    for (Eigen::Index k = 0; k < q_; ++k) {
      const Eigen::Index i = active_(k);
      const bool eq = k < qe_;
      const Scalar v = eq ? Scalar(Aeq_.row(i).dot(U_)) - b_eq(i) : row_times_U(i) - b_(i);
      const Scalar nrm = eq ? eq_nrm_(i) : nrm_(i);
      const Scalar tol = eq ? ptol * std::abs(b_eq(i)) + tu * nrm : row_tolerance(i, tu);
      if (!(std::abs(v) <= tol)) return Check::primal;
      // Held only thanks to f_floor_ |a_i| (see gather_violations) by a U that steps or
      // refinement produced: form U anew from the working set first.
      if (!at_rounding_level && !fresh_ && std::abs(v) > tol - f_floor_ * nrm)
        return Check::recompute;
    }
    if (!at_rounding_level && !fresh_ && gray_seen_) return Check::recompute;
    if (eq_dependent_) {  // implied equality rows (consistent data) must hold as well
      for (Eigen::Index i = 0; i < me_; ++i) {
        if (!eq_dep_(i)) continue;
        const Scalar v = Scalar(Aeq_.row(i).dot(U_)) - b_eq(i);
        if (!(std::abs(v) <= ptol * std::abs(b_eq(i)) + tu * eq_nrm_(i))) return Check::primal;
      }
    }
    // g = HU + f + A'mu + A_eq'lambda, with the terms A'mu (w_) and A_eq'lambda (z_) kept
    // apart for the scale S (both workspaces are free here).
    detail::gemv(n_, n_, H_.data(), n_, U_.data(), g_.data(), Scalar(1), false);
    w_.setZero();
    if (qe_ > 0) z_.setZero();
    for (Eigen::Index k = 0; k < q_; ++k) {
      const Eigen::Index i = active_(k);
      if (k < qe_)
        for (Eigen::Index j = 0; j < n_; ++j) z_(j) += u_(k) * Aeq_(i, j);
      else
        add_row_to(w_, i, reported_multiplier(k));
    }
    Scalar S = 0, G = 0;
    for (Eigen::Index j = 0; j < n_; ++j) {
      const Scalar hu = g_(j), fj = f_(j), am = w_(j), el = qe_ > 0 ? z_(j) : Scalar(0);
      S = std::max(
          S, std::max(std::max(std::abs(hu), std::abs(fj)), std::max(std::abs(am), std::abs(el))));
      G = std::max(G, std::abs(hu + fj + am + el));
    }
    for (Eigen::Index k = qe_; k < q_; ++k)
      if (!(u_(k) * nrm_(active_(k)) >= -ktol * S)) return Check::dual;
    // H U itself is formed to 16 eps |H|inf |U|inf at best (its terms cancel when the optimum
    // sits in a nearly flat direction of H, e.g. H = [1e6 + a, 1e6; 1e6, 1e6 + b]), and A_eq'lambda
    // to 16 eps max_j (|A_eq|'|lambda|)_j (its terms cancel when the equality rows are nearly
    // dependent: multipliers of 5e9 on a terminal constraint whose rows have cond 6e8, a fuzz
    // finding). Only the equalities' term: their multipliers are fixed by the data, while an
    // inequality's could be inflated by a wrong working set (rows of norm 7e21 beside a slack,
    // FuzzRegression.BadlyScaledSoftQpGetsAClearStatus), which this floor must not excuse.
    Scalar gfloor = 0;
    if (at_rounding_level) {
      Scalar umax = 0, amax = 0;
      for (Eigen::Index j = 0; j < n_; ++j) umax = std::max(umax, std::abs(U_(j)));
      if (qe_ > 0) {
        w_.setZero();  // |A_eq|'|lambda| (w_ is free after S and G)
        for (Eigen::Index k = 0; k < qe_; ++k)
          for (Eigen::Index j = 0; j < n_; ++j) w_(j) += std::abs(u_(k) * Aeq_(active_(k), j));
        for (Eigen::Index j = 0; j < n_; ++j) amax = std::max(amax, w_(j));
      }
      gfloor = Scalar(16) * Eigen::NumTraits<Scalar>::epsilon() * (hrow_ * umax + amax);
    }
    if (!(G <= ktol * S + gfloor)) return Check::stationarity;
    return Check::ok;
  }

  // What fails in verify() is repaired by refinement (active rows), by dropping the rows whose
  // multiplier is negative (dual) or by refactoring the working set (stationarity: the
  // updated factor drifted), or U is formed anew from the working set (recompute); A U is then
  // evaluated again.
  void repair(Check c, const Eigen::Ref<const Vector>& b_eq) {
    if (c == Check::recompute) {  // U formed anew: fresh_, so the rows' own rounding decides
      start_from_working_set(b_eq);
      return;
    }
    if (c == Check::primal) {
      refine_working_set(b_eq);
      return;
    }
    if (c == Check::stationarity) {
      rebuild_factorization();
      reset_bw();
    }
    start_from_working_set(b_eq);
    refine_working_set(b_eq);
  }

  // Row p cannot be added (d_ = J'a_p lies in the span of the active normals, r_ = R^{-1} d1 has
  // no entry that lets an active inequality give way): y = e_p - r is a Farkas certificate if
  // it passes the relative test; `infeasible` is reported only then, `inaccurate` otherwise
  // (the violation of row p is at rounding level of an ill-conditioned combination).
  QpStatus certify_infeasible(Eigen::Index p, const Eigen::Ref<const Vector>& b_eq) {
    y_.setZero();
    yeq_.setZero();
    y_(p) = Scalar(1);
    for (Eigen::Index k = 0; k < q_; ++k) {
      if (k < qe_)
        yeq_(active_(k)) = -r_(k);
      else
        y_(active_(k)) = std::max(Scalar(0), -r_(k));
    }
    certified_ = true;
    // Residual A'y + A_eq'y_eq, its scale sum |y_i| |a_i|, the gap b'y + b_eq'y_eq and its scale.
    g_.setZero();
    add_row_to(g_, p, Scalar(1));
    Scalar sa = nrm_(p), gap = b_(p), sb = std::abs(b_(p));
    for (Eigen::Index k = 0; k < q_; ++k) {
      const Eigen::Index i = active_(k);
      if (k < qe_) {
        g_.noalias() += yeq_(i) * Aeq_.row(i).transpose();
        sa += std::abs(yeq_(i)) * eq_nrm_(i);
        gap += yeq_(i) * b_eq(i);
        sb += std::abs(yeq_(i) * b_eq(i));
      } else {
        add_row_to(g_, i, y_(i));
        sa += y_(i) * nrm_(i);
        gap += y_(i) * b_(i);
        sb += std::abs(y_(i) * b_(i));
      }
    }
    const Scalar ktol = settings_.kkt_tolerance;
    // The gap must also exceed what the rows' tolerance floor allows (sum of y_i floor_): a QP
    // infeasible by less than that is feasible within the tolerance.
    Scalar ysum = 0;
    for (Eigen::Index i = 0; i < m_; ++i) ysum += y_(i);
    const bool ok =
        g_.cwiseAbs().maxCoeff() <= ktol * sa && gap < -std::max(ktol * sb, ysum * floor_);
    if (ok) return fail_infeasible();
    y_.setZero();
    yeq_.setZero();
    return finish(QpStatus::inaccurate);
  }

  QpStatus fail_infeasible() {
    warm_valid_ = false;
    mu_.setZero();
    lambda_.setZero();
    return status_ = QpStatus::infeasible;
  }

  // The multiplier of active position k as finish() reports it and verify() checks it: an
  // inequality's u_k within its tolerance below 0 (the factor's rounding) is 0, so that
  // `optimal` multipliers are nonnegative; equality multipliers as they are.
  Scalar reported_multiplier(Eigen::Index k) const {
    return k < qe_ ? u_(k) : std::max(u_(k), Scalar(0));
  }

  QpStatus finish(QpStatus st) {
    if (!detail::all_finite(U_) || !detail::all_finite(u_.head(q_))) {  // overflow: nothing to keep
      warm_valid_ = false;
      mu_.setZero();
      lambda_.setZero();
      return status_ = QpStatus::inaccurate;
    }
    mu_.setZero();
    for (Eigen::Index k = qe_; k < q_; ++k) mu_(active_(k)) = reported_multiplier(k);
    for (Eigen::Index k = 0; k < qe_; ++k) lambda_(active_(k)) = u_(k);
    warm_valid_ = true;
    return status_ = st;
  }

  Settings settings_;
  Eigen::Index n_ = 0, m_ = 0, me_ = 0, q_ = 0;
  Eigen::Index qe_ = 0;  // equality rows in the factor (the first qe_ active entries)
  IndexVector eq_dep_;   // 1 for an equality row dependent on the ones before it
  Matrix eq_coef_;       // column i: coefficients of dependent row i (see add_equalities)
  Matrix H_, Aeq_, Dt_, D_, J_, Jeq_, R_;  // Dt_ columns = D_ rows = distinct directions
  Vector inv_norm_, coef_, v_, d_, z_, r_, w_, u_, U_, f_, mu_, lambda_;
  Vector rcn_;                     // rcn_(k) = |R(:,k)| = |J'a| of active position k
  Vector uf_;                      // rounding level of each entry of U (u_rounding_into_uf)
  Vector b_, bw_, s_;              // b, b with active rows at +inf, A U - bw
  Vector nrm_, eq_nrm_;            // |a_i|, |a_eq,i| (Euclidean norms)
  Scalar floor_ = 0;               // 16 eps |b|inf + ptol rhs_scale_: the data's rounding level
  Scalar rhs_scale_ = 0;           // set_rhs_scale()
  Scalar hmax_ = 1, f_floor_ = 0;  // max H_ii; 16 eps |f|inf / hmax_ (see u_tolerance())
  Scalar hrow_ = 1;                // |H|inf (largest absolute row sum): rounding level of H U
  Vector g_;                       // stationarity / certificate residual (n)
  Vector y_, yeq_;                 // Farkas certificate of the last infeasible solve
  IndexVector idx_;                // row i of A U is coef_i * v_(idx_i), v_ = [Dt_'U; U]
  IndexVector cand_;               // candidate rows (see solve)
  IndexVector len_;                // direction r is zero beyond its first len_(r) entries
  IndexVector start_;              // column j of D_ is zero above row start_(j)
  IndexVector rep_;                // update_problem(): a representative row per direction
  std::vector<Eigen::Index> ref_;  // row i = coef_i * Dt_.col(ref_i), or coef_i * e_(-ref_i - 1)
  Eigen::Index k_ = 0;             // number of distinct general directions (columns of Dt_)
  IndexVector active_, saved_;
  std::vector<unsigned char> is_active_;
  bool eq_dependent_ = false, warm_valid_ = false, certified_ = false;
  // U was formed by solve_working_set (no step or refinement since); gather_violations met a row
  // that holds only thanks to f_floor_ while U was not fresh (verify() then recomputes U).
  bool fresh_ = false, gray_seen_ = false;
  long long rotations_since_refresh_ = 0;
  QpStatus status_ = QpStatus::not_run;
  int iterations_ = 0;
};

template <typename Scalar>
QpStatus DualActiveSetSolver<Scalar>::solve(const Eigen::Ref<const Vector>& f,
                                            const Eigen::Ref<const Vector>& b,
                                            const Eigen::Ref<const Vector>& b_eq) {
  iterations_ = 0;
  if (!valid_input(f, b, b_eq)) return status_ = QpStatus::invalid_input;
  f_ = f;
  b_ = b;
  if (certified_) {
    y_.setZero();
    yeq_.setZero();
    certified_ = false;
  }
  // Row tolerances: row_tolerance(), u_tolerance() (floor_, f_floor_ set by valid_input()).
  if (eq_dependent_ && !dependent_equalities_consistent(b_eq)) return fail_infeasible();
  if (!settings_.warm_start || !warm_valid_) {
    cold_reset();
  } else if (settings_.refresh_rotations > 0 &&
             rotations_since_refresh_ >= settings_.refresh_rotations) {
    rebuild_factorization();
  }
  const Scalar inf = std::numeric_limits<Scalar>::infinity();
  reset_bw();
  // Rows switched off (b = +inf) leave the warm working set.
  for (Eigen::Index k = q_ - 1; k >= qe_; --k)
    if (b_(active_(k)) == inf) drop(k, false);
  start_from_working_set(b_eq);
  bool refined = true;  // U, u_ freshly computed from the working set (no steps since)
  // Rows found violated by the last full evaluation of A U; while one of them is still
  // violated it is added next (any violated row keeps the method finite), so A U is evaluated
  // in full only when the candidates are exhausted. Optimality is declared only after a full
  // evaluation and the checks of verify().
  Eigen::Index ncand = 0;
  // One cold restart, for a warm start whose active rows lost accuracy or that reports
  // infeasibility (see restart_cold).
  bool can_restart = q_ > qe_;
  int repairs = 0;  // verification failures repaired since the start or the cold restart
  while (true) {
    Eigen::Index p = -1;
    Scalar sp = 0;  // violation of row p, tracked along the steps
    if (ncand > 0) {
      const Scalar tu = u_tolerance();
      Scalar best = 0;
      Eigen::Index kept = 0;
      for (Eigen::Index c = 0; c < ncand; ++c) {
        const Eigen::Index i = cand_(c);
        if (is_active_[static_cast<std::size_t>(i)]) continue;
        const Scalar v = row_times_U(i) - b_(i);
        if (!(v > row_tolerance(i, tu))) continue;
        cand_(kept++) = static_cast<int>(i);
        const Scalar score = v * inv_norm_(i);
        if (score > best) {
          best = score;
          p = i;
          sp = v;
        }
      }
      ncand = kept;
    }
    if (p < 0) {
      // Most violated inactive row, by violation / |a_i| (active rows have bw_ = +inf), among
      // those beyond their relative tolerance.
      Scalar top = 0;
      if (m_ > 0) {
        if (k_ > 0) directions_times_U();
        v_.tail(n_) = U_;
        top = gather_violations(u_tolerance(), p, ncand);
      }
      if (!(top > Scalar(0))) {
        // The inactive rows hold. The active ones are held as equalities by the factor, which
        // on very ill-conditioned H (or after many updates from a warm start) may have lost
        // the accuracy the tolerances promise: verify every condition; repair what fails
        // (refinement, dropping a negative multiplier, refactoring) and evaluate A U again;
        // after the repairs, once, a cold restart.
        const Check c = verify(b_eq);
        if (c == Check::ok) return finish(QpStatus::optimal);
        if (repairs < 3) {
          ++repairs;
          repair(c, b_eq);
          refined = true;
          ncand = 0;
          continue;
        }
        // Nothing left to try: the point is accepted if it is stationary to the rounding
        // level of H U (see verify); otherwise it is not certified.
        if (!can_restart)
          return finish(verify(b_eq, true) == Check::ok ? QpStatus::optimal : QpStatus::inaccurate);
        restart_cold(b_eq, can_restart, refined, ncand);
        repairs = 0;
        continue;
      }
      sp = s_(p);
    }
    Scalar up = 0;  // multiplier of row p accumulated by partial steps
    J_times_row(p);
    while (true) {
      if (iterations_ >= settings_.max_iterations) return finish(QpStatus::max_iterations);
      const Eigen::Index nq = n_ - q_;
      const Scalar dep = settings_.dependency_tolerance;
      // r = R^{-1} d1: rate at which the active multipliers decrease (set by is_dependent).
      Scalar d2 = 0;
      bool suspect = false;
      bool dependent = is_dependent(&d2, &suspect);
      // A row whose part outside the active span is at the rounding level of the combination
      // (J'a_k is orthogonal to J2 only to the factor's rounding, times the coefficients c_k)
      // is dependent when the full step it implies is absurd: sp / |d2| (its length in the H
      // metric) beyond 1e4 times the scale of the problem there, |U|_H + |b_p| / |d| +
      // |L^{-1} f| (fuzz, CI seed 1: exactly dependent output rows with |c| up to 8e3 showed
      // |d2| = 8e-10 |d| and a step of 4e16 threw U to 5e7). A small step on the same
      // evidence is taken (a nearly degenerate working set, |c| ~ 1e8 |d|: treating those
      // rows as dependent made the method cycle, fuzz seed 7).
      if (suspect) dependent = absurd_step(p, sp, d2);
      // Entries of r at rounding level cannot block: they arise when a_p is a combination of
      // active rows and would give absurd steps. The test is on r_k |a_k| (the rate of the
      // force mu_k a_k), so that rows of very different norms are compared fairly.
      Scalar t2 = inf;
      Eigen::Index l = -1;
      Scalar rmax = 0;
      for (Eigen::Index k = 0; k < q_; ++k) rmax = std::max(rmax, std::abs(r_(k)) * active_norm(k));
      const Scalar rmin = dep * rmax;
      for (Eigen::Index k = qe_; k < q_; ++k) {
        if (r_(k) * active_norm(k) > rmin) {
          const Scalar ratio = u_(k) / r_(k);
          if (ratio < t2) {
            t2 = ratio;
            l = k;
          }
        }
      }
      const Scalar t1 = dependent ? inf : sp / d2;
      if (!(t2 < inf) && !(t1 < inf)) {
        // Row p cannot be added: a_p = N r with no active inequality able to give way, so
        // y = e_p - r (on the active rows) is a Farkas certificate if it passes its test.
        // Before reporting, remove the rounding that the steps accumulated in U (large steps
        // on ill-conditioned data) and look again; a warm start on extremely ill-conditioned
        // data can also fake infeasibility: look once more from a cold start.
        if (refined && !can_restart) return certify_infeasible(p, b_eq);
        if (refined) {
          restart_cold(b_eq, can_restart, refined, ncand);
          repairs = 0;
          break;
        }
        start_from_working_set(b_eq);
        refine_working_set(b_eq);
        refined = true;
        ncand = 0;
        break;
      }
      ++iterations_;
      refined = false;
      if (dependent || t2 < t1) {
        // Partial step: the multiplier of row l reaches zero; drop it and retry row p.
        const Scalar t = t2;
        if (!dependent) {
          J2_times_d(nq);
          detail::axpy(n_, -t, z_.data(), U_.data());
          fresh_ = false;
          sp -= t * d2;
        }
        u_.head(q_).noalias() -= t * r_.head(q_);
        up += t;
        drop(l, true);
      } else {
        // Full step: row p becomes active.
        const Scalar t = t1;
        J2_times_d(nq);
        detail::axpy(n_, -t, z_.data(), U_.data());
        fresh_ = false;
        u_.head(q_).noalias() -= t * r_.head(q_);
        up += t;
        add(p, up, true);
        break;
      }
    }
  }
}

template <typename Scalar>
bool DualActiveSetSolver<Scalar>::update_problem(const Eigen::Ref<const Matrix>& H,
                                                 const Eigen::Ref<const Matrix>& A,
                                                 const Eigen::Ref<const Matrix>& A_eq) {
  if (A.rows() != m_ || A.cols() != n_ || A_eq.rows() != me_ || A_eq.cols() != n_) return false;
  if (H.rows() != n_ || H.cols() != n_ || !detail::all_finite(H) || !detail::all_finite(A) ||
      !detail::all_finite(A_eq))
    return false;
  if (!detail::is_symmetric(H)) return false;
  if (!same_structure(A)) return false;
  for (Eigen::Index k = qe_; k < q_; ++k) is_active_[static_cast<std::size_t>(active_(k))] = 0;
  if (!factor(H, A_eq)) {
    factor(H_);
    return false;
  }
  H_ = H;
  Aeq_ = A_eq;
  for (Eigen::Index i = 0; i < me_; ++i) eq_nrm_(i) = detail::row_norm(A_eq, i);
  for (Eigen::Index i = 0; i < m_; ++i) {
    const Scalar nrm = detail::row_norm(A, i);
    nrm_(i) = nrm;
    inv_norm_(i) = nrm > Scalar(0) ? Scalar(1) / nrm : Scalar(1);
    const Eigen::Index r = ref_[static_cast<std::size_t>(i)];
    if (r < 0) coef_(i) = A(i, -1 - r);
  }
  for (Eigen::Index r = 0; r < k_; ++r) {  // direction r = coef · its representative row
    const Eigen::Index p = rep_(r);
    Dt_.col(r) = coef_(p) * A.row(p).transpose();
  }
  D_ = Dt_.transpose();
  return true;
}

template <typename Scalar>
bool DualActiveSetSolver<Scalar>::update_hessian(const Eigen::Ref<const Matrix>& H) {
  if (H.rows() != n_ || H.cols() != n_ || !detail::all_finite(H)) return false;
  if (!detail::is_symmetric(H)) return false;
  for (Eigen::Index k = qe_; k < q_; ++k) is_active_[static_cast<std::size_t>(active_(k))] = 0;
  if (!factor(H)) {
    factor(H_);  // the old H factored before: restores the previous state
    return false;
  }
  H_ = H;
  return true;
}

template <typename Scalar>
void DualActiveSetSolver<Scalar>::init(const Matrix& H, const Matrix& A, const Matrix& A_eq,
                                       const Settings& settings) {
  const std::string who = "DualActiveSetSolver: ";
  detail::require(H.rows() >= 1, who + "H: must have at least one row");
  detail::check_symmetric(H, who + "H");
  n_ = H.rows();
  if (A.rows() > 0) detail::check_size(A, -1, n_, who + "A");
  // check_finite formats its message per entry; call it only to report a fault (P3's A has
  // 81000 entries: this keeps construction from being dominated by string formatting).
  if (!detail::all_finite(A)) detail::check_finite(A, who + "A");
  if (A_eq.rows() > 0) detail::check_size(A_eq, -1, n_, who + "A_eq");
  if (!detail::all_finite(A_eq)) detail::check_finite(A_eq, who + "A_eq");
  detail::require(
      settings.max_iterations >= 1,
      detail::cat(who, "settings.max_iterations: must be >= 1, got ", settings.max_iterations));
  detail::require(settings.primal_tolerance > Scalar(0) &&
                      std::isfinite(static_cast<double>(settings.primal_tolerance)),
                  detail::cat(who, "settings.primal_tolerance: must be positive and finite, got ",
                              settings.primal_tolerance));
  detail::require(settings.kkt_tolerance > Scalar(0) &&
                      std::isfinite(static_cast<double>(settings.kkt_tolerance)),
                  detail::cat(who, "settings.kkt_tolerance: must be positive and finite, got ",
                              settings.kkt_tolerance));
  detail::require(
      settings.dependency_tolerance > Scalar(0) && settings.dependency_tolerance < Scalar(1),
      detail::cat(who, "settings.dependency_tolerance: must be in (0, 1), got ",
                  settings.dependency_tolerance));
  detail::require(settings.refresh_rotations >= 0,
                  detail::cat(who, "settings.refresh_rotations: must be >= 0, got ",
                              settings.refresh_rotations));
  settings_ = settings;
  m_ = A.rows();
  me_ = A_eq.rows();
  H_ = H;
  compress_rows(A);
  Aeq_ = A_eq;
  J_.resize(n_, n_);
  R_ = Matrix::Zero(n_, n_);
  d_.setZero(n_);
  z_.setZero(n_);
  r_.setZero(n_);
  rcn_.setZero(n_);
  uf_.setZero(n_);
  w_.setZero(n_);
  u_.setZero(n_);
  U_.setZero(n_);
  f_.setZero(n_);
  v_.setZero(k_ + n_);
  s_.setZero(m_);
  g_.setZero(n_);
  y_.setZero(m_);
  yeq_.setZero(me_);
  eq_nrm_.resize(me_);
  for (Eigen::Index i = 0; i < me_; ++i) eq_nrm_(i) = detail::row_norm(A_eq, i);
  cand_.setZero(m_);
  b_.setZero(m_);
  bw_.setZero(m_);
  mu_.setZero(m_);
  lambda_.setZero(me_);
  active_.setConstant(n_, -1);
  saved_.setConstant(n_, -1);
  is_active_.assign(static_cast<std::size_t>(m_), 0);
  eq_dep_.setZero(me_);
  eq_coef_.setZero(me_, me_);
  // H = L L' and J = L^{-T} (the Goldfarb–Idnani working basis, J J' = H^{-1}), then the
  // equality rows, which enter the factorization first and stay.
  detail::require(factor(H_, Aeq_), who +
                                        "H: not positive definite (Cholesky factorization "
                                        "failed or H is numerically singular)");
  iterations_ = 0;
}

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(class DualActiveSetSolver<double>)
// clang-format on

}  // namespace dmpc
