#pragma once
/// \file
/// \brief Pole placement K = place(A, B, poles) with eig(A - B K) = poles, multi-input, by robust
/// eigenstructure assignment (Kautsky–Nichols–Van Dooren method 0, complex pairs by the
/// Tits–Yang pair update), and the controllability staircase it rests on. The seed uses it in
/// Example 4 through duality, L = place(A', C', poles_ob)' (see observer.hpp).
///
/// Method, in the coordinates of the orthogonal controllability staircase
/// T'AT = [Ac A12; 0 Auc], T'B = [Zr; 0] (Zr = rank(B) x m of full row rank):
///  1. uncontrollable modes eig(Auc) must be among the requested poles (they cannot move);
///  2. the remaining poles are assigned to (Ac, [I; 0]): every closed-loop eigenvector x_j lies in
///     S_j = null(U1'(Ac - λ_j I)), U1 = the rows below rank(B); orthonormal bases of S_j come
///     from an SVD; the eigenvector matrix X (real form: a complex pair contributes
///     Re x and Im x) is improved sweep by sweep, each column (or pair) being replaced by the
///     member of its S_j that maximises |det X| with the other columns fixed (KNV method 0 for
///     real poles, Tits–Yang's rank-2 update for pairs), until |det X| stops growing;
///  3. with Λ the real block-diagonal pole matrix, F = U0'(Ac X - X Λ) X^-1 (solved, not
///     inverted) and K = Zr^+ F T_c' (minimum-norm when B is rank deficient).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/detail/svd.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// Tuning of the eigenvector-conditioning iteration of place().
struct PlaceOptions {
  int max_sweeps = 100;     ///< upper bound on sweeps over all columns of X (>= 1)
  double tolerance = 1e-8;  ///< stop when |det X| grows by less than this fraction in a sweep
};

/// \brief Result of the controllability staircase of (A, B) (orthogonal, Van Dooren).
template <typename Scalar>
struct ControllabilityReport {
  Index states = 0;               ///< n
  Index controllable_states = 0;  ///< dimension of the controllable subspace
  Index input_rank = 0;           ///< numerical rank of B
  /// Eigenvalues of A restricted to the uncontrollable part (size n - controllable_states):
  /// the modes that no feedback u = -K x can move (PBH rank test fails exactly there).
  VectorX<std::complex<Scalar>> uncontrollable_modes;
  Scalar tolerance_B = Scalar(0);  ///< singular-value threshold of the rank decision on B
  Scalar tolerance_A = Scalar(0);  ///< threshold of the rank decisions on blocks of A
  bool controllable() const { return controllable_states == states; }  ///< (A, B) controllable
};

/// \brief Everything place_detailed() computed: the gain and the closed-loop eigenstructure.
template <typename Scalar>
struct PlaceResult {
  MatrixX<Scalar> K;  ///< m x n gain, eig(A - B K) = requested poles
  /// n x nc real-form closed-loop eigenvectors of the controllable part (a complex pair σ ± iω
  /// occupies two columns Re x, Im x), so that (A - B K) X = X Lambda.
  MatrixX<Scalar> X;
  MatrixX<Scalar> Lambda;        ///< nc x nc real block-diagonal [σ ω; -ω σ] / [λ]
  Scalar condition = Scalar(1);  ///< 2-norm condition number of X (1 is ideal)
  int sweeps = 0;                ///< conditioning sweeps performed
  ControllabilityReport<Scalar> controllability;  ///< staircase of (A, B)
};

namespace detail {

/// Argument names used in error messages, so observer_gain can speak of (A, C).
struct PlaceNames {
  std::string thing = "place";          ///< function name
  std::string pair = "(A, B)";          ///< the pair
  std::string mode = "uncontrollable";  ///< adjective of a mode that cannot move
  std::string rank = "rank(B)";         ///< the input rank
  std::string part = "controllable";    ///< the part the free poles go to
};

/// Human-readable complex number "a+bi".
template <typename Scalar>
std::string format_pole(const std::complex<Scalar>& p) {
  std::ostringstream os;
  os.precision(10);
  os << p.real();
  if (p.imag() != Scalar(0)) os << (p.imag() < Scalar(0) ? "-" : "+") << std::abs(p.imag()) << "i";
  return os.str();
}

/// Orthogonal controllability staircase: T'AT upper block Hessenberg, T'B = [Zr; 0] with
/// Zr = diag(sr) Vr' (SVD of B). Blocks whose singular values fall below the thresholds end it.
template <typename Scalar>
struct Staircase {
  MatrixX<Scalar> T;   ///< n x n orthogonal
  MatrixX<Scalar> At;  ///< T' A T
  MatrixX<Scalar> Vr;  ///< m x r0 right singular vectors of B
  VectorX<Scalar> sr;  ///< r0 leading singular values of B
  Index nc = 0;        ///< controllable dimension
  Index r0 = 0;        ///< rank(B)
  Scalar tol_a = Scalar(0), tol_b = Scalar(0);
};

/// A B (any real or complex expressions) through detail::multiply: one product kernel per scalar
/// type instead of Eigen's GEMM and GEMV for each operand type (compile cost, as SquareSvd).
template <typename DA, typename DB>
MatrixX<typename DA::Scalar> mul(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B) {
  using Scalar = typename DA::Scalar;
  return multiply<Scalar>(MatrixX<Scalar>(A), MatrixX<Scalar>(B));
}

template <typename Scalar>
Staircase<Scalar> staircase(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B) {
  using Matrix = MatrixX<Scalar>;
  const Index n = A.rows(), m = B.cols();
  const Scalar eps = Eigen::NumTraits<Scalar>::epsilon();
  Staircase<Scalar> s;
  s.tol_b = Scalar(10) * Scalar(std::max(n, m)) * eps * B.norm();
  s.tol_a = Scalar(10) * Scalar(n) * eps * A.norm();
  s.T = Matrix::Identity(n, n);
  s.At = A;
  const FullSvd<Scalar> svd_b = full_svd<Scalar>(B);
  s.r0 = count_above<Scalar>(svd_b.s, s.tol_b);
  if (s.r0 == 0) return s;
  s.T = svd_b.U;
  s.At = mul(mul(s.T.transpose(), A), s.T);
  s.Vr = svd_b.V.leftCols(s.r0);
  s.sr = svd_b.s.head(s.r0);
  Index k = s.r0, prev = 0, block = s.r0;
  while (k < n) {
    const FullSvd<Scalar> svd = full_svd<Scalar>(s.At.block(k, prev, n - k, block));
    const Index r = count_above<Scalar>(svd.s, s.tol_a);
    if (r == 0) break;
    const Matrix& U = svd.U;
    s.At.bottomRows(n - k) = mul(U.transpose(), s.At.bottomRows(n - k));
    s.At.rightCols(n - k) = mul(s.At.rightCols(n - k), U);
    s.T.rightCols(n - k) = mul(s.T.rightCols(n - k), U);
    prev = k;
    block = r;
    k += r;
  }
  s.nc = k;
  return s;
}

template <typename Scalar>
ControllabilityReport<Scalar> report_of(const Staircase<Scalar>& s) {
  ControllabilityReport<Scalar> rep;
  const Index n = s.At.rows();
  rep.states = n;
  rep.controllable_states = s.nc;
  rep.input_rank = s.r0;
  rep.tolerance_A = s.tol_a;
  rep.tolerance_B = s.tol_b;
  rep.uncontrollable_modes.resize(n - s.nc);
  if (n > s.nc)
    rep.uncontrollable_modes =
        general_eigenvalues<Scalar>(s.At.bottomRightCorner(n - s.nc, n - s.nc));
  return rep;
}

/// Requested poles split into real ones and complex pairs (represented by Im > 0).
template <typename Scalar>
struct PoleSet {
  std::vector<Scalar> real;
  std::vector<std::complex<Scalar>> pairs;
};

/// Validates finiteness and conjugate pairing; |Im p| <= 100 eps |p| counts as real and a partner
/// within 100 eps |p| of conj(p) as the exact conjugate.
template <typename Scalar>
PoleSet<Scalar> split_poles(const VectorX<std::complex<Scalar>>& p, const PlaceNames& names) {
  using std::abs;
  const Scalar tol = Scalar(100) * Eigen::NumTraits<Scalar>::epsilon();
  const Index n = p.size();
  for (Index i = 0; i < n; ++i)
    require(std::isfinite(double(p(i).real())) && std::isfinite(double(p(i).imag())),
            cat(names.thing, ": poles: non-finite entry (", format_pole(p(i)), ") at index ", i));
  PoleSet<Scalar> set;
  std::vector<bool> used(std::size_t(n), false);
  for (Index i = 0; i < n; ++i) {
    if (abs(p(i).imag()) <= tol * abs(p(i))) {
      set.real.push_back(p(i).real());
      used[std::size_t(i)] = true;
    }
  }
  for (Index i = 0; i < n; ++i) {
    if (used[std::size_t(i)] || p(i).imag() < Scalar(0)) continue;
    Index best = -1;
    Scalar best_d = Scalar(0);
    for (Index j = 0; j < n; ++j) {
      if (used[std::size_t(j)] || p(j).imag() >= Scalar(0)) continue;
      const Scalar d = abs(p(j) - std::conj(p(i)));
      if (d <= tol * abs(p(i)) && (best < 0 || d < best_d)) {
        best = j;
        best_d = d;
      }
    }
    require(best >= 0, cat(names.thing, ": poles: complex pole ", format_pole(p(i)), " at index ",
                           i, " has no complex-conjugate partner (poles must be self-conjugate)"));
    used[std::size_t(i)] = used[std::size_t(best)] = true;
    set.pairs.push_back(p(i));
  }
  for (Index i = 0; i < n; ++i)
    require(used[std::size_t(i)],
            cat(names.thing, ": poles: complex pole ", format_pole(p(i)), " at index ", i,
                " has no complex-conjugate partner (poles must be self-conjugate)"));
  return set;
}

/// Removes from `set` one requested pole per uncontrollable mode; throws naming a mode that has
/// no requested pole within sqrt(eps) max(|A|_F, |mode|) (the requested poles would move it).
template <typename Scalar>
void remove_fixed_modes(PoleSet<Scalar>& set, const VectorX<std::complex<Scalar>>& modes,
                        Scalar norm_a, const PlaceNames& names) {
  using std::abs;
  const Scalar root_eps = std::sqrt(Eigen::NumTraits<Scalar>::epsilon());
  for (Index i = 0; i < modes.size(); ++i) {
    const std::complex<Scalar> mode = modes(i);
    if (mode.imag() < Scalar(0)) continue;  // handled with its partner
    const Scalar tol = root_eps * std::max(norm_a, abs(mode));
    const std::string fail =
        cat(names.thing, ": poles: ", names.mode, " mode ", format_pole(mode), " of ", names.pair,
            " is not among the requested poles (the PBH rank test fails there, so no gain can "
            "move it); request it or use a pair without that mode");
    Index best = -1;
    Scalar best_d = Scalar(0);
    if (mode.imag() == Scalar(0)) {
      for (std::size_t j = 0; j < set.real.size(); ++j) {
        const Scalar d = abs(set.real[j] - mode.real());
        if (d <= tol && (best < 0 || d < best_d)) {
          best = Index(j);
          best_d = d;
        }
      }
      require(best >= 0, fail);
      set.real.erase(set.real.begin() + best);
    } else {
      for (std::size_t j = 0; j < set.pairs.size(); ++j) {
        const Scalar d = abs(set.pairs[j] - mode);
        if (d <= tol && (best < 0 || d < best_d)) {
          best = Index(j);
          best_d = d;
        }
      }
      require(best >= 0, fail);
      set.pairs.erase(set.pairs.begin() + best);
    }
  }
}

/// Two requested poles count as the same (repeated) pole within sqrt(eps) relative.
template <typename T>
bool same_pole(const T& a, const T& b) {
  using std::abs;
  using Real = decltype(abs(a));
  const Real root_eps = std::sqrt(Eigen::NumTraits<Real>::epsilon());
  return abs(a - b) <= root_eps * std::max(abs(a), abs(b));
}

/// Throws if a pole is requested more often than rank(B) (a diagonalisable closed loop, which
/// robust assignment produces, cannot have a larger geometric multiplicity).
template <typename T>
void check_multiplicity(const std::vector<T>& poles, Index rank, const PlaceNames& names) {
  using Real = decltype(std::abs(T()));
  for (std::size_t i = 0; i < poles.size(); ++i) {
    Index count = 0;
    for (std::size_t j = 0; j < poles.size(); ++j) count += same_pole(poles[i], poles[j]) ? 1 : 0;
    require(count <= rank,
            cat(names.thing, ": poles: pole ", format_pole(std::complex<Real>(poles[i])),
                " is requested ", count, " times (among the poles assigned to the ", names.part,
                " part), more than ", names.rank, " = ", rank));
  }
}

/// Orthonormal basis (columns) of null(M) for a full-row-rank M (rows < cols): the trailing
/// left singular vectors of M^H padded to a square (the orthogonal complement of range(M^H)).
template <typename Matrix>
Matrix null_basis(const Matrix& M, Index dim) {
  const Index n = M.cols();
  if (M.rows() == 0) return Matrix::Identity(n, n);
  return left_svd<Matrix>(M.adjoint()).matrixU().rightCols(dim);
}

/// Orthonormal basis of the orthogonal complement of all columns of X except [c0, c0 + width).
template <typename Scalar>
MatrixX<Scalar> complement_of_others(const MatrixX<Scalar>& X, Index c0, Index width) {
  const Index n = X.rows();
  if (n == width) return MatrixX<Scalar>::Identity(n, n);
  MatrixX<Scalar> others(n, n - width);
  others.leftCols(c0) = X.leftCols(c0);
  others.rightCols(n - width - c0) = X.rightCols(n - width - c0);
  return left_svd<MatrixX<Scalar>>(others).matrixU().rightCols(width);
}

/// Real-form columns of a complex eigenvector x (phase chosen so that Re x ⟂ Im x).
template <typename Scalar>
void set_pair_columns(MatrixX<Scalar>& X, Index c0, VectorX<std::complex<Scalar>> x) {
  const std::complex<Scalar> xx = x.conjugate().dot(x);  // x'x, unconjugated
  if (std::abs(xx) > Scalar(0)) x *= std::polar(Scalar(1), -std::arg(xx) / Scalar(2));
  x /= x.norm();
  const Scalar root2 = std::sqrt(Scalar(2));
  X.col(c0) = root2 * x.real();
  X.col(c0 + 1) = root2 * x.imag();
}

/// Deterministic, portable pseudo-random start vectors in [-1, 1] (64-bit LCG).
struct StartVectors {
  unsigned long long state = 0x9E3779B97F4A7C15ull;
  template <typename Scalar>
  VectorX<Scalar> next(Index size) {
    VectorX<Scalar> v(size);
    for (Index i = 0; i < size; ++i) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      v(i) = Scalar(double(state >> 11) * (2.0 / 9007199254740992.0) - 1.0);
    }
    return v;
  }
};

/// |det X| as the product of the singular values of the square X.
template <typename Scalar>
Scalar abs_det(const MatrixX<Scalar>& X) {
  return SquareSvd<MatrixX<Scalar>>(X).singularValues().prod();
}

/// KNV method 0 / Tits–Yang sweeps on (Ac, [I_r; 0]); returns the eigenvector matrix X and the
/// real block-diagonal Λ with columns: real poles first, then one (Re, Im) pair per complex pair.
template <typename Scalar>
void assign_eigenvectors(const MatrixX<Scalar>& Ac, Index r, const PoleSet<Scalar>& set,
                         const PlaceOptions& opt, MatrixX<Scalar>& X, MatrixX<Scalar>& Lambda,
                         int& sweeps) {
  using Complex = std::complex<Scalar>;
  using Matrix = MatrixX<Scalar>;
  using CMatrix = MatrixX<Complex>;
  const Index n = Ac.rows();
  const Index nr = Index(set.real.size()), np = Index(set.pairs.size());
  const Scalar eps = Eigen::NumTraits<Scalar>::epsilon();
  std::vector<Matrix> Sr(static_cast<std::size_t>(nr));
  std::vector<CMatrix> Sc(static_cast<std::size_t>(np));
  X.setZero(n, n);
  Lambda.setZero(n, n);
  // generic start (repeated poles share S_j, so they need different starting vectors)
  StartVectors start;
  for (Index j = 0; j < nr; ++j) {
    const Scalar lam = set.real[std::size_t(j)];
    const Matrix M = (Ac - lam * Matrix::Identity(n, n)).bottomRows(n - r);
    Sr[std::size_t(j)] = null_basis<Matrix>(M, r);
    const VectorX<Scalar> x = mul(Sr[std::size_t(j)], start.template next<Scalar>(r));
    X.col(j) = x / x.norm();
    Lambda(j, j) = lam;
  }
  for (Index k = 0; k < np; ++k) {
    const Complex lam = set.pairs[std::size_t(k)];
    const CMatrix M =
        (Ac.template cast<Complex>() - lam * CMatrix::Identity(n, n)).bottomRows(n - r);
    Sc[std::size_t(k)] = null_basis<CMatrix>(M, r);
    const Index c0 = nr + 2 * k;
    const VectorX<Complex> c =
        start.template next<Scalar>(r).template cast<Complex>() +
        Complex(0, 1) * start.template next<Scalar>(r).template cast<Complex>();
    set_pair_columns<Scalar>(X, c0, mul(Sc[std::size_t(k)], c));
    Lambda.template block<2, 2>(c0, c0) << lam.real(), lam.imag(), -lam.imag(), lam.real();
  }
  sweeps = 0;
  Scalar det_old = abs_det<Scalar>(X);
  for (int sweep = 0; sweep < opt.max_sweeps; ++sweep) {
    for (Index j = 0; j < nr; ++j) {
      // KNV method 0: the unit vector of S_j closest to the complement of the other columns
      const Matrix y = complement_of_others<Scalar>(X, j, 1);
      const Matrix& S = Sr[std::size_t(j)];
      const VectorX<Scalar> x = mul(S, mul(S.transpose(), y.col(0)));
      const Scalar norm = x.norm();
      if (norm > eps) X.col(j) = x / norm;
    }
    for (Index k = 0; k < np; ++k) {
      // Tits–Yang pair update: x = S c maximises |det(Y'[Re x, Im x])| = |c^H H c|, ||c|| = 1,
      // with Y the complement of the other columns and H = (w1^H w2 - w2^H w1) / (2i), W = Y'S.
      const Index c0 = nr + 2 * k;
      const Matrix Y = complement_of_others<Scalar>(X, c0, 2);
      const CMatrix& S = Sc[std::size_t(k)];
      const CMatrix W = mul(Y.transpose().template cast<Complex>(), S);
      const CMatrix D = mul(W.row(0).adjoint(), W.row(1));
      const CMatrix H = (D - D.adjoint()) * Complex(Scalar(0), Scalar(-0.5));
      // The eigenvector of the eigenvalue of largest modulus, from the SVD H = U Σ V^H: for
      // Hermitian H, H u0 = σ0 v0 and H v0 = σ0 u0, so u0 + v0 and u0 - v0 are eigenvectors
      // (of +σ0 and -σ0), whichever is nonzero — also when ±σ0 are both eigenvalues.
      const SquareSvd<CMatrix> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
      if (svd.singularValues()(0) > eps) {
        const VectorX<Complex> plus = svd.matrixU().col(0) + svd.matrixV().col(0);
        const VectorX<Complex> minus = svd.matrixU().col(0) - svd.matrixV().col(0);
        set_pair_columns<Scalar>(X, c0, mul(S, plus.norm() >= minus.norm() ? plus : minus));
      }
    }
    sweeps = sweep + 1;
    const Scalar det_new = abs_det<Scalar>(X);
    if (det_new - det_old <= Scalar(opt.tolerance) * det_new) break;
    det_old = det_new;
  }
}

/// Shared implementation of place() and observer_gain(); arguments already validated.
template <typename Scalar>
PlaceResult<Scalar> place_impl(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B,
                               const VectorX<std::complex<Scalar>>& poles, const PlaceOptions& opt,
                               const PlaceNames& names) {
  require(opt.max_sweeps >= 1,
          cat(names.thing, ": options.max_sweeps: must be >= 1, got ", opt.max_sweeps));
  require(opt.tolerance >= 0 && std::isfinite(opt.tolerance),
          cat(names.thing, ": options.tolerance: must be finite and >= 0, got ", opt.tolerance));
  const Index n = A.rows(), m = B.cols();
  PoleSet<Scalar> set = split_poles<Scalar>(poles, names);
  const Staircase<Scalar> st = staircase<Scalar>(A, B);
  PlaceResult<Scalar> res;
  res.controllability = report_of(st);
  remove_fixed_modes<Scalar>(set, res.controllability.uncontrollable_modes, A.norm(), names);
  check_multiplicity(set.real, st.r0, names);
  check_multiplicity(set.pairs, st.r0, names);
  const Index nc = st.nc;
  res.K.setZero(m, n);
  res.X.resize(n, 0);
  res.Lambda.resize(0, 0);
  if (nc == 0) return res;
  const MatrixX<Scalar> Ac = st.At.topLeftCorner(nc, nc);
  MatrixX<Scalar> X, Lambda;
  assign_eigenvectors<Scalar>(Ac, st.r0, set, opt, X, Lambda, res.sweeps);
  const SquareSvd<MatrixX<Scalar>> svd(X, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const VectorX<Scalar> sv = svd.singularValues();
  res.condition = sv(0) / sv(nc - 1);
  require(sv(nc - 1) > Scalar(nc) * Eigen::NumTraits<Scalar>::epsilon() * sv(0),
          cat(names.thing,
              ": poles: cannot be assigned: the closed-loop eigenvector matrix is "
              "singular to working precision (condition number ",
              res.condition, "); the pair is nearly ", names.mode, " or poles nearly repeated"));
  // F X = U0'(Ac X - X Λ), solved with the SVD X = U Σ V' (no inverse formed):
  // F = ((G V) Σ^-1) U'; then K_c = Zr^+ F.
  const MatrixX<Scalar> G = (mul(Ac, X) - mul(X, Lambda)).topRows(st.r0);
  const MatrixX<Scalar> F =
      mul(mul(G, svd.matrixV()) * sv.cwiseInverse().asDiagonal(), svd.matrixU().transpose());
  const MatrixX<Scalar> Kc = mul(st.Vr, st.sr.cwiseInverse().asDiagonal() * F);
  res.K = mul(Kc, st.T.leftCols(nc).transpose());
  res.X = mul(st.T.leftCols(nc), X);
  res.Lambda = Lambda;
  return res;
}

/// ControllabilityReport in another scalar type.
template <typename To, typename From>
ControllabilityReport<To> cast_report(const ControllabilityReport<From>& r) {
  ControllabilityReport<To> out;
  out.states = r.states;
  out.controllable_states = r.controllable_states;
  out.input_rank = r.input_rank;
  out.uncontrollable_modes = r.uncontrollable_modes.template cast<std::complex<To>>();
  out.tolerance_B = static_cast<To>(r.tolerance_B);
  out.tolerance_A = static_cast<To>(r.tolerance_A);
  return out;
}

/// place_impl for any Scalar: float (or another real type) is computed in double and the result
/// rounded — more accurate than the same steps in float, and the eigenstructure code is
/// instantiated once, for double, whatever the user's Scalar (it dominates compile time).
template <typename Scalar>
PlaceResult<Scalar> place_in_double(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B,
                                    const VectorX<std::complex<Scalar>>& poles,
                                    const PlaceOptions& opt, const PlaceNames& names) {
  if constexpr (std::is_same<Scalar, double>::value) {
    return place_impl<double>(A, B, poles, opt, names);
  } else {
    const PlaceResult<double> r =
        place_impl<double>(A.template cast<double>(), B.template cast<double>(),
                           poles.template cast<std::complex<double>>(), opt, names);
    PlaceResult<Scalar> out;
    out.K = r.K.template cast<Scalar>();
    out.X = r.X.template cast<Scalar>();
    out.Lambda = r.Lambda.template cast<Scalar>();
    out.condition = static_cast<Scalar>(r.condition);
    out.sweeps = r.sweeps;
    out.controllability = cast_report<Scalar>(r.controllability);
    return out;
  }
}

/// Controllability report, computed in double for every Scalar (see place_in_double).
template <typename Scalar>
ControllabilityReport<Scalar> report_in_double(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B) {
  if constexpr (std::is_same<Scalar, double>::value) {
    return report_of(staircase<double>(A, B));
  } else {
    return cast_report<Scalar>(
        report_of(staircase<double>(A.template cast<double>(), B.template cast<double>())));
  }
}

/// Poles of any real or complex Eigen vector expression as a complex column vector.
template <typename Scalar, typename DP>
VectorX<std::complex<Scalar>> complex_poles(const Eigen::MatrixBase<DP>& poles, Index n,
                                            const std::string& thing) {
  require(poles.rows() == 1 || poles.cols() == 1,
          cat(thing, ": poles: must be a vector, got ", poles.rows(), "x", poles.cols()));
  require(poles.size() == n, cat(thing, ": poles: wrong size: expected ", n,
                                 " (number of states), got ", poles.size()));
  const typename DP::PlainObject p = poles;
  VectorX<std::complex<Scalar>> out(n);
  for (Index i = 0; i < n; ++i) out(i) = std::complex<Scalar>(p(i));
  return out;
}

template <typename Scalar, typename DA, typename DB>
void check_pair(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B,
                const std::string& thing) {
  check_square(A, thing + ": A");
  require(A.rows() >= 1, thing + ": A: must have at least one state");
  require(B.rows() == A.rows(), cat(thing, ": B: wrong number of rows: expected ", A.rows(),
                                    " (rows of A), got ", B.rows()));
  require(B.cols() >= 1, thing + ": B: must have at least one input column");
  check_finite(A, thing + ": A");
  check_finite(B, thing + ": B");
}

}  // namespace detail

/// \brief Controllability staircase of (A, B): controllable dimension, rank(B) and the modes no
/// state feedback can move. A n x n, B n x m, finite; throws std::invalid_argument otherwise.
template <typename DA, typename DB>
ControllabilityReport<typename DA::Scalar> controllability(const Eigen::MatrixBase<DA>& A,
                                                           const Eigen::MatrixBase<DB>& B) {
  using Scalar = typename DA::Scalar;
  static_assert(std::is_same<Scalar, typename DB::Scalar>::value, "A and B: same Scalar");
  detail::check_pair<Scalar>(A, B, "controllability");
  return detail::report_in_double<Scalar>(A, B);
}

/// \brief True if (A, B) is controllable (staircase reaches all n states; equivalently the PBH
/// rank test rank[A - λI, B] = n holds at every eigenvalue λ of A).
template <typename DA, typename DB>
bool is_controllable(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B) {
  return controllability(A, B).controllable();
}

/// \brief Robust pole placement with diagnostics (see the file comment for the method).
///
/// \param A n x n, \param B n x m (rank deficiency allowed: then K is the minimum-norm gain,
/// K = B^+ B K, and multiplicities are limited by rank(B)), \param poles n real or complex values
/// (self-conjugate; real or complex Eigen vector). Uncontrollable modes of (A, B) must be among
/// the poles; they are kept and the remaining poles go to the controllable part. Each pole may
/// appear at most rank(B) times there. Throws std::invalid_argument naming the argument and the
/// fault (size, non-finite entry, unpaired complex pole, multiplicity, uncontrollable mode).
/// \param options sweep limit and stopping tolerance of the eigenvector-conditioning iteration
template <typename DA, typename DB, typename DP>
PlaceResult<typename DA::Scalar> place_detailed(const Eigen::MatrixBase<DA>& A,
                                                const Eigen::MatrixBase<DB>& B,
                                                const Eigen::MatrixBase<DP>& poles,
                                                const PlaceOptions& options = PlaceOptions()) {
  using Scalar = typename DA::Scalar;
  static_assert(!Eigen::NumTraits<Scalar>::IsComplex, "place: A must be real");
  static_assert(std::is_same<Scalar, typename DB::Scalar>::value, "place: A and B: same Scalar");
  detail::check_pair<Scalar>(A, B, "place");
  const VectorX<std::complex<Scalar>> p = detail::complex_poles<Scalar>(poles, A.rows(), "place");
  return detail::place_in_double<Scalar>(A, B, p, options, detail::PlaceNames());
}

/// \brief K (m x n) with eig(A - B K) = poles, like MATLAB's place(A, B, p), for any number of
/// inputs; among all such K the one whose closed-loop eigenvector matrix is well conditioned
/// (robust to perturbations of A, B). Arguments and errors as place_detailed().
template <typename DA, typename DB, typename DP>
Eigen::Matrix<typename DA::Scalar, DB::ColsAtCompileTime, DA::ColsAtCompileTime> place(
    const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B,
    const Eigen::MatrixBase<DP>& poles, const PlaceOptions& options = PlaceOptions()) {
  return place_detailed(A, B, poles, options).K;
}

/// place() with the poles as a list, e.g. `place(A, B, {{-1, 1}, {-1, -1}, {-2, 0}})`.
template <typename DA, typename DB>
Eigen::Matrix<typename DA::Scalar, DB::ColsAtCompileTime, DA::ColsAtCompileTime> place(
    const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B,
    const std::vector<std::complex<typename DA::Scalar>>& poles,
    const PlaceOptions& options = PlaceOptions()) {
  const VectorX<std::complex<typename DA::Scalar>> p =
      Eigen::Map<const VectorX<std::complex<typename DA::Scalar>>>(poles.data(),
                                                                   Index(poles.size()));
  return place_detailed(A, B, p, options).K;
}

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(PlaceResult<double> detail::place_impl<double>(const MatrixX<double>&, const MatrixX<double>&, const VectorX<std::complex<double>>&, const PlaceOptions&, const PlaceNames&))
DMPC_EXTERN_TEMPLATE(PlaceResult<double> detail::place_in_double<double>(const MatrixX<double>&, const MatrixX<double>&, const VectorX<std::complex<double>>&, const PlaceOptions&, const PlaceNames&))
DMPC_EXTERN_TEMPLATE(ControllabilityReport<double> detail::report_in_double<double>(const MatrixX<double>&, const MatrixX<double>&))
// clang-format on

}  // namespace dmpc
