#pragma once
/// \file
/// \brief State estimators for x[k+1] = Φ x + Γ u, y = C x (equations (1)–(2)) behind one small
/// interface, StateEstimator: the steady-state and the time-varying Kalman filter, a Luenberger
/// estimator (pole placement) and MeasuredState (the state is measured). All run-time sized;
/// every step call is allocation-free after construction and never throws.
///
/// A control loop uses either the filter (current) form
/// \code
///   est.correct(y);              // x̂[k|k]
///   u = controller(est.estimate());
///   est.predict(u);              // x̂[k+1|k]
/// \endcode
/// or the predictor form `est.update(u, y)` (x̂[k+1|k] from x̂[k|k−1], u[k] and y[k]); for every
/// estimator correct(y) followed by predict(u) gives the same x̂[k+1|k] as update(u, y).
///
/// Coordinates: with an operating point (u_op, y_op, drive) set, the estimators work in
/// deviation coordinates, x̂[k+1] = Φ x̂ + Γ (u − u_op) + drive and innovation
/// e = y − y_op − C x̂ (drive carries the constant term of an affine model, e.g. Φx_op + Γu_op −
/// x_op for a non-equilibrium linearisation point); all three default to 0.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <complex>
#include <exception>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/model.hpp"
#include "dmpc/observer.hpp"
#include "dmpc/riccati.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// \brief The interface every state estimator implements (run-time sizes throughout).
///
/// Step calls (correct, predict, update) never throw and never allocate: a wrong-size or
/// non-finite y or u returns ObserverStatus::size_mismatch / non_finite_input and leaves the
/// estimate (and every other state) unchanged. Set-up calls (reset, set_operating_point) throw
/// std::invalid_argument on a wrong size or a non-finite entry.
template <typename Scalar = double>
class StateEstimator {
 public:
  virtual ~StateEstimator() = default;
  /// Measurement update with y[k] (outputs() entries): estimate() becomes x̂[k|k].
  virtual ObserverStatus correct(Eigen::Ref<const VectorX<Scalar>> y) = 0;
  /// Time update with the input u[k] (inputs() entries): estimate() becomes x̂[k+1|k].
  virtual ObserverStatus predict(Eigen::Ref<const VectorX<Scalar>> u) = 0;
  /// Predictor form in one call: x̂[k+1|k] = Φ x̂[k|k−1] + Γ(u − u_op) + drive
  /// + L (y − y_op − C x̂[k|k−1]); the same as correct(y) then predict(u).
  virtual ObserverStatus update(Eigen::Ref<const VectorX<Scalar>> u,
                                Eigen::Ref<const VectorX<Scalar>> y) = 0;
  /// The current estimate x̂ (states() entries; 0 after construction).
  virtual const VectorX<Scalar>& estimate() const = 0;
  /// Restarts the estimate at x0 (states() entries). Set-up call: throws on a wrong size or NaN.
  virtual void reset(Eigen::Ref<const VectorX<Scalar>> x0) = 0;
  /// A copy of this estimator with its current state.
  virtual std::unique_ptr<StateEstimator> clone() const = 0;
  virtual Index states() const = 0;   ///< n
  virtual Index inputs() const = 0;   ///< m
  virtual Index outputs() const = 0;  ///< p
  /// The innovation y − y_op − C x̂ of the last correct() / update() (0 before the first).
  virtual const VectorX<Scalar>& innovation() const = 0;
  /// Operating point: predict uses Γ (u − u_op) + drive, correct uses y − y_op (defaults 0).
  /// u_op: inputs(), y_op: outputs(), drive: states() entries. Set-up call: throws
  /// std::invalid_argument on a wrong size or a non-finite entry.
  virtual void set_operating_point(Eigen::Ref<const VectorX<Scalar>> u_op,
                                   Eigen::Ref<const VectorX<Scalar>> y_op,
                                   Eigen::Ref<const VectorX<Scalar>> drive) = 0;
  /// \brief Adaptive / LTV estimation: replaces the model by Φ (n x n), Γ (n x m), C (p x n)
  /// of the same sizes; the estimate, covariance and operating point stay. Returns false,
  /// changing nothing, on a wrong size or a non-finite entry — and always for an estimator whose
  /// gain was designed for one model (SteadyKalmanFilter, LuenbergerEstimator, the default):
  /// build a new one then. KalmanFilter (time-varying: its covariance is propagated with the new
  /// model, the reason MATLAB's adaptive MPC uses one) and MeasuredState accept. Allocation-free,
  /// never throws.
  virtual bool update_model(Eigen::Ref<const MatrixX<Scalar>> /*Phi*/,
                            Eigen::Ref<const MatrixX<Scalar>> /*Gamma*/,
                            Eigen::Ref<const MatrixX<Scalar>> /*C*/) {
    return false;
  }
  /// Whether update_model() accepts a model of the right size (false by default).
  virtual bool accepts_model_updates() const { return false; }

 protected:
  /// \name Copy and move for the implementations (clone()), not through the interface
  /// \{
  StateEstimator() = default;                                      ///< empty interface
  StateEstimator(const StateEstimator&) = default;                 ///< copy
  StateEstimator(StateEstimator&&) noexcept = default;             ///< move
  StateEstimator& operator=(const StateEstimator&) = default;      ///< copy
  StateEstimator& operator=(StateEstimator&&) noexcept = default;  ///< move
  /// \}
};

/// How LuenbergerEstimator::from_poles designs its gains.
enum class LuenbergerForm {
  /// Current estimator: M with eig(Φ − M C Φ) = poles (= eig(Φ − L C) for L = Φ M); correct()
  /// improves the estimate with y[k] before the control is computed.
  current,
  /// Predictor estimator: L with eig(Φ − L C) = poles and M = 0; correct() only records the
  /// innovation, predict() applies L to it.
  predictor,
};

template <typename Scalar, typename Solver>
class TrackingMpc;

namespace detail {

/// Estimate, innovation, operating point, sizes and the set-up calls shared by all estimators.
template <typename Scalar>
class EstimatorCore : public StateEstimator<Scalar> {
 public:
  /// \copydoc StateEstimator::estimate
  const VectorX<Scalar>& estimate() const override { return x_; }
  /// \copydoc StateEstimator::innovation
  const VectorX<Scalar>& innovation() const override { return e_; }
  Index states() const override { return x_.size(); }                      ///< n
  Index inputs() const override { return u_op_.size(); }                   ///< m
  Index outputs() const override { return y_op_.size(); }                  ///< p
  const VectorX<Scalar>& input_operating_point() const { return u_op_; }   ///< u_op
  const VectorX<Scalar>& output_operating_point() const { return y_op_; }  ///< y_op
  const VectorX<Scalar>& drive() const { return drive_; }                  ///< drive

  /// \copydoc StateEstimator::reset
  void reset(Eigen::Ref<const VectorX<Scalar>> x0) override {
    check_vector(x0, x_.size(), "x0");
    x_ = x0;
    e_.setZero();
    on_reset();
  }

  /// \copydoc StateEstimator::set_operating_point
  void set_operating_point(Eigen::Ref<const VectorX<Scalar>> u_op,
                           Eigen::Ref<const VectorX<Scalar>> y_op,
                           Eigen::Ref<const VectorX<Scalar>> drive) override {
    check_vector(u_op, u_op_.size(), "u_op");
    check_vector(y_op, y_op_.size(), "y_op");
    check_vector(drive, x_.size(), "drive");
    u_op_ = u_op;
    y_op_ = y_op;
    drive_ = drive;
  }

 protected:
  EstimatorCore(std::string thing, Index n, Index m, Index p) : thing_(std::move(thing)) {
    x_.setZero(n);
    next_.setZero(n);
    drive_.setZero(n);
    u_op_.setZero(m);
    du_.setZero(m);
    y_op_.setZero(p);
    e_.setZero(p);
  }

  /// Step-time check of u: size_mismatch, non_finite_input or ok (no allocation).
  ObserverStatus check_input(const Eigen::Ref<const VectorX<Scalar>>& u) const {
    if (u.size() != u_op_.size()) return ObserverStatus::size_mismatch;
    if (!detail::all_finite(u)) return ObserverStatus::non_finite_input;
    return ObserverStatus::ok;
  }
  /// Step-time check of y.
  ObserverStatus check_output(const Eigen::Ref<const VectorX<Scalar>>& y) const {
    if (y.size() != y_op_.size()) return ObserverStatus::size_mismatch;
    if (!detail::all_finite(y)) return ObserverStatus::non_finite_input;
    return ObserverStatus::ok;
  }
  /// Set-up check of a vector argument (throws).
  void check_vector(const Eigen::Ref<const VectorX<Scalar>>& v, Index size,
                    const char* name) const {
    // The messages are formatted only on a fault: a valid call allocates nothing (TrackingMpc
    // moves the operating point between steps).
    if (v.size() != size)
      require(false, cat(thing_, ": ", name, ": wrong size: expected ", size, ", got ", v.size()));
    if (!detail::all_finite(v)) check_finite(v, thing_ + ": " + name);
  }
  /// What a derived estimator restarts besides x̂ and the innovation.
  virtual void on_reset() {}

  std::string thing_;
  VectorX<Scalar> x_, e_, u_op_, y_op_, drive_;
  VectorX<Scalar> du_, next_;  // workspaces: u − u_op, the next estimate
};

/// \brief C ← (add ? C : 0) + alpha A op(B), op(B) = B or B' (`transpose_b`), column by column
/// through detail::gemv: one instantiation of Eigen's matrix–vector kernel per scalar type for
/// every product of the time-varying filter, and no allocation (`work` holds a row of B, at
/// least A.cols() entries). C must not share storage with A or B.
template <typename Scalar>
void product_into(MatrixX<Scalar>& C, const MatrixX<Scalar>& A, const MatrixX<Scalar>& B,
                  bool transpose_b, Scalar alpha, bool add, VectorX<Scalar>& work) {
  const Index inner = A.cols();
  for (Index j = 0; j < C.cols(); ++j) {
    const Scalar* x = B.data() + j * B.rows();  // column j of B
    if (transpose_b) {
      for (Index k = 0; k < inner; ++k) work(k) = B(j, k);  // row j of B
      x = work.data();
    }
    gemv<Scalar>(A.rows(), inner, A.data(), A.rows(), x, C.data() + j * C.rows(), alpha, add);
  }
}

/// Validates the model (Φ n x n, Γ n x m, C p x n, finite) in the names of `thing`.
template <typename Scalar>
void check_estimator_model(const MatrixX<Scalar>& Phi, const MatrixX<Scalar>& Gamma,
                           const MatrixX<Scalar>& C, const std::string& thing) {
  check_square(Phi, thing + ": Phi");
  const Index n = Phi.rows();
  require(n >= 1, thing + ": Phi: must have at least one state");
  require(Gamma.rows() == n && Gamma.cols() >= 1,
          cat(thing, ": Gamma: wrong size: expected ", n, "xm with m >= 1 (rows of Phi), got ",
              Gamma.rows(), "x", Gamma.cols()));
  require(C.cols() == n && C.rows() >= 1, cat(thing, ": C: wrong size: expected px", n,
                                              " with p >= 1, got ", C.rows(), "x", C.cols()));
  check_finite(Phi, thing + ": Phi");
  check_finite(Gamma, thing + ": Gamma");
  check_finite(C, thing + ": C");
}

/// An estimator with a model: Φ, Γ, C and the two model-driven step kernels.
template <typename Scalar>
class ModelEstimatorCore : public EstimatorCore<Scalar> {
 public:
  const MatrixX<Scalar>& Phi() const { return Phi_; }      ///< Φ, n x n
  const MatrixX<Scalar>& Gamma() const { return Gamma_; }  ///< Γ, n x m
  const MatrixX<Scalar>& C() const { return C_; }          ///< C, p x n

 protected:
  ModelEstimatorCore(const std::string& thing, const MatrixX<Scalar>& Phi,
                     const MatrixX<Scalar>& Gamma, const MatrixX<Scalar>& C)
      : EstimatorCore<Scalar>((check_estimator_model<Scalar>(Phi, Gamma, C, thing), thing),
                              Phi.rows(), Gamma.cols(), C.rows()),
        Phi_(Phi),
        Gamma_(Gamma),
        C_(C) {}

  /// Replaces Φ, Γ, C by finite matrices of the same sizes; false (nothing changed) otherwise.
  bool assign_model(const Eigen::Ref<const MatrixX<Scalar>>& Phi,
                    const Eigen::Ref<const MatrixX<Scalar>>& Gamma,
                    const Eigen::Ref<const MatrixX<Scalar>>& C) {
    return detail::assign_model_matrices(Phi_, Gamma_, C_, Phi, Gamma, C);
  }
  /// e ← y − y_op − C x̂. (The short vector operations of the step are plain loops: Eigen's
  /// assignment of dynamic vectors is an out-of-line call each, which costs more than P1's three
  /// entries; docs/performance.md.)
  void innovate(const Eigen::Ref<const VectorX<Scalar>>& y) {
    Scalar* e = this->e_.data();
    const Scalar* y0 = this->y_op_.data();
    for (Index i = 0; i < this->e_.size(); ++i) e[i] = y(i) - y0[i];
    gemv<Scalar>(C_.rows(), C_.cols(), C_.data(), C_.rows(), this->x_.data(), this->e_.data(),
                 Scalar(-1), true);
  }
  /// next ← Φ x̂ + Γ (u − u_op) + drive.
  void propagate(const Eigen::Ref<const VectorX<Scalar>>& u) {
    Scalar* du = this->du_.data();
    const Scalar* u0 = this->u_op_.data();
    for (Index i = 0; i < this->du_.size(); ++i) du[i] = u(i) - u0[i];
    Scalar* next = this->next_.data();
    const Scalar* drive = this->drive_.data();
    for (Index i = 0; i < this->next_.size(); ++i) next[i] = drive[i];
    gemv<Scalar>(Phi_.rows(), Phi_.cols(), Phi_.data(), Phi_.rows(), this->x_.data(),
                 this->next_.data(), Scalar(1), true);
    gemv<Scalar>(Gamma_.rows(), Gamma_.cols(), Gamma_.data(), Gamma_.rows(), this->du_.data(),
                 this->next_.data(), Scalar(1), true);
  }

  MatrixX<Scalar> Phi_, Gamma_, C_;
};

/// \brief A constant-gain estimator (filter gain M, predictor gain L): correct() applies M,
/// predict() adds (L − Φ M) e for the innovation e of the correct() since the last predict(),
/// so that correct + predict = update (steady Kalman filter, Luenberger estimator).
template <typename Scalar>
class GainEstimator : public ModelEstimatorCore<Scalar> {
 public:
  /// x̂ ← x̂ + M (y − y_op − C x̂): x̂[k|k]. Bad y: status, nothing changes.
  ObserverStatus correct(Eigen::Ref<const VectorX<Scalar>> y) override {
    settle();
    const ObserverStatus s = this->check_output(y);
    if (s != ObserverStatus::ok) return s;
    this->innovate(y);
    gemv<Scalar>(M_.rows(), M_.cols(), M_.data(), M_.rows(), this->e_.data(), this->x_.data(),
                 Scalar(1), true);
    corrected_ = true;
    return ObserverStatus::ok;
  }
  /// x̂ ← Φ x̂ + Γ (u − u_op) + drive [+ (L − Φ M) e after a correct()]: x̂[k+1|k].
  /// Without a correct() since the last predict() this is the open-loop prediction (a missed
  /// measurement). Bad u: status, nothing changes.
  ObserverStatus predict(Eigen::Ref<const VectorX<Scalar>> u) override {
    settle();
    const ObserverStatus s = this->check_input(u);
    if (s != ObserverStatus::ok) return s;
    time_update(u);
    return ObserverStatus::ok;
  }
  /// x̂ ← Φ x̂ + Γ (u − u_op) + drive + L (y − y_op − C x̂). Bad u or y: status, nothing changes.
  ObserverStatus update(Eigen::Ref<const VectorX<Scalar>> u,
                        Eigen::Ref<const VectorX<Scalar>> y) override {
    settle();
    ObserverStatus s = this->check_input(u);
    if (s == ObserverStatus::ok) s = this->check_output(y);
    if (s != ObserverStatus::ok) return s;
    this->innovate(y);
    this->propagate(u);
    gemv<Scalar>(L_.rows(), L_.cols(), L_.data(), L_.rows(), this->e_.data(), this->next_.data(),
                 Scalar(1), true);
    this->x_.swap(this->next_);
    corrected_ = false;
    return ObserverStatus::ok;
  }
  /// \copydoc StateEstimator::estimate
  const VectorX<Scalar>& estimate() const override {
    settle();
    return this->x_;
  }
  /// \copydoc StateEstimator::set_operating_point
  void set_operating_point(Eigen::Ref<const VectorX<Scalar>> u_op,
                           Eigen::Ref<const VectorX<Scalar>> y_op,
                           Eigen::Ref<const VectorX<Scalar>> drive) override {
    settle();  // a deferred prediction uses the operating point it was made with
    ModelEstimatorCore<Scalar>::set_operating_point(u_op, y_op, drive);
  }
  const MatrixX<Scalar>& filter_gain() const { return M_; }     ///< M, n x p (correct)
  const MatrixX<Scalar>& predictor_gain() const { return L_; }  ///< L, n x p (update)
  /// eig(Φ − L C): the poles of the prediction error x − x̂[k+1|k] (computed at construction).
  const VectorX<std::complex<Scalar>>& error_eigenvalues() const { return eig_; }

 protected:
  GainEstimator(const std::string& thing, const MatrixX<Scalar>& Phi, const MatrixX<Scalar>& Gamma,
                const MatrixX<Scalar>& C, const MatrixX<Scalar>& L, const MatrixX<Scalar>& M)
      : ModelEstimatorCore<Scalar>(thing, Phi, Gamma, C) {
    const Index n = Phi.rows(), p = C.rows();
    check_size(L, n, p, thing + ": L");
    check_size(M, n, p, thing + ": M");
    check_finite(L, thing + ": L");
    check_finite(M, thing + ": M");
    L_ = L;
    M_ = M;
    D_ = L - multiply(Phi, M);
    eig_ = general_eigenvalues<Scalar>(Phi - multiply(L, C));
    pu_.setZero(Gamma.cols());
  }
  // A copy is never deferred: the source's prediction is made first (see settle()).
  GainEstimator(const GainEstimator& o)
      : ModelEstimatorCore<Scalar>((o.settle(), o)),
        M_(o.M_),
        L_(o.L_),
        D_(o.D_),
        eig_(o.eig_),
        pu_(o.pu_),
        corrected_(o.corrected_) {}
  GainEstimator& operator=(const GainEstimator& o) {
    if (this != &o) {
      o.settle();
      ModelEstimatorCore<Scalar>::operator=(o);
      M_ = o.M_;
      L_ = o.L_;
      D_ = o.D_;
      eig_ = o.eig_;
      pu_ = o.pu_;
      corrected_ = o.corrected_;
      deferred_ = false;
    }
    return *this;
  }
  void on_reset() override {
    corrected_ = false;
    deferred_ = false;
  }
  // x̂ ← Φ x̂ + Γ (u − u_op) + drive [+ D e after a correction]: predict() without its checks.
  void time_update(const Eigen::Ref<const VectorX<Scalar>>& u) {
    this->propagate(u);
    if (corrected_)
      gemv<Scalar>(D_.rows(), D_.cols(), D_.data(), D_.rows(), this->e_.data(), this->next_.data(),
                   Scalar(1), true);
    this->x_.swap(this->next_);  // (same sizes: the storage is exchanged, nothing copied)
    corrected_ = false;
  }
  // A deferred prediction (deferred_: predict(pu_) is due) is made before anything reads or
  // changes the estimate. Only an estimator that TrackingMpc owns (never a const object) is
  // deferred — copies settle their source — so the const_cast modifies a non-const object.
  void settle() const {
    if (!deferred_) return;
    GainEstimator& self = const_cast<GainEstimator&>(*this);
    self.deferred_ = false;
    self.time_update(pu_);
  }

  // TrackingMpc composes the correction and prediction with its own maps (its gain_maps())
  // and sets the estimate, innovation and corrected_ as correct() / predict() would.
  template <typename S, typename Solver>
  friend class dmpc::TrackingMpc;

  MatrixX<Scalar> M_, L_, D_;  // D = L − Φ M
  VectorX<std::complex<Scalar>> eig_;
  // TrackingMpc defers a prediction: with x̂ = x̂[k|k] and the innovation set (corrected_), it
  // writes the input [u; v] (finite) to pu_ and sets deferred_; settle() makes the prediction
  // when the estimate is next read or changed — or it is never made, when the next TrackingMpc
  // step composes it with its correction (TrackingMpc::gain_maps()) and clears deferred_.
  VectorX<Scalar> pu_;
  bool corrected_ = false, deferred_ = false;
};

}  // namespace detail

/// \brief Steady-state Kalman filter: constant gains M, L from kalman() (the steady solution of
/// the filter Riccati equation), for x[k+1] = Φx + Γu + G w, y = C x + v, E[ww'] = W,
/// E[vv'] = V, E[wv'] = N.
///
/// correct(y): x̂[k|k] = x̂ + M e; predict(u): x̂[k+1|k] = Φ x̂[k|k] + Γ(u − u_op) + drive
/// + (L − Φ M) e (the cross-covariance term G N (C P C' + V)⁻¹ e, 0 when N = 0);
/// update(u, y): x̂[k+1|k] = Φ x̂ + Γ(u − u_op) + drive + L e, with e = y − y_op − C x̂.
template <typename Scalar = double>
class SteadyKalmanFilter : public detail::GainEstimator<Scalar> {
  using Base = detail::GainEstimator<Scalar>;

 public:
  /// \param Phi n x n, \param Gamma n x m, \param C p x n (the model), \param G n x q noise input,
  /// \param W q x q process-noise covariance (⪰ 0), \param V p x p measurement-noise covariance
  /// (≻ 0). Estimate starts at 0. Throws std::invalid_argument as kalman() (messages begin
  /// "SteadyKalmanFilter:"), e.g. for (C, Phi) not detectable.
  template <typename DPhi, typename DGamma, typename DC, typename DG, typename DW, typename DV>
  SteadyKalmanFilter(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
                     const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DG>& G,
                     const Eigen::MatrixBase<DW>& W, const Eigen::MatrixBase<DV>& V)
      : SteadyKalmanFilter(
            detail::dynamic_copy(Phi), detail::dynamic_copy(Gamma), detail::dynamic_copy(C),
            design(detail::dynamic_copy(Phi), detail::dynamic_copy(G), detail::dynamic_copy(C),
                   detail::dynamic_copy(W), detail::dynamic_copy(V),
                   MatrixX<Scalar>::Zero(G.cols(), C.rows()), false)) {}

  /// As above, with the cross covariance N = E[w v'] (q x p, [W N; N' V] ⪰ 0).
  template <typename DPhi, typename DGamma, typename DC, typename DG, typename DW, typename DV,
            typename DN>
  SteadyKalmanFilter(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
                     const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DG>& G,
                     const Eigen::MatrixBase<DW>& W, const Eigen::MatrixBase<DV>& V,
                     const Eigen::MatrixBase<DN>& N)
      : SteadyKalmanFilter(detail::dynamic_copy(Phi), detail::dynamic_copy(Gamma),
                           detail::dynamic_copy(C),
                           design(detail::dynamic_copy(Phi), detail::dynamic_copy(G),
                                  detail::dynamic_copy(C), detail::dynamic_copy(W),
                                  detail::dynamic_copy(V), detail::dynamic_copy(N), true)) {}

  /// The steady design: M, L, P (a priori), Z (a posteriori), eig(Φ − L C).
  const KalmanGains<Scalar>& gains() const { return gains_; }

  /// \copydoc StateEstimator::clone
  std::unique_ptr<StateEstimator<Scalar>> clone() const override {
    return std::make_unique<SteadyKalmanFilter>(*this);
  }

 private:
  static KalmanGains<Scalar> design(const MatrixX<Scalar>& Phi, const MatrixX<Scalar>& G,
                                    const MatrixX<Scalar>& C, const MatrixX<Scalar>& W,
                                    const MatrixX<Scalar>& V, const MatrixX<Scalar>& N,
                                    bool has_N) {
    return detail::kalman_core<Scalar>(Phi, G, C, W, V, N, has_N, "SteadyKalmanFilter");
  }
  SteadyKalmanFilter(const MatrixX<Scalar>& Phi, const MatrixX<Scalar>& Gamma,
                     const MatrixX<Scalar>& C, KalmanGains<Scalar> g)
      : Base("SteadyKalmanFilter", Phi, Gamma, C, g.L, g.M), gains_(std::move(g)) {}

  KalmanGains<Scalar> gains_;
};

/// \brief Time-varying Kalman filter: the gain follows the error covariance, which is updated
/// every step in Joseph form (symmetric and positive semidefinite by construction); from any
/// P0 ⪰ 0 it converges to the SteadyKalmanFilter's P and M whenever kalman() has a solution.
///
/// correct(y): S = C P C' + V (Cholesky in preallocated storage), M = P C' S⁻¹,
/// x̂ ← x̂ + M e, P ← (I − M C) P (I − M C)' + M V M' (= P[k|k]).
/// predict(u): after a correct(), L = (Φ P⁻ C' + G N) S⁻¹ (P⁻ the covariance before it),
/// x̂ ← Φ x̂ + Γ(u − u_op) + drive + G N S⁻¹ e,
/// P ← (Φ − L C) P⁻ (Φ − L C)' + [G −L] [W N; N' V] [G −L]' (= P[k+1|k]); without a correct()
/// (a missed measurement) x̂ ← Φ x̂ + Γ(u − u_op) + drive, P ← Φ P Φ' + G W G'.
/// update(u, y) is correct(y) then predict(u). O(n³) per step, no allocation.
template <typename Scalar = double>
class KalmanFilter : public detail::ModelEstimatorCore<Scalar> {
  using Base = detail::ModelEstimatorCore<Scalar>;

 public:
  /// \param Phi n x n, \param Gamma n x m, \param C p x n, \param G n x q, \param W q x q (⪰ 0),
  /// \param V p x p (≻ 0), \param P0 n x n initial covariance of x − x̂ (symmetric, ⪰ 0).
  /// Estimate starts at 0 with covariance P0. Throws std::invalid_argument naming the argument.
  template <typename DPhi, typename DGamma, typename DC, typename DG, typename DW, typename DV,
            typename DP>
  KalmanFilter(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
               const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DG>& G,
               const Eigen::MatrixBase<DW>& W, const Eigen::MatrixBase<DV>& V,
               const Eigen::MatrixBase<DP>& P0)
      : KalmanFilter(detail::dynamic_copy(Phi), detail::dynamic_copy(Gamma),
                     detail::dynamic_copy(C), detail::dynamic_copy(G), detail::dynamic_copy(W),
                     detail::dynamic_copy(V), detail::dynamic_copy(P0),
                     MatrixX<Scalar>::Zero(G.cols(), C.rows()), false) {}

  /// As above, with the cross covariance N = E[w v'] (q x p, [W N; N' V] ⪰ 0).
  template <typename DPhi, typename DGamma, typename DC, typename DG, typename DW, typename DV,
            typename DP, typename DN>
  KalmanFilter(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
               const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DG>& G,
               const Eigen::MatrixBase<DW>& W, const Eigen::MatrixBase<DV>& V,
               const Eigen::MatrixBase<DP>& P0, const Eigen::MatrixBase<DN>& N)
      : KalmanFilter(detail::dynamic_copy(Phi), detail::dynamic_copy(Gamma),
                     detail::dynamic_copy(C), detail::dynamic_copy(G), detail::dynamic_copy(W),
                     detail::dynamic_copy(V), detail::dynamic_copy(P0), detail::dynamic_copy(N),
                     true) {}

  /// \copydoc StateEstimator::correct
  /// Returns non_finite_input, changing nothing, also if C P C' + V is not positive definite
  /// (only possible once the covariance has overflowed).
  ObserverStatus correct(Eigen::Ref<const VectorX<Scalar>> y) override {
    const ObserverStatus s = this->check_output(y);
    if (s != ObserverStatus::ok) return s;
    return correct_checked(y);
  }
  /// \copydoc StateEstimator::predict
  ObserverStatus predict(Eigen::Ref<const VectorX<Scalar>> u) override {
    const ObserverStatus s = this->check_input(u);
    if (s != ObserverStatus::ok) return s;
    predict_checked(u);
    return ObserverStatus::ok;
  }
  /// correct(y) then predict(u); on a bad u or y nothing changes.
  ObserverStatus update(Eigen::Ref<const VectorX<Scalar>> u,
                        Eigen::Ref<const VectorX<Scalar>> y) override {
    ObserverStatus s = this->check_input(u);
    if (s == ObserverStatus::ok) s = this->check_output(y);
    if (s == ObserverStatus::ok) s = correct_checked(y);
    if (s != ObserverStatus::ok) return s;
    predict_checked(u);
    return ObserverStatus::ok;
  }

  /// The current error covariance: P[k|k] after correct(), P[k+1|k] after predict() / update().
  const MatrixX<Scalar>& covariance() const { return P_; }
  /// The filter gain M = P C'(C P C' + V)⁻¹ of the last correct() (0 before the first).
  const MatrixX<Scalar>& gain() const { return M_; }
  /// The predictor gain L of the last predict() after a correct() (0 before the first).
  const MatrixX<Scalar>& predictor_gain() const { return L_; }

  /// \copydoc StateEstimator::update_model
  bool update_model(Eigen::Ref<const MatrixX<Scalar>> Phi, Eigen::Ref<const MatrixX<Scalar>> Gamma,
                    Eigen::Ref<const MatrixX<Scalar>> C) override {
    return this->assign_model(Phi, Gamma, C);
  }
  /// True: the time-varying filter takes a new model at any step.
  bool accepts_model_updates() const override { return true; }

  /// Replaces the current covariance (n x n, symmetric, ⪰ 0). Set-up call: throws.
  template <typename DP>
  void set_covariance(const Eigen::MatrixBase<DP>& P) {
    const MatrixX<Scalar> Pd = detail::dynamic_copy(P);
    check_covariance(Pd, "P");
    P_ = Pd;
    detail::symmetrise_in_place(P_);
    corrected_ = false;
  }

  /// \copydoc StateEstimator::clone
  std::unique_ptr<StateEstimator<Scalar>> clone() const override {
    return std::make_unique<KalmanFilter>(*this);
  }

 protected:
  /// reset(x0) also restarts the covariance at P0.
  void on_reset() override {
    P_ = P0_;
    corrected_ = false;
  }

 private:
  KalmanFilter(const MatrixX<Scalar>& Phi, const MatrixX<Scalar>& Gamma, const MatrixX<Scalar>& C,
               const MatrixX<Scalar>& G, const MatrixX<Scalar>& W, const MatrixX<Scalar>& V,
               const MatrixX<Scalar>& P0, const MatrixX<Scalar>& N, bool has_N)
      : Base("KalmanFilter", Phi, Gamma, C) {
    const std::string& t = this->thing_;
    const Index n = Phi.rows(), p = C.rows();
    detail::require(G.rows() == n && G.cols() >= 1,
                    detail::cat(t, ": G: wrong size: expected ", n,
                                "xq with q >= 1 (rows of Phi), got ", G.rows(), "x", G.cols()));
    const Index q = G.cols();
    detail::check_finite(G, t + ": G");
    detail::check_size(W, q, q, t + ": W");
    detail::check_size(V, p, p, t + ": V");
    if (has_N) detail::check_size(N, q, p, t + ": N");
    detail::check_symmetric(W, t + ": W");
    detail::check_symmetric(V, t + ": V");
    if (has_N) detail::check_finite(N, t + ": N");
    detail::check_weights<Scalar>(W, V, N, has_N, t, "W", "V", "N");
    check_covariance(P0, "P0");
    Qd_ = detail::multiply(detail::multiply(G, W), detail::transposed(G));
    detail::symmetrise_in_place(Qd_);
    GN_ = has_N ? detail::multiply(G, N) : MatrixX<Scalar>::Zero(n, p);
    V_ = V;
    detail::symmetrise_in_place(V_);
    P0_ = P0;
    detail::symmetrise_in_place(P0_);
    P_ = P0_;
    Pprior_ = P0_;
    PCt_.setZero(n, p);
    S_.setZero(p, p);
    PCt_spare_.setZero(n, p);
    S_spare_.setZero(p, p);
    Mt_.setZero(p, n);
    Lt_.setZero(p, n);
    M_.setZero(n, p);
    L_.setZero(n, p);
    F_.setZero(n, n);
    T1_.setZero(n, n);
    T3_.setZero(n, n);
    T2_.setZero(n, p);
    w_.setZero(p, 1);
    work_.setZero(std::max(n, p));
  }

  void check_covariance(const MatrixX<Scalar>& P, const char* name) const {
    const std::string what = this->thing_ + ": " + name;
    detail::check_size(P, this->Phi_.rows(), this->Phi_.rows(), what);
    detail::check_symmetric(P, what);
    const VectorX<Scalar> ev = detail::symmetric_eigenvalues<Scalar>(P);
    const Scalar scale = std::max(std::abs(ev(0)), std::abs(ev(ev.size() - 1)));
    detail::require(
        ev(0) >= -Scalar(100) * Scalar(P.rows()) * Eigen::NumTraits<Scalar>::epsilon() * scale,
        detail::cat(what, ": not positive semidefinite (smallest eigenvalue ", ev(0), ")"));
  }

  // y already checked.
  ObserverStatus correct_checked(const Eigen::Ref<const VectorX<Scalar>>& y) {
    const MatrixX<Scalar>& C = this->C_;
    // into spare buffers first, so that a failed factorisation changes nothing
    detail::product_into<Scalar>(PCt_spare_, P_, C, true, Scalar(1), false, work_);
    S_spare_ = V_;
    detail::product_into<Scalar>(S_spare_, C, PCt_spare_, false, Scalar(1), true, work_);
    if (!detail::cholesky_in_place(S_spare_)) return ObserverStatus::non_finite_input;
    PCt_.swap(PCt_spare_);  // pointer swaps, no allocation
    S_.swap(S_spare_);
    this->innovate(y);
    Mt_ = PCt_.transpose();  // M' = S⁻¹ C P
    detail::cholesky_solve_in_place(S_, Mt_);
    M_ = Mt_.transpose();
    detail::gemv<Scalar>(M_.rows(), M_.cols(), M_.data(), M_.rows(), this->e_.data(),
                         this->x_.data(), Scalar(1), true);
    w_.col(0) = this->e_;  // S⁻¹ e, for the cross term of predict()
    detail::cholesky_solve_in_place(S_, w_);
    // Joseph form: P[k|k] = (I − M C) P (I − M C)' + M V M'
    F_.setIdentity();
    detail::product_into<Scalar>(F_, M_, C, false, Scalar(-1), true, work_);
    detail::product_into<Scalar>(T1_, F_, P_, false, Scalar(1), false, work_);
    Pprior_ = P_;
    detail::product_into<Scalar>(P_, T1_, F_, true, Scalar(1), false, work_);
    detail::product_into<Scalar>(T2_, M_, V_, false, Scalar(1), false, work_);
    detail::product_into<Scalar>(P_, T2_, M_, true, Scalar(1), true, work_);
    detail::symmetrise_in_place(P_);
    corrected_ = true;
    return ObserverStatus::ok;
  }

  // u already checked.
  void predict_checked(const Eigen::Ref<const VectorX<Scalar>>& u) {
    const MatrixX<Scalar>& Phi = this->Phi_;
    this->propagate(u);
    if (corrected_) {
      detail::gemv<Scalar>(GN_.rows(), GN_.cols(), GN_.data(), GN_.rows(), w_.data(),
                           this->next_.data(), Scalar(1), true);
      // L = (Φ P⁻ C' + G N) S⁻¹
      detail::product_into<Scalar>(T2_, Phi, PCt_, false, Scalar(1), false, work_);
      T2_ += GN_;
      Lt_ = T2_.transpose();
      detail::cholesky_solve_in_place(S_, Lt_);
      L_ = Lt_.transpose();
      // P = (Φ − L C) P⁻ (Φ − L C)' + G W G' − G N L' − L N'G' + L V L'
      F_ = Phi;
      detail::product_into<Scalar>(F_, L_, this->C_, false, Scalar(-1), true, work_);
      detail::product_into<Scalar>(T1_, F_, Pprior_, false, Scalar(1), false, work_);
      detail::product_into<Scalar>(P_, T1_, F_, true, Scalar(1), false, work_);
      P_ += Qd_;
      detail::product_into<Scalar>(T2_, L_, V_, false, Scalar(1), false, work_);
      detail::product_into<Scalar>(P_, T2_, L_, true, Scalar(1), true, work_);
      detail::product_into<Scalar>(T3_, GN_, L_, true, Scalar(1), false, work_);
      P_ -= T3_;
      P_ -= T3_.transpose();
    } else {
      detail::product_into<Scalar>(T1_, Phi, P_, false, Scalar(1), false, work_);
      detail::product_into<Scalar>(P_, T1_, Phi, true, Scalar(1), false, work_);
      P_ += Qd_;
    }
    detail::symmetrise_in_place(P_);
    this->x_.swap(this->next_);  // (same sizes: the storage is exchanged)
    corrected_ = false;
  }

  MatrixX<Scalar> Qd_, GN_, V_, P0_;   // G W G', G N, V, P0
  MatrixX<Scalar> P_, Pprior_;         // current covariance, covariance before the last correct
  MatrixX<Scalar> PCt_, S_, Mt_, Lt_;  // P⁻C', Cholesky factor of C P⁻C' + V, M', L'
  MatrixX<Scalar> PCt_spare_, S_spare_;
  MatrixX<Scalar> M_, L_, F_, T1_, T2_, T3_, w_;
  VectorX<Scalar> work_;  // a row of a right-hand factor (product_into)
  bool corrected_ = false;
};

/// \brief Luenberger state estimator with constant gains: predictor gain L (update():
/// x̂[k+1|k] = Φ x̂ + Γ(u − u_op) + drive + L e, error dynamics Φ − L C) and filter gain M
/// (correct(): x̂[k|k] = x̂ + M e); predict() adds (L − Φ M) e after a correct(), so
/// correct + predict = update for any pair (M, L).
template <typename Scalar = double>
class LuenbergerEstimator : public detail::GainEstimator<Scalar> {
  using Base = detail::GainEstimator<Scalar>;

 public:
  /// Predictor estimator from L (n x p) with M = 0: correct() records the innovation only and
  /// predict() applies L to it. Model Phi n x n, Gamma n x m, C p x n.
  template <typename DPhi, typename DGamma, typename DC, typename DL>
  LuenbergerEstimator(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
                      const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DL>& L)
      : Base("LuenbergerEstimator", detail::dynamic_copy(Phi), detail::dynamic_copy(Gamma),
             detail::dynamic_copy(C), detail::dynamic_copy(L),
             MatrixX<Scalar>::Zero(L.rows(), L.cols())) {}

  /// Estimator with both gains: predictor gain L and filter gain M (n x p each;
  /// L = Φ M for a current estimator).
  template <typename DPhi, typename DGamma, typename DC, typename DL, typename DM>
  LuenbergerEstimator(const Eigen::MatrixBase<DPhi>& Phi, const Eigen::MatrixBase<DGamma>& Gamma,
                      const Eigen::MatrixBase<DC>& C, const Eigen::MatrixBase<DL>& L,
                      const Eigen::MatrixBase<DM>& M)
      : Base("LuenbergerEstimator", detail::dynamic_copy(Phi), detail::dynamic_copy(Gamma),
             detail::dynamic_copy(C), detail::dynamic_copy(L), detail::dynamic_copy(M)) {}

  /// \brief Designs the gains by pole placement (observer_gain) and builds the estimator.
  ///
  /// LuenbergerForm::current (default): M = observer_gain(Φ, C Φ, poles), L = Φ M, so that both
  /// the a posteriori error (Φ − M C Φ) and the prediction error (Φ − L C) have the poles; needs
  /// (C Φ, Φ) observable (Φ singular may prevent it: use the predictor form).
  /// LuenbergerForm::predictor: L = observer_gain(Φ, C, poles), M = 0.
  /// `poles`: n values, real or complex (self-conjugate), typically |poles| < 1.
  template <typename DPhi, typename DGamma, typename DC, typename DP>
  static LuenbergerEstimator from_poles(const Eigen::MatrixBase<DPhi>& Phi,
                                        const Eigen::MatrixBase<DGamma>& Gamma,
                                        const Eigen::MatrixBase<DC>& C,
                                        const Eigen::MatrixBase<DP>& poles,
                                        LuenbergerForm form = LuenbergerForm::current) {
    const MatrixX<Scalar> Ph = detail::dynamic_copy(Phi), Ga = detail::dynamic_copy(Gamma),
                          Cd = detail::dynamic_copy(C);
    const std::string thing = "LuenbergerEstimator::from_poles";
    detail::check_estimator_model<Scalar>(Ph, Ga, Cd, thing);
    if (form == LuenbergerForm::predictor)
      return LuenbergerEstimator(Ph, Ga, Cd, MatrixX<Scalar>(observer_gain(Ph, Cd, poles)));
    MatrixX<Scalar> M;
    try {
      M = observer_gain(Ph, detail::multiply(Cd, Ph), poles);
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what(), prefix = "dmpc: ";
      detail::require(false, detail::cat(thing, " (current form, poles of Phi - M C Phi): ",
                                         what.compare(0, prefix.size(), prefix) == 0
                                             ? what.substr(prefix.size())
                                             : what));
    }
    return LuenbergerEstimator(Ph, Ga, Cd, detail::multiply(Ph, M), M);
  }

  /// \copydoc StateEstimator::clone
  std::unique_ptr<StateEstimator<Scalar>> clone() const override {
    return std::make_unique<LuenbergerEstimator>(*this);
  }
};

/// \brief "The state is measured": y = x (outputs() = states() = n). correct(y) sets
/// x̂ = y − y_op; predict(u) checks u and keeps x̂ (there is no model); update(u, y) is
/// correct(y) after checking u. The innovation is y − y_op − x̂ (the previous estimate).
template <typename Scalar = double>
class MeasuredState : public detail::EstimatorCore<Scalar> {
  using Base = detail::EstimatorCore<Scalar>;

 public:
  /// \param n states (= outputs, >= 1), \param m inputs (>= 0). Throws std::invalid_argument.
  MeasuredState(Index n, Index m) : Base("MeasuredState", check_n(n), check_m(m), n) {}

  /// \copydoc StateEstimator::correct
  ObserverStatus correct(Eigen::Ref<const VectorX<Scalar>> y) override {
    const ObserverStatus s = this->check_output(y);
    if (s != ObserverStatus::ok) return s;
    this->e_ = y - this->y_op_;
    this->e_ -= this->x_;
    this->x_ = y - this->y_op_;
    return ObserverStatus::ok;
  }
  /// Checks u; the estimate stays (the state is measured at the next correct()).
  ObserverStatus predict(Eigen::Ref<const VectorX<Scalar>> u) override {
    return this->check_input(u);
  }
  /// correct(y) after checking u; on a bad u or y nothing changes.
  ObserverStatus update(Eigen::Ref<const VectorX<Scalar>> u,
                        Eigen::Ref<const VectorX<Scalar>> y) override {
    const ObserverStatus s = this->check_input(u);
    if (s != ObserverStatus::ok) return s;
    return correct(y);
  }
  /// \copydoc StateEstimator::clone
  std::unique_ptr<StateEstimator<Scalar>> clone() const override {
    return std::make_unique<MeasuredState>(*this);
  }
  /// There is no model to replace: true for finite Φ (n x n), Γ (n x m), C (n x n), which are
  /// not used.
  bool update_model(Eigen::Ref<const MatrixX<Scalar>> Phi, Eigen::Ref<const MatrixX<Scalar>> Gamma,
                    Eigen::Ref<const MatrixX<Scalar>> C) override {
    const Index n = this->states(), m = this->inputs();
    return Phi.rows() == n && Phi.cols() == n && Gamma.rows() == n && Gamma.cols() == m &&
           C.rows() == n && C.cols() == n && detail::all_finite(Phi) && detail::all_finite(Gamma) &&
           detail::all_finite(C);
  }
  /// True (see update_model()).
  bool accepts_model_updates() const override { return true; }

 private:
  static Index check_n(Index n) {
    detail::require(n >= 1, detail::cat("MeasuredState: n: must be >= 1, got ", n));
    return n;
  }
  static Index check_m(Index m) {
    detail::require(m >= 0, detail::cat("MeasuredState: m: must be >= 0, got ", m));
    return m;
  }
};

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(void detail::product_into<double>(MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, bool, double, bool, VectorX<double>&))
DMPC_EXTERN_TEMPLATE(void detail::check_estimator_model<double>(const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, const std::string&))
// clang-format on

}  // namespace dmpc
