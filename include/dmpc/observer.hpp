#pragma once
/// \file
/// \brief Luenberger observers for MPC when the plant state is not measured (Figure 4):
/// the gain L = place(A', C', poles)' (Example 4), a continuous observer stepped over the
/// sampling interval (the seed's loop) and a discrete one-step-prediction observer.
///
/// The seed's Example 4 compensator, with the robot linearised about (z_e, u_e), reads
/// \code
///   poles_ob = [-7+i -7-i -7.5+i -7.5-i];  L = place(A', C', poles_ob)';
///   ye = C*x;                                  % before the loop
///   loop:  x = plant(x, u, h);  y = C*x;
///          zdot = (A - L*C)*z + B*(u - ue) + L*(y - ye);  z_new = z + zdot*h;
///          za = [z_new - z; y];  z = z_new;     % augmented state for W, Z of eq. (9)
///          Δu = MPC(za);  u = u + Δu;
/// \endcode
/// With dmpc the same loop is
/// \code
///   auto obs = dmpc::LuenbergerObserver<double, 4, 2, 2>::from_poles(A, B, C, poles_ob, h);
///   obs.set_offsets(ue, ye);
///   loop:  y = ...;  obs.update(u, y);          // z_new from z, u (held) and the new y
///          xa << obs.increment(), y;            // x_a = [z_new - z; y]
///          u += mpc_step(xa);
/// \endcode

#include <Eigen/Core>
#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/place.hpp"
#include "dmpc/simulation.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// \brief Observer gain L (n x p) with eig(A - L C) = poles, by duality L = place(A', C', poles)'
/// (Example 4). A n x n, C p x n; poles as for place(). Throws std::invalid_argument naming the
/// argument and the fault; an unobservable mode must be among the poles, and each pole may be
/// requested at most rank(C) times (among the poles of the observable part).
template <typename DA, typename DC, typename DP>
Eigen::Matrix<typename DA::Scalar, DA::RowsAtCompileTime, DC::RowsAtCompileTime> observer_gain(
    const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DC>& C,
    const Eigen::MatrixBase<DP>& poles, const PlaceOptions& options = PlaceOptions()) {
  using Scalar = typename DA::Scalar;
  static_assert(!Eigen::NumTraits<Scalar>::IsComplex, "observer_gain: A must be real");
  static_assert(std::is_same<Scalar, typename DC::Scalar>::value,
                "observer_gain: A and C: same Scalar");
  const std::string thing = "observer_gain";
  detail::check_square(A, thing + ": A");
  detail::require(A.rows() >= 1, thing + ": A: must have at least one state");
  detail::require(C.cols() == A.rows(),
                  detail::cat(thing, ": C: wrong number of columns: expected ", A.rows(),
                              " (rows of A), got ", C.cols()));
  detail::require(C.rows() >= 1, thing + ": C: must have at least one output row");
  detail::check_finite(A, thing + ": A");
  detail::check_finite(C, thing + ": C");
  const VectorX<std::complex<Scalar>> p = detail::complex_poles<Scalar>(poles, A.rows(), thing);
  detail::PlaceNames names;
  names.thing = thing;
  names.pair = "(A, C)";
  names.mode = "unobservable";
  names.rank = "rank(C)";
  names.part = "observable";
  const MatrixX<Scalar> At = A.transpose(), Ct = C.transpose();
  return detail::place_in_double<Scalar>(At, Ct, p, options, names).K.transpose();
}

/// observer_gain() with the poles as a list, e.g. `observer_gain(A, C, {{-7, 1}, {-7, -1}, ...})`.
template <typename DA, typename DC>
Eigen::Matrix<typename DA::Scalar, DA::RowsAtCompileTime, DC::RowsAtCompileTime> observer_gain(
    const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DC>& C,
    const std::vector<std::complex<typename DA::Scalar>>& poles,
    const PlaceOptions& options = PlaceOptions()) {
  const VectorX<std::complex<typename DA::Scalar>> p =
      Eigen::Map<const VectorX<std::complex<typename DA::Scalar>>>(poles.data(),
                                                                   Index(poles.size()));
  return observer_gain(A, C, p, options);
}

/// \brief True if (A, C) is observable, i.e. (A', C') is controllable.
template <typename DA, typename DC>
bool is_observable(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DC>& C) {
  detail::require(C.cols() == A.rows(),
                  detail::cat("is_observable: C: wrong number of columns: expected ", A.rows(),
                              " (rows of A), got ", C.cols()));
  return is_controllable(A.transpose(), C.transpose());
}

/// Outcome of one observer update (never an exception at step time).
enum class ObserverStatus {
  ok,                ///< estimate advanced
  size_mismatch,     ///< u or y has the wrong size; estimate unchanged
  non_finite_input,  ///< u or y contains NaN/Inf; estimate unchanged
};

namespace detail {

/// State, gain, offsets and workspaces shared by the continuous and the discrete observer.
/// `G` is B (continuous) or Γ (discrete); `E` is A - L C or Φ - L C.
template <typename Scalar, int N, int M, int P>
class ObserverCore {
 public:
  using StateVector = Eigen::Matrix<Scalar, N, 1>;   ///< z, n
  using InputVector = Eigen::Matrix<Scalar, M, 1>;   ///< u, m
  using OutputVector = Eigen::Matrix<Scalar, P, 1>;  ///< y, p
  using StateMatrix = Eigen::Matrix<Scalar, N, N>;   ///< A or Φ, n x n
  using InputMatrix = Eigen::Matrix<Scalar, N, M>;   ///< B or Γ, n x m
  using OutputMatrix = Eigen::Matrix<Scalar, P, N>;  ///< C, p x n
  using GainMatrix = Eigen::Matrix<Scalar, N, P>;    ///< L, n x p
  using EigenvalueVector = Eigen::Matrix<std::complex<Scalar>, N, 1>;

  /// Current estimate z (after the last update).
  const StateVector& estimate() const { return z_; }
  /// Estimate before the last update (equals estimate() after construction or reset()).
  const StateVector& previous_estimate() const { return zprev_; }
  /// z_new - z of the last update: the Δx part of the seed's x_a = [z_new - z; y] (Figure 4).
  auto increment() const { return z_ - zprev_; }
  /// Observer gain L, n x p.
  const GainMatrix& gain() const { return L_; }
  /// Estimation-error matrix A - L C (continuous) or Φ - L C (discrete), n x n.
  const StateMatrix& error_matrix() const { return E_; }
  /// Eigenvalues of error_matrix() (computed at construction).
  const EigenvalueVector& eigenvalues() const { return eig_; }
  const InputVector& input_offset() const { return ue_; }    ///< u_e
  const OutputVector& output_offset() const { return ye_; }  ///< y_e
  Index states() const { return z_.size(); }                 ///< n
  Index inputs() const { return ue_.size(); }                ///< m
  Index outputs() const { return ye_.size(); }               ///< p

  /// Sets the operating-point offsets u_e (m) and y_e (p) of the observer's inputs (default 0).
  /// Set-up call: throws std::invalid_argument on a wrong size or a non-finite entry.
  template <typename DU, typename DY>
  void set_offsets(const Eigen::MatrixBase<DU>& u_e, const Eigen::MatrixBase<DY>& y_e) {
    check_vector(u_e, ue_.size(), "u_e");
    check_vector(y_e, ye_.size(), "y_e");
    ue_ = u_e;
    ye_ = y_e;
  }

  /// Restarts the estimate at z0 (n); previous_estimate() = z0 too. Set-up call, may throw.
  template <typename DZ>
  void reset(const Eigen::MatrixBase<DZ>& z0) {
    check_vector(z0, z_.size(), "z0");
    z_ = z0;
    zprev_ = z_;
  }

 protected:
  template <typename DA, typename DB, typename DC, typename DL>
  ObserverCore(const std::string& thing, const char* a_name, const char* b_name,
               const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B,
               const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DL>& L)
      : thing_(thing) {
    const std::string an = thing + ": " + a_name, bn = thing + ": " + b_name;
    check_square(A, an);
    const Index n = A.rows();
    require(n >= 1, an + ": must have at least one state");
    require(B.rows() == n && B.cols() >= 1,
            cat(bn, ": wrong size: expected ", n, "xm with m >= 1 (rows of ", a_name, "), got ",
                B.rows(), "x", B.cols()));
    require(C.cols() == n && C.rows() >= 1, cat(thing, ": C: wrong size: expected px", n,
                                                " with p >= 1, got ", C.rows(), "x", C.cols()));
    const Index m = B.cols(), p = C.rows();
    check_size(L, n, p, thing + ": L");
    require(N == Eigen::Dynamic || N == n,
            cat(an, ": ", n, " states but the observer type has ", N));
    require(M == Eigen::Dynamic || M == m,
            cat(bn, ": ", m, " inputs but the observer type has ", M));
    require(P == Eigen::Dynamic || P == p,
            cat(thing, ": C: ", p, " outputs but the observer type has ", P));
    check_finite(A, an);
    check_finite(B, bn);
    check_finite(C, thing + ": C");
    check_finite(L, thing + ": L");
    L_ = L;
    G_ = B;
    E_ = A;
    E_.noalias() -= L_ * C;
    eig_ = detail::general_eigenvalues<Scalar>(detail::dynamic_copy(E_));
    z_.setZero(n);
    zprev_.setZero(n);
    ue_.setZero(m);
    ye_.setZero(p);
    du_.setZero(m);
    dy_.setZero(p);
  }

  /// Step-time validation and offsets: du = u - u_e, dy = y - y_e (no allocation).
  template <typename DU, typename DY>
  ObserverStatus load(const Eigen::MatrixBase<DU>& u, const Eigen::MatrixBase<DY>& y) {
    if (u.rows() != ue_.size() || u.cols() != 1 || y.rows() != ye_.size() || y.cols() != 1)
      return ObserverStatus::size_mismatch;
    if (!detail::all_finite(u) || !detail::all_finite(y)) return ObserverStatus::non_finite_input;
    du_ = u - ue_;
    dy_ = y - ye_;
    return ObserverStatus::ok;
  }

  template <typename D>
  void check_vector(const Eigen::MatrixBase<D>& v, Index size, const char* name) const {
    require(v.cols() == 1 && v.rows() == size, cat(thing_, ": ", name, ": wrong size: expected ",
                                                   size, "x1, got ", v.rows(), "x", v.cols()));
    check_finite(v, thing_ + ": " + name);
  }

  std::string thing_;
  GainMatrix L_;
  InputMatrix G_;
  StateMatrix E_;
  EigenvalueVector eig_;
  StateVector z_, zprev_;
  InputVector ue_, du_;
  OutputVector ye_, dy_;
};

}  // namespace detail

/// \brief Continuous Luenberger observer z' = (A - L C) z + B (u - u_e) + L (y - y_e), stepped
/// over the sampling interval h with u and y held (the seed's Example 4 loop, Figure 4).
///
/// Forward Euler with one sub-step reproduces the seed exactly (z_new = z + h zdot); RK4 and
/// sub-steps integrate the same ODE more accurately. update() never allocates (fixed or dynamic
/// sizes) and never throws.
/// \tparam Scalar float or double; \tparam N states n; \tparam M inputs m; \tparam P outputs p
/// (each fixed or Eigen::Dynamic).
template <typename Scalar = double, int N = Dynamic, int M = Dynamic, int P = Dynamic>
class LuenbergerObserver : public detail::ObserverCore<Scalar, N, M, P> {
  using Core = detail::ObserverCore<Scalar, N, M, P>;

 public:
  using typename Core::StateVector;

  /// \param A n x n, \param B n x m, \param C p x n (the continuous linearisation),
  /// \param L n x p gain (e.g. observer_gain(A, C, poles)), \param h sampling interval > 0 [s],
  /// \param method Euler (seed) or RK4, \param substeps equal sub-steps per update (>= 1).
  /// Estimate starts at 0; offsets u_e, y_e are 0 until set_offsets(). Throws on bad arguments.
  template <typename DA, typename DB, typename DC, typename DL>
  LuenbergerObserver(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B,
                     const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DL>& L, Scalar h,
                     Integration method = Integration::euler, int substeps = 1)
      : Core("LuenbergerObserver", "A", "B", A, B, C, L),
        h_(h),
        integrator_(A.rows(), method, substeps),
        drive_(A.rows()) {
    detail::require(std::isfinite(double(h)) && h > Scalar(0),
                    detail::cat("LuenbergerObserver: h: must be finite and > 0, got ", h));
  }

  /// Designs L = observer_gain(A, C, poles) (Example 4: poles −7 ± i, −7.5 ± i) and builds the
  /// observer; other arguments as the constructor.
  template <typename DA, typename DB, typename DC, typename DP>
  static LuenbergerObserver from_poles(const Eigen::MatrixBase<DA>& A,
                                       const Eigen::MatrixBase<DB>& B,
                                       const Eigen::MatrixBase<DC>& C,
                                       const Eigen::MatrixBase<DP>& poles, Scalar h,
                                       Integration method = Integration::euler, int substeps = 1) {
    return LuenbergerObserver(A, B, C, observer_gain(A, C, poles), h, method, substeps);
  }

  /// Advances z over one interval h with u (m) and y (p) held: z' = (A - LC) z + B (u - u_e)
  /// + L (y - y_e). As in the seed, y is the output measured at the end of the interval and u
  /// the input applied during it. On a bad size or non-finite input the estimate is unchanged.
  template <typename DU, typename DY>
  ObserverStatus update(const Eigen::MatrixBase<DU>& u, const Eigen::MatrixBase<DY>& y) {
    const ObserverStatus status = this->load(u, y);
    if (status != ObserverStatus::ok) return status;
    drive_.noalias() = this->G_ * this->du_;
    drive_.noalias() += this->L_ * this->dy_;
    this->zprev_ = this->z_;
    integrator_.step(
        [this](const StateVector& z, StateVector& zdot) {
          zdot.noalias() = this->E_ * z;
          zdot += drive_;
        },
        this->z_, h_);
    return ObserverStatus::ok;
  }

  Scalar sample_time() const { return h_; }                         ///< h [s]
  Integration method() const { return integrator_.method(); }       ///< Euler or RK4
  int substeps() const { return integrator_.substeps(); }           ///< sub-steps per update
  const typename Core::InputMatrix& B() const { return this->G_; }  ///< B, n x m

 private:
  Scalar h_;
  OdeIntegrator<Scalar, N> integrator_;
  StateVector drive_;  // B (u - u_e) + L (y - y_e), constant over the interval
};

/// \brief Discrete (one-step-prediction) Luenberger observer for x[k+1] = Φ x[k] + Γ u[k],
/// y[k] = C x[k] (eqs. (1)–(2)): ẑ[k+1] = Φ ẑ[k] + Γ (u[k] - u_e) + L (y[k] - y_e - C ẑ[k]),
/// so the error e = x - ẑ obeys e[k+1] = (Φ - L C) e[k]; design L = observer_gain(Φ, C, poles)
/// with |poles| < 1. update() never allocates and never throws.
/// \tparam Scalar float or double; \tparam N, M, P sizes n, m, p (fixed or Eigen::Dynamic).
template <typename Scalar = double, int N = Dynamic, int M = Dynamic, int P = Dynamic>
class DiscreteLuenbergerObserver : public detail::ObserverCore<Scalar, N, M, P> {
  using Core = detail::ObserverCore<Scalar, N, M, P>;

 public:
  /// \param Phi n x n, \param Gamma n x m, \param C p x n, \param L n x p. Estimate starts at 0,
  /// offsets at 0. Throws std::invalid_argument on bad arguments.
  template <typename DA, typename DB, typename DC, typename DL>
  DiscreteLuenbergerObserver(const Eigen::MatrixBase<DA>& Phi, const Eigen::MatrixBase<DB>& Gamma,
                             const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DL>& L)
      : Core("DiscreteLuenbergerObserver", "Phi", "Gamma", Phi, Gamma, C, L), next_(Phi.rows()) {}

  /// Designs L = observer_gain(Phi, C, poles) and builds the observer.
  template <typename DA, typename DB, typename DC, typename DP>
  static DiscreteLuenbergerObserver from_poles(const Eigen::MatrixBase<DA>& Phi,
                                               const Eigen::MatrixBase<DB>& Gamma,
                                               const Eigen::MatrixBase<DC>& C,
                                               const Eigen::MatrixBase<DP>& poles) {
    return DiscreteLuenbergerObserver(Phi, Gamma, C, observer_gain(Phi, C, poles));
  }

  /// ẑ ← (Φ - L C) ẑ + Γ (u - u_e) + L (y - y_e) with u = u[k] (m), y = y[k] (p).
  /// On a bad size or non-finite input the estimate is unchanged.
  template <typename DU, typename DY>
  ObserverStatus update(const Eigen::MatrixBase<DU>& u, const Eigen::MatrixBase<DY>& y) {
    const ObserverStatus status = this->load(u, y);
    if (status != ObserverStatus::ok) return status;
    next_.noalias() = this->E_ * this->z_;
    next_.noalias() += this->G_ * this->du_;
    next_.noalias() += this->L_ * this->dy_;
    this->zprev_ = this->z_;
    this->z_ = next_;
    return ObserverStatus::ok;
  }

  const typename Core::InputMatrix& Gamma() const { return this->G_; }  ///< Γ, n x m

 private:
  typename Core::StateVector next_;
};

}  // namespace dmpc
