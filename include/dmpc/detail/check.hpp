#pragma once
/// \file
/// \brief Argument checks shared by every dmpc builder: each throws std::invalid_argument with a
/// message that names the argument and the fault ("dmpc: Q: not symmetric (|Q - Q'| = 0.5)").

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace dmpc {
namespace detail {

/// \brief Whether every coefficient of M is finite (no NaN, no Inf), by a plain loop.
///
/// Used instead of Eigen's `allFinite()`, which forms M − M, wraps it as an array and compares it
/// with itself: three expression types for every argument type, each a full DenseBase /
/// MatrixBase instantiation in every user translation unit (docs/performance.md, "Compile cost").
template <typename Derived>
bool all_finite(const Eigen::DenseBase<Derived>& M) {
  // Branch-free: the common, finite case reads every entry anyway, and the loop vectorises
  // (the solver's and the step's checks of f, b, U).
  using std::isfinite;
  unsigned bad = 0;
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      bad |= static_cast<unsigned>(!isfinite(M.coeff(i, j)));
  return bad == 0;
}

/// max_ij |M_ij| (0 for an empty matrix), by a plain loop (see all_finite; NaN entries are
/// skipped, as Eigen's cwiseAbs().maxCoeff() may skip them).
template <typename Derived>
typename Derived::Scalar max_abs(const Eigen::DenseBase<Derived>& M) {
  using std::abs;
  typename Derived::Scalar best(0);
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i) best = std::max(best, abs(M.coeff(i, j)));
  return best;
}

/// Throws std::invalid_argument("dmpc: <what>") unless `ok`.
inline void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("dmpc: " + what);
}

/// Formats any streamable values into one string.
template <typename... Args>
std::string cat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}

/// One expected dimension for a message: a negative one (not checked) reads "any".
inline std::string dim(Eigen::Index d) {
  return d < 0 ? std::string("any") : std::to_string(d);
}

/// `name` must be rows x cols (a negative expectation is not checked).
template <typename Derived>
void check_size(const Eigen::MatrixBase<Derived>& M, Eigen::Index rows, Eigen::Index cols,
                const std::string& name) {
  if ((rows >= 0 && M.rows() != rows) || (cols >= 0 && M.cols() != cols))
    require(false, cat(name, ": wrong size: expected ", dim(rows), "x", dim(cols), ", got ",
                       M.rows(), "x", M.cols()));
}

/// `name` must be square.
template <typename Derived>
void check_square(const Eigen::MatrixBase<Derived>& M, const std::string& name) {
  if (M.rows() != M.cols())
    require(false, cat(name, ": must be square, got ", M.rows(), "x", M.cols()));
}

/// Every entry of `name` must be finite (no NaN, no Inf).
template <typename Derived>
void check_finite(const Eigen::MatrixBase<Derived>& M, const std::string& name) {
  // The message is formatted only for the entry that fails (construction of large problems
  // would otherwise spend most of its time formatting strings).
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      if (!std::isfinite(static_cast<double>(M(i, j))))
        require(false, cat(name, ": non-finite entry (", M(i, j), ") at (", i, ",", j, ")"));
}

/// Entries may be +-Inf (a missing limit) but never NaN.
template <typename Derived>
void check_not_nan(const Eigen::MatrixBase<Derived>& M, const std::string& name) {
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      if (std::isnan(static_cast<double>(M(i, j))))
        require(false, cat(name, ": NaN entry at (", i, ",", j, ")"));
}

/// Relative symmetry tolerance used by every check: |M - M'|max <= tol * max(1, |M|max).
template <typename Scalar>
Scalar symmetry_tolerance() {
  return Scalar(100) * Eigen::NumTraits<Scalar>::epsilon();
}

/// max |M_ij − M_ji| over the pairs of a square M; NaN if any pair involves a NaN (so that no
/// comparison with a tolerance accepts it). Loops: see all_finite.
template <typename Derived>
typename Derived::Scalar max_asymmetry(const Eigen::MatrixBase<Derived>& M) {
  using Scalar = typename Derived::Scalar;
  using std::abs;
  Scalar asym(0);
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = j + 1; i < M.rows(); ++i) {
      const Scalar d = abs(M(i, j) - M(j, i));
      if (d != d) return d;  // NaN: no tolerance may accept it
      asym = std::max(asym, d);
    }
  return asym;
}

/// Whether a square M is symmetric to the relative tolerance (no allocation, never throws:
/// for the online updates, which report a bool).
template <typename Derived>
bool is_symmetric(const Eigen::MatrixBase<Derived>& M) {
  using Scalar = typename Derived::Scalar;
  return max_asymmetry(M) <= symmetry_tolerance<Scalar>() * std::max(Scalar(1), max_abs(M));
}

/// `name` must be square, finite and symmetric to a relative tolerance.
template <typename Derived>
void check_symmetric(const Eigen::MatrixBase<Derived>& M, const std::string& name) {
  using Scalar = typename Derived::Scalar;
  check_square(M, name);
  check_finite(M, name);
  const Scalar scale = std::max(Scalar(1), max_abs(M));
  const Scalar asym = max_asymmetry(M);
  if (!(asym <= symmetry_tolerance<Scalar>() * scale)) {
    // name may carry a prefix ("DualActiveSetSolver: H"): the formula names the matrix only.
    const std::size_t colon = name.rfind(": ");
    const std::string sym = colon == std::string::npos ? name : name.substr(colon + 2);
    require(false, cat(name, ": not symmetric (max |", sym, " - ", sym, "'| = ", asym, ")"));
  }
}

}  // namespace detail
}  // namespace dmpc
