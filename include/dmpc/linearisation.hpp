#pragma once
/// \file
/// \brief Taylor linearisation of a nonlinear continuous model x' = f(x, u) with exact Jacobians
/// from forward-mode automatic differentiation (unsupported/Eigen/AutoDiff), and the equilibrium
/// input u_e that makes f(z_e, u_e) = 0 — the first two steps of the seed's Example 4, which
/// the seed does with MATLAB's `jacobian` and `subs`.
///
/// The model is any callable f(x, u) returning an Eigen column vector, written generically in its
/// scalar type so that an `Eigen::AutoDiffScalar` can flow through it, e.g.
/// \code
///   auto f = [](const auto& x, const auto& u) {
///     using T = typename std::decay_t<decltype(x)>::Scalar;
///     using std::cos;
///     Eigen::Matrix<T, 2, 1> xdot;
///     xdot << x(1), -cos(x(0)) + u(0);
///     return xdot;
///   };
/// \endcode
/// (`using std::cos;` plus an unqualified call lets argument-dependent lookup pick Eigen's
/// AutoDiff overloads.)

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <type_traits>
#include <unsupported/Eigen/AutoDiff>
#include <utility>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/svd.hpp"
#include "dmpc/simulation.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

namespace detail {

/// Forward-mode scalar carrying `Nd` directional derivatives of base type `Scalar`.
template <typename Scalar, int Nd>
using AdScalar = Eigen::AutoDiffScalar<Eigen::Matrix<Scalar, Nd, 1>>;

/// Copies `v` into an AutoDiff vector whose entry i has derivative e_{offset+i} in R^nd.
template <typename Ad, typename D>
Eigen::Matrix<Ad, D::RowsAtCompileTime, 1> seed_variables(const Eigen::MatrixBase<D>& v,
                                                          Eigen::Index offset, Eigen::Index nd) {
  using Der = typename Ad::DerType;
  Eigen::Matrix<Ad, D::RowsAtCompileTime, 1> a(v.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    a(i).value() = v(i);
    a(i).derivatives() = Der::Unit(nd, offset + i);
  }
  return a;
}

/// Evaluates an AutoDiff result into a plain column vector of Ad (f may return an expression).
template <typename Ad, typename R>
auto plain_ad_vector(const R& r) {
  using Plain = typename R::PlainObject;
  static_assert(Plain::ColsAtCompileTime == 1 || Plain::ColsAtCompileTime == Eigen::Dynamic,
                "dmpc: the model must return a column vector");
  return Eigen::Matrix<Ad, Plain::RowsAtCompileTime, 1>(r);
}

/// Row `r` of a Jacobian from the derivative vector of an AutoDiff output (empty = constant).
template <typename Ad, typename DJ>
void derivative_row(const Ad& y, Eigen::Index offset, Eigen::MatrixBase<DJ>& J, Eigen::Index row) {
  if (y.derivatives().size() == 0)
    J.row(row).setZero();
  else
    J.row(row) = y.derivatives().segment(offset, J.cols()).transpose();
}

}  // namespace detail

/// \brief Value and Jacobian of a one-argument vector function: y = f(x), J = ∂f/∂x (ny x nx).
template <typename Scalar, int Ny = Eigen::Dynamic, int Nx = Eigen::Dynamic>
struct ValueJacobian {
  Eigen::Matrix<Scalar, Ny, 1> value;  ///< f(x)
  Eigen::Matrix<Scalar, Ny, Nx> J;     ///< ∂f/∂x at x
};

/// \brief Value and both Jacobians of f(x, u) at (x, u): ∂f/∂x (ny x nx), ∂f/∂u (ny x nu).
template <typename Scalar, int Ny = Eigen::Dynamic, int Nx = Eigen::Dynamic,
          int Nu = Eigen::Dynamic>
struct Jacobians {
  Eigen::Matrix<Scalar, Ny, 1> value;  ///< f(x, u)
  Eigen::Matrix<Scalar, Ny, Nx> Jx;    ///< ∂f/∂x
  Eigen::Matrix<Scalar, Ny, Nu> Ju;    ///< ∂f/∂u
};

/// \brief Exact value and Jacobian ∂f/∂x of f at x by forward-mode AutoDiff (one pass, nx
/// directional derivatives). The derivative vector has fixed size when x does.
template <typename F, typename DX>
auto jacobian(F&& f, const Eigen::MatrixBase<DX>& x) {
  using Scalar = typename DX::Scalar;
  constexpr int Nx = DX::RowsAtCompileTime;
  using Ad = detail::AdScalar<Scalar, Nx>;
  const auto xa = detail::seed_variables<Ad>(x, 0, x.size());
  const auto ya = detail::plain_ad_vector<Ad>(f(xa));
  constexpr int Ny = std::decay_t<decltype(ya)>::RowsAtCompileTime;
  ValueJacobian<Scalar, Ny, Nx> out;
  out.value.resize(ya.size());
  out.J.resize(ya.size(), x.size());
  for (Eigen::Index r = 0; r < ya.size(); ++r) {
    out.value(r) = ya(r).value();
    detail::derivative_row(ya(r), 0, out.J, r);
  }
  return out;
}

/// \brief Exact value f(x, u) and Jacobians ∂f/∂x, ∂f/∂u at (x, u) by forward-mode AutoDiff
/// (one pass, nx + nu directional derivatives; fixed-size when x and u are).
template <typename F, typename DX, typename DU>
auto jacobians(F&& f, const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DU>& u) {
  using Scalar = typename DX::Scalar;
  static_assert(std::is_same<Scalar, typename DU::Scalar>::value,
                "dmpc: jacobians: x and u must have the same scalar type");
  constexpr int Nx = DX::RowsAtCompileTime;
  constexpr int Nu = DU::RowsAtCompileTime;
  using Ad = detail::AdScalar<Scalar, detail::add_sizes(Nx, Nu)>;
  const Eigen::Index nd = x.size() + u.size();
  const auto xa = detail::seed_variables<Ad>(x, 0, nd);
  const auto ua = detail::seed_variables<Ad>(u, x.size(), nd);
  const auto ya = detail::plain_ad_vector<Ad>(f(xa, ua));
  constexpr int Ny = std::decay_t<decltype(ya)>::RowsAtCompileTime;
  Jacobians<Scalar, Ny, Nx, Nu> out;
  out.value.resize(ya.size());
  out.Jx.resize(ya.size(), x.size());
  out.Ju.resize(ya.size(), u.size());
  for (Eigen::Index r = 0; r < ya.size(); ++r) {
    out.value(r) = ya(r).value();
    detail::derivative_row(ya(r), 0, out.Jx, r);
    detail::derivative_row(ya(r), x.size(), out.Ju, r);
  }
  return out;
}

/// \brief Linearised model about (x_e, u_e): d/dt Δx ≈ f0 + A Δx + B Δu, with A = ∂f/∂x (n x n),
/// B = ∂f/∂u (n x m) and f0 = f(x_e, u_e) (zero at an equilibrium pair) — Example 4's
/// "Taylor linearize the model about the equilibrium pair (z_e, u_e)".
template <typename Scalar, int Nx = Eigen::Dynamic, int Nu = Eigen::Dynamic>
struct Linearisation {
  Eigen::Matrix<Scalar, Nx, Nx> A;  ///< ∂f/∂x at (x_e, u_e)
  Eigen::Matrix<Scalar, Nx, Nu> B;  ///< ∂f/∂u at (x_e, u_e)
  Eigen::Matrix<Scalar, Nx, 1> f0;  ///< f(x_e, u_e): the drift; zero at an equilibrium
};

/// \brief Exact linearisation of x' = f(x, u) at (x_e, u_e) by AutoDiff: A = ∂f/∂x, B = ∂f/∂u.
///
/// Any point may be used (f0 reports f(x_e, u_e); it is zero at an equilibrium pair).
/// \throws std::invalid_argument if x_e, u_e are not finite column vectors or f does not return
/// n = x_e.size() entries
template <typename F, typename DX, typename DU>
auto linearise(F&& f, const Eigen::MatrixBase<DX>& x_e, const Eigen::MatrixBase<DU>& u_e) {
  using Scalar = typename DX::Scalar;
  constexpr int Nx = DX::RowsAtCompileTime;
  constexpr int Nu = DU::RowsAtCompileTime;
  detail::check_size(x_e, -1, 1, "linearise: x_e");
  detail::check_size(u_e, -1, 1, "linearise: u_e");
  detail::check_finite(x_e, "linearise: x_e");
  detail::check_finite(u_e, "linearise: u_e");
  const auto J = jacobians(std::forward<F>(f), x_e, u_e);
  constexpr int Ny = std::decay_t<decltype(J.value)>::RowsAtCompileTime;
  static_assert(Ny == Eigen::Dynamic || Nx == Eigen::Dynamic || Ny == Nx,
                "dmpc: linearise: f must return one entry per state");
  detail::require(J.value.size() == x_e.size(),
                  detail::cat("linearise: f: must return ", x_e.size(),
                              " entries (one per state), got ", J.value.size()));
  Linearisation<Scalar, Nx, Nu> lin;
  lin.A = J.Jx;
  lin.B = J.Ju;
  lin.f0 = J.value;
  return lin;
}

/// \brief Sampled linear model of the one-sample map x[k+1] = F(x[k], u[k]) of x' = f(x, u)
/// under ZOH: Φ = ∂F/∂x, Γ = ∂F/∂u (the integrator differentiated exactly by AutoDiff) and
/// next = F(x, u). At an equilibrium pair Φ, Γ approach the matrix-exponential discretisation
/// (`c2d` in Example 4) as the integration error vanishes.
template <typename Scalar, int Nx = Eigen::Dynamic, int Nu = Eigen::Dynamic>
struct SampledLinearisation {
  Eigen::Matrix<Scalar, Nx, Nx> Phi;    ///< ∂F/∂x
  Eigen::Matrix<Scalar, Nx, Nu> Gamma;  ///< ∂F/∂u
  Eigen::Matrix<Scalar, Nx, 1> next;    ///< F(x, u)
};

/// \brief Φ, Γ of one ZOH sample of length h of x' = f(x, u) about (x, u), integrated with
/// `method` and `substeps` exactly as `integrate` does.
/// \throws std::invalid_argument for non-finite (x, u), h <= 0, substeps < 1
template <typename F, typename DX, typename DU>
auto linearise_sampled(F&& f, const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DU>& u,
                       typename DX::Scalar h, Integration method = Integration::rk4,
                       int substeps = 1) {
  using Scalar = typename DX::Scalar;
  constexpr int Nx = DX::RowsAtCompileTime;
  constexpr int Nu = DU::RowsAtCompileTime;
  detail::check_size(x, -1, 1, "linearise_sampled: x");
  detail::check_size(u, -1, 1, "linearise_sampled: u");
  detail::check_finite(x, "linearise_sampled: x");
  detail::check_finite(u, "linearise_sampled: u");
  detail::check_sample_time(h, "linearise_sampled");
  detail::require(substeps >= 1,
                  detail::cat("linearise_sampled: substeps: must be >= 1, got ", substeps));
  auto one_sample = [&](const auto& xa, const auto& ua) {
    using Ad = typename std::decay_t<decltype(xa)>::Scalar;
    return integrate(f, xa, ua, Ad(h), method, substeps);
  };
  const auto J = jacobians(one_sample, x, u);
  SampledLinearisation<Scalar, Nx, Nu> out;
  out.Phi = J.Jx;
  out.Gamma = J.Ju;
  out.next = J.value;
  return out;
}

/// Settings of `equilibrium_input`.
template <typename Scalar>
struct EquilibriumSettings {
  /// Accept u when ||f(z_e, u)||_inf <= tolerance; a value <= 0 selects
  /// sqrt(eps) * max(1, ||f(z_e, u_guess)||_inf).
  Scalar tolerance = Scalar(0);
  int max_iterations = 50;  ///< Gauss–Newton iterations
};

/// \brief The input u_e with f(z_e, u_e) = 0: Example 4's first step ("we calculate u_e that
/// yields the corresponding equilibrium state z_e").
///
/// Solves min_u ½||f(z_e, u)||² by Gauss–Newton with a backtracking line search; each step is the
/// least-squares solution of (∂f/∂u) δ = −f via column-pivoting QR, with ∂f/∂u from AutoDiff. f has
/// n equations and m unknowns (usually n > m: the system is overdetermined but consistent when
/// z_e can be an equilibrium).
/// \returns u_e (m)
/// \throws std::invalid_argument on non-finite or mis-shaped z_e, u_guess, or when no input makes
/// f(z_e, u) small: the message gives the least-squares residual ||f(z_e, u)||_inf reached
template <typename F, typename DZ, typename DU>
typename DU::PlainObject equilibrium_input(
    F&& f, const Eigen::MatrixBase<DZ>& z_e, const Eigen::MatrixBase<DU>& u_guess,
    const EquilibriumSettings<typename DZ::Scalar>& settings = {}) {
  using Scalar = typename DZ::Scalar;
  using std::sqrt;
  using UPlain = typename DU::PlainObject;
  using Ad = detail::AdScalar<Scalar, DU::RowsAtCompileTime>;
  detail::check_size(z_e, -1, 1, "equilibrium_input: z_e");
  detail::check_size(u_guess, -1, 1, "equilibrium_input: u_guess");
  detail::check_finite(z_e, "equilibrium_input: z_e");
  detail::check_finite(u_guess, "equilibrium_input: u_guess");
  detail::require(u_guess.size() >= 1, "equilibrium_input: u_guess: must not be empty");
  detail::require(settings.max_iterations >= 1,
                  detail::cat("equilibrium_input: settings.max_iterations: must be >= 1, got ",
                              settings.max_iterations));

  // z_e enters as a constant: AutoDiff entries with zero derivatives.
  const Eigen::Matrix<Ad, DZ::RowsAtCompileTime, 1> za = z_e.template cast<Ad>();
  auto residual_of_u = [&](const auto& ua) { return f(za, ua); };
  auto residual_value = [&](const UPlain& u) {
    return jacobian(residual_of_u, u).value;  // value only; cheap for small models
  };

  UPlain u = u_guess;
  auto fj = jacobian(residual_of_u, u);
  detail::require(fj.value.size() >= 1, "equilibrium_input: f: returned an empty vector");
  const Scalar tol = settings.tolerance > Scalar(0)
                         ? settings.tolerance
                         : sqrt(Eigen::NumTraits<Scalar>::epsilon()) *
                               std::max(Scalar(1), Scalar(fj.value.cwiseAbs().maxCoeff()));
  Scalar norm = fj.value.norm();
  for (int it = 0; it < settings.max_iterations; ++it) {
    if (!(fj.value.cwiseAbs().maxCoeff() > tol)) break;
    // Gauss–Newton step: the minimum-norm least-squares solution of J δ = −f
    const UPlain delta =
        detail::least_squares<Scalar>(detail::dynamic_copy(fj.J), -detail::dynamic_copy(fj.value));
    Scalar t(1);
    bool improved = false;
    for (int ls = 0; ls < 40; ++ls, t /= Scalar(2)) {
      const UPlain trial = u + t * delta;
      const Scalar trial_norm = residual_value(trial).norm();
      if (trial_norm < norm) {
        u = trial;
        norm = trial_norm;
        improved = true;
        break;
      }
    }
    if (!improved) break;
    fj = jacobian(residual_of_u, u);
  }
  const Scalar worst = fj.value.cwiseAbs().maxCoeff();
  detail::require(
      worst <= tol,
      detail::cat("equilibrium_input: z_e: no input makes f(z_e, u) = 0: the least-squares "
                  "residual is ||f(z_e, u)||_inf = ",
                  worst, " (tolerance ", tol, ") at u = [", u.transpose(), "]"));
  return u;
}

}  // namespace dmpc
