#pragma once
/// \file
/// \brief Offset-free tracking MPC for real plants: measured output in, applied input out.
/// An operating point, an unmeasured-disturbance model, a state estimator (Kalman by default),
/// measured disturbances, the steady-state target calculation and weights on output error,
/// input deviation and input rate, on top of the textbook layer: one Controller (prediction
/// W, Z of eq. (9), stacked constraints of eqs. (13)–(23), the QP solver) on an augmented model.
///
/// The design in equations (docs/theory.md, "Tracking MPC for real plants"):
/// - plant model about the operating point (x_op, u_op, y_op, d_op, f_op):
///   x[k+1] = x_op + f_op + Φ (x − x_op) + Γ (u − u_op) + B_v (v − d_op) + B_d d,
///   y[k]   = y_op + C (x − x_op) + C_d d, with d the unmeasured disturbance (d[k+1] = d[k]) and
///   v the measured disturbance;
/// - the estimator runs on the augmented state [x; d] (physical units);
/// - the target (x_s, u_s) solves x_s = Φ x_s + Γ u_s + B_v v + B_d d̂ + c_x, C x_s + C_d d̂ + c_y
///   = r within the input limits (closest reachable steady state if r is not reachable);
/// - the controller minimises Σ_j ‖y − r‖²_Q + ‖u − u_s‖²_{R_u} + ‖Δu‖²_{R_Δu} (+ a terminal
///   cost) subject to the limits, all in physical units.

#include <Eigen/Core>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <typeinfo>
#include <vector>

#include "dmpc/constraints.hpp"
#include "dmpc/controller.hpp"
#include "dmpc/delay_states.hpp"
#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/estimation.hpp"
#include "dmpc/model.hpp"
#include "dmpc/qp/qp.hpp"
#include "dmpc/riccati.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// The unmeasured-disturbance model that makes the tracking offset-free.
enum class DisturbanceModel {
  output,  ///< an integrating disturbance on each measured output: B_d = 0, C_d = I (default)
  input,   ///< an integrating disturbance on each input: B_d = Γ, C_d = 0
  custom,  ///< user-given B_d, C_d (TrackingDesign::disturbance_model)
  none     ///< no disturbance states: offset-free only for a perfect model
};

/// The state estimator a TrackingMpc uses.
enum class EstimatorKind {
  steady_kalman,   ///< steady-state Kalman filter (default)
  kalman,          ///< time-varying Kalman filter (covariance updated each step)
  luenberger,      ///< pole-placement estimator on the augmented model
  state_measured,  ///< the plant state is measured: step() takes x
  custom           ///< a user-supplied StateEstimator
};

/// How the last steady-state target was obtained.
enum class TargetStatus {
  reachable,    ///< C x_s + C_d d̂ + c_y = r exactly, u_s within the input limits
  unreachable,  ///< r is not reachable within the limits: the closest steady state (least
                ///< squares in the output weight Q) is tracked instead
  failed        ///< no target could be computed (e.g. non-finite data): the previous is kept
};

/// Lower-case name of a target status, for logs.
inline const char* to_string(TargetStatus s) {
  switch (s) {
    case TargetStatus::reachable:
      return "reachable";
    case TargetStatus::unreachable:
      return "unreachable";
    case TargetStatus::failed:
      return "failed";
  }
  return "unknown";
}

/// \brief Everything a TrackingMpc is built from, in physical units: model, horizons,
/// operating point, weights, limits, disturbance model, estimator and measured disturbances.
///
/// \code
/// dmpc::TrackingDesign<double> d(model, 20, 5);        // DiscreteModel, Np, Nu
/// d.weights(Qy, Ru, Rdu);                               // output, input, input-rate weights
/// auto u_lim = d.input_limits(-0.3, 0.5);               // a handle for update_limits
/// d.output_limits(-1.0, 1.5, dmpc::Horizon::all, dmpc::Soft<double>{1e3, 1e2});
/// dmpc::TrackingMpc<double> mpc(d);                     // Kalman + output disturbances
/// loop: mpc.step(y_measured, r);  apply(mpc.input());
/// \endcode
/// Defaults: Q_y = I, R_u = 0, R_Δu = 0.1 I (MATLAB MPC Toolbox's OV, MV and MVRate weights);
/// an integrating output disturbance per output; a steady-state Kalman filter with unit process
/// noise (G = I, W diagonal) on every augmented state except the plant's shift registers — the
/// delay lines x_i⁺ = x_l or x_i⁺ = u_j of a model with dead time (shift_register_states()),
/// which are exact and get 0 — and unit measurement noise (V = I), as ModelPredictiveControl.jl's
/// defaults but for the delay states (MATLAB's default filter draws its white noise through the
/// disturbance and noise models' inputs, not on each plant state, so the delay states its
/// absorbDelay adds carry none of their own either). TrackingMpc::process_noise() returns the W
/// in use. Without delay states W = I, as before. No scale factors: scale_factors(s_u, s_y)
/// (MATLAB's MV/OV ScaleFactor) poses the inner QP in ũ = u / s_u with output-limit rows in
/// y / s_y for a badly scaled plant, while everything given and read stays in engineering units.
template <typename Scalar = double>
class TrackingDesign {
 public:
  using Matrix = MatrixX<Scalar>;  ///< dynamic-size matrix
  using Vector = VectorX<Scalar>;  ///< dynamic-size vector
  using L = Limit<Scalar>;         ///< limit argument (scalar, per channel, per step)

  /// From a discrete model (any fixed or dynamic sizes) with horizons Np ≥ Nu ≥ 1.
  template <int N, int M, int P>
  TrackingDesign(const DiscreteModel<Scalar, N, M, P>& model, Index Np, Index Nu)
      : Phi_(detail::dynamic_copy(model.Phi())),
        Gamma_(detail::dynamic_copy(model.Gamma())),
        C_(detail::dynamic_copy(model.C())),
        h_(model.sample_time()),
        Np_(Np),
        Nu_(Nu) {
    detail::check_horizons(Np, Nu);
    const Index n = states(), m = inputs(), p = outputs();
    x_op_ = Vector::Zero(n);
    u_op_ = Vector::Zero(m);
    y_op_ = Vector::Zero(p);
    f_op_ = Vector::Zero(n);
    Qy_ = Matrix::Identity(p, p);
    Ru_ = Matrix::Zero(m, m);
    Rdu_ = Scalar(0.1) * Matrix::Identity(m, m);
    Bv_ = Matrix::Zero(n, 0);
    d_op_ = Vector::Zero(0);
  }

  /// From a continuous model x' = A x + B u, y = C x discretised by c2d with sampling time h.
  template <typename DA, typename DB, typename DC>
  static TrackingDesign continuous(const Eigen::MatrixBase<DA>& A, const Eigen::MatrixBase<DB>& B,
                                   const Eigen::MatrixBase<DC>& C, Scalar h, Index Np, Index Nu) {
    const auto d = c2d(detail::dynamic_copy(A), detail::dynamic_copy(B), h);
    return TrackingDesign(DiscreteModel<Scalar>(d.Phi, d.Gamma, detail::dynamic_copy(C), h), Np,
                          Nu);
  }

  /// \brief The operating point the model was linearised at: x_op (n), u_op (m), y_op (p) and,
  /// for a linearisation away from equilibrium, the residual f_op = f(x_op, u_op) − x_op (n; the
  /// discrete model's drift there, 0 at an equilibrium). Default: all zero.
  template <typename DX, typename DU, typename DY>
  TrackingDesign& operating_point(const Eigen::MatrixBase<DX>& x_op,
                                  const Eigen::MatrixBase<DU>& u_op,
                                  const Eigen::MatrixBase<DY>& y_op) {
    set_vector(x_op_, x_op, states(), "operating_point: x_op");
    set_vector(u_op_, u_op, inputs(), "operating_point: u_op");
    set_vector(y_op_, y_op, outputs(), "operating_point: y_op");
    return *this;
  }
  /// The operating point with its residual f_op (n).
  template <typename DX, typename DU, typename DY, typename DF>
  TrackingDesign& operating_point(const Eigen::MatrixBase<DX>& x_op,
                                  const Eigen::MatrixBase<DU>& u_op,
                                  const Eigen::MatrixBase<DY>& y_op,
                                  const Eigen::MatrixBase<DF>& f_op) {
    operating_point(x_op, u_op, y_op);
    set_vector(f_op_, f_op, states(), "operating_point: f_op");
    return *this;
  }

  /// \brief Weights: Q_y on the output error y − r (p x p, ⪰ 0), R_u on the input's deviation
  /// from its steady-state target u − u_s (m x m, ⪰ 0), R_Δu on the input rate Δu (m x m, ⪰ 0).
  /// Any may be zero as long as the QP stays strictly convex (checked when the TrackingMpc is
  /// built). A vector argument is taken as the diagonal.
  template <typename DQ, typename DR, typename DD>
  TrackingDesign& weights(const Eigen::MatrixBase<DQ>& Qy, const Eigen::MatrixBase<DR>& Ru,
                          const Eigen::MatrixBase<DD>& Rdu) {
    Qy_ = weight(detail::dynamic_copy(Qy), outputs(), "weights: Q_y");
    Ru_ = weight(detail::dynamic_copy(Ru), inputs(), "weights: R_u");
    Rdu_ = weight(detail::dynamic_copy(Rdu), inputs(), "weights: R_du");
    return *this;
  }

  /// \brief Hard (or, with `soft`, slack-relaxed) limits on the applied input u, physical
  /// units. Each limit declaration returns a handle for TrackingMpc::update_limits.
  ///
  /// Soft limits: one slack ε ≥ 0 per declaration relaxes all of its channels, sides and steps
  /// (cost l1 ε + ½ l2 ε²). For the soft limit to hold whenever the hard one could, l1 must
  /// exceed the sum of the multipliers the hard version would have (an exact penalty): scale it
  /// to the cost of violating by one unit, e.g. l1 ≈ 10–1000 × the output weight times the
  /// typical error, and keep l2 small (it only keeps the QP strictly convex); `Soft{}` (l1 = 0,
  /// l2 = 1) is a weak quadratic penalty that lets the limit be violated whenever that lowers
  /// the tracking cost. Separate declarations give separate slacks.
  ///
  /// The steady-state target respects the hard input limits only: output and state limits act
  /// on the predicted transient, so a reference whose steady state violates them is reported
  /// `reachable` and the MPC holds the limit instead (with a steady offset).
  LimitHandle input_limits(const L& lo, const L& hi, Horizon steps = Horizon::all,
                           const Soft<Scalar>* soft = nullptr) {
    return declare(Kind::input, lo, hi, steps, soft);
  }
  /// Limits on the input rate Δu[k] = u[k] − u[k−1].
  LimitHandle rate_limits(const L& lo, const L& hi, Horizon steps = Horizon::all,
                          const Soft<Scalar>* soft = nullptr) {
    return declare(Kind::rate, lo, hi, steps, soft);
  }
  /// Limits on the predicted outputs y (physical units, disturbance estimate included).
  LimitHandle output_limits(const L& lo, const L& hi, Horizon steps = Horizon::all,
                            const Soft<Scalar>* soft = nullptr) {
    return declare(Kind::output, lo, hi, steps, soft);
  }
  /// Limits on the predicted plant states x (physical units).
  LimitHandle state_limits(const L& lo, const L& hi, Horizon steps = Horizon::all,
                           const Soft<Scalar>* soft = nullptr) {
    return declare(Kind::state, lo, hi, steps, soft);
  }

  /// Selects a built-in disturbance model (output: default; input; none).
  TrackingDesign& disturbance_model(DisturbanceModel kind) {
    detail::require(kind != DisturbanceModel::custom,
                    "TrackingDesign: disturbance_model: give B_d and C_d for a custom model");
    dist_ = kind;
    dist_default_ = false;
    return *this;
  }
  /// A custom disturbance model: x⁺ = … + B_d d, y = … + C_d d, d⁺ = d (B_d n x n_d, C_d p x n_d).
  template <typename DB, typename DC>
  TrackingDesign& disturbance_model(const Eigen::MatrixBase<DB>& Bd,
                                    const Eigen::MatrixBase<DC>& Cd) {
    detail::require(Bd.cols() == Cd.cols() && Bd.cols() >= 1,
                    detail::cat("TrackingDesign: disturbance_model: B_d and C_d need the same ",
                                "number (>= 1) of columns (disturbance states), got ", Bd.cols(),
                                " and ", Cd.cols()));
    detail::check_size(Bd, states(), Bd.cols(), "TrackingDesign: disturbance_model: B_d");
    detail::check_size(Cd, outputs(), Cd.cols(), "TrackingDesign: disturbance_model: C_d");
    detail::check_finite(Bd, "TrackingDesign: disturbance_model: B_d");
    detail::check_finite(Cd, "TrackingDesign: disturbance_model: C_d");
    dist_ = DisturbanceModel::custom;
    dist_default_ = false;
    Bd_custom_ = Bd;
    Cd_custom_ = Cd;
    return *this;
  }

  /// \brief Measured disturbances v (n_v): x⁺ = … + B_v (v − d_op). With `preview`, step()
  /// takes v over the horizon (Np·n_v, v[k], …, v[k+Np−1]); otherwise v is held constant.
  template <typename DB>
  TrackingDesign& measured_disturbances(const Eigen::MatrixBase<DB>& Bv, bool preview = false) {
    detail::check_size(Bv, states(), Bv.cols(), "TrackingDesign: measured_disturbances: B_v");
    detail::require(Bv.cols() >= 1,
                    "TrackingDesign: measured_disturbances: B_v: needs at least one column");
    detail::check_finite(Bv, "TrackingDesign: measured_disturbances: B_v");
    Bv_ = Bv;
    preview_ = preview;
    d_op_ = Vector::Zero(Bv.cols());
    return *this;
  }
  /// The measured disturbance's operating point d_op (n_v; default 0).
  template <typename DD>
  TrackingDesign& disturbance_operating_point(const Eigen::MatrixBase<DD>& d_op) {
    set_vector(d_op_, d_op, Bv_.cols(), "disturbance_operating_point: d_op");
    return *this;
  }

  /// \brief Steady-state Kalman filter (default) with process-noise covariance W on the
  /// augmented state [x; d] (n + n_d square, ⪰ 0, entering directly: G = I), measurement-noise
  /// covariance V (p x p, ≻ 0) and optional cross-covariance N ((n + n_d) x p). Without this
  /// call W is the default of the class comment (I but 0 on shift-register states).
  template <typename DW, typename DV>
  TrackingDesign& kalman(const Eigen::MatrixBase<DW>& W, const Eigen::MatrixBase<DV>& V) {
    est_ = EstimatorKind::steady_kalman;
    W_ = detail::dynamic_copy(W);
    V_ = detail::dynamic_copy(V);
    N_ = Matrix();
    return *this;
  }
  /// kalman() with the cross-covariance N.
  template <typename DW, typename DV, typename DN>
  TrackingDesign& kalman(const Eigen::MatrixBase<DW>& W, const Eigen::MatrixBase<DV>& V,
                         const Eigen::MatrixBase<DN>& N) {
    kalman(W, V);
    N_ = detail::dynamic_copy(N);
    return *this;
  }
  /// Time-varying Kalman filter with initial covariance P0 (n + n_d square); W, V as kalman().
  template <typename DW, typename DV, typename DP>
  TrackingDesign& time_varying_kalman(const Eigen::MatrixBase<DW>& W,
                                      const Eigen::MatrixBase<DV>& V,
                                      const Eigen::MatrixBase<DP>& P0) {
    kalman(W, V);
    est_ = EstimatorKind::kalman;
    // The filter is made by a factory instantiated here, so that only a translation unit that
    // asks for it compiles it (as for luenberger()).
    factory_ = [P0 = detail::dynamic_copy(P0)](const Matrix& Phi, const Matrix& Gamma,
                                               const Matrix& C, const Matrix& G, const Matrix& Wk,
                                               const Matrix& Vk) {
      return std::unique_ptr<StateEstimator<Scalar>>(
          new KalmanFilter<Scalar>(Phi, Gamma, C, G, Wk, Vk, P0));
    };
    return *this;
  }
  /// Luenberger estimator on the augmented model with the given poles (n + n_d of them; the
  /// current form of LuenbergerEstimator::from_poles). Pole placement is compiled only in a
  /// translation unit that calls this.
  template <typename DP>
  TrackingDesign& luenberger(const Eigen::MatrixBase<DP>& poles) {
    est_ = EstimatorKind::luenberger;
    factory_ = [poles = Eigen::Matrix<std::complex<Scalar>, Dynamic, 1>(
                    poles.template cast<std::complex<Scalar>>())](
                   const Matrix& Phi, const Matrix& Gamma, const Matrix& C, const Matrix&,
                   const Matrix&, const Matrix&) {
      return std::unique_ptr<StateEstimator<Scalar>>(new LuenbergerEstimator<Scalar>(
          LuenbergerEstimator<Scalar>::from_poles(Phi, Gamma, C, poles)));
    };
    return *this;
  }
  /// The plant state is measured: step() (or step_state()) takes x instead of y. The default
  /// disturbance model becomes an input disturbance (an output disturbance is not observable
  /// from x); with DisturbanceModel::none no estimator runs at all.
  TrackingDesign& state_measured() {
    est_ = EstimatorKind::state_measured;
    return *this;
  }
  /// A user-supplied estimator on the augmented model (see TrackingMpc::estimator_model()).
  TrackingDesign& estimator(const StateEstimator<Scalar>& e) {
    est_ = EstimatorKind::custom;
    custom_.reset(e.clone().release());
    return *this;
  }

  /// \brief Scale factors per input s_u (m entries) and per output s_y (p entries), finite and
  /// > 0 (MATLAB's `MV(j).ScaleFactor`, `OV(i).ScaleFactor`; typically each variable's span):
  /// the inner QP is posed in ũ = u / s_u — H's, A's and f's columns scaled by s_u — with the
  /// rows of input and rate limits divided by their channel's s_u and those of output limits by
  /// s_y, so that a plant whose variables differ in units by orders of magnitude gets a
  /// well-conditioned QP. Only the QP's conditioning changes: weights, limits, references,
  /// measurements, input(), the target, predictions and the estimator stay in engineering
  /// units, and the input applied is the one without scaling (to rounding). Unlike MATLAB,
  /// whose weights act on the scaled variables, the weights here are in engineering units
  /// (MATLAB's output term (w (r − y) / s)² is Q_y = (w/s)² here, likewise for the inputs). The
  /// target QP is not rescaled. controller().posed_hessian() and controller().solver() show the
  /// posed QP (its solution is ũ); every other accessor is in engineering units. Default: none
  /// (all ones behaves identically).
  /// \throws std::invalid_argument naming `su` or `sy` and its expected size on a wrong size, a
  /// non-finite or a non-positive entry
  template <typename DU, typename DY>
  TrackingDesign& scale_factors(const Eigen::MatrixBase<DU>& su, const Eigen::MatrixBase<DY>& sy) {
    check_scale(su, inputs(), "su");
    check_scale(sy, outputs(), "sy");
    su_ = su;
    sy_ = sy;
    return *this;
  }

  /// Adds the terminal cost ½ (z_Np − z_s)' P (z_Np − z_s) with P from dare() (the infinite-
  /// horizon cost of the unconstrained LQ problem beyond the horizon): the usual way to nominal
  /// stability beside the reference text's terminal equality (Theorem 1).
  TrackingDesign& terminal_cost(bool on = true) {
    terminal_ = on;
    return *this;
  }

  Index states() const { return Phi_.rows(); }    ///< n
  Index inputs() const { return Gamma_.cols(); }  ///< m
  Index outputs() const { return C_.rows(); }     ///< p
  Index Np() const { return Np_; }                ///< prediction horizon
  Index Nu() const { return Nu_; }                ///< control horizon

 private:
  template <typename, typename>
  friend class TrackingMpc;
  enum class Kind { input, rate, output, state };
  struct Decl {
    Kind kind;
    L lo, hi;
    Horizon steps;
    bool soft;
    Soft<Scalar> weights;
  };

  LimitHandle declare(Kind kind, const L& lo, const L& hi, Horizon steps,
                      const Soft<Scalar>* soft) {
    decls_.push_back(Decl{kind, lo, hi, steps, soft != nullptr, soft ? *soft : Soft<Scalar>{}});
    return LimitHandle{Index(decls_.size()) - 1};
  }
  template <typename D>
  static void set_vector(Vector& dst, const Eigen::MatrixBase<D>& v, Index size, const char* name) {
    detail::check_size(v, size, 1, detail::cat("TrackingDesign: ", name));
    detail::check_finite(v, detail::cat("TrackingDesign: ", name));
    dst = v;
  }
  template <typename D>
  static void check_scale(const Eigen::MatrixBase<D>& s, Index size, const char* name) {
    detail::require((s.cols() == 1 || s.rows() == 1) && s.size() == size,
                    detail::cat("TrackingDesign: scale_factors: ", name, ": expected ", size,
                                " entries (one per ", name[1] == 'u' ? "input" : "output",
                                "), got ", s.rows(), " x ", s.cols()));
    for (Index i = 0; i < size; ++i)
      detail::require(std::isfinite(s(i)) && s(i) > Scalar(0),
                      detail::cat("TrackingDesign: scale_factors: ", name, "(", i, ") = ", s(i),
                                  ": expected ", size, " finite entries > 0"));
  }
  static Matrix weight(const Matrix& W, Index size, const char* name) {
    Matrix S = W;
    if ((W.cols() == 1 && W.rows() == size && size > 1) || (W.rows() == 1 && W.cols() == size))
      S = Eigen::Map<const Vector>(W.data(), size).asDiagonal();
    return stack_weight(S, size, 1, detail::cat("TrackingDesign: ", name), false);
  }

  Matrix Phi_, Gamma_, C_;
  Scalar h_;
  Index Np_, Nu_;
  Vector x_op_, u_op_, y_op_, f_op_, d_op_;
  Matrix Qy_, Ru_, Rdu_;
  std::vector<Decl> decls_;
  DisturbanceModel dist_ = DisturbanceModel::output;
  bool dist_default_ = true;
  Matrix Bd_custom_, Cd_custom_;
  Matrix Bv_;
  bool preview_ = false;
  EstimatorKind est_ = EstimatorKind::steady_kalman;
  Matrix W_, V_, N_;
  // Makes the estimator of time_varying_kalman() / luenberger() from (Φ_e, Γ_e, C_e, G, W, V).
  std::function<std::unique_ptr<StateEstimator<Scalar>>(
      const Matrix&, const Matrix&, const Matrix&, const Matrix&, const Matrix&, const Matrix&)>
      factory_;
  std::shared_ptr<StateEstimator<Scalar>> custom_;
  bool terminal_ = false;
  Vector su_, sy_;  // scale_factors() (empty: none)
};

/// \brief Offset-free tracking MPC from measured output to applied input (see the file
/// comment for the equations), built on one Controller.
///
/// The prediction model of the inner Controller has the state
/// z = [x; d; v; u[k−1]; u[k−2]; 1] (plant state, disturbance estimate, measured disturbances —
/// over the horizon with preview —, the last two inputs, a constant 1 carrying the operating
/// point) and the input u; its cost outputs per step are [y; u; Δu] (and [x; u] at the last
/// step with a terminal cost), weighted blkdiag(Q_y, R_u, R_Δu) against [r; u_s; 0]. Limits
/// become the Controller's stacked rows (input and rate limits as such, output and state limits
/// as auxiliary outputs of z). Everything the textbook layer exposes (W, Z, H, A, b, the
/// solver) is reachable through controller().
///
/// A step: (1) the estimator's measurement update with y[k] (filter form); (2) the target
/// (x_s, u_s); (3) the Controller's step with z and [r; u_s; 0]; (4) the estimator's time update
/// with the applied u[k]. NaN/Inf or a wrong size in y, r or v: status `invalid_input`, the
/// estimate is kept (advanced open-loop with the applied input) and the Controller's fallback
/// (clipped to the hard input and rate limits) is applied. Never throws, never allocates.
/// \tparam Solver the QP solver (DualActiveSetSolver by default; see Controller)
template <typename Scalar = double, typename Solver = DualActiveSetSolver<Scalar>>
class TrackingMpc {
 public:
  using Matrix = MatrixX<Scalar>;                                       ///< dynamic matrix
  using Vector = VectorX<Scalar>;                                       ///< dynamic vector
  using Inner = Controller<Scalar, Dynamic, Dynamic, Dynamic, Solver>;  ///< the Controller
  using Design = TrackingDesign<Scalar>;                                ///< what it is built from

  /// Builds model, estimator, target calculation and Controller. Throws std::invalid_argument
  /// naming the argument and the condition: a non-detectable augmented model, weights that
  /// leave the QP not strictly convex, covariances not ⪰ 0 (V ≻ 0), bad limits, …
  explicit TrackingMpc(const Design& d,
                       const typename Solver::Settings& settings = typename Solver::Settings())
      : TrackingMpc(d, Prepared(d), settings) {}

  /// \brief One step: measured output y[k] (p; the state x[k] (n) for a state_measured design),
  /// reference r (p, or Np·p for a preview). Returns the QP status; input() is u[k].
  template <typename DY, typename DR>
  QpStatus step(const Eigen::MatrixBase<DY>& y, const Eigen::MatrixBase<DR>& r) {
    return step_impl(y, r, v_last_);
  }
  /// step() with the measured disturbances v[k] (n_v, or Np·n_v with preview).
  template <typename DY, typename DR, typename DV>
  QpStatus step(const Eigen::MatrixBase<DY>& y, const Eigen::MatrixBase<DR>& r,
                const Eigen::MatrixBase<DV>& v) {
    return step_impl(y, r, v);
  }
  /// step() for a state_measured design: x[k] (n) instead of y[k].
  template <typename DX, typename DR>
  QpStatus step_state(const Eigen::MatrixBase<DX>& x, const Eigen::MatrixBase<DR>& r) {
    if (!state_measured_) return reject(QpStatus::invalid_input);
    return step_impl(x, r, v_last_);
  }

  /// The input to apply, u[k] (physical units).
  const Vector& input() const { return ctrl_.input(); }
  /// Status of the last step.
  QpStatus status() const { return ctrl_.status(); }
  /// Whether the last step applied the Controller's fallback.
  bool used_fallback() const { return ctrl_.used_fallback(); }
  /// The estimator's status at the last step.
  ObserverStatus estimator_status() const { return est_status_; }
  /// How the last target was obtained.
  TargetStatus target_status() const { return target_status_; }
  /// Steady-state target state x_s (n).
  const Vector& target_state() const {
    materialize_target();
    return xs_;
  }
  /// Steady-state target input u_s (m).
  const Vector& target_input() const { return us_; }
  /// Output at the target, C x_s + C_d d̂ + c_y (= r when reachable).
  const Vector& target_output() const {
    materialize_target();
    return ys_;
  }
  /// Plant-state estimate x̂[k|k] used by the last step (n).
  auto state_estimate() const { return xhat_.head(n_); }
  /// Disturbance estimate d̂[k|k] used by the last step (n_d).
  auto disturbance_estimate() const { return xhat_.tail(nd_); }
  /// The estimator (its gain, covariance, innovation); its state is [x; d]. After a step it
  /// holds x̂[k+1|k] and that step's innovation, as if the step had called correct(y) and then
  /// predict([u; v]) (for a SteadyKalmanFilter or LuenbergerEstimator the step computes both in
  /// its own products: docs/theory.md, "The estimator in the same products").
  const StateEstimator<Scalar>& estimator() const { return *est_; }
  /// The inner Controller: W, Z, H, the stacked constraints, the solver.
  const Inner& controller() const { return ctrl_; }
  /// The augmented model the estimator runs on: [[Φ, B_d], [0, I]], [[Γ, B_v], [0, 0]],
  /// [C, C_d] (or [I, 0] for a state_measured design), physical units (see estimator_offsets).
  const DiscreteModel<Scalar>& estimator_model() const { return est_model_; }
  /// The prediction model of the inner Controller (state z, see the class comment).
  const DiscreteModel<Scalar>& prediction_model() const { return ctrl_.model(); }
  /// B_d (n x n_d) of the disturbance model.
  const Matrix& B_d() const { return Bd_; }
  /// C_d (p x n_d) of the disturbance model.
  const Matrix& C_d() const { return Cd_; }
  /// \brief The process-noise covariance W on the augmented state [x; d] ((n + n_d) square,
  /// G = I) the estimator was built with: the design's kalman() / time_varying_kalman() W, else
  /// the default — 1 on the diagonal except 0 on the plant's shift registers
  /// (shift_register_states() of Φ, Γ: exact delayed copies carry no noise; the disturbance
  /// states always carry it). A Luenberger, custom or (without disturbance states) measured-state
  /// estimator does not use it.
  const Matrix& process_noise() const { return W_; }
  /// Terminal weight P (empty without terminal_cost()).
  const Matrix& terminal_weight() const { return P_term_; }
  /// Number of disturbance states n_d.
  Index disturbance_states() const { return nd_; }
  /// The inner Controller's state z = [x̂; d̂; w; u[k−1]; u[k−2]; 1] of the last step that
  /// reached the QP (see the class comment; u[k−2] is not read by the prediction and held at 0).
  /// With cost_reference(), the inner QP of that step: a copy of controller() taken before
  /// it, stepped with (prediction_state(), cost_reference()), poses and solves the same QP (to
  /// rounding: a step whose target is the exact map's forms f by one fused product, see
  /// fused_maps()).
  const Vector& prediction_state() const { return z_; }
  /// The reference of the inner Controller's cost outputs at that step: [r; u_s; 0] per step
  /// (and x_s with a terminal cost) — q entries for a constant r, Np·q with a preview.
  auto cost_reference() const {
    materialize_target();
    return rz_.head(rz_len_);
  }

  /// Sets u[k−1] (default u_op). Set-up call: throws on a wrong size or non-finite entry.
  template <typename DU>
  void set_previous_input(const Eigen::MatrixBase<DU>& u) {
    ctrl_.set_previous_input(u);
  }
  /// Restarts the estimator at x0 (n) with zero disturbance estimate. Set-up call, may throw.
  template <typename DX>
  void reset_estimate(const Eigen::MatrixBase<DX>& x0) {
    detail::check_size(x0, n_, 1, "TrackingMpc: reset_estimate: x0");
    Vector xe = Vector::Zero(n_ + nd_);
    xe.head(n_) = x0;
    est_->reset(xe);
  }

  /// \brief Changes the limits of the declaration `handle` (returned by the TrackingDesign
  /// call) online; the forms of Controller::update_limits. Input limits also bound the target.
  /// Allocation-free, never throws; false (nothing changed) on a bad argument.
  template <typename DL, typename DH>
  bool update_limits(LimitHandle handle, const Eigen::MatrixBase<DL>& lo,
                     const Eigen::MatrixBase<DH>& hi) {
    if (!ctrl_.update_limits(handle.group, lo, hi)) return false;
    target_bounds();
    return true;
  }

  /// \brief Changes the weights online (MATLAB's mpcmoveopt OutputWeights, MVWeights,
  /// MVRateWeights): Q_y (p x p), R_u (m x m), R_Δu (m x m), as TrackingDesign::weights().
  /// Rebuilds the Controller's H and factor and the target calculation; takes effect at the next
  /// step. Allocation-free, never throws; false (nothing changed) on a wrong size, a non-finite
  /// or indefinite weight, a QP that would not be strictly convex, or a design with a terminal
  /// cost (its weight comes from a Riccati equation: build a new controller).
  template <typename DQ, typename DR, typename DD>
  bool update_weights(const Eigen::MatrixBase<DQ>& Qy, const Eigen::MatrixBase<DR>& Ru,
                      const Eigen::MatrixBase<DD>& Rdu) {
    if (P_term_.size() > 0) return false;
    materialize_target();  // the last step's target, from the maps it was computed with
    if (Qy.rows() != p_ || Qy.cols() != p_ || Ru.rows() != m_ || Ru.cols() != m_ ||
        Rdu.rows() != m_ || Rdu.cols() != m_)
      return false;
    Qstep_.setZero();
    Qstep_.topLeftCorner(p_, p_) = Qy;
    Qstep_.block(p_, p_, m_, m_) = Ru;
    Qstep_.block(p_ + m_, p_ + m_, m_, m_) = Rdu;
    if (!ctrl_.update_weights(Qstep_, zero_R_)) return false;
    Qy_ = Qy;
    Ru_ = Ru;
    return target_weights();  // positive definite by construction: succeeds
  }

  /// \brief Allocates the workspaces update_model() needs (the inner Controller's
  /// Controller::enable_model_updates() and copies of the augmented models): a set-up call, so
  /// that update_model() itself never allocates.
  void enable_model_updates() {
    ctrl_.enable_model_updates();
    const Index n = n_, m = m_;
    mu_Phi_ = Phi_;
    mu_Gamma_ = Gamma_;
    mu_C_ = C_;
    mu_xop_ = x_op_;
    mu_uop_ = u_op_;
    mu_yop_ = y_op_;
    mu_fop_ = f_op_;
    mu_cx_ = c_x_;
    mu_cy_ = c_y_;
    mu_Phi_z_ = ctrl_.model().Phi();
    mu_Gamma_z_ = ctrl_.model().Gamma();
    mu_C_z_ = ctrl_.model().C();
    mu_Phi_e_ = est_model_.Phi();
    mu_Gamma_e_ = est_model_.Gamma();
    mu_C_e_ = est_model_.C();
    mu_E_ = E_;
    mu_drive_ = Vector::Zero(n + nd_);
    mu_u0_ = Vector::Zero(m + nv_);
    mu_y0_ = Vector::Zero(est_model_.outputs());
    A_target_ = Matrix::Zero(2 * m, n + m);
    A_target_.block(0, n, m, m).setIdentity();
    A_target_.block(m, n, m, m) = -Matrix::Identity(m, m);
  }

  /// \brief Adaptive MPC (MATLAB's mpcmoveAdaptive with its Plant and Nominal arguments): a new
  /// plant model Φ (n x n), Γ (n x m), C (p x n) — e.g. re-linearised as the plant moves — and
  /// its operating point x_op (n), u_op (m), y_op (p), f_op (n, as operating_point()). Rebuilds
  /// the prediction model on z, W, Z, the predicted output rows, H and its factor (through
  /// Controller::update_model), the estimator's model and offsets, the steady-state target
  /// equations, and the constant terms c_x, c_y; the disturbance model (B_d, C_d; an input
  /// disturbance's B_d follows Γ), weights, limits, estimate and u[k−1] stay. Takes effect at
  /// the next step. Needs enable_model_updates() first and an estimator that accepts a new
  /// model (the time-varying Kalman filter of TrackingDesign::time_varying_kalman(), as MATLAB's
  /// adaptive MPC uses; the state itself when measured without a disturbance model; a custom one
  /// that implements StateEstimator::update_model) — a steady-state Kalman or Luenberger gain is
  /// designed for one model. The construction-time detectability and target-rank checks are not
  /// repeated; if the exact target's equations become singular, the least-squares target is
  /// used. Allocation-free, never throws; false, changing nothing, without the workspaces, with a
  /// terminal cost (a Riccati solution), on a wrong size or non-finite entry, or when the
  /// Controller rejects the model (see Controller::update_model).
  template <typename DPhi, typename DGamma, typename DC, typename DX, typename DU, typename DY,
            typename DF>
  bool update_model(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
                    const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DX>& x_op,
                    const Eigen::MatrixBase<DU>& u_op, const Eigen::MatrixBase<DY>& y_op,
                    const Eigen::MatrixBase<DF>& f_op) {
    if (mu_Phi_.rows() != n_) return false;  // enable_model_updates() not called
    if (Phi.rows() != n_ || Phi.cols() != n_ || Gamma.rows() != n_ || Gamma.cols() != m_ ||
        C.rows() != p_ || C.cols() != n_ || x_op.size() != n_ || u_op.size() != m_ ||
        y_op.size() != p_ || f_op.size() != n_)
      return false;
    if (!detail::all_finite(Phi) || !detail::all_finite(Gamma) || !detail::all_finite(C) ||
        !detail::all_finite(x_op) || !detail::all_finite(u_op) || !detail::all_finite(y_op) ||
        !detail::all_finite(f_op))
      return false;
    mu_Phi_ = Phi;
    mu_Gamma_ = Gamma;
    mu_C_ = C;
    mu_xop_ = x_op;
    mu_uop_ = u_op;
    mu_yop_ = y_op;
    mu_fop_ = f_op;
    return install_model();
  }
  /// update_model() keeping the current operating point (x_op, u_op, y_op, f_op).
  template <typename DPhi, typename DGamma, typename DC>
  bool update_model(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
                    const Eigen::MatrixBase<DC>& C) {
    return update_model(Phi, Gamma, C, x_op_, u_op_, y_op_, f_op_);
  }
  /// The plant model in use: Φ (n x n), Γ (n x m), C (p x n) (the design's, or the last
  /// update_model()'s).
  const Matrix& plant_Phi() const { return Phi_; }
  const Matrix& plant_Gamma() const { return Gamma_; }  ///< Γ of the plant model in use
  const Matrix& plant_C() const { return C_; }          ///< C of the plant model in use

  /// Heap bytes held (Controller, estimator excluded, target solvers and buffers).
  std::size_t memory_bytes() const {
    using detail::bytes_of;
    std::size_t s = ctrl_.memory_bytes() + target_eq_.memory_bytes() + target_ls_.memory_bytes();
    s += bytes_of(T_r_) + bytes_of(T_d_) + bytes_of(T_v_) + bytes_of(t0_) + bytes_of(z_);
    s += bytes_of(rz_) + bytes_of(ue_) + bytes_of(xhat_) + bytes_of(rhs_eq_) + bytes_of(f_ls_);
    s += bytes_of(Gz_) + bytes_of(Gr_) + bytes_of(pend_) + bytes_of(us_c_);
    s += bytes_of(Gc_) + bytes_of(Gp_) + bytes_of(Gq_) + bytes_of(s_) + bytes_of(ob_[0]);
    s += bytes_of(ob_[1]) + bytes_of(gp1_) + bytes_of(W_);
    return s;
  }

 private:
  // Everything computed from the design before the members are built.
  struct Prepared {
    Index n, m, p, nd, nv, nw, nz, q;
    Matrix Bd, Cd, Phi_e, Gamma_e, C_e, Phi_z, Gamma_z, C_z, Qz, P_term;
    Matrix W;  // the estimator's process noise on [x; d] (process_noise())
    Vector c_x, c_y;
    bool state_measured;
    bool bd_is_gamma = false;  // an input disturbance model: B_d follows Γ in update_model()

    explicit Prepared(const Design& d) {
      n = d.states();
      m = d.inputs();
      p = d.outputs();
      state_measured = d.est_ == EstimatorKind::state_measured;
      // Disturbance model.
      DisturbanceModel kind = d.dist_;
      if (state_measured && kind == DisturbanceModel::output && d.dist_default_)
        kind = DisturbanceModel::input;
      if (kind == DisturbanceModel::output) {
        Bd = Matrix::Zero(n, p);
        Cd = Matrix::Identity(p, p);
      } else if (kind == DisturbanceModel::input) {
        Bd = d.Gamma_;
        Cd = Matrix::Zero(p, m);
        bd_is_gamma = true;
      } else if (kind == DisturbanceModel::custom) {
        Bd = d.Bd_custom_;
        Cd = d.Cd_custom_;
      } else {
        Bd = Matrix::Zero(n, 0);
        Cd = Matrix::Zero(p, 0);
      }
      nd = Bd.cols();
      nv = d.Bv_.cols();
      nw = d.preview_ ? d.Np_ * nv : nv;
      // Constant terms of the physical-unit model: x⁺ = Φx + Γu + B_v v + B_d d + c_x,
      // y = C x + C_d d + c_y.
      c_x = d.x_op_ + d.f_op_ - d.Phi_ * d.x_op_ - d.Gamma_ * d.u_op_;
      if (nv > 0) c_x -= d.Bv_ * d.d_op_;
      c_y = d.y_op_ - d.C_ * d.x_op_;
      // Detectability of the disturbance model at steady state (offset-free condition).
      const Index pe = state_measured ? n : p;
      const Matrix Cm = state_measured ? Matrix(Matrix::Identity(n, n)) : d.C_;
      const Matrix Cdm = state_measured ? Matrix(Matrix::Zero(n, nd)) : Cd;
      if (nd > 0) {
        Matrix S(n + pe, n + nd);
        S << Matrix::Identity(n, n) - d.Phi_, -Bd, Cm, Cdm;
        const Index rank = detail::row_rank<Scalar>(
            S.transpose(), Scalar(1e4) * Eigen::NumTraits<Scalar>::epsilon());
        detail::require(
            rank == n + nd,
            detail::cat("TrackingMpc: disturbance model: the augmented model is not detectable: ",
                        "rank [I - Phi, -B_d; C, C_d] = ", rank, " < n + n_d = ", n + nd,
                        nd > pe ? detail::cat(" (more disturbance states, n_d = ", nd,
                                              ", than measured outputs, ", pe, ")")
                                : std::string(" (a disturbance is indistinguishable from the "
                                              "plant state at steady state)"),
                        "; use fewer disturbance states or DisturbanceModel::input/output"));
      }
      // Estimator model on [x; d] with inputs [u; v].
      Phi_e = Matrix::Identity(n + nd, n + nd);
      Phi_e.topLeftCorner(n, n) = d.Phi_;
      Phi_e.topRightCorner(n, nd) = Bd;
      Gamma_e = Matrix::Zero(n + nd, m + nv);
      Gamma_e.topLeftCorner(n, m) = d.Gamma_;
      if (nv > 0) Gamma_e.block(0, m, n, nv) = d.Bv_;
      C_e.resize(pe, n + nd);
      C_e << Cm, Cdm;
      // Process noise: the design's W, else 1 on every augmented state but the plant's shift
      // registers (exact delayed copies: shift_register_states()).
      if (d.W_.size() > 0) {
        W = d.W_;
      } else {
        W = Matrix::Identity(n + nd, n + nd);
        for (const Index i : shift_register_states(d.Phi_, d.Gamma_)) W(i, i) = 0;
      }
      // Prediction model on z = [x; d; w; u_prev; u_pp; 1].
      const Index iw = n + nd, iu = iw + nw, iup = iu + m, i1 = iup + m;
      nz = i1 + 1;
      Phi_z = Matrix::Zero(nz, nz);
      Phi_z.topLeftCorner(n, n) = d.Phi_;
      Phi_z.block(0, n, n, nd) = Bd;
      if (nv > 0) Phi_z.block(0, iw, n, nv) = d.Bv_;
      Phi_z.block(0, i1, n, 1) = c_x;
      Phi_z.block(n, n, nd, nd).setIdentity();
      if (nv > 0) {
        if (d.preview_) {  // w_j ← w_{j+1}, the last held
          for (Index j = 0; j + 1 < d.Np_; ++j)
            Phi_z.block(iw + j * nv, iw + (j + 1) * nv, nv, nv).setIdentity();
          Phi_z.block(iw + (d.Np_ - 1) * nv, iw + (d.Np_ - 1) * nv, nv, nv).setIdentity();
        } else {
          Phi_z.block(iw, iw, nv, nv).setIdentity();
        }
      }
      Phi_z.block(iup, iu, m, m).setIdentity();  // u_pp⁺ = u_prev
      Phi_z(i1, i1) = 1;
      // The input enters x through Γ (applied at this step) and becomes u_prev.
      Gamma_z = Matrix::Zero(nz, m);
      Gamma_z.topRows(n) = d.Gamma_;
      Gamma_z.block(iu, 0, m, m).setIdentity();
      // Cost outputs [y; u; Δu] (+ [x] with a terminal cost), z[k+j] holding u[k+j−1].
      const Index qx = d.terminal_ ? n : 0;
      q = p + 2 * m + qx;
      C_z = Matrix::Zero(q, nz);
      C_z.block(0, 0, p, n) = d.C_;
      C_z.block(0, n, p, nd) = Cd;
      C_z.block(0, i1, p, 1) = c_y;
      C_z.block(p, iu, m, m).setIdentity();
      C_z.block(p + m, iu, m, m).setIdentity();
      C_z.block(p + m, iup, m, m) = -Matrix::Identity(m, m);
      if (qx > 0) C_z.block(p + 2 * m, 0, n, n).setIdentity();
      // Stacked weight: blkdiag(Q_y, R_u, R_Δu, 0) per step, the terminal P at the last step.
      Matrix Qstep = Matrix::Zero(q, q);
      Qstep.topLeftCorner(p, p) = d.Qy_;
      Qstep.block(p, p, m, m) = d.Ru_;
      Qstep.block(p + m, p + m, m, m) = d.Rdu_;
      // Per step (the Controller stacks it cheaply), stacked only for the terminal block.
      if (!d.terminal_) {
        Qz = Qstep;
      } else {
        const Index Np = d.Np_;
        Qz = Matrix::Zero(Np * q, Np * q);
        for (Index j = 0; j < Np; ++j) Qz.block(j * q, j * q, q, q) = Qstep;
        terminal(d, Qz, q, n, m, p);
      }
    }

    // P from dare for the deviation dynamics beyond the horizon: on [x; u_prev] with input Δu
    // when R_Δu ≻ 0 (the cost's own structure), on x with input u when only R_u ≻ 0.
    void terminal(const Design& d, Matrix& Q, Index qq, Index nn, Index mm, Index pp) {
      const Matrix CQC = d.C_.transpose() * d.Qy_ * d.C_;
      const Index last = (d.Np_ - 1) * qq;
      const Index ix = last + pp + 2 * mm, iu_out = last + pp;
      if (positive_definite(d.Rdu_)) {
        Matrix A = Matrix::Zero(nn + mm, nn + mm), B(nn + mm, mm);
        A.topLeftCorner(nn, nn) = d.Phi_;
        A.topRightCorner(nn, mm) = d.Gamma_;
        A.bottomRightCorner(mm, mm).setIdentity();
        B << d.Gamma_, Matrix::Identity(mm, mm);
        Matrix Qa = Matrix::Zero(nn + mm, nn + mm);
        Qa.topLeftCorner(nn, nn) = CQC;
        Qa.bottomRightCorner(mm, mm) = d.Ru_;
        P_term = solve_dare(A, B, Qa, d.Rdu_);
        // The horizon already weighs the stage cost at its last step: the tail is P − Q_a,
        // so that horizon + terminal cost = the infinite-horizon cost.
        const Matrix tail = P_term - Qa;
        // P over [x; u]: x is the cost output block at ix, u the one at iu_out.
        Q.block(ix, ix, nn, nn) += tail.topLeftCorner(nn, nn);
        Q.block(ix, iu_out, nn, mm) += tail.topRightCorner(nn, mm);
        Q.block(iu_out, ix, mm, nn) += tail.bottomLeftCorner(mm, nn);
        Q.block(iu_out, iu_out, mm, mm) += tail.bottomRightCorner(mm, mm);
      } else if (positive_definite(d.Ru_)) {
        P_term = solve_dare(d.Phi_, d.Gamma_, CQC, d.Ru_);
        Q.block(ix, ix, nn, nn) += P_term - CQC;  // y[k+Np] is weighed in the horizon
      } else {
        detail::require(false,
                        "TrackingMpc: terminal_cost: needs R_du > 0 (or R_u > 0) for the "
                        "Riccati equation of the terminal weight");
      }
    }
    static Matrix solve_dare(const Matrix& A, const Matrix& B, const Matrix& Q, const Matrix& R) {
      try {
        return dare(A, B, Q, R).P;
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(std::string("TrackingMpc: terminal_cost: ") + e.what());
      }
    }
  };

  TrackingMpc(const Design& d, const Prepared& pr, const typename Solver::Settings& settings)
      : n_(pr.n),
        m_(pr.m),
        p_(pr.p),
        nd_(pr.nd),
        nv_(pr.nv),
        nw_(pr.nw),
        q_(pr.q),
        Np_(d.Np_),
        state_measured_(pr.state_measured),
        Phi_(d.Phi_),
        Gamma_(d.Gamma_),
        C_(d.C_),
        Bd_(pr.Bd),
        Cd_(pr.Cd),
        Bv_(d.Bv_),
        c_x_(pr.c_x),
        c_y_(pr.c_y),
        Qy_(d.Qy_),
        x_op_(d.x_op_),
        u_op_(d.u_op_),
        P_term_(pr.P_term),
        W_(pr.W),
        est_model_(pr.Phi_e, pr.Gamma_e, pr.C_e, d.h_),
        est_(make_estimator(d, pr)),
        ctrl_(make_controller(d, pr, settings)),
        target_eq_(target_solver(d, pr, true)),
        target_ls_(target_solver(d, pr, false)) {
    Ru_ = d.Ru_;
    y_op_ = d.y_op_;
    f_op_ = d.f_op_;
    bv_dop_ = Vector::Zero(n_);
    if (nv_ > 0) bv_dop_ = d.Bv_ * d.d_op_;
    bd_is_gamma_ = pr.bd_is_gamma;
    for (std::size_t g = 0; g < d.decls_.size(); ++g)
      if (d.decls_[g].kind == Design::Kind::output) output_groups_.push_back(Index(g));
    {
      const StateEstimator<Scalar>& e = *est_;
      gain_est_ = typeid(e) == typeid(SteadyKalmanFilter<Scalar>) ||
                  typeid(e) == typeid(LuenbergerEstimator<Scalar>);
    }
    target_setup();  // (and gain_maps())
    ue_ = Vector::Zero(m_ + nv_);
    z_ = Vector::Zero(pr.nz);
    z_(pr.nz - 1) = 1;
    rz_ = Vector::Zero(Np_ * q_);
    xhat_ = Vector::Zero(n_ + nd_);
    xhat_.head(n_) = x_op_;
    v_last_ = d.d_op_.replicate(d.preview_ ? Np_ : 1, 1);
    xs_ = x_op_;
    us_ = u_op_;
    ys_ = C_ * x_op_ + c_y_;
    rhs_eq_ = Vector::Zero(n_ + p_);
    f_ls_ = Vector::Zero(n_ + m_);
    b_bounds_ = Vector::Zero(2 * m_);
    v_ = Vector::Zero(n_ + m_);
    r_end_ = Vector::Zero(p_);
    ctrl_.set_previous_input(u_op_);
    target_bounds();
  }

  static std::unique_ptr<StateEstimator<Scalar>> make_estimator(const Design& d,
                                                                const Prepared& pr) {
    const Index ne = pr.n + pr.nd, pe = pr.C_e.rows();
    std::unique_ptr<StateEstimator<Scalar>> e;
    try {
      const Matrix& W = pr.W;
      const Matrix V = d.V_.size() ? d.V_ : Matrix(Matrix::Identity(pe, pe));
      const Matrix G = Matrix::Identity(ne, ne);
      switch (d.est_) {
        case EstimatorKind::steady_kalman:
          if (d.N_.size())
            e.reset(new SteadyKalmanFilter<Scalar>(pr.Phi_e, pr.Gamma_e, pr.C_e, G, W, V, d.N_));
          else
            e.reset(new SteadyKalmanFilter<Scalar>(pr.Phi_e, pr.Gamma_e, pr.C_e, G, W, V));
          break;
        case EstimatorKind::kalman:
        case EstimatorKind::luenberger:
          e = d.factory_(pr.Phi_e, pr.Gamma_e, pr.C_e, G, W, V);
          break;
        case EstimatorKind::state_measured:
          if (pr.nd == 0)
            e.reset(new MeasuredState<Scalar>(pr.n, pr.m + pr.nv));
          else
            e.reset(new SteadyKalmanFilter<Scalar>(pr.Phi_e, pr.Gamma_e, pr.C_e, G, W, V));
          break;
        case EstimatorKind::custom:
          e = d.custom_->clone();
          break;
      }
    } catch (const std::invalid_argument& ex) {
      throw std::invalid_argument(std::string("TrackingMpc: estimator: ") + ex.what());
    }
    detail::require(e->states() == ne && e->inputs() == pr.m + pr.nv && e->outputs() == pe,
                    detail::cat("TrackingMpc: estimator: expected ", ne, " states, ", pr.m + pr.nv,
                                " inputs and ", pe, " outputs (the augmented ",
                                "model, estimator_model()), got ", e->states(), ", ", e->inputs(),
                                ", ", e->outputs()));
    const Vector drive = (Vector(ne) << pr.c_x, Vector::Zero(pr.nd)).finished();
    const Vector y_off = pr.state_measured ? Vector(Vector::Zero(pe)) : pr.c_y;
    e->set_operating_point(Vector::Zero(pr.m + pr.nv), y_off, drive);
    Vector x0 = Vector::Zero(ne);
    x0.head(pr.n) = d.x_op_;
    e->reset(x0);
    return e;
  }

  static Inner make_controller(const Design& d, const Prepared& pr,
                               const typename Solver::Settings& settings) {
    const DiscreteModel<Scalar> model(pr.Phi_z, pr.Gamma_z, pr.C_z, d.h_);
    ConstraintBuilder<Scalar> cb(model, d.Np_, d.Nu_, DecisionVariable::input);
    const Index nz = pr.nz;
    Matrix Cy = Matrix::Zero(pr.p, nz), Cx = Matrix::Zero(pr.n, nz);
    Cy.leftCols(pr.n) = d.C_;
    Cy.middleCols(pr.n, pr.nd) = pr.Cd;
    Cy.col(nz - 1) = pr.c_y;
    Cx.leftCols(pr.n).setIdentity();
    for (const auto& decl : d.decls_) {
      const Soft<Scalar>* soft = decl.soft ? &decl.weights : nullptr;
      switch (decl.kind) {
        case Design::Kind::input:
          cb.input_limits(decl.lo, decl.hi, decl.steps, soft);
          break;
        case Design::Kind::rate:
          cb.input_rate_limits(decl.lo, decl.hi, decl.steps, soft);
          break;
        case Design::Kind::output:
          cb.auxiliary_limits(Cy, decl.lo, decl.hi, decl.steps, soft);
          break;
        case Design::Kind::state:
          cb.auxiliary_limits(Cx, decl.lo, decl.hi, decl.steps, soft);
          break;
      }
    }
    typename Inner::Weights w;
    if (d.su_.size() > 0) {  // scale_factors(): inputs by s_u, output-limit rows by s_y
      w.input_scale = d.su_;
      w.group_scale.resize(d.decls_.size());
      for (std::size_t g = 0; g < d.decls_.size(); ++g)
        if (d.decls_[g].kind == Design::Kind::output) w.group_scale[g] = d.sy_;
    }
    w.semidefinite_R = true;
    w.hint =
        "the tracking QP is not strictly convex: raise the input-rate weight R_du (MATLAB's "
        "MVRate weight) or the input weight R_u, or weight every output in Q_y";
    return Inner(cb, pr.Qz, Matrix(Matrix::Zero(pr.m, pr.m)), settings, w);
  }

  // The target QPs over v = [x_s; u_s] with u_min ≤ u_s ≤ u_max:
  // exact (eq = true): min ½‖u_s − u_op‖²_{R_s} + ½δ‖x_s − x_op‖² s.t. the steady state and
  //   C x_s + C_d d̂ + c_y = r;
  // least squares: min ½‖C x_s + C_d d̂ + c_y − r‖²_Q + ½δ'(‖u_s − u_op‖²_{R_s} + ‖x_s − x_op‖²)
  //   s.t. the steady state.
  // Built here with a placeholder H = I; target_weights() installs the Hessians.
  static DualActiveSetSolver<Scalar> target_solver(const Design& d, const Prepared& pr, bool eq) {
    const Index n = pr.n, m = pr.m, p = pr.p;
    const Matrix H = Matrix::Identity(n + m, n + m);
    Matrix A = Matrix::Zero(2 * m, n + m);
    A.block(0, n, m, m).setIdentity();
    A.block(m, n, m, m) = -Matrix::Identity(m, m);
    Matrix E1(n, n + m);
    E1 << Matrix::Identity(n, n) - d.Phi_, -d.Gamma_;
    if (eq) {
      Matrix E(n + p, n + m);
      E << E1, d.C_, Matrix::Zero(p, m);
      return DualActiveSetSolver<Scalar>(H, A, E);
    }
    const Index rank =
        detail::row_rank<Scalar>(E1, Scalar(1e4) * Eigen::NumTraits<Scalar>::epsilon());
    detail::require(
        rank == n, detail::cat("TrackingMpc: target calculation: [I - Phi, -Gamma] has rank ", rank,
                               " < n = ", n,
                               ": the plant has an uncontrollable mode at z = 1 (an integrator "
                               "no input reaches), so no steady state can be targeted"));
    return DualActiveSetSolver<Scalar>(H, A, E1);
  }

  // Sizes the target workspaces and decides whether the exact target is a linear map
  // ([I−Φ, −Γ; C, 0] of full row rank n + p); construction only.
  void target_setup() {
    const Index n = n_, m = m_, p = p_, nv = n + m, ne = n + p;
    E_.resize(ne, nv);
    E_ << Matrix::Identity(n, n) - Phi_, -Gamma_, C_, Matrix::Zero(p, m);
    exact_ = detail::row_rank<Scalar>(E_, Scalar(1e4) * Eigen::NumTraits<Scalar>::epsilon()) == ne;
    exact_design_ = exact_;
    T_r_ = Matrix::Zero(nv, p);
    T_d_ = Matrix::Zero(nv, nd_);
    T_v_ = Matrix::Zero(nv, nv_);
    t0_ = Vector::Zero(nv);
    f_eq_ = Vector::Zero(nv);
    f_ls0_ = Vector::Zero(nv);
    CtQ_ = Matrix::Zero(n, p);
    CQC_ = Matrix::Zero(n, n);
    Rs_ = Matrix::Zero(m, m);
    Rchk_ = Matrix::Zero(m, m);
    H_eq_ = Matrix::Zero(nv, nv);
    H_ls_ = Matrix::Zero(nv, nv);
    K_ws_ = Matrix::Zero(nv + ne, nv + ne);
    B_ws_ = Matrix::Zero(nv + ne, ne + 1);
    Qstep_ = Matrix::Zero(q_, q_);
    zero_R_ = Matrix::Zero(m, m);
    Gz_ = Matrix::Zero(ctrl_.cons_.decision_size, ctrl_.model().states());
    Gr_ = Matrix::Zero(ctrl_.cons_.decision_size, p);
    pend_ = Vector::Zero(p + nd_ + nv_);
    us_c_ = Vector::Zero(m);
    if (gain_est_) {                                    // the maps of gain_maps()
      const Index nxe = n + nd_, pe = est_->outputs();  // the estimator's states, outputs
      const Index ns = nxe + pe + p + nw_ + m + 1, np = nxe + pe + m + nv_;
      // f's rows join G_c when they cost no more than G_z z + G_r r: pe ≤ m (P1, P2; not P3,
      // whose 12 outputs would add 9 columns to 90 rows).
      gain_f_ = pe <= m;
      const Index rows = np + (gain_f_ ? ctrl_.cons_.decision_size : 0);
      Gc_ = Matrix::Zero(rows, ns);
      Gp_ = Matrix::Zero(nxe, np);
      gp1_ = Vector::Zero(nxe);
      s_ = Vector::Zero(ns);
      s_(ns - 1) = 1;
      // The next step's G_c composed with this step's prediction (G_q) when its pe + nv more
      // columns cost no more than the prediction's product: P1 (8 × 1 against 3 × 5), P3 (39 ×
      // 12 against 24 × 39); not P2 (60 × 2 against 6 × 10).
      gain_q_ = rows * (pe + nv_) <= nxe * np;
      const Index nq = gain_q_ ? np + pe + p + nw_ + 1 : 0;
      if (gain_q_) Gq_ = Matrix::Zero(rows, nq);
      ob_[0] = Vector::Zero(std::max(rows, nq));
      ob_[1] = Vector::Zero(std::max(rows, nq));
      oi_ = 0;
    }
    detail::require(target_weights(), "TrackingMpc: target calculation: internal error");
  }

  // Everything of the target that depends on the weights Q_y, R_u (R_s = R_u if R_u ≻ 0,
  // else I): the QPs' Hessians and linear terms, and the exact target's linear map
  // v = T_r r + T_d d̂ + T_v v + t_0 from the KKT system of the exact target QP without limits.
  // No allocation (lazy products into the workspaces sized by target_setup()).
  bool target_weights() {
    const Index n = n_, m = m_, p = p_, nv = n + m, ne = n + p;
    const Scalar eps = Eigen::NumTraits<Scalar>::epsilon();
    fused_ = false;
    bool ru_pd = m > 0;
    if (ru_pd) {
      Rchk_ = Ru_;
      ru_pd = detail::cholesky_in_place(Rchk_);
      if (ru_pd) {
        const Scalar lmin = Rchk_.diagonal().minCoeff();
        ru_pd = lmin * lmin > Scalar(m) * eps * std::max(Scalar(1), Ru_.cwiseAbs().maxCoeff());
      }
    }
    if (ru_pd)
      Rs_ = Ru_;
    else
      Rs_.setIdentity();
    const Scalar scale = std::max<Scalar>(Scalar(1), Rs_.cwiseAbs().maxCoeff());
    CtQ_.noalias() = C_.transpose().lazyProduct(Qy_);
    CQC_.noalias() = CtQ_.lazyProduct(C_);
    const Scalar d_eq = Scalar(1e-6) * scale;
    const Scalar d_ls =
        Scalar(1e-9) * std::max<Scalar>(Scalar(1), CQC_.cwiseAbs().maxCoeff()) / scale;
    H_eq_.setZero();
    H_eq_.topLeftCorner(n, n).diagonal().setConstant(d_eq);
    H_eq_.bottomRightCorner(m, m) = Rs_;
    H_ls_.setZero();
    H_ls_.topLeftCorner(n, n) = CQC_;
    H_ls_.topLeftCorner(n, n).diagonal().array() += d_ls;
    H_ls_.bottomRightCorner(m, m) = d_ls * Rs_;
    f_eq_.head(n) = -d_eq * x_op_;
    f_eq_.tail(m).noalias() = Rs_.lazyProduct(u_op_);
    f_eq_.tail(m) = -f_eq_.tail(m);
    f_ls0_.head(n) = -d_ls * x_op_;
    f_ls0_.tail(m) = d_ls * f_eq_.tail(m);
    if (!target_eq_.update_hessian(H_eq_) || !target_ls_.update_hessian(H_ls_)) return false;
    if (!exact_) {
      gain_maps();  // (without the target's rows: fused_ is false)
      return true;
    }
    K_ws_.setZero();
    K_ws_.topLeftCorner(nv, nv) = H_eq_;
    K_ws_.topRightCorner(nv, ne) = E_.transpose();
    K_ws_.bottomLeftCorner(ne, nv) = E_;
    // Right-hand sides: [H v_op; e] with e = [B_d d̂ + B_v v + c_x; r − C_d d̂ − c_y].
    B_ws_.setZero();
    B_ws_.block(nv, 0, ne, ne).setIdentity();
    B_ws_.block(0, ne, nv, 1) = -f_eq_;
    if (!detail::lu_solve_in_place<Scalar>(K_ws_, B_ws_)) return false;
    const auto Tx = B_ws_.block(0, 0, nv, n);  // v = Tx e1 + Ty e2 + B(:, ne)
    const auto Ty = B_ws_.block(0, n, nv, p);
    T_r_ = Ty;
    T_d_.noalias() = Tx.lazyProduct(Bd_);
    T_d_.noalias() -= Ty.lazyProduct(Cd_);
    if (nv_ > 0) T_v_.noalias() = Tx.lazyProduct(Bv_);
    t0_ = B_ws_.block(0, ne, nv, 1);
    t0_.noalias() += Tx.lazyProduct(c_x_);
    t0_.noalias() -= Ty.lazyProduct(c_y_);
    fused_maps();
    return true;
  }

  // The layer as one affine map, for the steps whose target is the exact map's (reachable
  // within the input limits, constant r): the inner Controller's f = F_x z + F_r,t (r; u_s; 0;
  // x_s) with [x_s; u_s] = t_0 + T_r r + T_d d̂ + T_v v, and d̂, v entries of z, is
  // f = G_z z + G_r r with
  //   G_r = F_r,t(:, r) + F_u T_r,u + F_xs T_r,x,
  //   G_z = F_x + (F_u T_·,u + F_xs T_·,x) on the columns of d̂, of v (the last previewed block)
  //         and of the constant 1 (t_0),
  // F_u, F_xs the columns of F_r,t that multiply u_s and x_s. One product instead of the target's
  // four and the reference block (issue 12's P1: the layer's small operations cost as much as
  // the solve). Refreshed with the target's map (target_weights()); no allocation (lazy
  // products into the matrices sized by target_setup()).
  void fused_maps() {
    const Index n = n_, m = m_, p = p_, nz = Gz_.cols();
    const auto& Fx = ctrl_.cost_.F_x;
    const Matrix& Ft = ctrl_.F_r_target_;
    if (Fx.rows() != Gz_.rows() || Fx.cols() != nz || Ft.cols() != q_) return;  // not this layout
    const bool with_xs = q_ > p + 2 * m;
    const auto Fu = Ft.middleCols(p, m);
    Gz_ = Fx;
    Gr_ = Ft.leftCols(p);
    Gr_.noalias() += Fu.lazyProduct(T_r_.bottomRows(m));
    if (nd_ > 0) Gz_.middleCols(n, nd_).noalias() += Fu.lazyProduct(T_d_.bottomRows(m));
    if (nv_ > 0)
      Gz_.middleCols(n + nd_ + nw_ - nv_, nv_).noalias() += Fu.lazyProduct(T_v_.bottomRows(m));
    Gz_.col(nz - 1).noalias() += Fu.lazyProduct(t0_.tail(m));
    if (with_xs) {
      const auto Fxs = Ft.middleCols(p + 2 * m, n);
      Gr_.noalias() += Fxs.lazyProduct(T_r_.topRows(n));
      if (nd_ > 0) Gz_.middleCols(n, nd_).noalias() += Fxs.lazyProduct(T_d_.topRows(n));
      if (nv_ > 0)
        Gz_.middleCols(n + nd_ + nw_ - nv_, nv_).noalias() += Fxs.lazyProduct(T_v_.topRows(n));
      Gz_.col(nz - 1).noalias() += Fxs.lazyProduct(t0_.head(n));
    }
    fused_ = Gz_.allFinite() && Gr_.allFinite();
    gain_maps();
  }

  // A gain estimator's correction and prediction (SteadyKalmanFilter, LuenbergerEstimator:
  // x̂[k|k] = x̂ + M e, e = y − y_op − C_e x̂; x̂[k+1|k] = Φ_e x̂[k|k] + Γ_e (u − u_op) + drive +
  // D e, D = L − Φ_e M) composed with the target and f, so that the layer's step has one or two
  // products of its own instead of seven (issue 12's P1, where each product is a call that
  // costs more than its 1–9 multiplications). On s = [x̂[k|k−1]; y; r; w; u[k−1]; 1]:
  //   o = [x̂[k|k]; e; u_s; v[k]; f] = G_c s,
  //       x̂[k|k] = (I − M C_e) x̂[k|k−1] + M y − M y_op,
  //       u_s = t_0,u + T_r,u r + T_d,u d̂[k|k] + T_v,u v (v the last block of w),
  //       f = fused_maps()' G_z z + G_r r with z's x̂ by its map (if gain_f_; else that
  //           product);
  //   x̂[k+1|k] = G_p q + g_1, q = [x̂[k|k]; e; u[k]; v[k]] (u[k] written over u_s),
  //       G_p = [Φ_e, D, Γ_e], g_1 = drive − Γ_e u_op.
  // With gain_q_ the prediction is not made by the step: the estimator defers it
  // (GainEstimator::pu_, deferred_) and the next step, if nothing read the estimate in between,
  // composes it with its correction: o = G_q [q[k−1]; y; r; w; 1], G_q = [G_c,x̂ G_p (+ G_c,u on
  // u[k−1], which is also z's u[k−1]), G_c,y, G_c,r, G_c,w, G_c,1 + G_c,x̂ g_1].
  // The rows of u_s and f are those of the exact target (used only when fused_). Built with the
  // target's map (fused_maps()) and at construction; the estimator's gains and model do not
  // change afterwards (a gain estimator refuses update_model). No allocation.
  void gain_maps() {
    if (!gain_est_) return;
    const Gain& g = static_cast<const Gain&>(*est_);
    const Index ne = n_ + nd_, pe = g.outputs(), np = Gp_.cols();
    const Index cy = ne, cr = cy + pe, cw = cr + p_, cu = cw + nw_, c1 = cu + m_;  // columns of s
    const Matrix& M = g.filter_gain();
    const Matrix& Ce = g.C();
    Gc_.setZero();
    // x̂[k|k] on s, the rows of the correction.
    auto X = Gc_.topRows(ne);
    X.leftCols(ne).noalias() = M.lazyProduct(Ce);
    X.leftCols(ne) = -X.leftCols(ne);
    X.leftCols(ne).diagonal().array() += Scalar(1);
    X.middleCols(cy, pe) = M;
    X.col(c1).noalias() = M.lazyProduct(g.output_operating_point());
    X.col(c1) = -X.col(c1);
    auto E = Gc_.middleRows(ne, pe);  // e = y − y_op − C_e x̂[k|k−1]
    E.leftCols(ne) = -Ce;
    E.middleCols(cy, pe).setIdentity();
    E.col(c1) = -g.output_operating_point();
    // [v[k]; 1] copied from s, for the prediction.
    for (Index i = 0; i < nv_; ++i) Gc_(ne + pe + m_ + i, cw + i) = Scalar(1);
    // G_p on [x̂[k|k]; e; u; v; 1].
    const Matrix& Phi = g.Phi();
    const Matrix& Gam = g.Gamma();
    Gp_.leftCols(ne) = Phi;
    Gp_.middleCols(ne, pe) = g.predictor_gain();
    Gp_.middleCols(ne, pe).noalias() -= Phi.lazyProduct(M);
    Gp_.middleCols(ne + pe, m_ + nv_) = Gam;
    gp1_ = g.drive();
    gp1_.noalias() -= Gam.lazyProduct(g.input_operating_point());
    gain_ok_ = Gc_.topRows(np).allFinite() && Gp_.allFinite() && gp1_.allFinite();
    target_rows(pe, cr, cw, cu, c1);
    if (!gain_q_) return;
    // G_q on [q[k−1]; y; r; w; 1]: G_c with x̂[k|k−1] = G_p q[k−1] + g_1.
    const auto Gx = Gc_.leftCols(ne);
    const Index nt = pe + p_ + nw_;  // y, r, w
    Gq_.leftCols(np).noalias() = Gx.lazyProduct(Gp_);
    Gq_.middleCols(ne + pe, m_) += Gc_.middleCols(cu, m_);
    Gq_.middleCols(np, nt) = Gc_.middleCols(cy, nt);
    Gq_.col(np + nt) = Gc_.col(c1);
    Gq_.col(np + nt).noalias() += Gx.lazyProduct(gp1_);
    gain_ok_ = gain_ok_ && Gq_.allFinite();
  }
  // gain_maps(): the rows of u_s and f in G_c (zero unless fused_; fused_ cleared if they are
  // not finite). pe: the estimator's outputs; cr, cw, cu, c1: the columns of r, w, u[k−1] and 1
  // in s.
  void target_rows(Index pe, Index cr, Index cw, Index cu, Index c1) {
    const Index ne = n_ + nd_, np = Gp_.cols();
    const auto X = Gc_.topRows(ne);
    auto U = Gc_.middleRows(ne + pe, m_);
    auto F = Gc_.bottomRows(Gc_.rows() - np);
    if (!fused_) return;
    // u_s = t_0,u + T_r,u r + T_d,u d̂[k|k] + T_v,u v (v: the last block of w).
    U.col(c1) = t0_.tail(m_);
    U.middleCols(cr, p_) = T_r_.bottomRows(m_);
    if (nv_ > 0) U.middleCols(cw + nw_ - nv_, nv_) = T_v_.bottomRows(m_);
    if (nd_ > 0) U.noalias() += T_d_.bottomRows(m_).lazyProduct(X.middleRows(n_, nd_));
    if (!gain_f_) {
      fused_ = U.allFinite();
      if (!fused_) U.setZero();
      return;
    }
    // f = G_z,x̂ x̂[k|k] + G_z,w w + G_z,u u[k−1] + G_z,1 + G_r r (z's entries of u[k−2] are 0).
    F.noalias() = Gz_.leftCols(ne).lazyProduct(X);
    F.middleCols(cr, p_) += Gr_;
    if (nw_ > 0) F.middleCols(cw, nw_) += Gz_.middleCols(ne, nw_);
    F.middleCols(cu, m_) += Gz_.middleCols(ne + nw_, m_);
    F.col(c1) += Gz_.col(Gz_.cols() - 1);
    fused_ = U.allFinite() && F.allFinite();
    if (!fused_) {
      U.setZero();
      F.setZero();
    }
  }

  // [x_s; u_s] = t_0 + T_r r + T_d d̂ + T_v v into v_: the exact target's map (target_weights()).
  // A fused step evaluates only its u_s rows: three m-row products without a gain estimator,
  // rows of G_c or G_q with one.
  void exact_target(const Scalar* rp, const Scalar* dp, const Scalar* vp) const {
    v_ = t0_;
    mv(T_r_, rp, v_.data(), Scalar(1));
    mv(T_d_, dp, v_.data(), Scalar(1));
    if (nv_ > 0) mv(T_v_, vp, v_.data(), Scalar(1));
  }
  // Block j of the reference of the cost outputs, [r_j; u_s; 0; x_s] (x_s where the design
  // weighs the state target).
  template <typename D>
  void put_reference_block(Index j, const Eigen::MatrixBase<D>& rj) const {
    auto blk = rz_.segment(j * q_, q_);
    blk.head(p_) = rj;
    blk.segment(p_, m_) = us_;
    blk.segment(p_ + m_, m_).setZero();
    if (q_ > p_ + 2 * m_) blk.tail(n_) = xs_;
  }

  // The target of a fused step, formed when first read: [x_s; u_s] from the exact map and the
  // inputs the step used (pend_ = [r; d̂; v]), y_s and the reference block. u_s is the one the
  // step computed (its bounds were tested on it).
  void materialize_target() const {
    if (!target_pending_) return;
    target_pending_ = false;
    const Scalar* rp = pend_.data();
    const Scalar* dp = rp + p_;
    const Scalar* vp = dp + nd_;
    exact_target(rp, dp, vp);
    xs_ = v_.head(n_);
    ys_ = c_y_;
    mv(C_, xs_.data(), ys_.data(), Scalar(1));
    mv(Cd_, dp, ys_.data(), Scalar(1));
    put_reference_block(0, pend_.head(p_));
  }

  // update_model() after its checks: the new plant model and operating point are in mu_Phi_ …
  // mu_fop_. Every matrix is formed in a preallocated workspace; the steps that can refuse (the
  // target solvers, then the Controller) come first, and are undone if a later one refuses.
  bool install_model() {
    if (P_term_.size() > 0 || !est_->accepts_model_updates()) return false;
    materialize_target();  // the last step's target, from the maps it was computed with
    const Index n = n_, m = m_, p = p_, nd = nd_, i1 = mu_Phi_z_.cols() - 1;
    // c_x = x_op + f_op − Φ x_op − Γ u_op − B_v d_op, c_y = y_op − C x_op.
    mu_cx_ = mu_xop_ + mu_fop_;
    mu_cx_ -= bv_dop_;
    detail::gemv<Scalar>(n, n, mu_Phi_.data(), n, mu_xop_.data(), mu_cx_.data(), Scalar(-1), true);
    detail::gemv<Scalar>(n, m, mu_Gamma_.data(), n, mu_uop_.data(), mu_cx_.data(), Scalar(-1),
                         true);
    mu_cy_ = mu_yop_;
    detail::gemv<Scalar>(p, n, mu_C_.data(), p, mu_xop_.data(), mu_cy_.data(), Scalar(-1), true);
    // The steady-state equations [I − Φ, −Γ; C, 0] of the target QPs.
    mu_E_.topLeftCorner(n, n) = -mu_Phi_;
    mu_E_.topLeftCorner(n, n).diagonal().array() += Scalar(1);
    mu_E_.block(0, n, n, m) = -mu_Gamma_;
    mu_E_.block(n, 0, p, n) = mu_C_;
    if (!target_eq_.update_problem(H_eq_, A_target_, mu_E_)) return false;
    if (!target_ls_.update_problem(H_ls_, A_target_, mu_E_.topRows(n))) {
      target_eq_.update_problem(H_eq_, A_target_, E_);  // as before (it was accepted then)
      return false;
    }
    // The prediction model on z = [x; d; w; u_prev; u_pp; 1] and the output-limit maps.
    mu_Phi_z_ = ctrl_.model().Phi();
    mu_Phi_z_.topLeftCorner(n, n) = mu_Phi_;
    if (bd_is_gamma_) mu_Phi_z_.block(0, n, n, nd) = mu_Gamma_;
    mu_Phi_z_.block(0, i1, n, 1) = mu_cx_;
    mu_Gamma_z_ = ctrl_.model().Gamma();
    mu_Gamma_z_.topRows(n) = mu_Gamma_;
    mu_C_z_ = ctrl_.model().C();
    mu_C_z_.block(0, 0, p, n) = mu_C_;
    mu_C_z_.block(0, i1, p, 1) = mu_cy_;
    output_maps(mu_C_, mu_cy_);
    if (!ctrl_.update_model(mu_Phi_z_, mu_Gamma_z_, mu_C_z_)) {
      output_maps(C_, c_y_);
      target_eq_.update_problem(H_eq_, A_target_, E_);
      target_ls_.update_problem(H_ls_, A_target_, E_.topRows(n));
      return false;
    }
    // Accepted: the plant model, its operating point and everything derived from them.
    Phi_ = mu_Phi_;
    Gamma_ = mu_Gamma_;
    C_ = mu_C_;
    if (bd_is_gamma_) Bd_ = mu_Gamma_;
    c_x_ = mu_cx_;
    c_y_ = mu_cy_;
    x_op_ = mu_xop_;
    u_op_ = mu_uop_;
    y_op_ = mu_yop_;
    f_op_ = mu_fop_;
    E_ = mu_E_;
    // The estimator's model [[Φ, B_d], [0, I]], [[Γ, B_v], [0, 0]], [C, C_d] and offsets.
    mu_Phi_e_ = est_model_.Phi();
    mu_Phi_e_.topLeftCorner(n, n) = Phi_;
    mu_Phi_e_.topRightCorner(n, nd) = Bd_;
    mu_Gamma_e_ = est_model_.Gamma();
    mu_Gamma_e_.topLeftCorner(n, m) = Gamma_;
    mu_C_e_ = est_model_.C();
    if (!state_measured_) mu_C_e_.leftCols(n) = C_;
    est_model_.assign(mu_Phi_e_, mu_Gamma_e_, mu_C_e_);
    est_->update_model(mu_Phi_e_, mu_Gamma_e_, mu_C_e_);  // accepts: checked above
    mu_drive_.head(n) = c_x_;
    if (state_measured_)
      est_->set_operating_point(mu_u0_, mu_y0_, mu_drive_);  // finite, right sizes: no throw
    else
      est_->set_operating_point(mu_u0_, c_y_, mu_drive_);
    // The target: Hessians (C'Q_y C), linear terms (x_op, u_op) and the exact target's map.
    exact_ = exact_design_;
    if (!target_weights()) exact_ = false;  // singular equations now: least squares only
    return true;
  }
  // The output-limit declarations' maps on z: [C, C_d, 0, …, c_y] (Controller::update_model
  // restacks their rows from them).
  void output_maps(const Matrix& C, const Vector& cy) {
    for (const Index g : output_groups_) {
      Matrix& map = ctrl_.cons_.group_maps[std::size_t(g)];
      map.leftCols(n_) = C;
      map.col(map.cols() - 1) = cy;
    }
  }

  // Per-channel bounds of u_s: the intersection of the hard input limits over their steps.
  void target_bounds() {
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    const auto& cons = ctrl_.constraints();
    for (Index c = 0; c < m_; ++c) {
      b_bounds_(c) = inf;       // u_s ≤ hi
      b_bounds_(m_ + c) = inf;  // −u_s ≤ −lo
    }
    for (std::size_t i = 0; i < cons.rows.size(); ++i) {
      const ConstraintRow& r = cons.rows[i];
      if (r.kind != ConstraintKind::input || r.soft) continue;
      const Scalar v = cons.b0(Index(i));
      Scalar& slot = r.upper ? b_bounds_(r.channel) : b_bounds_(m_ + r.channel);
      slot = std::min(slot, v);
    }
  }

  template <typename DY, typename DR, typename DV>
  QpStatus step_impl(const Eigen::MatrixBase<DY>& y, const Eigen::MatrixBase<DR>& r,
                     const Eigen::MatrixBase<DV>& v) {
    const bool r_ok = (r.size() == p_ || r.size() == Np_ * p_) && detail::all_finite(r);
    const bool v_ok = nv_ == 0 ? v.size() == v_last_.size()
                               : (v.size() == nv_ || v.size() == nw_) && detail::all_finite(v);
    // Measured disturbances over the horizon (held when given for one step).
    if (v_ok && nv_ > 0) {
      for (Index j = 0; j < nw_ / nv_; ++j) {
        if (v.size() == nv_)
          v_last_.segment(j * nv_, nv_) = v;
        else
          v_last_.segment(j * nv_, nv_) = v.segment(j * nv_, nv_);
      }
    }
    const Index ne = n_ + nd_, iw = ne, iu = iw + nw_;
    if (gain_ok_ && r_ok && v_ok) {
      // A gain estimator: its correction, u_s and (below) f from s in one product each.
      Gain& g = static_cast<Gain&>(*est_);
      est_status_ = g.check_output(y);
      if (est_status_ != ObserverStatus::ok) return reject(QpStatus::invalid_input);
      const Index pe = g.e_.size();
      const Scalar* up = ctrl_.previous_input().data();
      // The last step's prediction deferred (gain_q_), its u[k−1] the Controller's: composed.
      bool composed = g.deferred_;
      for (Index i = 0; i < m_ && composed; ++i) composed = g.pu_(i) == up[i];
      // o: this step's products, into the buffer the last step's did not use.
      Scalar* o = ob_[1 - oi_].data();
      if (composed) {  // s_q = [x̂[k−1|k−1]; e[k−1]; u[k−1]; v[k−1]; y; r; w; 1]
        // The last step's o holds q[k−1] (its u[k−1] written by advance()): y, r, w, 1 after it.
        Scalar* s = ob_[oi_].data() + Gp_.cols();
        put_measurements(s, y, r, pe);
        s[pe + p_ + nw_] = Scalar(1);
        g.deferred_ = false;  // (its x̂[k|k−1] is never formed: x̂[k|k] replaces x̂[k−1|k−1])
        detail::gemv8<Scalar>(Gq_.rows(), Gq_.cols(), Gq_.data(), Gq_.rows(), ob_[oi_].data(), o);
      } else {  // s = [x̂[k|k−1]; y; r; w; u[k−1]; 1]
        g.settle();
        Scalar* s = s_.data();
        for (Index i = 0; i < ne; ++i) s[i] = g.x_(i);
        put_measurements(s + ne, y, r, pe);
        for (Index i = 0; i < m_; ++i) s[ne + pe + p_ + nw_ + i] = up[i];
        detail::gemv8<Scalar>(Gc_.rows(), Gc_.cols(), Gc_.data(), Gc_.rows(), s, o);
      }
      oi_ = 1 - oi_;
      // The estimator's state after correct(y): x̂[k|k], the innovation, "corrected".
      for (Index i = 0; i < ne; ++i) g.x_(i) = xhat_(i) = z_(i) = o[i];
      for (Index i = 0; i < pe; ++i) g.e_(i) = o[ne + i];
      g.corrected_ = true;
      corrected_ = true;
      if (nv_ > 0) z_.segment(iw, nw_) = v_last_;
      for (Index i = 0; i < m_; ++i) z_(iu + i) = up[i];
      if (fused_ && r.size() == p_) {
        const Eigen::Map<const Vector> us(o + ne + pe, m_);
        if (within_bounds(us) && detail::all_finite(us)) {
          hold_target(us.data(), xhat_.data() + n_);
          const QpStatus st = gain_f_ ? ctrl_.step_fused(z_, o + Gp_.cols())
                                      : ctrl_.step_fused(z_, r_end_.data(), Gz_, Gr_);
          advance();
          return st;
        }
      }
    } else {
      est_status_ = gain_est_ ? static_cast<Gain&>(*est_).Gain::correct(y) : est_->correct(y);
      if (est_status_ != ObserverStatus::ok || !r_ok || !v_ok)
        return reject(QpStatus::invalid_input);
      // z = [x̂; d̂; w; u[k−1]; ·; 1] and the reference of the cost outputs (loops: P1's vectors
      // have 1–3 entries, and Eigen's dynamic assignments are out-of-line calls).
      const Scalar* xe = est_->estimate().data();
      const Scalar* up = ctrl_.previous_input().data();
      for (Index i = 0; i < ne; ++i) xhat_(i) = z_(i) = xe[i];
      if (nv_ > 0) z_.segment(iw, nw_) = v_last_;
      for (Index i = 0; i < m_; ++i) z_(iu + i) = up[i];
      for (Index i = 0; i < p_; ++i) r_end_(i) = r(r.size() - p_ + i);
      if (fused_ && r.size() == p_) {
        // u_s from the exact target's map (its last m rows): if it is within the input limits
        // the target is the exact one and the step is one product (fused_maps()); x_s, y_s and
        // the reference block are formed when read.
        const Scalar* dp = xhat_.data() + n_;
        const Scalar* vp = nv_ > 0 ? v_last_.data() + (v_last_.size() - nv_) : nullptr;
        const Index ld = n_ + m_;
        for (Index c = 0; c < m_; ++c) us_c_(c) = t0_(n_ + c);
        detail::gemv<Scalar>(m_, p_, T_r_.data() + n_, ld, r_end_.data(), us_c_.data(), Scalar(1),
                             true);
        if (nd_ > 0)  // (no pointer arithmetic on an empty map)
          detail::gemv<Scalar>(m_, nd_, T_d_.data() + n_, ld, dp, us_c_.data(), Scalar(1), true);
        if (nv_ > 0)
          detail::gemv<Scalar>(m_, nv_, T_v_.data() + n_, ld, vp, us_c_.data(), Scalar(1), true);
        if (within_bounds(us_c_) && detail::all_finite(us_c_)) {
          hold_target(us_c_.data(), dp);
          const QpStatus st = ctrl_.step_fused(z_, r_end_.data(), Gz_, Gr_);
          advance();
          return st;
        }
      }
    }
    compute_target();
    if (r.size() == p_) {  // a constant target: one block, the Controller's F_r (1 ⊗ I) form
      put_reference_block(0, r);
      rz_len_ = q_;
      const QpStatus s = ctrl_.step(z_, rz_.head(q_));
      advance();
      return s;
    }
    for (Index j = 0; j < Np_; ++j) put_reference_block(j, r.segment(j * p_, p_));
    rz_len_ = rz_.size();
    const QpStatus s = ctrl_.step(z_, rz_);
    advance();
    return s;
  }

  // [y; r; w] at s (p_e + p + n_w entries) for G_c's and G_q's vectors; r's last block is
  // kept as r_end_ (the target's reference).
  template <typename DY, typename DR>
  EIGEN_ALWAYS_INLINE void put_measurements(Scalar* s, const Eigen::MatrixBase<DY>& y,
                                            const Eigen::MatrixBase<DR>& r, Index pe) {
    for (Index i = 0; i < pe; ++i) s[i] = y(i);
    for (Index i = 0; i < p_; ++i) s[pe + i] = r_end_(i) = r(r.size() - p_ + i);
    for (Index i = 0; i < nw_; ++i) s[pe + p_ + i] = v_last_(i);
  }

  // A fused step's target: u_s at us (within the limits), the inputs of x_s, y_s and the
  // reference block (pend_ = [r; d̂; v]) kept for materialize_target(). d̂ at dp. (This,
  // advance() and within_bounds() are inlined: once per step, and at P1's sizes a call costs as
  // much as their loops.)
  EIGEN_ALWAYS_INLINE void hold_target(const Scalar* us, const Scalar* dp) {
    for (Index c = 0; c < m_; ++c)  // (a pending target of the step before is superseded)
      us_(c) = us[c];
    const Scalar* vp = nv_ > 0 ? v_last_.data() + (v_last_.size() - nv_) : nullptr;
    for (Index i = 0; i < p_; ++i) pend_(i) = r_end_(i);
    for (Index i = 0; i < nd_; ++i) pend_(p_ + i) = dp[i];
    for (Index i = 0; i < nv_; ++i) pend_(p_ + nd_ + i) = vp[i];
    target_pending_ = true;
    target_status_ = TargetStatus::reachable;
    rz_len_ = q_;
  }

  // Fallback of the Controller (clipped to the hard limits), estimator advanced open loop.
  QpStatus reject(QpStatus why) {
    ctrl_.fallback(why);
    advance();
    return why;
  }
  EIGEN_ALWAYS_INLINE void advance() {
    const Scalar* u = ctrl_.input().data();
    if (corrected_) {  // x̂[k+1|k] = G_p q + g_1, q = [x̂[k|k]; e; u; v] (gain_maps())
      corrected_ = false;
      Gain& g = static_cast<Gain&>(*est_);
      Scalar* slot = ob_[oi_].data() + (n_ + nd_ + g.e_.size());  // q's u (u_s is read already)
      for (Index i = 0; i < m_; ++i) slot[i] = u[i];
      if (gain_q_) {  // deferred, for the next step's G_q or the estimator's settle()
        for (Index i = 0; i < m_; ++i) g.pu_(i) = u[i];
        for (Index i = 0; i < nv_; ++i) g.pu_(m_ + i) = v_last_(i);
        g.deferred_ = true;
        return;
      }
      Scalar* x = g.x_.data();
      for (Index i = 0; i < Gp_.rows(); ++i) x[i] = gp1_(i);
      detail::gemv<Scalar>(Gp_.rows(), Gp_.cols(), Gp_.data(), Gp_.rows(), ob_[oi_].data(), x,
                           Scalar(1), true);
      g.corrected_ = false;
      return;
    }
    for (Index i = 0; i < m_; ++i) ue_(i) = u[i];
    if (nv_ > 0) ue_.tail(nv_) = v_last_.head(nv_);
    if (gain_est_)
      static_cast<Gain&>(*est_).Gain::predict(ue_);
    else
      est_->predict(ue_);
  }

  void compute_target() {
    materialize_target();  // a fused step's target is the previous one if this one fails
    bool done = false;
    // Products through detail::gemv (plain loops at P1's sizes, where Eigen's dispatch costs
    // more than the arithmetic); the disturbance and measured-disturbance estimates are the
    // contiguous tails of xhat_ and v_last_ (v at the end of the horizon: the current v
    // without preview).
    const Scalar* dp = xhat_.data() + n_;
    const Scalar* vp = nv_ > 0 ? v_last_.data() + (v_last_.size() - nv_) : nullptr;
    if (exact_) {
      exact_target(r_end_.data(), dp, vp);
      done = within_bounds(v_.tail(m_));
    }
    TargetStatus st = TargetStatus::reachable;
    if (!done) {
      // e1 = B_d d̂ + B_v v + c_x (n), e2 = r − C_d d̂ − c_y (p).
      rhs_eq_.head(n_) = c_x_;
      mv(Bd_, dp, rhs_eq_.data(), Scalar(1));
      if (nv_ > 0) mv(Bv_, vp, rhs_eq_.data(), Scalar(1));
      rhs_eq_.tail(p_) = r_end_ - c_y_;
      mv(Cd_, dp, rhs_eq_.data() + n_, Scalar(-1));
      QpStatus s = exact_ ? target_eq_.solve(f_eq_, b_bounds_, rhs_eq_) : QpStatus::infeasible;
      if (s == QpStatus::optimal) {
        v_ = target_eq_.solution();
      } else {
        // Least squares: f = −[C'Q (r − C_d d̂ − c_y); 0] − δ [x_op; R_s u_op].
        f_ls_.head(n_) = f_ls0_.head(n_);
        mv(CtQ_, rhs_eq_.data() + n_, f_ls_.data(), Scalar(-1));
        f_ls_.tail(m_) = f_ls0_.tail(m_);
        s = target_ls_.solve(f_ls_, b_bounds_, rhs_eq_.head(n_));
        if (s == QpStatus::optimal) {
          v_ = target_ls_.solution();
          st = TargetStatus::unreachable;
        } else {
          st = TargetStatus::failed;
        }
      }
    }
    target_status_ = st;
    if (st == TargetStatus::failed || !detail::all_finite(v_)) {
      target_status_ = TargetStatus::failed;
      return;  // keep the previous target
    }
    xs_ = v_.head(n_);
    us_ = v_.tail(m_);
    ys_ = c_y_;
    mv(C_, xs_.data(), ys_.data(), Scalar(1));
    mv(Cd_, dp, ys_.data(), Scalar(1));
  }
  // y += alpha · A x for contiguous x, y (the kernels of detail/linalg.hpp).
  static void mv(const Matrix& A, const Scalar* x, Scalar* y, Scalar alpha) {
    detail::gemv<Scalar>(A.rows(), A.cols(), A.data(), A.rows(), x, y, alpha, true);
  }
  static bool positive_definite(const Matrix& S) {
    if (S.rows() == 0) return false;
    Matrix L = S;
    if (!detail::cholesky_in_place<Scalar>(L)) return false;
    const Scalar lmin = L.diagonal().minCoeff();
    return lmin * lmin >
           Scalar(S.rows()) * Eigen::NumTraits<Scalar>::epsilon() * S.diagonal().maxCoeff();
  }

  template <typename D>
  EIGEN_ALWAYS_INLINE bool within_bounds(const Eigen::MatrixBase<D>& u) const {
    for (Index c = 0; c < m_; ++c)
      if (!(u(c) <= b_bounds_(c)) || !(-u(c) <= b_bounds_(m_ + c))) return false;
    return true;
  }

  Index n_, m_, p_, nd_, nv_, nw_, q_, Np_;
  bool state_measured_;
  Matrix Phi_, Gamma_, C_, Bd_, Cd_, Bv_;
  Vector c_x_, c_y_;
  Matrix Qy_;
  Vector x_op_, u_op_;
  Matrix P_term_;
  Matrix W_;  // process_noise()
  DiscreteModel<Scalar> est_model_;
  std::unique_ptr<StateEstimator<Scalar>> est_;
  Inner ctrl_;
  DualActiveSetSolver<Scalar> target_eq_, target_ls_;
  bool exact_ = false;
  Matrix T_r_, T_d_, T_v_;
  Vector t0_;
  Matrix CtQ_;           // C'Q_y for the least-squares target
  Vector f_eq_, f_ls0_;  // constant linear terms of the target QPs
  Matrix Ru_, E_, CQC_, Rs_, Rchk_, H_eq_, H_ls_, K_ws_, B_ws_, Qstep_, zero_R_;  // target
  Index rz_len_ = 0;  // entries of rz_ the last step passed to the Controller
  Vector ue_, z_, xhat_, v_last_, us_, rhs_eq_, f_ls_, b_bounds_, r_end_;
  mutable Vector rz_, xs_, ys_, v_;  // formed when read after a fused step (materialize_target)
  // The fused step (fused_maps()): f = G_z z + G_r r; pend_ = [r; d̂; v] of a fused step whose
  // x_s, y_s and reference block are not formed yet (target_pending_); us_c_ the candidate u_s.
  Matrix Gz_, Gr_;
  Vector pend_, us_c_;
  bool fused_ = false;
  // The estimator is a SteadyKalmanFilter or LuenbergerEstimator (exactly, not a class derived
  // from one): the step calls their correct/predict directly, not through the vtable.
  using Gain = detail::GainEstimator<Scalar>;
  bool gain_est_ = false;
  // gain_maps(): G_c, G_p, G_q, G_c's vector s; gain_ok_: the maps of the correction and
  // prediction are usable; gain_f_: f's rows are in G_c; gain_q_: the prediction is deferred and
  // composed (G_q); corrected_: o holds this step's x̂[k|k], e, v. o is ob_[oi_], the last
  // step's products; the next step writes the other buffer, and G_q reads this one: o's first
  // rows [x̂[k|k]; e; u_s; v[k]] are the start of G_q's vector once u[k] replaces u_s.
  Matrix Gc_, Gp_, Gq_;
  Vector s_, gp1_;
  Vector ob_[2];
  int oi_ = 0;
  bool gain_ok_ = false, gain_f_ = false, gain_q_ = false, corrected_ = false;
  mutable bool target_pending_ = false;
  ObserverStatus est_status_ = ObserverStatus::ok;
  TargetStatus target_status_ = TargetStatus::reachable;
  // update_model(): the operating point's other terms, what follows the model, workspaces.
  Vector y_op_, f_op_, bv_dop_;       // y_op, f_op, B_v d_op
  bool bd_is_gamma_ = false;          // input disturbance model: B_d = Γ
  bool exact_design_ = false;         // the exact target's equations had full rank at construction
  std::vector<Index> output_groups_;  // declarations of output limits (maps contain C, c_y)
  Matrix mu_Phi_, mu_Gamma_, mu_C_, mu_Phi_z_, mu_Gamma_z_, mu_C_z_, mu_Phi_e_, mu_Gamma_e_,
      mu_C_e_, mu_E_, A_target_;
  Vector mu_xop_, mu_uop_, mu_yop_, mu_fop_, mu_cx_, mu_cy_, mu_drive_, mu_u0_, mu_y0_;
};

}  // namespace dmpc
