#pragma once
/// \file
/// \brief Independent evaluation of the KKT conditions (seed eq. (32), SPP 5) of the dense QP
///
///     min 1/2 U'HU + f'U   s.t.   A U <= b,   A_eq U = b_eq,
///
/// for a candidate primal-dual point (U, mu, lambda). Used by the tests, the examples and the
/// first-order solver's report; it shares no code with the solvers it checks.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace dmpc {

/// \brief Residuals of the four KKT conditions of eq. (32) at a point (U, mu, lambda).
///
/// All are infinity norms (absolute unless produced by `kkt_residuals_relative`):
/// - stationarity  |HU + f + A'mu + A_eq'lambda|inf
/// - primal_infeasibility  max( max_i (AU - b)_i^+ , |A_eq U - b_eq|inf )
/// - dual_infeasibility  max_i (-mu_i)^+
/// - complementarity  max_i |mu_i (AU - b)_i|
/// Rows with b_i = +inf are ignored (a nonzero mu_i on such a row gives complementarity = inf).
template <typename Scalar>
struct KktResiduals {
  Scalar stationarity = Scalar(0);          ///< |HU + f + A'μ + A_eq'λ|∞
  Scalar primal_infeasibility = Scalar(0);  ///< max(max_i (AU − b)_i⁺, |A_eq U − b_eq|∞)
  Scalar dual_infeasibility = Scalar(0);    ///< max_i (−μ_i)⁺
  Scalar complementarity = Scalar(0);       ///< max_i |μ_i (AU − b)_i|

  /// Largest of the four residuals.
  Scalar max() const {
    return std::max(std::max(stationarity, primal_infeasibility),
                    std::max(dual_infeasibility, complementarity));
  }
};

namespace detail {

/// Throws std::invalid_argument naming the argument of kkt_residuals that has the wrong size.
/// The message is built only on failure, so a successful call does not allocate.
inline void kkt_check(bool ok, const char* arg, const char* expected) {
  if (!ok)
    throw std::invalid_argument(std::string("dmpc: kkt_residuals: ") + arg +
                                ": wrong size: expected " + expected);
}

/// Absolute residuals plus the natural scale of each one; see kkt_residuals_relative.
template <typename DH, typename Df, typename DA, typename Db, typename DAe, typename Dbe,
          typename DU, typename Dmu, typename Dl>
void kkt_evaluate(const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<Df>& f,
                  const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<Db>& b,
                  const Eigen::MatrixBase<DAe>& A_eq, const Eigen::MatrixBase<Dbe>& b_eq,
                  const Eigen::MatrixBase<DU>& U, const Eigen::MatrixBase<Dmu>& mu,
                  const Eigen::MatrixBase<Dl>& lambda, KktResiduals<typename DH::Scalar>& res,
                  KktResiduals<typename DH::Scalar>& scale) {
  using Scalar = typename DH::Scalar;
  using std::abs;
  using std::max;
  const Eigen::Index n = H.rows();
  const Eigen::Index m = A.rows();
  const Eigen::Index me = A_eq.rows();
  kkt_check(H.cols() == n, "H", "square n x n");
  kkt_check(f.size() == n, "f", "n entries (n = H.rows())");
  kkt_check(U.size() == n, "U", "n entries (n = H.rows())");
  kkt_check(m == 0 || A.cols() == n, "A", "m x n");
  kkt_check(b.size() == m, "b", "A.rows() entries");
  kkt_check(mu.size() == m, "mu", "A.rows() entries");
  kkt_check(me == 0 || A_eq.cols() == n, "A_eq", "m_eq x n");
  kkt_check(b_eq.size() == me, "b_eq", "A_eq.rows() entries");
  kkt_check(lambda.size() == me, "lambda", "A_eq.rows() entries");

  res = KktResiduals<Scalar>{};
  Scalar s_stat = 1, s_prim = 1, mu_max = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    const Scalar hu = H.row(j).dot(U);
    const Scalar am = m > 0 ? Scalar(A.col(j).dot(mu)) : Scalar(0);
    const Scalar el = me > 0 ? Scalar(A_eq.col(j).dot(lambda)) : Scalar(0);
    res.stationarity = max(res.stationarity, Scalar(abs(hu + f(j) + am + el)));
    s_stat = max(s_stat, max(max(abs(hu), Scalar(abs(f(j)))), max(abs(am), abs(el))));
  }
  for (Eigen::Index i = 0; i < m; ++i) {
    const Scalar mi = mu(i);
    res.dual_infeasibility = max(res.dual_infeasibility, -mi);
    mu_max = max(mu_max, Scalar(abs(mi)));
    if (b(i) == std::numeric_limits<Scalar>::infinity()) {
      if (mi != Scalar(0)) res.complementarity = std::numeric_limits<Scalar>::infinity();
      continue;
    }
    const Scalar au = A.row(i).dot(U);
    const Scalar g = au - b(i);
    res.primal_infeasibility = max(res.primal_infeasibility, g);
    res.complementarity = max(res.complementarity, Scalar(abs(mi * g)));
    s_prim = max(s_prim, max(Scalar(abs(au)), Scalar(abs(b(i)))));
  }
  Scalar lam_max = 0;
  for (Eigen::Index i = 0; i < me; ++i) {
    const Scalar au = A_eq.row(i).dot(U);
    res.primal_infeasibility = max(res.primal_infeasibility, Scalar(abs(au - b_eq(i))));
    s_prim = max(s_prim, max(Scalar(abs(au)), Scalar(abs(b_eq(i)))));
    lam_max = max(lam_max, Scalar(abs(lambda(i))));
  }
  // NaN anywhere must not pass as a small residual.
  const Scalar inf = std::numeric_limits<Scalar>::infinity();
  auto nan_to_inf = [inf](Scalar& v) {
    if (!(v == v)) v = inf;
  };
  if (!U.allFinite() || !mu.allFinite() || !lambda.allFinite()) {
    res.stationarity = res.primal_infeasibility = inf;
  }
  nan_to_inf(res.stationarity);
  nan_to_inf(res.primal_infeasibility);
  nan_to_inf(res.dual_infeasibility);
  nan_to_inf(res.complementarity);
  scale.stationarity = s_stat;
  scale.primal_infeasibility = s_prim;
  scale.dual_infeasibility = max(Scalar(1), max(mu_max, lam_max));
  scale.complementarity = scale.dual_infeasibility * s_prim;
}

}  // namespace detail

/// \brief Absolute KKT residuals (eq. (32)) of (U, mu, lambda) for
/// min 1/2 U'HU + f'U s.t. A U <= b, A_eq U = b_eq.
///
/// Sizes: H n x n, f and U n, A m x n, b and mu m, A_eq m_eq x n, b_eq and lambda m_eq (m and m_eq
/// may be 0). Only row/column dot products are used, so the call does not allocate.
/// \throws std::invalid_argument naming the first argument with a wrong size.
template <typename DH, typename Df, typename DA, typename Db, typename DAe, typename Dbe,
          typename DU, typename Dmu, typename Dl>
KktResiduals<typename DH::Scalar> kkt_residuals(
    const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<Df>& f, const Eigen::MatrixBase<DA>& A,
    const Eigen::MatrixBase<Db>& b, const Eigen::MatrixBase<DAe>& A_eq,
    const Eigen::MatrixBase<Dbe>& b_eq, const Eigen::MatrixBase<DU>& U,
    const Eigen::MatrixBase<Dmu>& mu, const Eigen::MatrixBase<Dl>& lambda) {
  KktResiduals<typename DH::Scalar> res, scale;
  detail::kkt_evaluate(H, f, A, b, A_eq, b_eq, U, mu, lambda, res, scale);
  return res;
}

/// Absolute KKT residuals of (U, mu) for a QP without equality constraints.
template <typename DH, typename Df, typename DA, typename Db, typename DU, typename Dmu>
KktResiduals<typename DH::Scalar> kkt_residuals(const Eigen::MatrixBase<DH>& H,
                                                const Eigen::MatrixBase<Df>& f,
                                                const Eigen::MatrixBase<DA>& A,
                                                const Eigen::MatrixBase<Db>& b,
                                                const Eigen::MatrixBase<DU>& U,
                                                const Eigen::MatrixBase<Dmu>& mu) {
  using Scalar = typename DH::Scalar;
  const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> none(0, H.cols());
  const Eigen::Matrix<Scalar, Eigen::Dynamic, 1> none_v(0);
  return kkt_residuals(H, f, A, b, none, none_v, U, mu, none_v);
}

/// \brief KKT residuals divided by the scale of the terms they compare, so that the result is
/// invariant to scaling the data:
/// - stationarity / max(1, |HU|inf, |f|inf, |A'mu|inf, |A_eq'lambda|inf) (componentwise terms)
/// - primal / max(1, |AU|inf, |b|inf, |A_eq U|inf, |b_eq|inf) (finite rows only)
/// - dual / max(1, |mu|inf, |lambda|inf);  complementarity / (that * primal scale).
template <typename DH, typename Df, typename DA, typename Db, typename DAe, typename Dbe,
          typename DU, typename Dmu, typename Dl>
KktResiduals<typename DH::Scalar> kkt_residuals_relative(
    const Eigen::MatrixBase<DH>& H, const Eigen::MatrixBase<Df>& f, const Eigen::MatrixBase<DA>& A,
    const Eigen::MatrixBase<Db>& b, const Eigen::MatrixBase<DAe>& A_eq,
    const Eigen::MatrixBase<Dbe>& b_eq, const Eigen::MatrixBase<DU>& U,
    const Eigen::MatrixBase<Dmu>& mu, const Eigen::MatrixBase<Dl>& lambda) {
  KktResiduals<typename DH::Scalar> res, scale;
  detail::kkt_evaluate(H, f, A, b, A_eq, b_eq, U, mu, lambda, res, scale);
  res.stationarity /= scale.stationarity;
  res.primal_infeasibility /= scale.primal_infeasibility;
  res.dual_infeasibility /= scale.dual_infeasibility;
  res.complementarity /= scale.complementarity;
  return res;
}

/// \brief Residuals of a Farkas certificate (y, y_eq) of infeasibility of A U <= b,
/// A_eq U = b_eq, each relative to its natural scale:
/// - dual: |A'y + A_eq'y_eq|inf / (sum_i |y_i| |a_i| + sum_j |y_eq,j| |a_eq,j|) (Euclidean rows)
/// - gap: (b'y + b_eq'y_eq) / (sum_i |y_i b_i| + sum_j |y_eq,j b_eq,j|)
/// - negativity: max_i (-y_i)^+ / max_i |y_i|
/// (y, y_eq) proves infeasibility when negativity = 0, dual <= tol and gap < -tol: any feasible
/// U would give 0 <= y'(b - AU) + y_eq'(b_eq - A_eq U) = b'y + b_eq'y_eq up to the dual
/// residual. Rows with b_i = +inf must have y_i = 0 (otherwise gap = +inf).
template <typename Scalar>
struct FarkasResiduals {
  Scalar dual = Scalar(0);        ///< relative |A'y + A_eq'y_eq|inf
  Scalar gap = Scalar(0);         ///< relative b'y + b_eq'y_eq (must be negative)
  Scalar negativity = Scalar(0);  ///< relative max(-y)^+

  /// Whether the residuals prove infeasibility with relative tolerance tol.
  bool certifies(Scalar tol) const { return negativity == Scalar(0) && dual <= tol && gap < -tol; }
};

/// \brief Evaluates a Farkas certificate (see FarkasResiduals); independent of the solvers.
/// Sizes: A m x n, b and y m, A_eq m_eq x n, b_eq and y_eq m_eq. Does not allocate.
/// \throws std::invalid_argument naming the first argument with a wrong size.
template <typename DA, typename Db, typename DAe, typename Dbe, typename Dy, typename Dye>
FarkasResiduals<typename DA::Scalar> farkas_residuals(const Eigen::MatrixBase<DA>& A,
                                                      const Eigen::MatrixBase<Db>& b,
                                                      const Eigen::MatrixBase<DAe>& A_eq,
                                                      const Eigen::MatrixBase<Dbe>& b_eq,
                                                      const Eigen::MatrixBase<Dy>& y,
                                                      const Eigen::MatrixBase<Dye>& y_eq) {
  using Scalar = typename DA::Scalar;
  using std::abs;
  const Eigen::Index m = A.rows(), me = A_eq.rows();
  const Eigen::Index n = m > 0 ? A.cols() : A_eq.cols();
  detail::kkt_check(b.size() == m, "b", "A.rows() entries");
  detail::kkt_check(y.size() == m, "y", "A.rows() entries");
  detail::kkt_check(me == 0 || A_eq.cols() == n, "A_eq", "m_eq x n (n = A.cols())");
  detail::kkt_check(b_eq.size() == me, "b_eq", "A_eq.rows() entries");
  detail::kkt_check(y_eq.size() == me, "y_eq", "A_eq.rows() entries");
  const Scalar inf = std::numeric_limits<Scalar>::infinity();
  FarkasResiduals<Scalar> res;
  Scalar sa = 0, sb = 0, gap = 0, ymax = 0, yneg = 0;
  for (Eigen::Index i = 0; i < m; ++i) {
    const Scalar yi = y(i);
    ymax = std::max(ymax, Scalar(abs(yi)));
    yneg = std::max(yneg, -yi);
    if (yi == Scalar(0)) continue;
    sa += abs(yi) * A.row(i).norm();
    if (b(i) == inf) {
      gap = inf;
      continue;
    }
    gap += yi * b(i);
    sb += abs(yi * b(i));
  }
  for (Eigen::Index i = 0; i < me; ++i) {
    sa += abs(y_eq(i)) * A_eq.row(i).norm();
    gap += y_eq(i) * b_eq(i);
    sb += abs(y_eq(i) * b_eq(i));
  }
  Scalar dual = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    Scalar s = 0;
    if (m > 0) s += A.col(j).dot(y);
    if (me > 0) s += A_eq.col(j).dot(y_eq);
    dual = std::max(dual, Scalar(abs(s)));
  }
  res.dual = sa > Scalar(0) ? dual / sa : (dual == Scalar(0) ? Scalar(0) : inf);
  res.gap =
      sb > Scalar(0) ? gap / sb : (gap < Scalar(0) ? -inf : (gap > Scalar(0) ? inf : Scalar(0)));
  res.negativity = ymax > Scalar(0) ? yneg / ymax : Scalar(0);
  if (!(res.dual == res.dual)) res.dual = inf;
  if (!(res.gap == res.gap)) res.gap = inf;
  return res;
}

}  // namespace dmpc
