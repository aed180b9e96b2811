#pragma once
/// \file
/// \brief Smooth nonlinear programs (seed eq. (31))
///
///     min f(x)   s.t.   g(x) <= 0 (p rows),   h(x) = 0 (q rows),   x in R^n,
///
/// their KKT conditions (eq. (32)), the seed's first-order Lagrangian algorithm (SPP 6) and a
/// sequential quadratic programming (SQP) method that solves each QP subproblem exactly with
/// `DualActiveSetSolver` — the library's counterpart of MATLAB's `fmincon` used in SPP 8.
///
/// Nothing here is meant for the real-time loop: NLP solves allocate (one QP solver is built per
/// SQP iteration). Solvers never throw once constructed; outcomes are status enums.

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/svd.hpp"
#include "dmpc/linearisation.hpp"
#include "dmpc/qp/dual_active_set.hpp"
#include "dmpc/qp/kkt.hpp"
#include "dmpc/qp/status.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// \brief A smooth NLP (eq. (31)) given by callables.
///
/// Sizes: x has n entries; g(x) p entries with Dg(x) p x n; h(x) q entries with Dh(x) q x n.
/// `f` and `grad_f` are needed by the SQP method (the first-order Lagrangian uses only grad_f);
/// g, Dg may be empty when p = 0 and h, Dh when q = 0. `hessian`, optional, returns the Hessian
/// of the Lagrangian ∇²f(x) + Σ μ_i ∇²g_i(x) + Σ λ_j ∇²h_j(x) (n x n) at (x, μ, λ).
/// `make_autodiff_nlp` fills the derivatives from generic f, g, h by AutoDiff.
template <typename Scalar = double>
struct Nlp {
  using Vector = VectorX<Scalar>;          ///< x (n), g(x) (p), h(x) (q), μ, λ
  using Matrix = MatrixX<Scalar>;          ///< Jacobians Dg (p x n), Dh (q x n), Hessian (n x n)
  Index n = 0;                             ///< number of variables
  Index p = 0;                             ///< number of inequalities g(x) <= 0
  Index q = 0;                             ///< number of equalities h(x) = 0
  std::function<Scalar(const Vector&)> f;  ///< objective
  std::function<Vector(const Vector&)> grad_f;  ///< ∇f (n)
  std::function<Vector(const Vector&)> g;       ///< inequality constraints (p)
  std::function<Matrix(const Vector&)> Dg;      ///< their Jacobian (p x n)
  std::function<Vector(const Vector&)> h;       ///< equality constraints (q)
  std::function<Matrix(const Vector&)> Dh;      ///< their Jacobian (q x n)
  /// optional ∇²_xx L(x, μ, λ) (n x n)
  std::function<Matrix(const Vector&, const Vector&, const Vector&)> hessian;
};

/// \brief An `Nlp` whose ∇f, Dg, Dh are exact AutoDiff derivatives of generic callables:
/// f(x) returns a scalar, g(x) a p-vector, h(x) a q-vector, all written for any scalar type T.
/// f must return T itself (declare `-> T`; a static_assert checks it): an AutoDiff expression
/// returned by value would dangle. g and h return Eigen vectors of T.
template <typename Scalar = double, typename F, typename G, typename H>
Nlp<Scalar> make_autodiff_nlp(Index n, F f, Index p, G g, Index q, H h) {
  using Vector = VectorX<Scalar>;
  using Matrix = MatrixX<Scalar>;
  Nlp<Scalar> nlp;
  nlp.n = n;
  nlp.p = p;
  nlp.q = q;
  auto f_vec = [f](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    // An AutoDiff expression returned by value would refer to the callable's destroyed
    // temporaries, so f must return the scalar type itself.
    static_assert(std::is_same<std::decay_t<decltype(f(x))>, T>::value,
                  "dmpc: make_autodiff_nlp: f(x) must return the scalar type of x (declare the "
                  "lambda's return type, e.g. -> typename std::decay_t<decltype(x)>::Scalar)");
    Eigen::Matrix<T, 1, 1> y;
    y(0) = f(x);
    return y;
  };
  nlp.f = [f](const Vector& x) { return Scalar(f(x)); };
  nlp.grad_f = [f_vec](const Vector& x) { return Vector(jacobian(f_vec, x).J.transpose()); };
  if (p > 0) {
    nlp.g = [g](const Vector& x) { return Vector(g(x)); };
    nlp.Dg = [g](const Vector& x) { return Matrix(jacobian(g, x).J); };
  }
  if (q > 0) {
    nlp.h = [h](const Vector& x) { return Vector(h(x)); };
    nlp.Dh = [h](const Vector& x) { return Matrix(jacobian(h, x).J); };
  }
  return nlp;
}

/// `make_autodiff_nlp` for a problem with inequalities only.
template <typename Scalar = double, typename F, typename G>
Nlp<Scalar> make_autodiff_nlp(Index n, F f, Index p, G g) {
  auto none = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    return Eigen::Matrix<T, Eigen::Dynamic, 1>(0);
  };
  return make_autodiff_nlp<Scalar>(n, std::move(f), p, std::move(g), 0, none);
}

/// `make_autodiff_nlp` for an unconstrained problem.
template <typename Scalar = double, typename F>
Nlp<Scalar> make_autodiff_nlp(Index n, F f) {
  auto none = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    return Eigen::Matrix<T, Eigen::Dynamic, 1>(0);
  };
  return make_autodiff_nlp<Scalar>(n, std::move(f), 0, none, 0, none);
}

namespace detail {

/// Values and first derivatives of an Nlp at one point.
template <typename Scalar>
struct NlpEval {
  Scalar f = Scalar(0);
  VectorX<Scalar> grad, g, h;
  MatrixX<Scalar> Dg, Dh;
};

/// Outcome of evaluating an Nlp's callables at one point.
enum class EvalResult { ok, wrong_size, non_finite };

/// Evaluates f (optional), ∇f, g, Dg, h, Dh at x.
template <typename Scalar>
EvalResult evaluate_nlp(const Nlp<Scalar>& nlp, const VectorX<Scalar>& x, bool with_f,
                        NlpEval<Scalar>& e) {
  e.f = with_f ? nlp.f(x) : Scalar(0);
  e.grad = nlp.grad_f(x);
  if (nlp.p > 0) {
    e.g = nlp.g(x);
    e.Dg = nlp.Dg(x);
  } else {
    e.g.resize(0);
    e.Dg.resize(0, nlp.n);
  }
  if (nlp.q > 0) {
    e.h = nlp.h(x);
    e.Dh = nlp.Dh(x);
  } else {
    e.h.resize(0);
    e.Dh.resize(0, nlp.n);
  }
  if (e.grad.size() != nlp.n || e.g.size() != nlp.p || e.h.size() != nlp.q ||
      e.Dg.rows() != nlp.p || e.Dg.cols() != nlp.n || e.Dh.rows() != nlp.q || e.Dh.cols() != nlp.n)
    return EvalResult::wrong_size;
  using std::isfinite;
  const bool finite = isfinite(e.f) && detail::all_finite(e.grad) && detail::all_finite(e.g) &&
                      detail::all_finite(e.Dg) && detail::all_finite(e.h) &&
                      detail::all_finite(e.Dh);
  return finite ? EvalResult::ok : EvalResult::non_finite;
}

/// KKT residuals of eq. (32) from evaluated data.
template <typename Scalar>
KktResiduals<Scalar> nlp_kkt(const NlpEval<Scalar>& e, const VectorX<Scalar>& mu,
                             const VectorX<Scalar>& lambda) {
  KktResiduals<Scalar> r;
  VectorX<Scalar> grad_l = e.grad;
  if (e.g.size() > 0) grad_l.noalias() += e.Dg.transpose() * mu;
  if (e.h.size() > 0) grad_l.noalias() += e.Dh.transpose() * lambda;
  r.stationarity = grad_l.size() > 0 ? grad_l.cwiseAbs().maxCoeff() : Scalar(0);
  for (Index i = 0; i < e.g.size(); ++i) {
    r.primal_infeasibility = std::max(r.primal_infeasibility, e.g(i));
    r.dual_infeasibility = std::max(r.dual_infeasibility, -mu(i));
    r.complementarity = std::max(r.complementarity, Scalar(std::abs(mu(i) * e.g(i))));
  }
  if (e.h.size() > 0)
    r.primal_infeasibility = std::max(r.primal_infeasibility, e.h.cwiseAbs().maxCoeff());
  auto nan_to_inf = [](Scalar& v) {
    if (!(v == v)) v = std::numeric_limits<Scalar>::infinity();
  };
  nan_to_inf(r.stationarity);
  nan_to_inf(r.primal_infeasibility);
  nan_to_inf(r.dual_infeasibility);
  nan_to_inf(r.complementarity);
  return r;
}

/// ℓ1 constraint violation θ = Σ max(g_i, 0) + Σ |h_j|.
template <typename Scalar>
Scalar violation(const VectorX<Scalar>& g, const VectorX<Scalar>& h) {
  return g.cwiseMax(Scalar(0)).sum() + h.cwiseAbs().sum();
}

/// Throws unless the Nlp's sizes and callables fit together.
template <typename Scalar>
void check_nlp(const Nlp<Scalar>& nlp, const std::string& who, bool needs_f) {
  require(nlp.n >= 1, cat(who, ": nlp.n: must be >= 1, got ", nlp.n));
  require(nlp.p >= 0, cat(who, ": nlp.p: must be >= 0, got ", nlp.p));
  require(nlp.q >= 0, cat(who, ": nlp.q: must be >= 0, got ", nlp.q));
  require(!needs_f || static_cast<bool>(nlp.f), cat(who, ": nlp.f: empty callable"));
  require(static_cast<bool>(nlp.grad_f), cat(who, ": nlp.grad_f: empty callable"));
  require(nlp.p == 0 || (nlp.g && nlp.Dg),
          cat(who, ": nlp.g / nlp.Dg: empty callable but nlp.p = ", nlp.p));
  require(nlp.q == 0 || (nlp.h && nlp.Dh),
          cat(who, ": nlp.h / nlp.Dh: empty callable but nlp.q = ", nlp.q));
}

}  // namespace detail

/// \brief KKT residuals (eq. (32)) of an NLP at (x, μ, λ): stationarity |∇f + Dg'μ + Dh'λ|inf,
/// primal max(max g_i, |h|inf, 0), dual max(−μ_i, 0), complementarity max |μ_i g_i|.
/// \throws std::invalid_argument on a malformed nlp, wrong sizes, or an evaluation that fails
template <typename Scalar>
KktResiduals<Scalar> nlp_kkt_residuals(const Nlp<Scalar>& nlp, const VectorX<Scalar>& x,
                                       const VectorX<Scalar>& mu, const VectorX<Scalar>& lambda) {
  detail::check_nlp(nlp, "nlp_kkt_residuals", false);
  detail::check_size(x, nlp.n, 1, "nlp_kkt_residuals: x");
  detail::check_size(mu, nlp.p, 1, "nlp_kkt_residuals: mu");
  detail::check_size(lambda, nlp.q, 1, "nlp_kkt_residuals: lambda");
  detail::NlpEval<Scalar> e;
  const bool with_f = static_cast<bool>(nlp.f);
  detail::require(detail::evaluate_nlp(nlp, x, with_f, e) == detail::EvalResult::ok,
                  "nlp_kkt_residuals: nlp: a callable returned a wrong size or a non-finite value");
  return detail::nlp_kkt(e, mu, lambda);
}

// ================================================================================================
// First-order Lagrangian algorithm (SPP 6)
// ================================================================================================

/// Outcome of `first_order_lagrangian`.
enum class LagrangianStatus {
  step_tolerance,  ///< |x_new − x| < step_tolerance in every component (SPP 6's stopping test)
  max_iterations,  ///< the iteration budget was used up (or the test was switched off)
  non_finite,      ///< an iterate or an evaluation became NaN/Inf (step sizes too large)
  invalid_input    ///< a callable returned a wrong size
};

/// Lower-case name of a LagrangianStatus.
inline const char* to_string(LagrangianStatus s) {
  switch (s) {
    case LagrangianStatus::step_tolerance:
      return "step_tolerance";
    case LagrangianStatus::max_iterations:
      return "max_iterations";
    case LagrangianStatus::non_finite:
      return "non_finite";
    case LagrangianStatus::invalid_input:
      return "invalid_input";
  }
  return "unknown";
}

/// Settings of the first-order Lagrangian algorithm; defaults are SPP 6's.
template <typename Scalar = double>
struct FirstOrderLagrangianSettings {
  using Vector = VectorX<Scalar>;        ///< μ0 (p), λ0 (q) and the observer's arguments
  Scalar alpha = Scalar(0.01);           ///< primal step α
  Scalar beta = Scalar(0.01);            ///< dual step β
  int max_iterations = 200;              ///< SPP 6: `for i = 1:200`
  bool stop_on_small_step = true;        ///< apply SPP 6's test `abs(next_x - x) < 1e-5`
  Scalar step_tolerance = Scalar(1e-5);  ///< its threshold
  Vector mu0;                            ///< initial μ (p); empty = zeros (as SPP 6)
  Vector lambda0;                        ///< initial λ (q); empty = zeros
  /// Called after every iteration i = 1, 2, ... with the new (x, μ, λ); may be empty.
  std::function<void(int, const Vector&, const Vector&, const Vector&)> observer;
};

/// Result of `first_order_lagrangian`.
template <typename Scalar = double>
struct FirstOrderLagrangianResult {
  /// why the loop stopped: step_tolerance (SPP 6's test), max_iterations, non_finite, invalid_input
  LagrangianStatus status = LagrangianStatus::max_iterations;
  int iterations = 0;        ///< updates performed
  VectorX<Scalar> x;         ///< final x (the newest iterate)
  VectorX<Scalar> mu;        ///< final μ (p)
  VectorX<Scalar> lambda;    ///< final λ (q)
  KktResiduals<Scalar> kkt;  ///< eq. (32) at (x, μ, λ); infinite if they could not be evaluated
};

/// \brief The first-order Lagrangian algorithm of SPP 6 (with equalities added):
///
///     x ← x − α (∇f(x) + Dg(x)'μ + Dh(x)'λ),   μ ← max(μ + β g(x), 0),   λ ← λ + β h(x),
///
/// all right-hand sides at the old x (as the seed's MATLAB loop, which evaluates g before
/// assigning x = next_x). With `stop_on_small_step` it stops when |x_new − x| < step_tolerance
/// componentwise; unlike the MATLAB `break`, the newest iterate x_new is returned. A gradient
/// method: it converges slowly (if at all) and certifies nothing; the KKT residuals say how far
/// the result is from a KKT point. Uses nlp.grad_f, g, Dg, h, Dh only.
/// (SPP 6's expanded update prints 2 μ2 x2 in the second row; the correct term 2 μ1 x2 — used by
/// its MATLAB code — is what Dg(x)'μ gives.)
/// \throws std::invalid_argument on a malformed nlp, wrong-size x0 / mu0 / lambda0, non-finite
/// x0, or invalid settings; evaluation faults during the run are reported by the status
template <typename Scalar, typename DX>
FirstOrderLagrangianResult<Scalar> first_order_lagrangian(
    const Nlp<Scalar>& nlp, const Eigen::MatrixBase<DX>& x0,
    const FirstOrderLagrangianSettings<Scalar>& settings = {}) {
  using Vector = VectorX<Scalar>;
  const std::string who = "first_order_lagrangian";
  detail::check_nlp(nlp, who, false);
  detail::check_size(x0, nlp.n, 1, who + ": x0");
  detail::check_finite(x0, who + ": x0");
  detail::require(
      settings.max_iterations >= 0,
      detail::cat(who, ": settings.max_iterations: must be >= 0, got ", settings.max_iterations));
  detail::require(settings.alpha > Scalar(0) && settings.beta >= Scalar(0),
                  detail::cat(who, ": settings.alpha / beta: need alpha > 0, beta >= 0, got ",
                              settings.alpha, ", ", settings.beta));
  detail::require(
      settings.mu0.size() == 0 || settings.mu0.size() == nlp.p,
      detail::cat(who, ": settings.mu0: expected ", nlp.p, " entries, got ", settings.mu0.size()));
  detail::require(settings.lambda0.size() == 0 || settings.lambda0.size() == nlp.q,
                  detail::cat(who, ": settings.lambda0: expected ", nlp.q, " entries, got ",
                              settings.lambda0.size()));
  FirstOrderLagrangianResult<Scalar> res;
  res.x = x0;
  res.mu = settings.mu0.size() ? settings.mu0 : Vector(Vector::Zero(nlp.p));
  res.lambda = settings.lambda0.size() ? settings.lambda0 : Vector(Vector::Zero(nlp.q));
  res.status = LagrangianStatus::max_iterations;
  detail::NlpEval<Scalar> e;
  Vector next_x(nlp.n);
  auto status_of = [](detail::EvalResult r) {
    return r == detail::EvalResult::wrong_size ? LagrangianStatus::invalid_input
                                               : LagrangianStatus::non_finite;
  };
  const Scalar inf = std::numeric_limits<Scalar>::infinity();
  res.kkt.stationarity = res.kkt.primal_infeasibility = inf;  // until evaluated at the end
  for (int i = 1; i <= settings.max_iterations; ++i) {
    const detail::EvalResult ev = detail::evaluate_nlp(nlp, res.x, false, e);
    if (ev != detail::EvalResult::ok) {
      res.status = status_of(ev);
      return res;
    }
    next_x = e.grad;
    if (nlp.p > 0) next_x.noalias() += e.Dg.transpose() * res.mu;
    if (nlp.q > 0) next_x.noalias() += e.Dh.transpose() * res.lambda;
    next_x = res.x - settings.alpha * next_x;
    res.mu = (res.mu + settings.beta * e.g).cwiseMax(Scalar(0));
    res.lambda += settings.beta * e.h;
    const bool small = (next_x - res.x).cwiseAbs().maxCoeff() < settings.step_tolerance;
    res.x = next_x;
    res.iterations = i;
    if (settings.observer) settings.observer(i, res.x, res.mu, res.lambda);
    if (!detail::all_finite(res.x) || !detail::all_finite(res.mu) ||
        !detail::all_finite(res.lambda)) {
      res.status = LagrangianStatus::non_finite;
      return res;
    }
    if (settings.stop_on_small_step && small) {
      res.status = LagrangianStatus::step_tolerance;
      break;
    }
  }
  const detail::EvalResult ev = detail::evaluate_nlp(nlp, res.x, false, e);
  if (ev != detail::EvalResult::ok) {
    res.status = status_of(ev);
    return res;
  }
  res.kkt = detail::nlp_kkt(e, res.mu, res.lambda);
  return res;
}

// ================================================================================================
// SQP
// ================================================================================================

/// Outcome of `SqpSolver::solve`.
enum class NlpStatus {
  optimal,             ///< every KKT residual (eq. (32)) <= settings.tolerance
  max_iterations,      ///< iteration budget used up; the last iterate is reported
  infeasible,          ///< stopped at an infeasible point where the ℓ1 violation cannot decrease
  line_search_failed,  ///< no step along the SQP direction decreased the merit function
  qp_failed,           ///< a QP subproblem could not be solved (QP iteration budget, bad data)
  invalid_input,       ///< x0 had a wrong size / non-finite entry, or a callable returned a
                       ///< wrong size or non-finite value (or threw)
  not_run              ///< solve() has not been called
};

/// Lower-case name of an NlpStatus.
inline const char* to_string(NlpStatus s) {
  switch (s) {
    case NlpStatus::optimal:
      return "optimal";
    case NlpStatus::max_iterations:
      return "max_iterations";
    case NlpStatus::infeasible:
      return "infeasible";
    case NlpStatus::line_search_failed:
      return "line_search_failed";
    case NlpStatus::qp_failed:
      return "qp_failed";
    case NlpStatus::invalid_input:
      return "invalid_input";
    case NlpStatus::not_run:
      return "not_run";
  }
  return "unknown";
}

namespace detail {
template <typename Scalar>
constexpr Scalar default_nlp_tolerance() {
  return sizeof(Scalar) >= 8 ? Scalar(1e-9) : Scalar(1e-3);
}
}  // namespace detail

/// What `SqpSettings::observer` sees after each SQP iteration.
template <typename Scalar = double>
struct SqpIterate {
  int iteration = 0;                     ///< 1, 2, ...
  const VectorX<Scalar>* x = nullptr;    ///< the new iterate
  Scalar objective = Scalar(0);          ///< f(x)
  Scalar violation = Scalar(0);          ///< θ(x) = Σ max(g_i, 0) + Σ |h_j|
  Scalar step_length = Scalar(0);        ///< accepted line-search step α (1 = full step)
  Scalar penalty = Scalar(0);            ///< merit penalty ν
  bool elastic = false;                  ///< the step came from the elastic QP
  bool second_order_correction = false;  ///< the step includes a second-order correction
};

/// Settings of SqpSolver.
template <typename Scalar = double>
struct SqpSettings {
  int max_iterations = 200;  ///< SQP iterations (one QP each, two when the QP is infeasible)
  /// Converged when each KKT residual (stationarity, primal, dual, complementarity; absolute,
  /// infinity norms) is <= tolerance. Default 1e-9 (double), 1e-3 (float).
  Scalar tolerance = detail::default_nlp_tolerance<Scalar>();
  /// Use nlp.hessian (regularised to positive definite when needed) instead of damped BFGS.
  bool use_exact_hessian = true;
  Scalar armijo = Scalar(1e-4);  ///< sufficient-decrease constant of the ℓ1 merit line search
  int max_backtracks = 40;       ///< step halvings per line search
  bool second_order_correction = true;  ///< try a second-order correction when the full step fails
  /// Infeasible when the constraint violation exceeds `tolerance` and the linearised violation
  /// can be reduced by at most this (relative to max(1, violation)) in any direction.
  Scalar infeasibility_tolerance = Scalar(1e2) * detail::default_nlp_tolerance<Scalar>();
  /// A QP solution whose largest multiplier exceeds this times max(1, |∇f|inf) is treated as an
  /// infeasible linearisation (elastic step): nearly inconsistent linearised constraints give
  /// huge multipliers and steps.
  Scalar elastic_multiplier_bound = Scalar(1e4);
  DualActiveSetSettings<Scalar> qp;  ///< settings of every QP subproblem
  /// Called after every accepted step (for logging); may be empty.
  std::function<void(const SqpIterate<Scalar>&)> observer;
};

/// \brief SQP for the smooth NLP (31): at x_k it solves the QP
///
///     min_d ½ d'B_k d + ∇f(x_k)'d   s.t.   g(x_k) + Dg(x_k) d <= 0,   h(x_k) + Dh(x_k) d = 0
///
/// exactly with DualActiveSetSolver (a new solver per iteration), then takes a step along d with
/// an Armijo backtracking line search on the ℓ1 merit function φ(x) = f(x) + ν θ(x),
/// θ = Σ max(g_i, 0) + Σ |h_j|, ν > max |multiplier| (non-decreasing); when the full step is
/// rejected it first tries a second-order correction (a minimum-norm step back onto the active
/// constraints), which avoids the Maratos effect. B_k is the Hessian of the Lagrangian when
/// nlp.hessian is given (shifted by a multiple of I until positive definite) or a damped (Powell)
/// BFGS approximation started at I.
///
/// Infeasible linearisation: when the QP has no solution the step comes from the elastic (ℓ1)
/// QP with slacks s, w:  min ½d'Bd + ∇f'd + ν(1's + 1'w) + (ε/2)(|s|² + |w|²)
/// s.t. g + Dg d <= s, s >= 0, −w <= h + Dh d <= w; ν is raised until the step achieves at least a
/// tenth of the best possible reduction of the linearised violation. If that best reduction (from
/// the same QP without ∇f) is ~0 while θ > tolerance, x is a stationary point of the violation
/// and the NLP is reported `infeasible`.
///
/// Convergence is declared at x_k with the QP multipliers (μ, λ) of its subproblem, on the KKT
/// conditions eq. (32) (SPP 5). Local convergence is superlinear (BFGS) or quadratic (exact
/// Hessian), from a local solution satisfying the usual second-order conditions; from far away the
/// method finds a KKT point, not necessarily the global minimiser.
/// \tparam Scalar float or double
template <typename Scalar = double>
class SqpSolver {
 public:
  using Vector = VectorX<Scalar>;        ///< x (n), μ (p), λ (q)
  using Matrix = MatrixX<Scalar>;        ///< n x n Hessian approximation, Jacobians
  using Settings = SqpSettings<Scalar>;  ///< tolerances, iteration limits, Hessian choice

  /// \throws std::invalid_argument on a malformed nlp (sizes, missing callables) or settings
  explicit SqpSolver(Nlp<Scalar> nlp, const Settings& settings = Settings())
      : nlp_(std::move(nlp)), settings_(settings) {
    const std::string who = "SqpSolver";
    detail::check_nlp(nlp_, who, true);
    detail::require(settings_.max_iterations >= 1,
                    detail::cat(who, ": settings.max_iterations: must be >= 1, got ",
                                settings_.max_iterations));
    detail::require(
        settings_.tolerance > Scalar(0),
        detail::cat(who, ": settings.tolerance: must be > 0, got ", settings_.tolerance));
    detail::require(
        settings_.armijo > Scalar(0) && settings_.armijo < Scalar(0.5),
        detail::cat(who, ": settings.armijo: must be in (0, 0.5), got ", settings_.armijo));
    detail::require(settings_.max_backtracks >= 1,
                    detail::cat(who, ": settings.max_backtracks: must be >= 1, got ",
                                settings_.max_backtracks));
    detail::require(settings_.elastic_multiplier_bound > Scalar(0),
                    detail::cat(who, ": settings.elastic_multiplier_bound: must be > 0, got ",
                                settings_.elastic_multiplier_bound));
    detail::require(settings_.infeasibility_tolerance > Scalar(0),
                    detail::cat(who, ": settings.infeasibility_tolerance: must be > 0, got ",
                                settings_.infeasibility_tolerance));
    x_.setZero(nlp_.n);
    mu_.setZero(nlp_.p);
    lambda_.setZero(nlp_.q);
  }

  /// \brief Solves the NLP from x0 (n). Never throws.
  /// \return optimal, max_iterations, infeasible, line_search_failed, qp_failed or invalid_input
  template <typename DX>
  NlpStatus solve(const Eigen::MatrixBase<DX>& x0) {
    iterations_ = 0;
    qp_iterations_ = 0;
    penalty_ = Scalar(0);
    kkt_ = KktResiduals<Scalar>{};
    kkt_.stationarity = kkt_.primal_infeasibility = std::numeric_limits<Scalar>::infinity();
    if (x0.rows() != nlp_.n || x0.cols() != 1 || !detail::all_finite(x0))
      return status_ = NlpStatus::invalid_input;
    try {
      return status_ = run(x0);
    } catch (...) {  // a user callable threw, or memory ran out: report, never propagate
      return status_ = NlpStatus::invalid_input;
    }
  }

  const Vector& solution() const { return x_; }             ///< last iterate x (n)
  const Vector& multipliers() const { return mu_; }         ///< μ (p), >= 0
  const Vector& eq_multipliers() const { return lambda_; }  ///< λ (q)
  Scalar objective() const { return f_; }                   ///< f(solution())
  /// θ = Σ max(g_i, 0) + Σ |h_j| at solution()
  Scalar constraint_violation() const { return violation_; }
  const KktResiduals<Scalar>& kkt() const { return kkt_; }  ///< eq. (32) at the reported point
  NlpStatus status() const { return status_; }              ///< outcome of the last solve()
  int iterations() const { return iterations_; }            ///< SQP iterations of the last solve
  int qp_iterations() const { return qp_iterations_; }      ///< active-set changes, all QPs
  Scalar penalty() const { return penalty_; }               ///< final ℓ1 merit penalty ν
  const Settings& settings() const { return settings_; }    ///< as given at construction
  const Nlp<Scalar>& problem() const { return nlp_; }       ///< the NLP being solved

 private:
  using Eval = detail::NlpEval<Scalar>;

  /// One QP step: direction d, multipliers, linearised violation θ_lin(d).
  struct Step {
    Vector d, mu, lambda;
    Scalar lin_violation = Scalar(0);
    bool elastic = false;
  };

  static Scalar eps() { return Eigen::NumTraits<Scalar>::epsilon(); }

  Scalar linearised_violation(const Eval& e, const Vector& d) const {
    // The linearised constraints formed into named vectors first: g++ 12 at -O2 reports a false
    // -Wuse-after-free inside Eigen for a product temporary inside a reduction.
    Scalar v(0);
    if (nlp_.p > 0) {
      Vector lin = e.g;
      lin.noalias() += e.Dg * d;
      for (Index i = 0; i < lin.size(); ++i) v += std::max(lin(i), Scalar(0));
    }
    if (nlp_.q > 0) {
      Vector lin = e.h;
      lin.noalias() += e.Dh * d;
      for (Index i = 0; i < lin.size(); ++i) v += std::abs(lin(i));
    }
    return v;
  }

  // Positive definite matrix for the QP: B itself, or B + τI with the smallest tried τ.
  static bool make_positive_definite(Matrix& B) {
    B = (B + B.transpose()).eval() / Scalar(2);
    const Index n = B.rows();
    const Scalar scale = std::max(Scalar(1), B.diagonal().cwiseAbs().maxCoeff());
    Scalar tau(0);
    for (int attempt = 0; attempt < 60; ++attempt) {
      Matrix T = B;
      T.diagonal().array() += tau;
      Eigen::LLT<Matrix> llt(T);
      if (llt.info() == Eigen::Success) {
        const Scalar lmin = llt.matrixLLT().diagonal().minCoeff();
        const Scalar hmax = T.diagonal().cwiseAbs().maxCoeff();
        // Margin well above the QP solver's own acceptance test.
        if (lmin > Scalar(0) && lmin * lmin > Scalar(1e3) * Scalar(n) * eps() * hmax) {
          B = T;
          return true;
        }
      }
      tau = tau == Scalar(0) ? std::sqrt(eps()) * scale : tau * Scalar(4);
    }
    return false;
  }

  // Solves the regular QP; returns its status and fills `st` when optimal.
  QpStatus regular_qp(const Matrix& B, const Eval& e, Step& st) {
    try {
      DualActiveSetSolver<Scalar> qp(B, e.Dg, e.Dh, settings_.qp);
      const QpStatus s = qp.solve(e.grad, -e.g, -e.h);
      qp_iterations_ += qp.iterations();
      if (s == QpStatus::optimal) {
        st.d = qp.solution();
        st.mu = qp.multipliers().cwiseMax(Scalar(0));
        st.lambda = qp.eq_multipliers();
        st.lin_violation = linearised_violation(e, st.d);
        st.elastic = false;
      }
      return s;
    } catch (const std::invalid_argument&) {  // the QP data was rejected (e.g. H not PD)
      return QpStatus::invalid_input;
    }
  }

  // Elastic QP with penalty rho on the slacks; objective_weight 0 gives the feasibility QP.
  QpStatus elastic_qp(const Matrix& B, const Eval& e, Scalar rho, Scalar objective_weight,
                      Step& st) {
    const Index n = nlp_.n, p = nlp_.p, q = nlp_.q, nz = n + p + q;
    const Scalar reg = std::sqrt(eps()) * std::max(Scalar(1), B.diagonal().maxCoeff());
    Matrix H = Matrix::Zero(nz, nz);
    H.topLeftCorner(n, n) = B;
    H.diagonal().tail(p + q).setConstant(reg);
    Matrix A = Matrix::Zero(2 * p + 2 * q, nz);
    Vector b(2 * p + 2 * q);
    if (p > 0) {
      A.block(0, 0, p, n) = e.Dg;
      A.block(0, n, p, p) = -Matrix::Identity(p, p);
      b.head(p) = -e.g;
      A.block(p, n, p, p) = -Matrix::Identity(p, p);
      b.segment(p, p).setZero();
    }
    if (q > 0) {
      A.block(2 * p, 0, q, n) = e.Dh;
      A.block(2 * p, n + p, q, q) = -Matrix::Identity(q, q);
      b.segment(2 * p, q) = -e.h;
      A.block(2 * p + q, 0, q, n) = -e.Dh;
      A.block(2 * p + q, n + p, q, q) = -Matrix::Identity(q, q);
      b.segment(2 * p + q, q) = e.h;
    }
    Vector c(nz);
    c.head(n) = objective_weight * e.grad;
    c.tail(p + q).setConstant(rho);
    try {
      DualActiveSetSolver<Scalar> qp(H, A, Matrix(0, nz), settings_.qp);
      const QpStatus s = qp.solve(c, b, Vector(0));
      qp_iterations_ += qp.iterations();
      if (s == QpStatus::optimal) {
        st.d = qp.solution().head(n);
        const Vector& m = qp.multipliers();
        st.mu = m.head(p).cwiseMax(Scalar(0));
        st.lambda = m.segment(2 * p, q) - m.segment(2 * p + q, q);
        st.lin_violation = linearised_violation(e, st.d);
        st.elastic = true;
      }
      return s;
    } catch (const std::invalid_argument&) {
      return QpStatus::invalid_input;
    }
  }

  // Second-order correction: minimum-norm dc with J dc = −c(x + d) on the QP's active rows.
  bool second_order_correction(const Eval& e, const Step& st, const Vector& g_trial,
                               const Vector& h_trial, Vector& dc) const {
    const Index n = nlp_.n;
    std::vector<Index> rows;
    const Scalar act_tol = std::sqrt(eps());
    for (Index i = 0; i < nlp_.p; ++i)
      if (st.mu(i) > Scalar(0) ||
          std::abs(e.g(i) + e.Dg.row(i).dot(st.d)) <= act_tol * (Scalar(1) + std::abs(e.g(i))))
        rows.push_back(i);
    const Index na = nlp_.q + static_cast<Index>(rows.size());
    if (na == 0 || na > n) return false;
    Matrix J(na, n);
    Vector c(na);
    if (nlp_.q > 0) {
      J.topRows(nlp_.q) = e.Dh;
      c.head(nlp_.q) = h_trial;
    }
    for (std::size_t k = 0; k < rows.size(); ++k) {
      J.row(nlp_.q + Index(k)) = e.Dg.row(rows[k]);
      c(nlp_.q + Index(k)) = g_trial(rows[k]);
    }
    Index rank = 0;
    dc = detail::least_squares<Scalar>(J, -c, &rank);  // minimum-norm solution of J dc = -c
    if (rank < na) return false;
    return detail::all_finite(dc);
  }

  Scalar max_abs_multiplier(const Step& st) const {
    Scalar m(0);
    if (nlp_.p > 0) m = std::max(m, st.mu.cwiseAbs().maxCoeff());
    if (nlp_.q > 0) m = std::max(m, st.lambda.cwiseAbs().maxCoeff());
    return m;
  }

  // f, g, h at a trial point; false if any is non-finite or mis-sized.
  bool values(const Vector& x, Scalar& f, Vector& g, Vector& h) const {
    f = nlp_.f(x);
    g = nlp_.p > 0 ? nlp_.g(x) : Vector(0);
    h = nlp_.q > 0 ? nlp_.h(x) : Vector(0);
    using std::isfinite;
    return g.size() == nlp_.p && h.size() == nlp_.q && isfinite(f) && detail::all_finite(g) &&
           detail::all_finite(h);
  }

  void report(const Vector& x, const Eval& e, const Vector& mu, const Vector& lambda) {
    x_ = x;
    mu_ = mu;
    lambda_ = lambda;
    f_ = e.f;
    violation_ = detail::violation(e.g, e.h);
    kkt_ = detail::nlp_kkt(e, mu_, lambda_);
  }

  template <typename DX>
  NlpStatus run(const Eigen::MatrixBase<DX>& x0) {
    const Index n = nlp_.n;
    const Scalar tol = settings_.tolerance;
    const bool exact = settings_.use_exact_hessian && static_cast<bool>(nlp_.hessian);
    Vector x = x0;
    Vector mu = Vector::Zero(nlp_.p), lambda = Vector::Zero(nlp_.q);
    Eval e, e_new;
    if (detail::evaluate_nlp(nlp_, x, true, e) != detail::EvalResult::ok)
      return NlpStatus::invalid_input;
    report(x, e, mu, lambda);
    Matrix B = Matrix::Identity(n, n);
    Scalar nu(0);
    bool just_reset = false;
    Step st;
    Vector g_t, h_t, x_t, dc;
    Scalar f_t;

    for (int k = 0; k < settings_.max_iterations; ++k) {
      iterations_ = k + 1;
      Matrix Hk = exact ? Matrix(nlp_.hessian(x, mu, lambda)) : B;
      if (Hk.rows() != n || Hk.cols() != n || !detail::all_finite(Hk))
        return NlpStatus::invalid_input;
      if (!make_positive_definite(Hk)) return NlpStatus::qp_failed;

      const Scalar theta = detail::violation(e.g, e.h);
      const QpStatus qs = regular_qp(Hk, e, st);
      // max_iterations: the exact solver could not certify a solution of the linearised
      // constraints (e.g. a vanishing constraint gradient with a slightly violated bound):
      // handled like an infeasible linearisation.
      bool elastic = qs == QpStatus::infeasible || qs == QpStatus::max_iterations;
      if (qs == QpStatus::optimal) {
        const KktResiduals<Scalar> r = detail::nlp_kkt(e, st.mu, st.lambda);
        if (r.max() <= tol) {
          report(x, e, st.mu, st.lambda);
          penalty_ = nu;
          return NlpStatus::optimal;
        }
        // Huge multipliers: the linearised constraints are nearly inconsistent (e.g. almost
        // parallel normals) and the step is unreliable; treat the QP as infeasible.
        const Scalar bound =
            settings_.elastic_multiplier_bound * std::max(Scalar(1), e.grad.cwiseAbs().maxCoeff());
        elastic = max_abs_multiplier(st) > bound;
      } else if (!elastic) {
        return NlpStatus::qp_failed;
      }
      if (elastic) {
        // Best achievable linearised violation (no objective), then steer ν.
        Step feas;
        if (elastic_qp(Hk, e, Scalar(1), Scalar(0), feas) != QpStatus::optimal)
          return NlpStatus::qp_failed;
        const Scalar best = theta - feas.lin_violation;
        if (theta > tol && best <= settings_.infeasibility_tolerance * std::max(Scalar(1), theta)) {
          report(x, e, feas.mu, feas.lambda);
          penalty_ = nu;
          return NlpStatus::infeasible;
        }
        Scalar rho = std::max({nu, Scalar(1), e.grad.cwiseAbs().maxCoeff()});
        bool steered = false;
        for (int raise = 0; raise < 12; ++raise, rho *= Scalar(10)) {
          if (elastic_qp(Hk, e, rho, Scalar(1), st) != QpStatus::optimal)
            return NlpStatus::qp_failed;
          if (theta - st.lin_violation >= Scalar(0.1) * best) {
            steered = true;
            break;
          }
        }
        if (!steered) st = feas;
        nu = std::max(nu, rho);
      }

      // Penalty: ν > max |multiplier| makes d a descent direction of φ = f + ν θ. (Elastic
      // multipliers are bounded by ρ <= ν by construction.)
      if (!st.elastic) {
        const Scalar mult = max_abs_multiplier(st);
        if (nu < Scalar(1.1) * mult + Scalar(1e-3)) nu = Scalar(1.5) * mult + Scalar(1e-3);
      }

      const Scalar phi0 = e.f + nu * theta;
      Scalar D = e.grad.dot(st.d) + nu * (st.lin_violation - theta);
      if (!(D < Scalar(0))) D = -eps() * std::max(Scalar(1), std::abs(phi0));
      // Armijo backtracking with one second-order correction at the full step.
      Scalar alpha(1);
      bool accepted = false, corrected = false;
      for (int bt = 0; bt <= settings_.max_backtracks; ++bt, alpha /= Scalar(2)) {
        x_t = x + alpha * st.d;
        Scalar phi_t = std::numeric_limits<Scalar>::infinity();
        if (values(x_t, f_t, g_t, h_t)) phi_t = f_t + nu * detail::violation(g_t, h_t);
        if (phi_t <= phi0 + settings_.armijo * alpha * D) {
          accepted = true;
          break;
        }
        if (bt == 0 && settings_.second_order_correction && std::isfinite(phi_t) &&
            second_order_correction(e, st, g_t, h_t, dc)) {
          const Vector x_c = x_t + dc;
          if (values(x_c, f_t, g_t, h_t) &&
              f_t + nu * detail::violation(g_t, h_t) <= phi0 + settings_.armijo * D) {
            x_t = x_c;
            accepted = corrected = true;
            break;
          }
        }
      }
      if (!accepted) {
        if (just_reset || exact) {
          report(x, e, st.mu, st.lambda);
          penalty_ = nu;
          return NlpStatus::line_search_failed;
        }
        B.setIdentity();  // a poor quasi-Newton model: restart it once
        just_reset = true;
        continue;
      }
      just_reset = false;
      if (detail::evaluate_nlp(nlp_, x_t, true, e_new) != detail::EvalResult::ok)
        return NlpStatus::invalid_input;

      // Damped BFGS update with y = ∇L(x+, μ+, λ+) − ∇L(x, μ+, λ+).
      if (!exact) {
        const Vector s = x_t - x;
        Vector y = e_new.grad - e.grad;
        if (nlp_.p > 0) y.noalias() += (e_new.Dg - e.Dg).transpose() * st.mu;
        if (nlp_.q > 0) y.noalias() += (e_new.Dh - e.Dh).transpose() * st.lambda;
        const Vector Bs = B * s;
        const Scalar sBs = s.dot(Bs), sy = s.dot(y);
        if (sBs > eps() * s.squaredNorm() && s.squaredNorm() > Scalar(0)) {
          const Scalar th = sy >= Scalar(0.2) * sBs ? Scalar(1) : Scalar(0.8) * sBs / (sBs - sy);
          const Vector r = th * y + (Scalar(1) - th) * Bs;
          const Scalar sr = s.dot(r);
          if (sr > Scalar(0)) {
            B.noalias() -= Bs * Bs.transpose() / sBs;
            B.noalias() += r * r.transpose() / sr;
            B = (B + B.transpose()).eval() / Scalar(2);
          }
        }
      }
      x = x_t;
      e = e_new;
      mu = st.mu;
      lambda = st.lambda;
      penalty_ = nu;
      report(x, e, mu, lambda);
      if (settings_.observer) {
        SqpIterate<Scalar> it;
        it.iteration = k + 1;
        it.x = &x_;
        it.objective = f_;
        it.violation = violation_;
        it.step_length = alpha;
        it.penalty = nu;
        it.elastic = st.elastic;
        it.second_order_correction = corrected;
        settings_.observer(it);
      }
    }
    return NlpStatus::max_iterations;
  }

  Nlp<Scalar> nlp_;
  Settings settings_;
  Vector x_, mu_, lambda_;
  Scalar f_ = Scalar(0), violation_ = Scalar(0), penalty_ = Scalar(0);
  KktResiduals<Scalar> kkt_;
  NlpStatus status_ = NlpStatus::not_run;
  int iterations_ = 0, qp_iterations_ = 0;
};

}  // namespace dmpc
