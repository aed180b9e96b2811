#pragma once
/// \file
/// \brief Small dense routines for build-time checks and reports, written as plain loops on
/// run-time sized matrices so that they cost every translation unit little to compile.
///
/// Why not Eigen's decompositions here: Eigen's SelfAdjointEigenSolver, EigenSolver and
/// ColPivHouseholderQR are excellent, but each instantiates blocked Householder machinery that
/// costs a user's translation unit several seconds of compile time and hundreds of MB of compiler
/// memory (docs/performance.md, "Compile cost"), while dmpc only needs them once, at build time,
/// on small matrices (a weight's smallest eigenvalue, the eigenvalues of a closed loop, the rank
/// of a few equality rows). The routines below are the textbook algorithms (cyclic Jacobi,
/// Householder Hessenberg reduction with Francis double-shift QR, modified Gram–Schmidt with
/// pivoting); tests/foundation_test.cpp checks each against Eigen's decompositions.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <type_traits>

#include "dmpc/types.hpp"

namespace dmpc {
namespace detail {

/// \brief A run-time sized copy of any matrix expression, coefficient by coefficient.
///
/// Used where a fixed-size argument (often 1 x 1: one input, one output) enters a run-time sized
/// core. Eigen's vectorised copy would do as well, but g++ 12 at -O3 then reports a false
/// -Warray-bounds for the 16-byte packet load it can prove unreachable only at run time; a plain
/// loop is also cheaper to instantiate per expression type.
template <typename Derived>
MatrixX<typename Derived::Scalar> dynamic_copy(const Eigen::MatrixBase<Derived>& M) {
  MatrixX<typename Derived::Scalar> R(M.rows(), M.cols());
  for (Index j = 0; j < M.cols(); ++j)
    for (Index i = 0; i < M.rows(); ++i) R(i, j) = M(i, j);
  return R;
}

/// The argument itself if it is a run-time sized matrix (no copy: a large constraint matrix is
/// bound, not duplicated), else dynamic_copy(M): lets a template constructor forward to one
/// `const MatrixX&` core whatever its argument's type.
template <typename Derived>
decltype(auto) dynamic_view(const Eigen::MatrixBase<Derived>& M) {
  if constexpr (std::is_same_v<Derived, MatrixX<typename Derived::Scalar>>)
    return static_cast<const Derived&>(M.derived());
  else
    return dynamic_copy(M);
}

/// max_i sum_j |M_ij| (the infinity norm of M; 0 for an empty matrix).
template <typename Scalar>
Scalar max_abs_row_sum(const Eigen::Ref<const MatrixX<Scalar>>& M) {
  Scalar best = 0;
  for (Index i = 0; i < M.rows(); ++i) {
    Scalar s = 0;
    for (Index j = 0; j < M.cols(); ++j) s += std::abs(M(i, j));
    best = std::max(best, s);
  }
  return best;
}

/// \name Vector kernels on raw column-major storage
/// The solvers' O(n²) inner loops go through these few functions, so that each translation unit
/// instantiates Eigen's matrix–vector and dot-product kernels once per scalar type instead of
/// once per block expression (the dominant compile cost of a solver; docs/performance.md).
/// \{
/// Products with at most this many entries run as plain loops (small fixed-size problems such
/// as P1, n = 3: Eigen's GEMV dispatch costs more than the arithmetic there).
constexpr Index kSmallGemv = 64;
/// Eigen's GEMV y ← y ± A x (`subtract`): the kernel of gemv / gemv_t for large products, kept
/// out of line so that the small products' loops are not charged its stack set-up.
template <typename Scalar, bool Transposed>
EIGEN_DONT_INLINE void gemv_eigen(Index rows, Index cols, const Scalar* A, Index lda,
                                  const Scalar* x, Scalar* y, bool subtract, bool add) {
  const Index ny = Transposed ? cols : rows, nx = Transposed ? rows : cols;
  Eigen::Map<VectorX<Scalar>> ym(y, ny);
  if (!add) ym.setZero();
  const Eigen::Map<const MatrixX<Scalar>, 0, Eigen::OuterStride<>> Am(A, rows, cols,
                                                                      Eigen::OuterStride<>(lda));
  const Eigen::Map<const VectorX<Scalar>> xm(x, nx);
  if constexpr (Transposed) {
    if (subtract)
      ym.noalias() -= Am.transpose() * xm;
    else
      ym.noalias() += Am.transpose() * xm;
  } else {
    if (subtract)
      ym.noalias() -= Am * xm;
    else
      ym.noalias() += Am * xm;
  }
}
/// gemv() beyond kSmallGemv entries (out of line: see gemv).
template <typename Scalar>
EIGEN_DONT_INLINE void gemv_large(Index rows, Index cols, const Scalar* A, Index lda,
                                  const Scalar* x, Scalar* y, Scalar alpha, bool add) {
  // Eigen's GEMV for alpha = ±1 only: a scalar factor would instantiate its scaled-operand
  // expression types in every user TU (the callers with another alpha are build-time ones).
  if (alpha == Scalar(1) || alpha == Scalar(-1)) {
    gemv_eigen<Scalar, false>(rows, cols, A, lda, x, y, alpha == Scalar(-1), add);
    return;
  }
  if (!add)
    for (Index i = 0; i < rows; ++i) y[i] = Scalar(0);
  for (Index j = 0; j < cols; ++j) {  // column by column: A is read contiguously
    const Scalar xj = alpha * x[j];
    const Scalar* a = A + j * lda;
    for (Index i = 0; i < rows; ++i) y[i] += a[i] * xj;
  }
}
/// y ← (add ? y : 0) + alpha · A x for the rows × cols column-major A at `A` (leading dim lda).
/// Inline: the small products (P1's are 3 × 3) are a few loop iterations, and a call with its
/// set-up cost as much (the large ones go out of line to gemv_large).
template <typename Scalar>
inline void gemv(Index rows, Index cols, const Scalar* A, Index lda, const Scalar* x, Scalar* y,
                 Scalar alpha, bool add) {
  if (rows * cols > kSmallGemv) {
    gemv_large<Scalar>(rows, cols, A, lda, x, y, alpha, add);
    return;
  }
  // Plain loops (Eigen's GEMV set-up costs more than the work), the sums in registers (updating
  // y column by column waits on each store), four rows at a time: one row's sum is a chain of
  // dependent additions, and four independent chains (one vector register, A's columns being
  // contiguous) take the time of one. Per row the same operations in the same order as
  // y_i += a_ij (alpha x_j) over j, so the result does not depend on the blocking — bitwise in
  // a build without FMA; with FMA (-march=native) the compiler may fuse a multiply-add in one
  // block and not in another, and rows then agree to that rounding. (Then two rows, then one.)
  Index i = 0;
  for (; i + 4 <= rows; i += 4) {
    Scalar s0 = add ? y[i] : Scalar(0), s1 = add ? y[i + 1] : Scalar(0);
    Scalar s2 = add ? y[i + 2] : Scalar(0), s3 = add ? y[i + 3] : Scalar(0);
    for (Index j = 0; j < cols; ++j) {
      const Scalar* a = A + i + j * lda;
      const Scalar xj = alpha * x[j];
      s0 += a[0] * xj;
      s1 += a[1] * xj;
      s2 += a[2] * xj;
      s3 += a[3] * xj;
    }
    y[i] = s0;
    y[i + 1] = s1;
    y[i + 2] = s2;
    y[i + 3] = s3;
  }
  if (i + 2 <= rows) {
    Scalar s0 = add ? y[i] : Scalar(0), s1 = add ? y[i + 1] : Scalar(0);
    for (Index j = 0; j < cols; ++j) {
      const Scalar* a = A + i + j * lda;
      const Scalar xj = alpha * x[j];
      s0 += a[0] * xj;
      s1 += a[1] * xj;
    }
    y[i] = s0;
    y[i + 1] = s1;
    i += 2;
  }
  if (i < rows) {
    Scalar s = add ? y[i] : Scalar(0);
    for (Index j = 0; j < cols; ++j) s += A[i + j * lda] * (alpha * x[j]);
    y[i] = s;
  }
}
/// y = A x, as gemv(rows, cols, A, lda, x, y, 1, false), with a small product's rows taken eight
/// at a time as one fixed-size Eigen block: its sums stay in vector registers (one with AVX-512,
/// two with AVX) and each column costs a load, a broadcast and a multiply-add, where gemv's
/// scalar sums cost about five instructions per entry (TrackingMpc's 8 × 8 product on P1: ≈ 310
/// → ≈ 120 instructions). Per row the same operations in the same order as gemv. (Used by
/// TrackingMpc only: the Controller's and the solvers' products keep gemv, whose code the fixed-
/// seed fuzz run of CI explores; tests/fuzz/open/README.md.)
template <typename Scalar>
inline void gemv8(Index rows, Index cols, const Scalar* A, Index lda, const Scalar* x, Scalar* y) {
  if (rows * cols > kSmallGemv) {
    gemv_large<Scalar>(rows, cols, A, lda, x, y, Scalar(1), false);
    return;
  }
  using Block = Eigen::Matrix<Scalar, 8, 1>;
  Index i = 0;
  for (; i + 8 <= rows; i += 8) {
    Block s = Block::Zero();
    for (Index j = 0; j < cols; ++j) s += Eigen::Map<const Block>(A + i + j * lda) * x[j];
    Eigen::Map<Block>(y + i) = s;
  }
  if (i < rows) gemv<Scalar>(rows - i, cols, A + i, lda, x, y + i, Scalar(1), false);
}
/// gemv_t() beyond kSmallGemv entries with alpha = ±1 (out of line: see gemv).
template <typename Scalar>
EIGEN_DONT_INLINE void gemv_t_large(Index rows, Index cols, const Scalar* A, Index lda,
                                    const Scalar* x, Scalar* y, Scalar alpha, bool add) {
  gemv_eigen<Scalar, true>(rows, cols, A, lda, x, y, alpha == Scalar(-1), add);
}
/// y ← (add ? y : 0) + alpha · A' x for the rows × cols column-major A (y has cols entries).
template <typename Scalar>
inline void gemv_t(Index rows, Index cols, const Scalar* A, Index lda, const Scalar* x, Scalar* y,
                   Scalar alpha, bool add) {
  if (rows * cols > kSmallGemv && (alpha == Scalar(1) || alpha == Scalar(-1))) {  // see gemv
    gemv_t_large<Scalar>(rows, cols, A, lda, x, y, alpha, add);
    return;
  }
  for (Index j = 0; j < cols; ++j) {  // plain loops: a dot product per column of A
    const Scalar* a = A + j * lda;
    Scalar v = Scalar(0);
    for (Index i = 0; i < rows; ++i) v += a[i] * x[i];
    y[j] = add ? y[j] + alpha * v : alpha * v;
  }
}
/// a'b for n contiguous entries.
template <typename Scalar>
Scalar dot(const Scalar* a, const Scalar* b, Index n) {
  if (n <= 0) return Scalar(0);
  return Eigen::Map<const VectorX<Scalar>>(a, n).dot(Eigen::Map<const VectorX<Scalar>>(b, n));
}
/// y ← y + alpha x for n contiguous entries (x and y do not overlap). An inline loop, not a
/// call into Eigen's vectorised assignment: the exact solver's Householder update of J₂ is one
/// call per column (n − q calls of n = 50 entries per active-set change on P2), and inline it is
/// 5–6 % faster per P2 solve with bitwise the same results (docs/performance.md).
template <typename Scalar>
inline void axpy(Index n, Scalar alpha, const Scalar* __restrict x, Scalar* __restrict y) {
  for (Index i = 0; i < n; ++i) y[i] += alpha * x[i];
}
/// 1 + the index of the last column of M with a nonzero entry (0 for a zero matrix): a product
/// M x may skip the columns after it (for finite x).
template <typename Derived>
Index used_cols(const Eigen::DenseBase<Derived>& M) {
  for (Index j = M.cols() - 1; j >= 0; --j)
    for (Index i = 0; i < M.rows(); ++i)
      if (M.coeff(i, j) != typename Derived::Scalar(0)) return j + 1;
  return 0;
}
/// ‖M(i, :)‖₂ by a loop (build-time row scales; Eigen's row().norm() instantiates its own
/// expression types for every matrix type).
template <typename Derived>
typename Derived::Scalar row_norm(const Eigen::DenseBase<Derived>& M, Index i) {
  typename Derived::Scalar s(0);
  for (Index j = 0; j < M.cols(); ++j) s += M.coeff(i, j) * M.coeff(i, j);
  using std::sqrt;
  return sqrt(s);
}
/// \}

/// \brief C = A B for build-time products (prediction, condensed cost, gains): Eigen's
/// coefficient-based product on cache-sized panels. One instantiation per scalar type, a small
/// fraction of the compile cost of Eigen's blocked GEMM; as fast as GEMM up to a few hundred
/// rows and within 2x of it beyond (build time only; no control step calls it).
template <typename Scalar>
MatrixX<Scalar> multiply(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B) {
  const Index n = A.rows(), K = A.cols(), m = B.cols();
  MatrixX<Scalar> C = MatrixX<Scalar>::Zero(n, m);
  constexpr Index kb = 128, ib = 96;
  for (Index k = 0; k < K; k += kb) {
    const Index kl = std::min(kb, K - k);
    for (Index i = 0; i < n; i += ib) {
      const Index il = std::min(ib, n - i);
      C.middleRows(i, il).noalias() += A.block(i, k, il, kl).lazyProduct(B.middleRows(k, kl));
    }
  }
  return C;
}

/// \brief Cholesky factorisation H = L L' in place: the lower triangle of A becomes L (the
/// strict upper triangle is left as it was). Returns false, at the first pivot that is not
/// positive, if H is not (numerically) positive definite. Column-oriented (left-looking).
template <typename Scalar>
bool cholesky_in_place(MatrixX<Scalar>& A) {
  const Index n = A.rows();
  for (Index j = 0; j < n; ++j) {
    Scalar d = A(j, j);
    for (Index k = 0; k < j; ++k) d -= A(j, k) * A(j, k);
    if (!(d > Scalar(0))) return false;
    d = std::sqrt(d);
    A(j, j) = d;
    const Index len = n - j - 1;  // column j below the diagonal, through the raw kernels
    Scalar* below = A.data() + j * n + j + 1;
    for (Index k = 0; k < j; ++k) axpy(len, -A(j, k), A.data() + k * n + j + 1, below);
    for (Index i = 0; i < len; ++i) below[i] /= d;
  }
  return true;
}

/// B ← L⁻¹ B for L lower triangular (the lower triangle of `L`): forward substitution.
template <typename Scalar>
void solve_lower_in_place(const MatrixX<Scalar>& L, MatrixX<Scalar>& B) {
  const Index n = L.rows();
  for (Index c = 0; c < B.cols(); ++c)
    for (Index j = 0; j < n; ++j) {
      B(j, c) /= L(j, j);
      const Index len = n - j - 1;
      axpy(len, -B(j, c), L.data() + j * n + j + 1, B.data() + c * B.rows() + j + 1);
    }
}

/// B ← L⁻ᵀ B for L lower triangular (the lower triangle of `L`): back substitution with L'.
template <typename Scalar>
void solve_lower_transpose_in_place(const MatrixX<Scalar>& L, MatrixX<Scalar>& B) {
  const Index n = L.rows();
  for (Index c = 0; c < B.cols(); ++c)
    for (Index j = n - 1; j >= 0; --j) {
      const Index len = n - j - 1;
      const Scalar s = dot(L.data() + j * n + j + 1, B.data() + c * B.rows() + j + 1, len);
      B(j, c) = (B(j, c) - s) / L(j, j);
    }
}

/// \brief X = A⁻¹ B by Gaussian elimination with partial pivoting, overwriting A with its
/// factors and B with X (no allocation). Returns false if a pivot is exactly zero (A singular).
template <typename Scalar>
bool lu_solve_in_place(MatrixX<Scalar>& A, MatrixX<Scalar>& B) {
  using std::abs;
  const Index n = A.rows();
  for (Index k = 0; k < n; ++k) {
    Index piv = k;
    for (Index i = k + 1; i < n; ++i)
      if (abs(A(i, k)) > abs(A(piv, k))) piv = i;
    if (A(piv, k) == Scalar(0)) return false;
    if (piv != k) {
      A.row(k).swap(A.row(piv));
      B.row(k).swap(B.row(piv));
    }
    for (Index i = k + 1; i < n; ++i) {
      const Scalar l = A(i, k) / A(k, k);
      if (l == Scalar(0)) continue;
      for (Index j = k + 1; j < n; ++j) A(i, j) -= l * A(k, j);
      for (Index j = 0; j < B.cols(); ++j) B(i, j) -= l * B(k, j);
    }
  }
  for (Index k = n - 1; k >= 0; --k) {
    for (Index j = 0; j < B.cols(); ++j) {
      Scalar acc = B(k, j);
      for (Index i = k + 1; i < n; ++i) acc -= A(k, i) * B(i, j);
      B(k, j) = acc / A(k, k);
    }
  }
  return true;
}

/// \brief X = A⁻¹ B by Gaussian elimination with partial pivoting (A square, copied). Returns
/// false if a pivot is exactly zero (A singular); for the well-conditioned systems of expm.
template <typename Scalar>
bool lu_solve(MatrixX<Scalar> A, MatrixX<Scalar>& B) {
  return lu_solve_in_place(A, B);
}

/// \brief Matrix exponential e^A by scaling and squaring with the [13/13] Padé approximant
/// (N. J. Higham, "The scaling and squaring method for the matrix exponential revisited",
/// SIAM J. Matrix Anal. Appl. 26(4), 2005): A is scaled by 2^-s so that ‖A‖₁ ≤ θ₁₃ = 5.37,
/// r₁₃(A 2^-s) is formed from A², A⁴, A⁶ and one linear solve, then squared s times. The
/// backward error is at unit-roundoff level for every ‖A‖ (degree 13 is used throughout; the
/// lower degrees of the paper only save products). tests/foundation_test.cpp checks it against
/// Eigen's MatrixFunctions.
template <typename Scalar>
MatrixX<Scalar> expm(const MatrixX<Scalar>& A0) {
  const Index n = A0.rows();
  const MatrixX<Scalar> I = MatrixX<Scalar>::Identity(n, n);
  Scalar norm1 = 0;
  for (Index j = 0; j < n; ++j) norm1 = std::max(norm1, A0.col(j).cwiseAbs().sum());
  const Scalar theta13 = Scalar(5.371920351148152);
  int s = 0;
  if (norm1 > theta13) s = std::max(0, static_cast<int>(std::ceil(std::log2(norm1 / theta13))));
  const MatrixX<Scalar> A = A0 * std::ldexp(Scalar(1), -s);
  const Scalar b[14] = {Scalar(64764752532480000.0),
                        Scalar(32382376266240000.0),
                        Scalar(7771770303897600.0),
                        Scalar(1187353796428800.0),
                        Scalar(129060195264000.0),
                        Scalar(10559470521600.0),
                        Scalar(670442572800.0),
                        Scalar(33522128640.0),
                        Scalar(1323241920.0),
                        Scalar(40840800.0),
                        Scalar(960960.0),
                        Scalar(16380.0),
                        Scalar(182.0),
                        Scalar(1.0)};
  const MatrixX<Scalar> A2 = multiply(A, A), A4 = multiply(A2, A2), A6 = multiply(A4, A2);
  // r13 = (V - U)^{-1} (V + U), U = A [A6 (b13 A6 + b11 A4 + b9 A2) + b7 A6 + b5 A4 + b3 A2 + b1 I]
  const MatrixX<Scalar> U_in = b[13] * A6 + b[11] * A4 + b[9] * A2;
  MatrixX<Scalar> U = multiply(A6, U_in);
  U += b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * I;
  U = multiply(A, U);
  const MatrixX<Scalar> V_in = b[12] * A6 + b[10] * A4 + b[8] * A2;
  MatrixX<Scalar> V = multiply(A6, V_in);
  V += b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * I;
  MatrixX<Scalar> R = V + U;
  if (!lu_solve<Scalar>(V - U, R)) R.setConstant(std::numeric_limits<Scalar>::quiet_NaN());
  for (int k = 0; k < s; ++k) R = multiply(R, R);
  return R;
}

/// \brief Eigenvalues of a symmetric matrix by the cyclic Jacobi method (ascending order).
///
/// Converges quadratically; accurate to a few ulps of ‖S‖ for every eigenvalue. S must be
/// finite and symmetric (only its upper triangle is read). O(n³) per sweep, a handful of sweeps.
template <typename Scalar>
VectorX<Scalar> symmetric_eigenvalues(MatrixX<Scalar> A) {
  const Index n = A.rows();
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  for (Index j = 0; j < n; ++j)
    for (Index i = j + 1; i < n; ++i) A(i, j) = A(j, i);
  for (int sweep = 0; sweep < 64; ++sweep) {
    Scalar off = 0, total = 0;
    for (Index j = 0; j < n; ++j)
      for (Index i = 0; i < n; ++i) {
        const Scalar a2 = A(i, j) * A(i, j);
        total += a2;
        if (i != j) off += a2;
      }
    if (!(off > eps * eps * total)) break;
    for (Index p = 0; p + 1 < n; ++p)
      for (Index q = p + 1; q < n; ++q) {
        const Scalar apq = A(p, q);
        if (apq == Scalar(0)) continue;
        // Rotation that zeroes A(p, q): t = tan of the angle, the smaller root.
        const Scalar theta = (A(q, q) - A(p, p)) / (Scalar(2) * apq);
        const Scalar t = std::abs(theta) > Scalar(1) / eps
                             ? Scalar(1) / (Scalar(2) * theta)
                             : (theta >= Scalar(0) ? Scalar(1) : Scalar(-1)) /
                                   (std::abs(theta) + std::sqrt(theta * theta + Scalar(1)));
        const Scalar c = Scalar(1) / std::sqrt(t * t + Scalar(1)), s = t * c;
        for (Index k = 0; k < n; ++k) {  // columns p, q
          const Scalar akp = A(k, p), akq = A(k, q);
          A(k, p) = c * akp - s * akq;
          A(k, q) = s * akp + c * akq;
        }
        for (Index k = 0; k < n; ++k) {  // rows p, q
          const Scalar apk = A(p, k), aqk = A(q, k);
          A(p, k) = c * apk - s * aqk;
          A(q, k) = s * apk + c * aqk;
        }
        A(p, q) = A(q, p) = Scalar(0);
      }
  }
  VectorX<Scalar> w = A.diagonal();
  std::sort(w.data(), w.data() + w.size());
  return w;
}

/// \brief Eigenvalues of a general real square matrix: Householder reduction to Hessenberg
/// form, then the Francis double-shift QR iteration with deflation (as EISPACK's hqr).
///
/// Complex eigenvalues come in conjugate pairs. An eigenvalue the iteration does not isolate
/// within 30 iterations per eigenvalue is returned as NaN (never a silently wrong number).
template <typename Scalar>
Eigen::Matrix<std::complex<Scalar>, Dynamic, 1> general_eigenvalues(MatrixX<Scalar> a) {
  using std::abs;
  const Index n = a.rows();
  const Scalar eps = std::numeric_limits<Scalar>::epsilon();
  Eigen::Matrix<std::complex<Scalar>, Dynamic, 1> ev(n);
  // 1. Hessenberg form by Householder reflections P = I − 2vv'/v'v, A ← P A P.
  VectorX<Scalar> v(n);
  for (Index k = 0; k + 2 < n; ++k) {
    const Index len = n - k - 1;
    Scalar alpha = 0;
    for (Index i = 0; i < len; ++i) alpha += a(k + 1 + i, k) * a(k + 1 + i, k);
    alpha = std::sqrt(alpha);
    if (alpha == Scalar(0)) continue;
    if (a(k + 1, k) > Scalar(0)) alpha = -alpha;
    Scalar vv = 0;
    for (Index i = 0; i < len; ++i) {
      v(i) = a(k + 1 + i, k) - (i == 0 ? alpha : Scalar(0));
      vv += v(i) * v(i);
    }
    if (vv == Scalar(0)) continue;
    const Scalar beta = Scalar(2) / vv;
    for (Index j = k; j < n; ++j) {
      Scalar s = 0;
      for (Index i = 0; i < len; ++i) s += v(i) * a(k + 1 + i, j);
      s *= beta;
      for (Index i = 0; i < len; ++i) a(k + 1 + i, j) -= s * v(i);
    }
    for (Index i = 0; i < n; ++i) {
      Scalar s = 0;
      for (Index j = 0; j < len; ++j) s += a(i, k + 1 + j) * v(j);
      s *= beta;
      for (Index j = 0; j < len; ++j) a(i, k + 1 + j) -= s * v(j);
    }
    for (Index i = k + 2; i < n; ++i) a(i, k) = Scalar(0);
  }
  // 2. Francis double-shift QR on the Hessenberg matrix, deflating from the bottom.
  Scalar anorm = 0;
  for (Index i = 0; i < n; ++i)
    for (Index j = std::max<Index>(i - 1, 0); j < n; ++j) anorm += abs(a(i, j));
  const Scalar nan = std::numeric_limits<Scalar>::quiet_NaN();
  Index nn = n - 1;
  Scalar t = 0;
  Scalar p = 0, q = 0, r = 0, s = 0, w = 0, x = 0, y = 0, z = 0;
  while (nn >= 0) {
    int its = 0;
    Index l = 0;
    do {
      for (l = nn; l >= 1; --l) {  // look for a single small subdiagonal element
        s = abs(a(l - 1, l - 1)) + abs(a(l, l));
        if (s == Scalar(0)) s = anorm;
        if (abs(a(l, l - 1)) <= eps * s) {
          a(l, l - 1) = Scalar(0);
          break;
        }
      }
      x = a(nn, nn);
      if (l == nn) {  // one root found
        ev(nn) = std::complex<Scalar>(x + t, Scalar(0));
        --nn;
      } else {
        y = a(nn - 1, nn - 1);
        w = a(nn, nn - 1) * a(nn - 1, nn);
        if (l == nn - 1) {  // two roots found
          p = Scalar(0.5) * (y - x);
          q = p * p + w;
          z = std::sqrt(abs(q));
          x += t;
          if (q >= Scalar(0)) {
            z = p + (p >= Scalar(0) ? z : -z);
            const Scalar r1 = x + z, r2 = z != Scalar(0) ? x - w / z : x + z;
            ev(nn - 1) = std::complex<Scalar>(r1, Scalar(0));
            ev(nn) = std::complex<Scalar>(r2, Scalar(0));
          } else {
            ev(nn - 1) = std::complex<Scalar>(x + p, z);
            ev(nn) = std::complex<Scalar>(x + p, -z);
          }
          nn -= 2;
        } else {  // no root yet: a double-shift QR sweep on rows/columns l..nn
          if (its == 30) {
            for (Index i = 0; i <= nn; ++i) ev(i) = std::complex<Scalar>(nan, nan);
            return ev;
          }
          if (its == 10 || its == 20) {  // exceptional shift
            t += x;
            for (Index i = 0; i <= nn; ++i) a(i, i) -= x;
            s = abs(a(nn, nn - 1)) + abs(a(nn - 1, nn - 2));
            y = x = Scalar(0.75) * s;
            w = Scalar(-0.4375) * s * s;
          }
          ++its;
          Index m = nn - 2;
          for (; m >= l; --m) {  // two consecutive small subdiagonal elements
            z = a(m, m);
            r = x - z;
            s = y - z;
            p = (r * s - w) / a(m + 1, m) + a(m, m + 1);
            q = a(m + 1, m + 1) - z - r - s;
            r = a(m + 2, m + 1);
            s = abs(p) + abs(q) + abs(r);
            p /= s;
            q /= s;
            r /= s;
            if (m == l) break;
            const Scalar u = abs(a(m, m - 1)) * (abs(q) + abs(r));
            const Scalar vv = abs(p) * (abs(a(m - 1, m - 1)) + abs(z) + abs(a(m + 1, m + 1)));
            if (u <= eps * vv) break;
          }
          for (Index i = m + 2; i <= nn; ++i) {
            a(i, i - 2) = Scalar(0);
            if (i != m + 2) a(i, i - 3) = Scalar(0);
          }
          for (Index k = m; k <= nn - 1; ++k) {
            if (k != m) {
              p = a(k, k - 1);
              q = a(k + 1, k - 1);
              r = k != nn - 1 ? a(k + 2, k - 1) : Scalar(0);
              x = abs(p) + abs(q) + abs(r);
              if (x != Scalar(0)) {
                p /= x;
                q /= x;
                r /= x;
              }
            }
            s = std::sqrt(p * p + q * q + r * r);
            if (p < Scalar(0)) s = -s;
            if (s != Scalar(0)) {
              if (k == m) {
                if (l != m) a(k, k - 1) = -a(k, k - 1);
              } else {
                a(k, k - 1) = -s * x;
              }
              p += s;
              x = p / s;
              y = q / s;
              z = r / s;
              q /= p;
              r /= p;
              for (Index j = k; j <= nn; ++j) {  // row modification
                p = a(k, j) + q * a(k + 1, j);
                if (k != nn - 1) {
                  p += r * a(k + 2, j);
                  a(k + 2, j) -= p * z;
                }
                a(k + 1, j) -= p * y;
                a(k, j) -= p * x;
              }
              const Index mmin = nn < k + 3 ? nn : k + 3;
              for (Index i = l; i <= mmin; ++i) {  // column modification
                p = x * a(i, k) + y * a(i, k + 1);
                if (k != nn - 1) {
                  p += z * a(i, k + 2);
                  a(i, k + 2) -= p * r;
                }
                a(i, k + 1) -= p * q;
                a(i, k) -= p;
              }
            }
          }
        }
      }
    } while (nn >= 0 && l < nn - 1);
  }
  return ev;
}

/// \brief Numerical rank of the rows of A: modified Gram–Schmidt with row pivoting (largest
/// remaining norm first, orthogonalised twice). A row counts while its remaining norm exceeds
/// `threshold` times the largest row norm of A. The rank-revealing QR of A' in all but name.
template <typename Scalar>
Index row_rank(MatrixX<Scalar> A, Scalar threshold) {
  const Index q = A.rows(), nc = A.cols();
  Scalar amax = 0;
  for (Index i = 0; i < q; ++i) amax = std::max(amax, row_norm(A, i));
  if (q == 0 || !(amax > Scalar(0))) return 0;
  Index rank = 0;
  for (; rank < q; ++rank) {
    Index best = rank;
    Scalar bn = -1;
    for (Index i = rank; i < q; ++i) {
      const Scalar ni = row_norm(A, i);
      if (ni > bn) {
        bn = ni;
        best = i;
      }
    }
    if (!(bn > threshold * amax)) break;
    A.row(rank).swap(A.row(best));
    A.row(rank) /= bn;
    for (int pass = 0; pass < 2; ++pass)
      for (Index i = rank + 1; i < q; ++i) {
        Scalar d = 0;
        for (Index j = 0; j < nc; ++j) d += A(i, j) * A(rank, j);
        for (Index j = 0; j < nc; ++j) A(i, j) -= d * A(rank, j);
      }
  }
  return rank;
}

}  // namespace detail

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(double detail::max_abs_row_sum<double>(const Eigen::Ref<const MatrixX<double>>&))
DMPC_EXTERN_TEMPLATE(void detail::gemv_eigen<double, false>(Index, Index, const double*, Index, const double*, double*, bool, bool))
DMPC_EXTERN_TEMPLATE(void detail::gemv_eigen<double, true>(Index, Index, const double*, Index, const double*, double*, bool, bool))
DMPC_EXTERN_TEMPLATE(void detail::gemv_large<double>(Index, Index, const double*, Index, const double*, double*, double, bool))
DMPC_EXTERN_TEMPLATE(void detail::gemv_t_large<double>(Index, Index, const double*, Index, const double*, double*, double, bool))
DMPC_EXTERN_TEMPLATE(MatrixX<double> detail::multiply<double>(const MatrixX<double>&, const MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(bool detail::cholesky_in_place<double>(MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(void detail::solve_lower_in_place<double>(const MatrixX<double>&, MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(void detail::solve_lower_transpose_in_place<double>(const MatrixX<double>&, MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(bool detail::lu_solve_in_place<double>(MatrixX<double>&, MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(bool detail::lu_solve<double>(MatrixX<double>, MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(MatrixX<double> detail::expm<double>(const MatrixX<double>&))
DMPC_EXTERN_TEMPLATE(VectorX<double> detail::symmetric_eigenvalues<double>(MatrixX<double>))
DMPC_EXTERN_TEMPLATE(Eigen::Matrix<std::complex<double>, Dynamic, 1> detail::general_eigenvalues<double>(MatrixX<double>))
DMPC_EXTERN_TEMPLATE(Index detail::row_rank<double>(MatrixX<double>, double))
// clang-format on

}  // namespace dmpc
