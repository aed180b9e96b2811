// libFuzzer target: bytes -> a random constrained MPC problem -> invariants of dmpc::Controller.
//
// Build and run: tests/fuzz/run.sh BUILD_DIR SECONDS (see tests/fuzz/README.md).
// The checking code is in namespace dmpc_fuzz and reusable: reliability_test.cpp defines
// DMPC_FUZZ_NO_ENTRY and includes this file to replay the corpus reproducers as regression tests.
//
// Invariants (a violation prints an explanation and aborts):
//  1. Building the model, the constraints and the controller either succeeds or throws
//     std::invalid_argument whose message starts with "dmpc: " (no other exception, no crash).
//  2. step() never throws; input(), increment(), sequence(), slacks(), predicted_outputs() are
//     always finite.
//  3. optimal: the KKT residuals (eq. (32)) of the QP formed from the controller's own
//     qp_hessian(), f(), constraints().A, b(), A_eq and b_eq = b_eq0 + B_eq_x x (computed here)
//     are within tolerance, and the applied input is the first block of the plan.
//  4. infeasible: an independent phase-1 computation (below) finds no point violating the
//     constraints by more than its tolerance; dependent equality rows (documented to give
//     infeasible) are excluded.
//  5. invalid_input only when x or r is not finite or the step data b, f overflow / contain -inf,
//     or b leaves Controller::rhs_limit() (the limits lost in the rounding of b).
//  6. Whenever the fallback is used, the input lies within the first-step magnitude limits and
//     (when they are compatible with them) the first-step rate limits around u[k-1].
//  7. max_iterations (or inaccurate) never happens with the exact solver's default budget (it would
//  mean
//     cycling) unless the data's magnitude (A, b, f) exceeds Tolerances::max_scale or cond(H) >
//     1e12 (documented limitations: the tolerance cannot be certified on such data), and not_run is
//     never returned.
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <dmpc/constraints.hpp>
#include <dmpc/controller.hpp>
#include <dmpc/model.hpp>
#include <dmpc/qp/kkt.hpp>

namespace dmpc_fuzz {

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;

/// Reads the fuzzer's bytes; past the end every read returns 0 (so any input is a problem).
class Bytes {
 public:
  Bytes(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  std::uint8_t byte() { return i_ < n_ ? d_[i_++] : std::uint8_t(0); }
  /// Integer in [lo, hi].
  int range(int lo, int hi) { return lo + int(byte() % unsigned(hi - lo + 1)); }
  /// A coefficient: mostly in [-2, 2] on a grid of 1/32, sometimes 0 or a larger magnitude.
  double coef() {
    const std::uint8_t b = byte();
    if (b < 32) return 0.0;
    if (b >= 248) {
      const double big[8] = {10.0, -10.0, 100.0, -100.0, 1e3, 1e-3, -1e-4, 1e4};
      return big[b - 248];
    }
    return (double(b) - 140.0) / 54.0;
  }
  /// A positive value in [1e-4, 1e2] on a log grid.
  double positive() { return std::pow(10.0, -4.0 + 6.0 * double(byte()) / 255.0); }
  /// A limit magnitude: mostly in (0, 5], sometimes 0 or +inf.
  double magnitude() {
    const std::uint8_t b = byte();
    if (b < 8) return 0.0;
    if (b >= 240) return std::numeric_limits<double>::infinity();
    return 5.0 * double(b) / 240.0;
  }
  /// A value that is occasionally NaN or infinite (step-time data).
  double maybe_bad() {
    const std::uint8_t b = byte();
    if (b == 255) return std::numeric_limits<double>::quiet_NaN();
    if (b == 254) return std::numeric_limits<double>::infinity();
    if (b == 253) return -std::numeric_limits<double>::infinity();
    return (double(b) - 126.0) / 25.0;
  }
  bool empty() const { return i_ >= n_; }

 private:
  const std::uint8_t* d_;
  std::size_t n_, i_ = 0;
};

/// Largest violation of a row of A z <= b, A_eq z = b_eq in units of the exact solver's own row
/// tolerance ptol (|a_i| |z| + |b_i| + beta) + 16 eps (|b|inf + |a_i| |f|inf / max H_ii)
/// (DualActiveSetSettings, set_rhs_scale): <= 1 is what its `optimal` promises.
template <typename C>
double relative_row_violation(const C& c, const MatrixXd& A, const VectorXd& b,
                              const MatrixXd& A_eq, const VectorXd& b_eq, const VectorXd& z) {
  const double ptol = c.solver().settings().primal_tolerance;
  const double beta = c.solver().rhs_scale();
  double bmax = 0, rel = 0;
  for (Eigen::Index i = 0; i < b.size(); ++i)
    if (std::isfinite(b(i))) bmax = std::max(bmax, std::abs(b(i)));
  // The rounding level of U: 16 eps |f|inf / max H_ii (DualActiveSetSettings::primal_tolerance).
  const double eps16 = 16 * std::numeric_limits<double>::epsilon();
  const MatrixXd H = c.qp_hessian();
  const double zn = z.norm() + eps16 * c.f().cwiseAbs().maxCoeff() / H.diagonal().maxCoeff() / ptol;
  const double fl = eps16 * bmax;
  for (Eigen::Index i = 0; i < b.size(); ++i) {
    if (!std::isfinite(b(i))) continue;
    const double v = A.row(i).dot(z) - b(i);
    rel = std::max(rel, v / (ptol * (A.row(i).norm() * zn + std::abs(b(i)) + beta) + fl));
  }
  for (Eigen::Index i = 0; i < b_eq.size(); ++i) {
    const double v = std::abs(A_eq.row(i).dot(z) - b_eq(i));
    rel = std::max(rel, v / (ptol * (A_eq.row(i).norm() * zn + std::abs(b_eq(i))) + fl));
  }
  return rel;
}

/// Result of the phase-1 computation: the point found and its largest violation.
struct Phase1 {
  VectorXd z;
  double violation = 0;  ///< max( max_i (A z − b)_i^+, |A_eq z − b_eq|inf ) at z
  double scale = 1;      ///< max(1, |b|inf finite part, |b_eq|inf, |A z|inf, |A_eq z|inf)
  int iterations = 0;
};

/// Magnitude of the data: max(1, |A|, |b| (finite), |A_eq|, |b_eq|).
inline double data_scale(const MatrixXd& A, const VectorXd& b, const MatrixXd& Ae,
                         const VectorXd& be) {
  double s = 1;
  if (A.size() > 0) s = std::max(s, A.cwiseAbs().maxCoeff());
  if (Ae.size() > 0) s = std::max(s, Ae.cwiseAbs().maxCoeff());
  for (Index i = 0; i < b.size(); ++i)
    if (std::isfinite(b(i))) s = std::max(s, std::abs(b(i)));
  if (be.size() > 0) s = std::max(s, be.cwiseAbs().maxCoeff());
  return s;
}

/// Largest violation of A z ≤ b (rows with b = +inf ignored), A_eq z = b_eq.
inline double violation(const MatrixXd& A, const VectorXd& b, const MatrixXd& Ae,
                        const VectorXd& be, const VectorXd& z, double* scale) {
  double v = 0, s = 1;
  const double inf = std::numeric_limits<double>::infinity();
  for (Index i = 0; i < A.rows(); ++i) {
    if (b(i) == inf) continue;
    const double az = A.row(i).dot(z);
    v = std::max(v, az - b(i));
    s = std::max(s, std::max(std::abs(az), std::abs(b(i))));
  }
  for (Index i = 0; i < Ae.rows(); ++i) {
    const double az = Ae.row(i).dot(z);
    v = std::max(v, std::abs(az - be(i)));
    s = std::max(s, std::max(std::abs(az), std::abs(be(i))));
  }
  if (scale) *scale = s;
  return v;
}

/// \brief Phase 1, independent of the dual active-set solver: minimises the convex piecewise
/// quadratic φ(z) = ½‖(A z − b)+‖² + ½‖A_eq z − b_eq‖² by a semismooth Gauss–Newton method.
///
/// At z the rows with A_i z > b_i (and all equalities) form J; the step solves the linear least
/// squares problem min ‖J (z + s) − b_J‖ (column-pivoting QR, minimum-norm via complete
/// orthogonal decomposition) and is damped by backtracking on φ. φ is convex with a Lipschitz
/// gradient, so the iteration decreases φ monotonically; when the QP is feasible the minimum is
/// φ = 0 and each Gauss–Newton step on the violated set lands on its least squares solution, so
/// it typically terminates in a few iterations with a point violating by rounding only. The
/// result is used one way only: a point with violation ≤ Tolerances::feasible proves feasibility
/// (and then `infeasible` from the solver is a finding). Not finding one proves nothing.
inline Phase1 phase1(const MatrixXd& A, const VectorXd& b, const MatrixXd& Ae, const VectorXd& be,
                     int max_iter = 50) {
  const Index n = A.cols() > 0 ? A.cols() : Ae.cols();
  const double inf = std::numeric_limits<double>::infinity();
  Phase1 out;
  out.z = VectorXd::Zero(n);
  auto phi = [&](const VectorXd& z) {
    double s = 0;
    for (Index i = 0; i < A.rows(); ++i)
      if (b(i) < inf) {
        const double g = A.row(i).dot(z) - b(i);
        if (g > 0) s += 0.5 * g * g;
      }
    for (Index i = 0; i < Ae.rows(); ++i) {
      const double g = Ae.row(i).dot(z) - be(i);
      s += 0.5 * g * g;
    }
    return s;
  };
  VectorXd z = out.z;
  double f = phi(z);
  for (int it = 0; it < max_iter && f > 0; ++it) {
    out.iterations = it + 1;
    std::vector<Index> rows;
    for (Index i = 0; i < A.rows(); ++i)
      if (b(i) < inf && A.row(i).dot(z) - b(i) > 0) rows.push_back(i);
    const Index k = Index(rows.size()) + Ae.rows();
    MatrixXd J(k, n);
    VectorXd res(k);
    for (std::size_t j = 0; j < rows.size(); ++j) {
      J.row(Index(j)) = A.row(rows[j]);
      res(Index(j)) = b(rows[j]) - A.row(rows[j]).dot(z);
    }
    for (Index i = 0; i < Ae.rows(); ++i) {
      J.row(Index(rows.size()) + i) = Ae.row(i);
      res(Index(rows.size()) + i) = be(i) - Ae.row(i).dot(z);
    }
    const VectorXd s = Eigen::CompleteOrthogonalDecomposition<MatrixXd>(J).solve(res);
    // Backtracking on φ (Armijo with the Gauss–Newton model's predicted decrease).
    double t = 1;
    bool moved = false;
    for (int ls = 0; ls < 40; ++ls, t *= 0.5) {
      const VectorXd zt = z + t * s;
      const double ft = phi(zt);
      if (ft < f) {
        z = zt;
        moved = f - ft > 1e-14 * f;
        f = ft;
        break;
      }
    }
    if (!moved) break;
  }
  out.z = z;
  out.violation = violation(A, b, Ae, be, z, &out.scale);
  return out;
}

/// Whether A_eq has dependent rows (numerical rank below its row count, loose threshold).
inline bool dependent_rows(const MatrixXd& Ae) {
  if (Ae.rows() == 0) return false;
  if (Ae.rows() > Ae.cols()) return true;
  Eigen::ColPivHouseholderQR<MatrixXd> qr(Ae.transpose());
  qr.setThreshold(1e-8);
  return qr.rank() < Ae.rows();
}

/// Tolerances of the invariants (absolute primal, relative stationarity/complementarity).
struct Tolerances {
  double primal = 1e-8;  ///< max (A z − b)+ and |A_eq z − b_eq| over max(1, scale)
  double kkt = 1e-7;     ///< kkt_residuals_relative: stationarity, dual, complementarity
  /// Phase-1 violation (absolute) that proves feasibility: 10× below the solver's primal
  /// tolerance 1e-10, so a problem infeasible by less than the solver's tolerance is not flagged.
  double feasible = 1e-11;
  double max_scale = 1e4;  ///< infeasible is checked only for data scales up to this
};

/// What one fuzz input did (for reports and regression tests).
struct Outcome {
  bool built = false;     ///< the controller was constructed
  std::string exception;  ///< the invalid_argument message if construction threw
  int steps = 0, optimal = 0, infeasible = 0, invalid = 0, other = 0;
  std::string failure;  ///< empty if every invariant held; otherwise the explanation
  /// The QP of the failing step (min ½z'Hz + f'z, A z ≤ b, A_eq z = b_eq) and the solver's
  /// (z, μ, λ), filled when a KKT or infeasibility invariant fails.
  MatrixXd H, A, A_eq;
  VectorXd f, b, b_eq, z, mu, lambda;
};

namespace detail {

inline std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

/// A limit value or vector for `channels` channels: scalar or per channel.
inline VectorXd limit_vector(Bytes& in, Index channels, bool lower) {
  const bool per_channel = in.byte() & 1;
  VectorXd v(per_channel ? channels : 1);
  for (Index i = 0; i < v.size(); ++i) v(i) = (lower ? -1.0 : 1.0) * in.magnitude();
  return v;
}

}  // namespace detail

/// Decodes `data` into a problem, builds it, steps it and checks every invariant.
inline Outcome run_one(const std::uint8_t* data, std::size_t size,
                       const Tolerances& tol = Tolerances()) {
  using detail::fmt;
  Outcome out;
  Bytes in(data, size);
  const std::uint8_t flags = in.byte();
  const bool corrupt = (flags & 0x0f) == 0x0f;  // 1 in 16 inputs: one invalid datum on purpose
  const int corrupt_what = in.range(0, 11);
  const int n = in.range(1, 6), m = in.range(1, 4), p = in.range(1, 4);
  const int Np = in.range(1, 15);
  const int Nu = in.range(1, Np);
  const auto decision =
      (flags & 0x10) ? dmpc::DecisionVariable::increment : dmpc::DecisionVariable::input;
  const auto policy = static_cast<dmpc::FallbackPolicy>((flags >> 5) % 3);
  const double nan = std::numeric_limits<double>::quiet_NaN();

  MatrixXd Phi(n, n), Gamma(n, m), C(p, n);
  for (Index j = 0; j < n; ++j)
    for (Index i = 0; i < n; ++i) Phi(i, j) = 0.5 * in.coef();
  for (Index j = 0; j < m; ++j)
    for (Index i = 0; i < n; ++i) Gamma(i, j) = in.coef();
  for (Index j = 0; j < n; ++j)
    for (Index i = 0; i < p; ++i) C(i, j) = in.coef();
  // Q = diag + L L' (⪰ 0), R = diag(positive) + small L L' (≻ 0).
  MatrixXd Lq(p, p), Lr(m, m);
  for (Index j = 0; j < p; ++j)
    for (Index i = 0; i < p; ++i) Lq(i, j) = 0.5 * in.coef();
  for (Index j = 0; j < m; ++j)
    for (Index i = 0; i < m; ++i) Lr(i, j) = 0.1 * in.coef();
  MatrixXd Q = Lq * Lq.transpose(), R = Lr * Lr.transpose();
  for (Index i = 0; i < p; ++i) Q(i, i) += double(in.byte() % 4);
  for (Index i = 0; i < m; ++i) R(i, i) += in.positive();
  if (corrupt) {
    switch (corrupt_what) {
      case 0:
        Phi(0, 0) = nan;
        break;
      case 1:
        Gamma(n - 1, 0) = std::numeric_limits<double>::infinity();
        break;
      case 2:
        Q(0, 0) = -1.0 - Q(0, 0);
        break;  // indefinite Q
      case 3:
        R(0, 0) = 0.0;
        if (m > 1) R.row(0).setZero(), R.col(0).setZero();
        break;  // singular R
      case 4:
        if (m > 1)
          R(0, 1) += 1.0;
        else
          R(0, 0) = -R(0, 0);
        break;  // asymmetric / negative
      case 5:
        Q.conservativeResize(p + 1, p + 1);
        Q.row(p).setZero();
        Q.col(p).setZero();
        break;
      default:
        break;  // later cases corrupt limits or horizons below
    }
  }
  const int Np_used = corrupt && corrupt_what == 6 ? 0 : Np;
  const int Nu_used = corrupt && corrupt_what == 7 ? Np + 1 : Nu;

  // Constraint declarations.
  struct Decl {
    int kind;
    bool first, soft;
    VectorXd lo, hi;
    MatrixXd G;
    double l1, l2;
  };
  std::vector<Decl> decls;
  const int ndecl = in.range(0, 5);
  for (int k = 0; k < ndecl; ++k) {
    Decl d;
    d.kind = in.range(0, 7);
    const std::uint8_t o = in.byte();
    d.first = o & 1;
    d.soft = o & 2;
    Index ch = d.kind <= 1 ? m : d.kind <= 2 ? p : n;
    if (d.kind == 4) {  // auxiliary output of 1..2 rows
      d.G = MatrixXd(1 + (o >> 7), n);
      for (Index j = 0; j < n; ++j)
        for (Index i = 0; i < d.G.rows(); ++i) d.G(i, j) = in.coef();
      ch = d.G.rows();
    } else if (d.kind == 5) {  // general linear rows on U
      d.G = MatrixXd(1 + ((o >> 6) & 1), Nu * m);
      for (Index j = 0; j < d.G.cols(); ++j)
        for (Index i = 0; i < d.G.rows(); ++i) d.G(i, j) = in.coef();
      ch = d.G.rows();
    }
    d.lo = detail::limit_vector(in, ch, true);
    d.hi = detail::limit_vector(in, ch, false);
    if (o & 4) d.lo = d.lo.cwiseMin(0.0) + VectorXd::Constant(d.lo.size(), 0.5 * in.coef());
    if ((o & 8) && d.lo.size() == d.hi.size()) d.hi = d.lo;  // equal limits (a point)
    if (d.lo.size() == d.hi.size()) d.hi = d.hi.cwiseMax(d.lo);
    d.l1 = 100.0 * in.positive();
    d.l2 = in.positive();
    decls.push_back(d);
  }
  if (corrupt && corrupt_what == 8 && !decls.empty()) decls[0].lo = decls[0].hi.array() + 1.0;
  if (corrupt && corrupt_what == 9 && !decls.empty()) decls[0].hi(0) = nan;
  if (corrupt && corrupt_what == 10 && !decls.empty())
    decls[0].lo = VectorXd::Zero(decls[0].lo.size() + 1);

  // Build.
  std::unique_ptr<dmpc::Controller<double>> ctrl;
  try {
    const dmpc::DiscreteModel<double> model(Phi, Gamma, C, 0.1);
    dmpc::ConstraintBuilder<double> cb(model, Np_used, Nu_used, decision);
    for (const Decl& d : decls) {
      const dmpc::Horizon hz = d.first ? dmpc::Horizon::first : dmpc::Horizon::all;
      const dmpc::Soft<double> soft{d.l1, d.l2};
      const dmpc::Soft<double>* sp = d.soft ? &soft : nullptr;
      switch (d.kind) {
        case 0:
          cb.input_limits(d.lo, d.hi, hz);
          break;
        case 1:
          cb.input_rate_limits(d.lo, d.hi, hz);
          break;
        case 2:
          cb.output_limits(d.lo, d.hi, hz, sp);
          break;
        case 3:
          cb.state_limits(d.lo, d.hi, hz, sp);
          break;
        case 4:
          cb.auxiliary_limits(d.G, d.lo, d.hi, hz, sp);
          break;
        case 5:
          cb.linear(d.G, d.lo, d.hi);
          break;
        case 6:
          cb.terminal_state();
          break;
        default:
          cb.input_limits(d.lo, d.hi, hz);
          break;
      }
    }
    ctrl.reset(new dmpc::Controller<double>(cb, Q, R));
    ctrl->set_fallback_policy(policy);
  } catch (const std::invalid_argument& e) {
    out.exception = e.what();
    if (out.exception.rfind("dmpc: ", 0) != 0)
      out.failure =
          "construction threw invalid_argument without the 'dmpc: ' prefix: " + out.exception;
    return out;
  } catch (const std::exception& e) {
    out.failure = std::string("construction threw a non-invalid_argument exception: ") + e.what();
    return out;
  } catch (...) {
    out.failure = "construction threw a non-std exception";
    return out;
  }
  out.built = true;
  if (corrupt && (corrupt_what <= 4 || corrupt_what == 6 || corrupt_what == 7)) {
    // The corruptions 0–4, 6, 7 are always invalid: construction must have thrown.
    out.failure = "invalid datum (corruption " + std::to_string(corrupt_what) +
                  ") was accepted at construction";
    return out;
  }

  dmpc::Controller<double>& c = *ctrl;
  const auto& cons = c.constraints();
  const MatrixXd H = c.qp_hessian();
  // A backward-stable solver gets the KKT conditions only to about cond(H)·eps (relative), so
  // the stationarity / complementarity tolerance grows with the condition number of H.
  const Eigen::VectorXd eig =
      Eigen::SelfAdjointEigenSolver<MatrixXd>(H, Eigen::EigenvaluesOnly).eigenvalues();
  const double cond = eig(0) > 0 ? eig(eig.size() - 1) / eig(0) : INFINITY;
  const double kkt_tol = std::max(tol.kkt, 10.0 * cond * 2.220446049250313e-16);
  const bool dep = dependent_rows(cons.A_eq);
  // Every row the builder accepted must be satisfiable by some value: b0 is never NaN or −inf
  // (a limit min = +inf or max = −inf would give the row a'z ≤ −inf, infeasible for every x).
  for (Index i = 0; i < cons.b0.size(); ++i)
    if (std::isnan(cons.b0(i)) || cons.b0(i) == -std::numeric_limits<double>::infinity()) {
      out.failure = "accepted constraints contain a row a'z <= " + fmt(cons.b0(i)) +
                    " (a limit min = +inf or max = -inf), row " + std::to_string(i);
      return out;
    }
  if (in.byte() & 1) {
    VectorXd u0(m);
    for (Index i = 0; i < m; ++i) u0(i) = 0.5 * in.coef();
    c.set_previous_input(u0);
  }
  const int steps = in.range(1, 8);
  VectorXd x(n), r;
  for (int k = 0; k < steps; ++k) {
    for (Index i = 0; i < n; ++i) x(i) = in.maybe_bad();
    r.resize((in.byte() & 1) ? Index(Np) * p : p);
    for (Index i = 0; i < r.size(); ++i) r(i) = in.maybe_bad();
    const VectorXd u_prev = c.previous_input();
    dmpc::QpStatus st = dmpc::QpStatus::not_run;
    try {
      st = c.step(x, r);
    } catch (...) {
      out.failure = "step() threw";
      return out;
    }
    ++out.steps;
    const std::string at = " (step " + std::to_string(k) + ", n=" + std::to_string(n) +
                           " m=" + std::to_string(m) + " p=" + std::to_string(p) +
                           " Np=" + std::to_string(Np) + " Nu=" + std::to_string(Nu) + ")";
    if (!c.input().allFinite() || !c.increment().allFinite() || !c.sequence().allFinite() ||
        !c.slacks().allFinite() || !c.predicted_outputs().allFinite()) {
      out.failure = "non-finite output after status " + std::string(dmpc::to_string(st)) + at;
      return out;
    }
    const bool data_finite = x.allFinite() && r.allFinite();
    // Independent b and b_eq for this step.
    VectorXd b = cons.b0 + cons.B_x * x + cons.B_u * u_prev;
    const VectorXd beq = cons.b_eq0 + cons.B_eq_x * x;
    // Rows beyond Controller::rhs_limit() ((1e-6/eps) times the largest finite |b0|: the
    // limits are lost in the rounding of b) are documented to give invalid_input.
    double lim = 0, bmax = 0;
    for (Eigen::Index i = 0; i < b.size(); ++i) {
      if (!std::isfinite(cons.b0(i))) continue;
      lim = std::max(lim, std::abs(cons.b0(i)));
      bmax = std::max(bmax, std::abs(b(i)));
    }
    const bool b_in_scale =
        lim == 0 || bmax <= 1e-6 / std::numeric_limits<double>::epsilon() * lim * (1 - 1e-12);
    const bool b_ok = !b.hasNaN() && (b.size() == 0 || b.minCoeff() > -INFINITY) &&
                      beq.allFinite() && c.f().allFinite() && b_in_scale;
    if (st == dmpc::QpStatus::optimal) {
      ++out.optimal;
      if (c.used_fallback()) {
        out.failure = "optimal but used_fallback()" + at;
        return out;
      }
      const auto& s = c.solver();
      const auto rel =
          dmpc::kkt_residuals_relative(H, c.f(), cons.A, c.b(), cons.A_eq, beq, s.solution(),
                                       s.multipliers(), s.eq_multipliers());
      const auto ab = dmpc::kkt_residuals(H, c.f(), cons.A, c.b(), cons.A_eq, beq, s.solution(),
                                          s.multipliers(), s.eq_multipliers());
      double scale = 1;
      violation(cons.A, c.b(), cons.A_eq, beq, s.solution(), &scale);
      // Stationarity: relative to the terms (kkt_residuals_relative), or — for ill-conditioned or
      // badly scaled data, where H z and A'μ cancel — the forward-error level
      // 10·cond(H)·eps·‖|H||z| + |f| + |A|'|μ| + |A_eq|'|λ|‖∞.
      const VectorXd terms = H.cwiseAbs() * s.solution().cwiseAbs() + c.f().cwiseAbs() +
                             cons.A.cwiseAbs().transpose() * s.multipliers().cwiseAbs() +
                             cons.A_eq.cwiseAbs().transpose() * s.eq_multipliers().cwiseAbs();
      const double fwd = 10.0 * cond * 2.220446049250313e-16 * terms.maxCoeff();
      const bool stat_ok = rel.stationarity <= kkt_tol || ab.stationarity <= fwd;
      // Rows: the absolute check, or the exact solver's documented per-row relative promise.
      const bool prim_ok =
          ab.primal_infeasibility <= tol.primal * scale ||
          relative_row_violation(c, cons.A, c.b(), cons.A_eq, beq, s.solution()) <= 1.0 + 1e-6;
      if (!prim_ok || !stat_ok || !(rel.dual_infeasibility <= kkt_tol) ||
          !(rel.complementarity <= kkt_tol)) {
        out.H = H, out.A = cons.A, out.A_eq = cons.A_eq, out.f = c.f(), out.b = c.b();
        out.b_eq = beq, out.z = s.solution(), out.mu = s.multipliers();
        out.lambda = s.eq_multipliers();
        out.failure = "optimal but KKT residuals too large: primal " +
                      fmt(ab.primal_infeasibility) + " (scale " + fmt(scale) + "), rel stat " +
                      fmt(rel.stationarity) + ", dual " + fmt(rel.dual_infeasibility) + ", compl " +
                      fmt(rel.complementarity) + ", tolerance " + fmt(kkt_tol) + " (cond(H) " +
                      fmt(cond) + ")" + at;
        return out;
      }
      if (b.size() > 0 && b.allFinite() &&
          (b - c.b()).cwiseAbs().maxCoeff() > 1e-9 * std::max(1.0, b.cwiseAbs().maxCoeff())) {
        out.failure = "b() differs from b0 + B_x x + B_u u[k-1]" + at;
        return out;
      }
      const VectorXd first = c.sequence().head(m);
      const VectorXd expect =
          decision == dmpc::DecisionVariable::increment ? u_prev + first : first;
      if ((c.input() - expect).cwiseAbs().maxCoeff() > 1e-12 * (1 + expect.cwiseAbs().maxCoeff())) {
        out.failure = "applied input is not the first block of the plan" + at;
        return out;
      }
    } else {
      if (!c.used_fallback()) {
        out.failure = std::string("status ") + dmpc::to_string(st) + " without fallback" + at;
        return out;
      }
      // The fallback input must respect the first-step limits (magnitude always; rate where it
      // does not conflict with the magnitude limits).
      for (Index ch = 0; ch < m; ++ch) {
        const double u = c.input()(ch), lo = c.fallback_input_min()(ch),
                     hi = c.fallback_input_max()(ch);
        if (lo <= hi && !(u >= lo && u <= hi)) {
          out.failure =
              "fallback input " + fmt(u) + " outside [" + fmt(lo) + ", " + fmt(hi) + "]" + at;
          return out;
        }
        const double rlo = u_prev(ch) + c.fallback_rate_min()(ch),
                     rhi = u_prev(ch) + c.fallback_rate_max()(ch);
        if (std::isfinite(u_prev(ch)) && lo <= hi && rlo <= rhi &&
            std::max(lo, rlo) <= std::min(hi, rhi) &&
            !(u >= rlo - 1e-12 * (1 + std::abs(rlo)) && u <= rhi + 1e-12 * (1 + std::abs(rhi)))) {
          out.failure = "fallback input " + fmt(u) + " outside the rate window [" + fmt(rlo) +
                        ", " + fmt(rhi) + "]" + at;
          return out;
        }
      }
      if (st == dmpc::QpStatus::infeasible) {
        ++out.infeasible;
        if (!data_finite) {
          out.failure = "infeasible for non-finite x or r (expected invalid_input)" + at;
          return out;
        }
        if (!dep && b.allFinite()) {
          const Phase1 ph = phase1(cons.A, b, cons.A_eq, beq);
          // Only where the solver's absolute primal tolerance (1e-10) is above the rounding
          // level of the data (scale · eps): beyond tol.max_scale it cannot certify anything.
          // A point proves feasibility only if it meets every row well inside the exact
          // solver's own (relative) row tolerance (see relative_row_violation); a QP infeasible
          // by less than the data's own rounding scale may be reported either way.
          const double rel = relative_row_violation(c, cons.A, b, cons.A_eq, beq, ph.z);
          if (ph.scale <= tol.max_scale && ph.violation <= tol.feasible && rel <= 0.1) {
            out.H = H, out.A = cons.A, out.A_eq = cons.A_eq, out.f = c.f(), out.b = b;
            out.b_eq = beq, out.z = ph.z;
            out.failure = "infeasible, but phase 1 found a point violating by " +
                          fmt(ph.violation) + " (scale " + fmt(ph.scale) + ")" + at;
            return out;
          }
        }
      } else if (st == dmpc::QpStatus::invalid_input) {
        ++out.invalid;
        if (data_finite && b_ok) {
          out.failure = "invalid_input although x, r, f and b are fine" + at;
          return out;
        }
      } else if ((st == dmpc::QpStatus::max_iterations || st == dmpc::QpStatus::inaccurate) &&
                 data_finite && b_ok &&
                 (std::max(data_scale(cons.A, b, cons.A_eq, beq), c.f().cwiseAbs().maxCoeff()) >
                      tol.max_scale ||
                  cond > 1e12)) {
        // Known limitations (docs/reliability.md): on data spanning many orders of magnitude
        // (beyond what the absolute 1e-10 tolerance can resolve) the active-set method may
        // cycle to its budget, and at cond(H) > 1e12 the factorization may not hold the active
        // rows to the tolerance even from a cold start; the status says so and the fallback is
        // applied (checked above).
        ++out.other;
      } else {
        ++out.other;
        out.H = H, out.A = cons.A, out.A_eq = cons.A_eq, out.f = c.f(), out.b = b;
        out.b_eq = beq;
        out.failure = std::string("unexpected status ") + dmpc::to_string(st) + at;
        return out;
      }
    }
  }
  return out;
}

}  // namespace dmpc_fuzz

#ifndef DMPC_FUZZ_NO_ENTRY
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // DMPC_FUZZ_ALLOW="text1|text2" (optional): failures whose explanation contains one of the
  // texts are printed once and not treated as findings, so a run can look past known, reported
  // findings. CI does not set it.
  static const char* allow = std::getenv("DMPC_FUZZ_ALLOW");
  const dmpc_fuzz::Outcome o = dmpc_fuzz::run_one(data, size);
  if (!o.failure.empty() && allow && *allow) {
    const std::string list(allow);
    for (std::size_t b = 0; b <= list.size();) {
      std::size_t e = list.find('|', b);
      if (e == std::string::npos) e = list.size();
      const std::string part = list.substr(b, e - b);
      if (!part.empty() && o.failure.find(part) != std::string::npos) {
        std::fprintf(stderr, "dmpc fuzz: allowed (DMPC_FUZZ_ALLOW): %s\n", o.failure.c_str());
        return 0;
      }
      b = e + 1;
    }
  }
  if (!o.failure.empty()) {
    std::fprintf(stderr, "dmpc fuzz invariant violated: %s\n", o.failure.c_str());
    std::abort();
  }
  return 0;
}
#endif
