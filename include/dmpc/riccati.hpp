#pragma once
/// \file
/// \brief The discrete algebraic Riccati equation (DARE) and the two designs that rest on it:
/// the infinite-horizon LQ regulator dlqr() and the steady-state Kalman filter kalman() / dlqe()
/// (the conventions of MATLAB's idare/dare, dlqr, kalman and dlqe).
///
/// dare(A, B, Q, R, N) returns the stabilising solution P of
/// \code
///   A'PA − P − (A'PB + N)(R + B'PB)⁻¹(B'PA + N') + Q = 0                            (R1)
/// \endcode
/// Method, on run-time sized matrices (one instantiation per scalar type):
///  1. the cross term is eliminated, Â = A − B R⁻¹N', Q̂ = Q − N R⁻¹N', G = B R⁻¹B' (Cholesky
///     solves with R, no inverse), so that (R1) reads Â'P(I + G P)⁻¹Â − P + Q̂ = 0;
///  2. the structured doubling algorithm (SDA; Chu, Fan, Lin & Wang, "Structure-preserving
///     algorithms for periodic discrete-time algebraic Riccati equations", Int. J. Control 77,
///     2004) iterates, from A₀ = Â, G₀ = G, H₀ = Q̂,
///     \code
///       W = I + G_k H_k,  A_{k+1} = A_k W⁻¹A_k,  G_{k+1} = G_k + A_k W⁻¹G_k A_k',
///       H_{k+1} = H_k + A_k' H_k W⁻¹A_k                                              (R2)
///     \endcode
///     (one LU solve with W per step). H_k is the Riccati difference solution at horizon 2^k,
///     so it converges quadratically to P whenever the stabilising solution exists, with no
///     eigenvalue problem of size 2n and no inverse of A (A may be singular);
///  2'. if (Q̂, Â) is not detectable (a mode outside the unit circle that Q̂ does not observe),
///     H_k tends to a solution that does not stabilise (or A_k overflows); then (R2) is run with
///     Q̂ + αI (α = ‖Q̂‖_F, or 1), whose solution gives a stabilising gain, and Newton's method
///     (Hewer 1971) from there converges to the maximal solution, the stabilising one;
///  3. one or two Newton (Kleinman) corrections refine P: E solves the Stein equation
///     E − A_c'E A_c = Res(P) (A_c = A − B K, squared Smith iteration) and P + E is kept if its
///     residual is smaller;
///  4. the result is accepted only if the closed loop A − B K is strictly stable (spectral radius
///     < 1 − √ε) and the relative residual is below √ε. Otherwise no stabilising solution exists
///     (to working precision) and the failure is diagnosed by PBH rank tests: an uncontrollable
///     mode of (A, B) with |λ| ≥ 1 (not stabilisable) or a mode of Â on the unit circle that Q̂
///     does not observe (the symplectic pencil has an eigenvalue on the unit circle).
///
/// kalman() solves the filter Riccati equation by duality (A → Φ', B → C', Q → G W G', R → V,
/// N → G N).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <sstream>
#include <string>
#include <type_traits>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// \brief The stabilising solution of the DARE (R1) and what it implies (dare()).
template <typename Scalar>
struct DareSolution {
  MatrixX<Scalar> P;  ///< n x n stabilising solution, symmetric positive semidefinite
  MatrixX<Scalar> K;  ///< m x n LQ gain (R + B'PB)⁻¹(B'PA + N'); u = −K x
  /// The n eigenvalues of A − B K, all strictly inside the unit circle.
  VectorX<std::complex<Scalar>> closed_loop_eigenvalues;
  /// ‖Res(P)‖_F / (‖Q‖_F + ‖P‖_F + ‖A'PA‖_F + ‖(A'PB + N) K‖_F), Res the left side of (R1).
  Scalar residual = Scalar(0);
  int iterations = 0;        ///< doubling steps (R2) taken (both runs when step 2' was needed)
  int refinement_steps = 0;  ///< Newton steps taken (steps 2' and 3 of the file comment)
};

/// \brief Infinite-horizon discrete LQ regulator (MATLAB's `[K, S, e] = dlqr(A, B, Q, R, N)`).
template <typename Scalar>
struct LqrResult {
  MatrixX<Scalar> K;  ///< m x n state-feedback gain, u[k] = −K x[k]
  MatrixX<Scalar> P;  ///< n x n solution of the DARE (MATLAB's S); cost x₀'P x₀
  VectorX<std::complex<Scalar>> closed_loop_eigenvalues;  ///< eig(A − B K)
};

/// \brief Steady-state Kalman filter for x[k+1] = Φx + Γu + G w, y = C x + v with
/// E[ww'] = W, E[vv'] = V, E[wv'] = N (MATLAB's `kalman` / `[M, P, Z, E] = dlqe(...)`).
///
/// Filter form: x̂[k|k] = x̂[k|k−1] + M (y[k] − C x̂[k|k−1]); predictor form:
/// x̂[k+1|k] = Φ x̂[k|k−1] + Γ u[k] + L (y[k] − C x̂[k|k−1]). With N = 0, L = Φ M.
template <typename Scalar>
struct KalmanGains {
  MatrixX<Scalar> M;  ///< n x p innovation (filter) gain P C'(C P C' + V)⁻¹
  MatrixX<Scalar> L;  ///< n x p predictor gain (Φ P C' + G N)(C P C' + V)⁻¹
  MatrixX<Scalar> P;  ///< n x n steady a priori error covariance E[e e'], e = x − x̂[k|k−1]
  MatrixX<Scalar> Z;  ///< n x n steady a posteriori error covariance P − M C P
  /// eig(Φ − L C): the poles of the estimation error of the predictor (MATLAB's E).
  VectorX<std::complex<Scalar>> error_eigenvalues;
};

namespace detail {

/// How dare's messages name things: the regulator problem, or its dual (the filter problem).
struct RiccatiNames {
  std::string thing = "dare";  ///< function or class that reports
  bool dual = false;           ///< kalman / dlqe: A = Φ', B = C', Q = G W G', R = V, N = G N
  bool has_cross = false;      ///< a nonzero cross weight N was given
};

/// Symmetric part (S + S')/2, in place.
template <typename Scalar>
void symmetrise_in_place(MatrixX<Scalar>& S) {
  const Index n = S.rows();
  for (Index j = 0; j < n; ++j)
    for (Index i = j + 1; i < n; ++i) {
      const Scalar a = Scalar(0.5) * (S(i, j) + S(j, i));
      S(i, j) = a;
      S(j, i) = a;
    }
}

/// M' as a run-time sized matrix (detail::multiply takes plain matrices).
template <typename Scalar>
MatrixX<Scalar> transposed(const MatrixX<Scalar>& M) {
  return M.transpose();
}

/// B ← S⁻¹ B for S = L L', L the Cholesky factor in the lower triangle of `L`.
template <typename Scalar>
void cholesky_solve_in_place(const MatrixX<Scalar>& L, MatrixX<Scalar>& B) {
  solve_lower_in_place(L, B);
  solve_lower_transpose_in_place(L, B);
}

/// "a + bi" with six significant digits, for messages.
template <typename Scalar>
std::string format_eigenvalue(const std::complex<Scalar>& z) {
  std::ostringstream os;
  os.precision(6);
  os << z.real();
  if (z.imag() != Scalar(0))
    os << (z.imag() < Scalar(0) ? " - " : " + ") << std::abs(z.imag()) << "i";
  return os.str();
}

/// Largest modulus of a set of eigenvalues; NaN if one of them is NaN (not computed).
template <typename Scalar>
Scalar spectral_radius(const VectorX<std::complex<Scalar>>& ev) {
  Scalar rho = 0;
  for (Index i = 0; i < ev.size(); ++i) {
    const Scalar a = std::abs(ev(i));
    if (!(a == a)) return std::numeric_limits<Scalar>::quiet_NaN();
    rho = std::max(rho, a);
  }
  return rho;
}

/// \brief PBH rank test: true if rank [F − λI, E] < n (F n x n, E n x q, λ complex), i.e. the mode
/// λ of F is uncontrollable from E. The complex matrix X + iY has rank r exactly when the real
/// [[X, −Y], [Y, X]] has rank 2r; its rank is decided by detail::row_rank at `threshold`.
template <typename Scalar>
bool pbh_deficient(const MatrixX<Scalar>& F, const MatrixX<Scalar>& E, std::complex<Scalar> lambda,
                   Scalar threshold) {
  const Index n = F.rows(), c = n + E.cols();
  MatrixX<Scalar> X(n, c), Y = MatrixX<Scalar>::Zero(n, c);
  X.leftCols(n) = F;
  X.rightCols(E.cols()) = E;
  for (Index i = 0; i < n; ++i) {
    X(i, i) -= lambda.real();
    Y(i, i) = -lambda.imag();
  }
  MatrixX<Scalar> real_form(2 * n, 2 * c);
  real_form.topLeftCorner(n, c) = X;
  real_form.topRightCorner(n, c) = -Y;
  real_form.bottomLeftCorner(n, c) = Y;
  real_form.bottomRightCorner(n, c) = X;
  return row_rank<Scalar>(real_form, threshold) < 2 * n;
}

/// \brief Weight checks shared by dare, dlqr, kalman and the Kalman filters: Q ⪰ 0, R ≻ 0 and,
/// with a cross term, [Q N; N' R] ⪰ 0 (to a relative tolerance of 100 (size) ε). The names are
/// those of the caller's arguments.
template <typename Scalar>
void check_weights(const MatrixX<Scalar>& Q, const MatrixX<Scalar>& R, const MatrixX<Scalar>& N,
                   bool has_N, const std::string& thing, const char* qn, const char* rn,
                   const char* nn) {
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  const Index n = Q.rows(), m = R.rows();
  const VectorX<Scalar> eq = symmetric_eigenvalues<Scalar>(Q);
  const Scalar qscale = std::max(std::abs(eq(0)), std::abs(eq(n - 1)));
  require(eq(0) >= -Scalar(100) * Scalar(n) * eps * qscale,
          cat(thing, ": ", qn, ": not positive semidefinite (smallest eigenvalue ", eq(0),
              "): indefinite weight"));
  const VectorX<Scalar> er = symmetric_eigenvalues<Scalar>(R);
  require(er(0) > Scalar(10) * Scalar(m) * eps * er(m - 1),
          cat(thing, ": ", rn, ": not positive definite (eigenvalues from ", er(0), " to ",
              er(m - 1), "): singular or indefinite"));
  if (!has_N) return;
  MatrixX<Scalar> J(n + m, n + m);
  J.topLeftCorner(n, n) = Q;
  J.topRightCorner(n, m) = N;
  J.bottomLeftCorner(m, n) = N.transpose();
  J.bottomRightCorner(m, m) = R;
  const VectorX<Scalar> ej = symmetric_eigenvalues<Scalar>(J);
  const Scalar jscale = std::max(std::abs(ej(0)), std::abs(ej(n + m - 1)));
  require(ej(0) >= -Scalar(100) * Scalar(n + m) * eps * jscale,
          cat(thing, ": [", qn, " ", nn, "; ", nn, "' ", rn,
              "]: not positive semidefinite (smallest "
              "eigenvalue ",
              ej(0), "): indefinite weights"));
}

/// Sizes, finiteness, symmetry and definiteness of dare's arguments (names A, B, Q, R, N).
template <typename Scalar>
void check_dare_arguments(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B,
                          const MatrixX<Scalar>& Q, const MatrixX<Scalar>& R,
                          const MatrixX<Scalar>& N, bool has_N, const std::string& thing) {
  check_square(A, thing + ": A");
  const Index n = A.rows();
  require(n >= 1, thing + ": A: must have at least one state");
  require(B.rows() == n,
          cat(thing, ": B: wrong number of rows: expected ", n, " (rows of A), got ", B.rows()));
  require(B.cols() >= 1, thing + ": B: must have at least one input column");
  const Index m = B.cols();
  check_size(Q, n, n, thing + ": Q");
  check_size(R, m, m, thing + ": R");
  if (has_N) check_size(N, n, m, thing + ": N");
  check_finite(A, thing + ": A");
  check_finite(B, thing + ": B");
  check_symmetric(Q, thing + ": Q");
  check_symmetric(R, thing + ": R");
  if (has_N) check_finite(N, thing + ": N");
  check_weights<Scalar>(Q, R, N, has_N, thing, "Q", "R", "N");
}

/// Sizes, finiteness, symmetry and definiteness of kalman's arguments (Φ, G, C, W, V, N).
template <typename Scalar>
void check_kalman_arguments(const MatrixX<Scalar>& Phi, const MatrixX<Scalar>& G,
                            const MatrixX<Scalar>& C, const MatrixX<Scalar>& W,
                            const MatrixX<Scalar>& V, const MatrixX<Scalar>& N, bool has_N,
                            const std::string& thing) {
  check_square(Phi, thing + ": Phi");
  const Index n = Phi.rows();
  require(n >= 1, thing + ": Phi: must have at least one state");
  require(G.rows() == n && G.cols() >= 1,
          cat(thing, ": G: wrong size: expected ", n, "xq with q >= 1 (rows of Phi), got ",
              G.rows(), "x", G.cols()));
  require(C.cols() == n && C.rows() >= 1, cat(thing, ": C: wrong size: expected px", n,
                                              " with p >= 1, got ", C.rows(), "x", C.cols()));
  const Index q = G.cols(), p = C.rows();
  check_size(W, q, q, thing + ": W");
  check_size(V, p, p, thing + ": V");
  if (has_N) check_size(N, q, p, thing + ": N");
  check_finite(Phi, thing + ": Phi");
  check_finite(G, thing + ": G");
  check_finite(C, thing + ": C");
  check_symmetric(W, thing + ": W");
  check_symmetric(V, thing + ": V");
  if (has_N) check_finite(N, thing + ": N");
  check_weights<Scalar>(W, V, N, has_N, thing, "W", "V", "N");
}

/// K, A − B K and the residual of (R1) at P; `ok` is false if R + B'PB is not positive definite
/// or a number overflowed.
template <typename Scalar>
struct RiccatiEvaluation {
  MatrixX<Scalar> K, Acl, Res;
  Scalar residual = std::numeric_limits<Scalar>::quiet_NaN();
  bool ok = false;
};

/// Evaluates K, A − B K and Res(P) (the left side of (R1)) with its relative size.
template <typename Scalar>
RiccatiEvaluation<Scalar> riccati_evaluate(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B,
                                           const MatrixX<Scalar>& Q, const MatrixX<Scalar>& R,
                                           const MatrixX<Scalar>& N, const MatrixX<Scalar>& P) {
  RiccatiEvaluation<Scalar> ev;
  const MatrixX<Scalar> PB = multiply(P, B);
  MatrixX<Scalar> S = R + multiply(transposed(B), PB);  // R + B'PB
  symmetrise_in_place(S);
  const MatrixX<Scalar> T = multiply(transposed(PB), A) + N.transpose();  // B'PA + N'
  if (!cholesky_in_place(S)) return ev;
  ev.K = T;
  cholesky_solve_in_place(S, ev.K);
  const MatrixX<Scalar> AtPA = multiply(multiply(transposed(A), P), A);
  const MatrixX<Scalar> TtK = multiply(transposed(T), ev.K);
  ev.Res = AtPA - P - TtK + Q;  // the left side of (R1)
  symmetrise_in_place(ev.Res);
  ev.Acl = A - multiply(B, ev.K);
  const Scalar scale = Q.norm() + P.norm() + AtPA.norm() + TtK.norm();
  ev.residual = ev.Res.norm() / (scale > Scalar(0) ? scale : Scalar(1));
  ev.ok = std::isfinite(static_cast<double>(ev.residual)) && detail::all_finite(ev.Acl);
  return ev;
}

/// \brief X with X − F'X F = W for a stable F: the squared Smith iteration
/// X = Σ_k (F')^k W F^k summed 2^j terms at a time. False if it does not converge (F not stable).
template <typename Scalar>
bool stein_solve(const MatrixX<Scalar>& F, const MatrixX<Scalar>& W, MatrixX<Scalar>& X) {
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  X = W;
  MatrixX<Scalar> Fk = F;
  for (int it = 0; it < 64; ++it) {
    const MatrixX<Scalar> inc = multiply(multiply(transposed(Fk), X), Fk);
    X += inc;
    if (!detail::all_finite(X)) return false;
    if (inc.norm() <= eps * X.norm()) {
      symmetrise_in_place(X);
      return true;
    }
    Fk = multiply(Fk, Fk);
  }
  return false;
}

/// \brief The structured doubling algorithm (R2) from (A₀, G₀, H₀); H converges to the
/// stabilising solution. False on overflow, a singular W or no convergence in 64 steps.
template <typename Scalar>
bool structured_doubling(MatrixX<Scalar> Ak, MatrixX<Scalar> Gk, MatrixX<Scalar> Hk,
                         MatrixX<Scalar>& X, int& iterations, std::string& why) {
  const Index n = Ak.rows();
  const Scalar tol = Scalar(4) * Scalar(n) * std::numeric_limits<Scalar>::epsilon();
  const MatrixX<Scalar> I = MatrixX<Scalar>::Identity(n, n);
  MatrixX<Scalar> rhs(n, 2 * n);
  constexpr int max_steps = 64;
  for (int k = 0; k < max_steps; ++k) {
    iterations = k + 1;
    const MatrixX<Scalar> W = I + multiply(Gk, Hk);
    rhs.leftCols(n) = Ak;
    rhs.rightCols(n) = Gk;
    if (!lu_solve<Scalar>(W, rhs)) {  // W⁻¹[A_k, G_k]
      why = "the doubling iteration met a singular I + G H";
      return false;
    }
    const MatrixX<Scalar> WA = rhs.leftCols(n), WG = rhs.rightCols(n);
    const MatrixX<Scalar> Akt = transposed(Ak);
    MatrixX<Scalar> Gn = Gk + multiply(multiply(Ak, WG), Akt);
    MatrixX<Scalar> Hn = Hk + multiply(multiply(Akt, Hk), WA);
    Ak = multiply(Ak, WA);
    symmetrise_in_place(Gn);
    symmetrise_in_place(Hn);
    if (!detail::all_finite(Hn) || !detail::all_finite(Gn) || !detail::all_finite(Ak)) {
      why = cat("the doubling iteration overflowed at step ", k + 1);
      return false;
    }
    const Scalar change = (Hn - Hk).norm(), size = Hn.norm();
    Hk.swap(Hn);
    Gk.swap(Gn);
    if (change <= tol * size) {
      X = Hk;
      return true;
    }
  }
  why = cat("the doubling iteration did not converge in ", max_steps, " steps");
  return false;
}

/// Explains why no stabilising solution exists (PBH rank tests) and throws.
template <typename Scalar>
[[noreturn]] void riccati_failure(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B,
                                  const MatrixX<Scalar>& Ahat, const MatrixX<Scalar>& Qhat,
                                  const RiccatiNames& names, const std::string& why) {
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  const Scalar threshold = std::sqrt(eps), circle = std::cbrt(eps);
  const std::string& t = names.thing;
  const VectorX<std::complex<Scalar>> ev = general_eigenvalues<Scalar>(A);
  for (Index i = 0; i < ev.size(); ++i) {
    const Scalar r = std::abs(ev(i));
    if (!(r >= Scalar(1) - threshold) || !pbh_deficient<Scalar>(A, B, ev(i), threshold)) continue;
    if (names.dual)
      require(false, cat(t, ": (C, Phi) is not detectable: the mode λ = ", format_eigenvalue(ev(i)),
                         " of Phi (|λ| = ", r,
                         " >= 1) is unobservable from C (PBH rank test: "
                         "rank [Phi - λI; C] < n), so no gain L makes Phi - L C stable"));
    require(false, cat(t, ": (A, B) is not stabilisable: the mode λ = ", format_eigenvalue(ev(i)),
                       " of A (|λ| = ", r,
                       " >= 1) is uncontrollable (PBH rank test: "
                       "rank [A - λI, B] < n), so no gain K makes A - B K stable"));
  }
  const VectorX<std::complex<Scalar>> eh = general_eigenvalues<Scalar>(Ahat);
  const MatrixX<Scalar> Aht = transposed(Ahat);
  for (Index i = 0; i < eh.size(); ++i) {
    const Scalar r = std::abs(eh(i));
    if (!(std::abs(r - Scalar(1)) <= circle) || !pbh_deficient<Scalar>(Aht, Qhat, eh(i), threshold))
      continue;
    if (names.dual)
      require(false, cat(t, ": no stabilising solution: the mode λ = ", format_eigenvalue(eh(i)),
                         " of Phi", names.has_cross ? " - G N V^-1 C" : "",
                         " is on the unit circle and is not excited by the process noise "
                         "(uncontrollable from G W G'",
                         names.has_cross ? " - G N V^-1 N' G'" : "",
                         "): the symplectic pencil has an eigenvalue on the unit circle"));
    require(false, cat(t, ": no stabilising solution: the mode λ = ", format_eigenvalue(eh(i)),
                       " of A", names.has_cross ? " - B R^-1 N'" : "",
                       " is on the unit circle and unobservable from Q",
                       names.has_cross ? " - N R^-1 N'" : "",
                       ": the symplectic pencil has an eigenvalue on the unit circle"));
  }
  require(false, cat(t, ": no stabilising solution: ", why,
                     "; the symplectic pencil has an eigenvalue on (or within rounding of) the "
                     "unit circle"));
  throw std::logic_error("unreachable");
}

/// \brief The run-time sized DARE solver behind dare(), dlqr() and kalman() (see the file
/// comment); `validate` false when the caller has checked its own arguments already.
template <typename Scalar>
DareSolution<Scalar> dare_core(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B,
                               const MatrixX<Scalar>& Q_in, const MatrixX<Scalar>& R_in,
                               const MatrixX<Scalar>& N, bool has_N, RiccatiNames names,
                               bool validate) {
  if (validate) check_dare_arguments<Scalar>(A, B, Q_in, R_in, N, has_N, names.thing);
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  names.has_cross = has_N && N.cwiseAbs().maxCoeff() > Scalar(0);
  MatrixX<Scalar> Q = Q_in, R = R_in;
  symmetrise_in_place(Q);
  symmetrise_in_place(R);
  // 1. eliminate the cross term: Â = A − B R⁻¹N', Q̂ = Q − N R⁻¹N', G = B R⁻¹B' (R = Lr Lr')
  MatrixX<Scalar> Lr = R;
  require(cholesky_in_place(Lr),
          cat(names.thing, names.dual ? ": V" : ": R", ": not positive definite"));
  MatrixX<Scalar> Bs = transposed(B), Ns = transposed(N);  // Lr⁻¹B', Lr⁻¹N'
  solve_lower_in_place(Lr, Bs);
  solve_lower_in_place(Lr, Ns);
  const MatrixX<Scalar> Bst = transposed(Bs);
  const MatrixX<Scalar> Ahat = A - multiply(Bst, Ns);
  MatrixX<Scalar> G = multiply(Bst, Bs), Qhat = Q - multiply(transposed(Ns), Ns);
  symmetrise_in_place(G);
  symmetrise_in_place(Qhat);
  // 2. structured doubling (R2)
  DareSolution<Scalar> sol;
  const Scalar margin = std::sqrt(eps);
  MatrixX<Scalar> P;
  RiccatiEvaluation<Scalar> ev;
  std::string why;
  bool stable = structured_doubling<Scalar>(Ahat, G, Qhat, P, sol.iterations, why);
  if (stable) {
    ev = riccati_evaluate<Scalar>(A, B, Q, R, N, P);
    stable = ev.ok && spectral_radius<Scalar>(general_eigenvalues<Scalar>(ev.Acl)) < 1 - margin;
  }
  if (!stable) {
    // 2'. (Q̂, Â) not detectable: H_k tends to a solution that is not stabilising (or A_k
    // overflows). The same iteration with Q̂ + αI (detectable) gives P_aux whose gain
    // stabilises; Newton's method started there converges to the maximal solution, the
    // stabilising one when it exists (Hewer 1971; Guo 1998).
    const Scalar qn = Qhat.norm();
    const Scalar alpha = qn > Scalar(0) ? qn : Scalar(1);
    const MatrixX<Scalar> Qaux = Qhat + alpha * MatrixX<Scalar>::Identity(A.rows(), A.rows());
    int aux_iterations = 0;
    if (!structured_doubling<Scalar>(Ahat, G, Qaux, P, aux_iterations, why))
      riccati_failure<Scalar>(A, B, Ahat, Qhat, names, why);
    sol.iterations += aux_iterations;
    ev = riccati_evaluate<Scalar>(A, B, Q, R, N, P);
    constexpr int max_newton = 100;
    for (int step = 0;; ++step) {
      MatrixX<Scalar> E;
      if (!ev.ok || step == max_newton || !stein_solve<Scalar>(ev.Acl, ev.Res, E))
        riccati_failure<Scalar>(A, B, Ahat, Qhat, names,
                                "Newton's method from a stabilising gain did not converge to a "
                                "stabilising solution");
      P += E;
      symmetrise_in_place(P);
      ev = riccati_evaluate<Scalar>(A, B, Q, R, N, P);
      ++sol.refinement_steps;
      if (E.norm() <= Scalar(10) * Scalar(A.rows()) * eps * P.norm()) break;
    }
  }
  // 3. Newton (Kleinman) corrections: E − A_c'E A_c = Res(P), P ← P + E while it helps
  for (int step = 0; step < 2 && ev.residual > Scalar(A.rows()) * eps; ++step) {
    MatrixX<Scalar> E;
    if (!stein_solve<Scalar>(ev.Acl, ev.Res, E)) break;
    MatrixX<Scalar> P1 = P + E;
    symmetrise_in_place(P1);
    RiccatiEvaluation<Scalar> ev1 = riccati_evaluate<Scalar>(A, B, Q, R, N, P1);
    if (!ev1.ok || !(ev1.residual < ev.residual)) break;
    P.swap(P1);
    ev = std::move(ev1);
    ++sol.refinement_steps;
  }
  // 4. acceptance: strictly stable closed loop, small residual
  sol.closed_loop_eigenvalues = general_eigenvalues<Scalar>(ev.Acl);
  const Scalar rho = spectral_radius<Scalar>(sol.closed_loop_eigenvalues);
  if (!(rho < Scalar(1) - margin))
    riccati_failure<Scalar>(A, B, Ahat, Qhat, names,
                            cat("the closed loop of the best solution found has spectral radius ",
                                rho, " (must be < 1 - ", margin, ")"));
  if (!(ev.residual <= margin))
    riccati_failure<Scalar>(A, B, Ahat, Qhat, names,
                            cat("the best solution found has relative residual ", ev.residual));
  sol.P = std::move(P);
  sol.K = std::move(ev.K);
  sol.residual = ev.residual;
  return sol;
}

/// The run-time sized Kalman design behind kalman(), dlqe() and SteadyKalmanFilter.
template <typename Scalar>
KalmanGains<Scalar> kalman_core(const MatrixX<Scalar>& Phi, const MatrixX<Scalar>& G,
                                const MatrixX<Scalar>& C, const MatrixX<Scalar>& W,
                                const MatrixX<Scalar>& V, const MatrixX<Scalar>& N, bool has_N,
                                const std::string& thing) {
  check_kalman_arguments<Scalar>(Phi, G, C, W, V, N, has_N, thing);
  RiccatiNames names;
  names.thing = thing;
  names.dual = true;
  // duality: A → Φ', B → C', Q → G W G', R → V, N → G N
  MatrixX<Scalar> Qd = multiply(multiply(G, W), transposed(G));
  symmetrise_in_place(Qd);
  const MatrixX<Scalar> Nd = has_N ? multiply(G, N) : MatrixX<Scalar>::Zero(Phi.rows(), C.rows());
  DareSolution<Scalar> s =
      dare_core<Scalar>(transposed(Phi), transposed(C), Qd, V, Nd, has_N, names, false);
  KalmanGains<Scalar> g;
  g.L = transposed(s.K);
  const MatrixX<Scalar> PCt = multiply(s.P, transposed(C));
  MatrixX<Scalar> S = V + multiply(C, PCt);  // C P C' + V
  symmetrise_in_place(S);
  require(cholesky_in_place(S), cat(thing, ": C P C' + V: not positive definite"));
  MatrixX<Scalar> Mt = transposed(PCt);
  cholesky_solve_in_place(S, Mt);
  g.M = transposed(Mt);
  g.Z = s.P - multiply(g.M, transposed(PCt));  // P − M C P
  symmetrise_in_place(g.Z);
  g.P = std::move(s.P);
  g.error_eigenvalues = std::move(s.closed_loop_eigenvalues);  // eig(Φ' − C'L') = eig(Φ − L C)
  return g;
}

template <typename DA, typename DB>
void check_same_real_scalar() {
  static_assert(std::is_same<typename DA::Scalar, typename DB::Scalar>::value,
                "dmpc riccati: all matrices must have the same Scalar");
  static_assert(!Eigen::NumTraits<typename DA::Scalar>::IsComplex,
                "dmpc riccati: matrices must be real");
}

}  // namespace detail

/// \brief Stabilising solution of the DARE (R1)
/// A'PA − P − (A'PB + N)(R + B'PB)⁻¹(B'PA + N') + Q = 0 (MATLAB's `idare(A, B, Q, R, N)`).
///
/// \param A n x n, \param B n x m, \param Q n x n symmetric, \param R m x m symmetric positive
/// definite, \param N n x m cross weight, with [Q N; N' R] positive semidefinite (the cost
/// Σ x'Qx + 2x'Nu + u'Ru). Method: structured doubling plus Newton refinement (file comment).
/// Throws std::invalid_argument naming the argument and the fault: a size, a non-finite entry,
/// Q or R not symmetric, an indefinite weight ("R: not positive definite", "[Q N; N' R]: not
/// positive semidefinite"), (A, B) not stabilisable, or no stabilising solution (a mode on the
/// unit circle unobservable from Q − N R⁻¹N': an eigenvalue of the symplectic pencil on the
/// unit circle).
template <typename DA, typename DB, typename DQ, typename DR, typename DN>
DareSolution<typename DA::Scalar> dare(const Eigen::MatrixBase<DA>& A,
                                       const Eigen::MatrixBase<DB>& B,
                                       const Eigen::MatrixBase<DQ>& Q,
                                       const Eigen::MatrixBase<DR>& R,
                                       const Eigen::MatrixBase<DN>& N) {
  using Scalar = typename DA::Scalar;
  detail::check_same_real_scalar<DA, DB>();
  detail::check_same_real_scalar<DA, DQ>();
  detail::check_same_real_scalar<DA, DR>();
  detail::check_same_real_scalar<DA, DN>();
  detail::RiccatiNames names;
  return detail::dare_core<Scalar>(detail::dynamic_copy(A), detail::dynamic_copy(B),
                                   detail::dynamic_copy(Q), detail::dynamic_copy(R),
                                   detail::dynamic_copy(N), true, names, true);
}

/// dare() without cross weight (N = 0): A'PA − P − A'PB(R + B'PB)⁻¹B'PA + Q = 0.
template <typename DA, typename DB, typename DQ, typename DR>
DareSolution<typename DA::Scalar> dare(const Eigen::MatrixBase<DA>& A,
                                       const Eigen::MatrixBase<DB>& B,
                                       const Eigen::MatrixBase<DQ>& Q,
                                       const Eigen::MatrixBase<DR>& R) {
  using Scalar = typename DA::Scalar;
  detail::check_same_real_scalar<DA, DB>();
  detail::check_same_real_scalar<DA, DQ>();
  detail::check_same_real_scalar<DA, DR>();
  detail::RiccatiNames names;
  return detail::dare_core<Scalar>(detail::dynamic_copy(A), detail::dynamic_copy(B),
                                   detail::dynamic_copy(Q), detail::dynamic_copy(R),
                                   MatrixX<Scalar>::Zero(A.rows(), B.cols()), false, names, true);
}

/// \brief Infinite-horizon discrete LQ regulator minimising Σ x'Qx + 2x'Nu + u'Ru subject to
/// x[k+1] = A x + B u (MATLAB's `dlqr(A, B, Q, R, N)`): K = (R + B'PB)⁻¹(B'PA + N'),
/// u = −K x, P from dare(). Arguments and errors as dare() (messages begin "dlqr:").
template <typename DA, typename DB, typename DQ, typename DR, typename DN>
LqrResult<typename DA::Scalar> dlqr(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B,
                                    const Eigen::MatrixBase<DQ>& Q, const Eigen::MatrixBase<DR>& R,
                                    const Eigen::MatrixBase<DN>& N) {
  using Scalar = typename DA::Scalar;
  detail::check_same_real_scalar<DA, DB>();
  detail::check_same_real_scalar<DA, DQ>();
  detail::check_same_real_scalar<DA, DR>();
  detail::check_same_real_scalar<DA, DN>();
  detail::RiccatiNames names;
  names.thing = "dlqr";
  DareSolution<Scalar> s = detail::dare_core<Scalar>(
      detail::dynamic_copy(A), detail::dynamic_copy(B), detail::dynamic_copy(Q),
      detail::dynamic_copy(R), detail::dynamic_copy(N), true, names, true);
  return {std::move(s.K), std::move(s.P), std::move(s.closed_loop_eigenvalues)};
}

/// dlqr() without cross weight (N = 0).
template <typename DA, typename DB, typename DQ, typename DR>
LqrResult<typename DA::Scalar> dlqr(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B,
                                    const Eigen::MatrixBase<DQ>& Q,
                                    const Eigen::MatrixBase<DR>& R) {
  using Scalar = typename DA::Scalar;
  detail::check_same_real_scalar<DA, DB>();
  detail::check_same_real_scalar<DA, DQ>();
  detail::check_same_real_scalar<DA, DR>();
  detail::RiccatiNames names;
  names.thing = "dlqr";
  DareSolution<Scalar> s = detail::dare_core<Scalar>(
      detail::dynamic_copy(A), detail::dynamic_copy(B), detail::dynamic_copy(Q),
      detail::dynamic_copy(R), MatrixX<Scalar>::Zero(A.rows(), B.cols()), false, names, true);
  return {std::move(s.K), std::move(s.P), std::move(s.closed_loop_eigenvalues)};
}

/// \brief Steady-state Kalman filter for x[k+1] = Φx + Γu + G w, y = C x + v, with
/// E[ww'] = W (q x q, ⪰ 0), E[vv'] = V (p x p, ≻ 0), E[wv'] = N (q x p), [W N; N' V] ⪰ 0
/// (MATLAB's `kalman` for a discrete plant). P solves the filter DARE
/// Φ P Φ' − P − (Φ P C' + G N)(C P C' + V)⁻¹(C P Φ' + N'G') + G W G' = 0 (dare() by duality).
///
/// \param Phi n x n, \param G n x q noise input, \param C p x n, \param W q x q, \param V p x p,
/// \param N q x p (as above).
/// Throws std::invalid_argument naming the argument and the fault: a size, a non-finite entry,
/// W or V not symmetric, "V: not positive definite", "W: not positive semidefinite",
/// "[W N; N' V]: not positive semidefinite", "(C, Phi) is not detectable", or no stabilising
/// solution (a mode on the unit circle that the process noise does not excite).
template <typename DPhi, typename DG, typename DC, typename DW, typename DV, typename DN>
KalmanGains<typename DPhi::Scalar> kalman(const Eigen::MatrixBase<DPhi>& Phi,
                                          const Eigen::MatrixBase<DG>& G,
                                          const Eigen::MatrixBase<DC>& C,
                                          const Eigen::MatrixBase<DW>& W,
                                          const Eigen::MatrixBase<DV>& V,
                                          const Eigen::MatrixBase<DN>& N) {
  using Scalar = typename DPhi::Scalar;
  detail::check_same_real_scalar<DPhi, DG>();
  detail::check_same_real_scalar<DPhi, DC>();
  detail::check_same_real_scalar<DPhi, DW>();
  detail::check_same_real_scalar<DPhi, DV>();
  detail::check_same_real_scalar<DPhi, DN>();
  return detail::kalman_core<Scalar>(
      detail::dynamic_copy(Phi), detail::dynamic_copy(G), detail::dynamic_copy(C),
      detail::dynamic_copy(W), detail::dynamic_copy(V), detail::dynamic_copy(N), true, "kalman");
}

/// kalman() with uncorrelated process and measurement noise (N = 0).
template <typename DPhi, typename DG, typename DC, typename DW, typename DV>
KalmanGains<typename DPhi::Scalar> kalman(const Eigen::MatrixBase<DPhi>& Phi,
                                          const Eigen::MatrixBase<DG>& G,
                                          const Eigen::MatrixBase<DC>& C,
                                          const Eigen::MatrixBase<DW>& W,
                                          const Eigen::MatrixBase<DV>& V) {
  using Scalar = typename DPhi::Scalar;
  detail::check_same_real_scalar<DPhi, DG>();
  detail::check_same_real_scalar<DPhi, DC>();
  detail::check_same_real_scalar<DPhi, DW>();
  detail::check_same_real_scalar<DPhi, DV>();
  return detail::kalman_core<Scalar>(detail::dynamic_copy(Phi), detail::dynamic_copy(G),
                                     detail::dynamic_copy(C), detail::dynamic_copy(W),
                                     detail::dynamic_copy(V),
                                     MatrixX<Scalar>::Zero(G.cols(), C.rows()), false, "kalman");
}

/// \brief MATLAB's `[M, P, Z, E] = dlqe(Phi, G, C, W, V)`: kalman() with N = 0 (M, P, Z and
/// E = error_eigenvalues = eig(Φ − Φ M C); here L = Φ M). Errors as kalman() ("dlqe:").
template <typename DPhi, typename DG, typename DC, typename DW, typename DV>
KalmanGains<typename DPhi::Scalar> dlqe(const Eigen::MatrixBase<DPhi>& Phi,
                                        const Eigen::MatrixBase<DG>& G,
                                        const Eigen::MatrixBase<DC>& C,
                                        const Eigen::MatrixBase<DW>& W,
                                        const Eigen::MatrixBase<DV>& V) {
  using Scalar = typename DPhi::Scalar;
  detail::check_same_real_scalar<DPhi, DG>();
  detail::check_same_real_scalar<DPhi, DC>();
  detail::check_same_real_scalar<DPhi, DW>();
  detail::check_same_real_scalar<DPhi, DV>();
  return detail::kalman_core<Scalar>(detail::dynamic_copy(Phi), detail::dynamic_copy(G),
                                     detail::dynamic_copy(C), detail::dynamic_copy(W),
                                     detail::dynamic_copy(V),
                                     MatrixX<Scalar>::Zero(G.cols(), C.rows()), false, "dlqe");
}

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(DareSolution<double> detail::dare_core<double>(const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, bool, RiccatiNames, bool))
DMPC_EXTERN_TEMPLATE(KalmanGains<double> detail::kalman_core<double>(const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, bool, const std::string&))
// clang-format on

}  // namespace dmpc
