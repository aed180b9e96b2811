#pragma once
/// \file
/// \brief Closed-loop simulation: a controller against a plant (a dmpc model, a transfer-function
/// plant through its c2d model, or a user's nonlinear function) for N steps with references,
/// unmeasured input / output disturbances and measurement noise, logging the time series
/// (t, u, y, x, r, status, fallback, solve time). The CSV writer is in closed_loop_csv.hpp.
///
/// Simulation knows models, not controllers: the controller is any type with
/// `QpStatus step(meas, r)`, `input()` and `used_fallback()` (Controller, TrackingMpc, ...).

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <random>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/model.hpp"
#include "dmpc/qp/status.hpp"
#include "dmpc/simulation.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// \brief A linear plant x[k+1] = Φ x[k] + Γ u[k], y[k] = C x[k] made from any DiscreteModel
/// (a transfer-function plant enters as the DiscreteModel its c2d returns); dynamic-size copies.
/// \tparam Scalar float or double
template <typename Scalar = double>
class LinearPlant {
 public:
  using Vector = VectorX<Scalar>;  ///< x (n), u (m) or y (p)
  using Matrix = MatrixX<Scalar>;  ///< Φ, Γ, C

  /// \param model the plant's model (copied); \param x0 initial state (n)
  /// \throws std::invalid_argument when x0 does not have n entries
  template <int N, int M, int P, typename DX>
  LinearPlant(const DiscreteModel<Scalar, N, M, P>& model, const Eigen::MatrixBase<DX>& x0)
      : Phi_(model.Phi()), Gamma_(model.Gamma()), C_(model.C()), h_(model.sample_time()) {
    reset(x0);
  }

  Index states() const { return Phi_.rows(); }    ///< n
  Index inputs() const { return Gamma_.cols(); }  ///< m
  Index outputs() const { return C_.rows(); }     ///< p
  Scalar sample_time() const { return h_; }       ///< the model's h (0 if it has none)
  const Vector& state() const { return x_; }      ///< x[k]
  Vector output() const { return C_ * x_; }       ///< y[k] = C x[k] (p)

  /// x ← Φ x + Γ u with u (m) held over one sample.
  /// \throws std::invalid_argument when u does not have m entries
  template <typename DU>
  void step(const Eigen::MatrixBase<DU>& u) {
    detail::check_size(u, inputs(), 1, "LinearPlant::step: u");
    next_.noalias() = Phi_ * x_;
    next_.noalias() += Gamma_ * u;
    x_.swap(next_);
  }

  /// Restarts from x0 (n). \throws std::invalid_argument on a wrong size
  template <typename DX>
  void reset(const Eigen::MatrixBase<DX>& x0) {
    detail::check_size(x0, states(), 1, "LinearPlant: x0");
    x_ = x0;
    next_.resize(states());
  }

 private:
  Matrix Phi_, Gamma_, C_;
  Scalar h_;
  Vector x_, next_;
};

/// \brief A user's nonlinear plant: continuous x' = f(x, u) sampled with a zero-order hold
/// (ContinuousPlant: RK4 or Euler with sub-steps), or discrete x[k+1] = f(x[k], u[k]); output
/// y = g(x) (an empty g means y = x).
/// \tparam Scalar float or double
template <typename Scalar = double>
class NonlinearPlant {
 public:
  using Vector = VectorX<Scalar>;                                        ///< x, u or y
  using Dynamics = std::function<Vector(const Vector&, const Vector&)>;  ///< f(x, u)
  using OutputMap = std::function<Vector(const Vector&)>;                ///< g(x) → y (p)

  /// \brief x' = f(x, u), u held over each sample of h seconds (one ContinuousPlant step).
  /// \param f right-hand side (n); \param g output map (empty: y = x); \param x0 initial state
  /// \param nu inputs m; \param h sample time > 0; \param method scheme; \param substeps per sample
  /// \throws std::invalid_argument naming the argument on an empty f, h <= 0, or f(x0, 0), g(x0)
  /// of wrong size
  template <typename DX>
  static NonlinearPlant continuous(Dynamics f, OutputMap g, const Eigen::MatrixBase<DX>& x0,
                                   Index nu, Scalar h, Integration method = Integration::rk4,
                                   int substeps = 1) {
    detail::check_sample_time(h, "NonlinearPlant::continuous");
    NonlinearPlant plant(std::move(f), std::move(g), x0, nu, h);
    plant.ct_.emplace(plant.f_, x0, nu, h, method, substeps);
    return plant;
  }

  /// \brief x[k+1] = f(x[k], u[k]); `h` only labels time in the log (0: none).
  /// \throws std::invalid_argument as continuous() (h must be finite and >= 0)
  template <typename DX>
  static NonlinearPlant discrete(Dynamics f, OutputMap g, const Eigen::MatrixBase<DX>& x0, Index nu,
                                 Scalar h = Scalar(0)) {
    return NonlinearPlant(std::move(f), std::move(g), x0, nu, h);
  }

  Index states() const { return n_; }                              ///< n
  Index inputs() const { return m_; }                              ///< m
  Index outputs() const { return p_; }                             ///< p
  Scalar sample_time() const { return h_; }                        ///< h (0: none given)
  const Vector& state() const { return ct_ ? ct_->state() : x_; }  ///< x[k]
  Vector output() const { return g_ ? g_(state()) : state(); }     ///< y[k] = g(x[k])

  /// Advances one sample with u (m) held. \throws std::invalid_argument on a wrong size of u or
  /// of a discrete f's answer
  template <typename DU>
  void step(const Eigen::MatrixBase<DU>& u) {
    detail::check_size(u, m_, 1, "NonlinearPlant::step: u");
    if (ct_) {
      ct_->step(u);
      return;
    }
    Vector next = f_(x_, u);
    detail::check_size(next, n_, 1, "NonlinearPlant::step: f(x, u)");
    x_.swap(next);
  }

  /// Restarts from x0 (n). \throws std::invalid_argument on a wrong size
  template <typename DX>
  void reset(const Eigen::MatrixBase<DX>& x0) {
    detail::check_size(x0, n_, 1, "NonlinearPlant: x0");
    if (ct_) ct_->reset(x0);
    x_ = x0;
  }

 private:
  template <typename DX>
  NonlinearPlant(Dynamics f, OutputMap g, const Eigen::MatrixBase<DX>& x0, Index nu, Scalar h)
      : f_(std::move(f)), g_(std::move(g)), x_(column(x0)), n_(x0.rows()), m_(nu), p_(0), h_(h) {
    detail::require(static_cast<bool>(f_), "NonlinearPlant: f: empty callable");
    detail::require(nu >= 1, detail::cat("NonlinearPlant: nu: must be >= 1, got ", nu));
    detail::require(std::isfinite(double(h)) && h >= Scalar(0),
                    detail::cat("NonlinearPlant: h: must be finite and >= 0, got ", h));
    detail::check_size(f_(x_, Vector::Zero(nu)), n_, 1, "NonlinearPlant: f(x0, 0)");
    p_ = output().size();
    detail::require(p_ >= 1, "NonlinearPlant: g: g(x0) must have at least one entry");
  }

  // x0 as the state vector, checked before it is copied.
  template <typename DX>
  static Vector column(const Eigen::MatrixBase<DX>& x0) {
    detail::require(x0.cols() == 1 && x0.rows() >= 1,
                    detail::cat("NonlinearPlant: x0: expected a column vector (n >= 1), got ",
                                x0.rows(), "x", x0.cols()));
    return x0;
  }

  Dynamics f_;
  OutputMap g_;
  std::optional<ContinuousPlant<Scalar>> ct_;
  Vector x_;  // the state of a discrete plant
  Index n_, m_, p_;
  Scalar h_;
};

namespace detail {
/// A signal over the steps of a run: zero, one constant vector, a matrix with one column per
/// step, or a function of k; resolved to a rows x steps matrix before the loop starts.
template <typename Scalar>
struct Signal {
  MatrixX<Scalar> values;                          // rows x 1 (constant) or rows x N
  std::function<VectorX<Scalar>(Index)> function;  // k → value, when set
  bool given = false;

  MatrixX<Scalar> resolve(Index rows, Index steps, const std::string& name) const {
    if (!given) return MatrixX<Scalar>::Zero(rows, steps);
    if (function) return sample(rows, steps, name);
    const bool ok = values.rows() == rows && (values.cols() == 1 || values.cols() == steps);
    require(ok, cat(name, ": wrong size: expected ", rows, "x1 (constant) or ", rows, "x", steps,
                    " (one column per step), got ", values.rows(), "x", values.cols()));
    if (values.cols() == steps) return values;
    return values.col(0).replicate(1, steps);
  }
  MatrixX<Scalar> sample(Index rows, Index steps, const std::string& name) const {
    MatrixX<Scalar> out(rows, steps);
    for (Index k = 0; k < steps; ++k) {
      const VectorX<Scalar> v = function(k);
      require(v.size() == rows,
              cat(name, "(k) at k = ", k, ": wrong size: expected ", rows, ", got ", v.size()));
      out.col(k) = v;
    }
    return out;
  }
};
}  // namespace detail

/// \brief What a closed-loop run meets: references, unmeasured disturbances, measurement noise,
/// what the controller measures, and extra columns to record. Every signal defaults to zero.
///
/// A signal is given as one constant vector, a matrix with one column per step, or a function
/// k → vector; sizes are checked by simulate_loop() before the first step.
/// \tparam Scalar float or double (the plant's)
template <typename Scalar = double>
class Scenario {
 public:
  using Vector = VectorX<Scalar>;                   ///< one sample of a signal
  using Matrix = MatrixX<Scalar>;                   ///< one column per step
  using Function = std::function<Vector(Index k)>;  ///< a signal as a function of the step k
  using Recorder = std::function<Vector(Index k)>;  ///< extra columns after step k's solve

  /// Reference r[k] (p): a p-vector or a p x N matrix. \param r the reference
  template <typename D>
  Scenario& reference(const Eigen::MatrixBase<D>& r) {
    return set(r_, r);
  }
  /// Reference r[k] = r(k) (p). \param r the reference as a function of k
  Scenario& reference(Function r) { return set(r_, std::move(r)); }
  /// Unmeasured input disturbance du[k] (m): the plant is driven by u[k] + du[k]. \param du it
  template <typename D>
  Scenario& input_disturbance(const Eigen::MatrixBase<D>& du) {
    return set(du_, du);
  }
  /// Input disturbance du[k] = du(k) (m). \param du it as a function of k
  Scenario& input_disturbance(Function du) { return set(du_, std::move(du)); }
  /// Unmeasured output disturbance dy[k] (p), added to the measured output. \param dy it
  template <typename D>
  Scenario& output_disturbance(const Eigen::MatrixBase<D>& dy) {
    return set(dy_, dy);
  }
  /// Output disturbance dy[k] = dy(k) (p). \param dy it as a function of k
  Scenario& output_disturbance(Function dy) { return set(dy_, std::move(dy)); }

  /// \brief Gaussian measurement noise: n_i[k] = σ_i · Scalar(z), z drawn from
  /// std::normal_distribution<double>(0, 1) on std::mt19937_64(seed), in the order k = 0, 1, ...
  /// and i = 1..p within a step (one draw per output and step, also where σ_i = 0).
  /// Reproducible for one standard library. \param sigma σ (p, finite, >= 0) \param seed seed
  template <typename D>
  Scenario& gaussian_noise(const Eigen::MatrixBase<D>& sigma, std::uint64_t seed) {
    sigma_ = sigma;
    seed_ = seed;
    noise_ = detail::Signal<Scalar>{};
    return *this;
  }
  /// Measurement noise given sample by sample (p x N, or p: constant). \param noise it
  template <typename D>
  Scenario& measurement_noise(const Eigen::MatrixBase<D>& noise) {
    sigma_.resize(0);
    return set(noise_, noise);
  }

  /// The controller measures the plant state x[k] instead of the output (a Controller, a
  /// state_measured TrackingMpc); y is still logged as measured. \param on whether it does
  Scenario& measure_state(bool on = true) {
    measure_state_ = on;
    return *this;
  }
  /// Sample time of the log's t = k h (default: the plant's; 1 if neither is > 0). \param h it
  Scenario& sample_time(Scalar h) {
    h_ = h;
    return *this;
  }
  /// \brief Extra log columns: `record(k)` (one entry per name) is called after the controller's
  /// step k, before the plant moves (e.g. an estimate). \param names column names \param record it
  Scenario& record(std::vector<std::string> names, Recorder record) {
    extra_names_ = std::move(names);
    recorder_ = std::move(record);
    return *this;
  }

  bool state_measured() const { return measure_state_; }  ///< see measure_state()
  Scalar sample_time() const { return h_; }               ///< 0 unless set
  const std::vector<std::string>& extra_names() const { return extra_names_; }  ///< see record()
  const Recorder& recorder() const { return recorder_; }                        ///< see record()

  /// The signals of a run resolved to matrices, one column per step.
  struct Resolved {
    Matrix r;      ///< p x N references
    Matrix du;     ///< m x N input disturbances
    Matrix dy;     ///< p x N output disturbances
    Matrix noise;  ///< p x N measurement noise
  };
  /// \brief Every signal as a matrix for a run of `steps` on a plant with m inputs, p outputs.
  /// \throws std::invalid_argument naming the signal, the expected and the given size
  Resolved resolve(Index m, Index p, Index steps) const {
    Resolved s;
    s.r = r_.resolve(p, steps, "simulate_loop: scenario.reference");
    s.du = du_.resolve(m, steps, "simulate_loop: scenario.input_disturbance");
    s.dy = dy_.resolve(p, steps, "simulate_loop: scenario.output_disturbance");
    s.noise = sigma_.size() > 0 ? gaussian(p, steps)
                                : noise_.resolve(p, steps, "simulate_loop: scenario.noise");
    return s;
  }

 private:
  template <typename D>
  Scenario& set(detail::Signal<Scalar>& s, const Eigen::MatrixBase<D>& v) {
    s = detail::Signal<Scalar>{};
    s.values = v;
    s.given = true;
    return *this;
  }
  Scenario& set(detail::Signal<Scalar>& s, Function f) {
    detail::require(static_cast<bool>(f), "Scenario: empty signal function");
    s = detail::Signal<Scalar>{};
    s.function = std::move(f);
    s.given = true;
    return *this;
  }
  Matrix gaussian(Index p, Index steps) const {
    detail::require(sigma_.size() == p,
                    detail::cat("simulate_loop: scenario.gaussian_noise: sigma: wrong size: "
                                "expected ",
                                p, ", got ", sigma_.size()));
    for (Index i = 0; i < p; ++i)
      detail::require(std::isfinite(double(sigma_(i))) && sigma_(i) >= Scalar(0),
                      detail::cat("simulate_loop: scenario.gaussian_noise: sigma(", i,
                                  ") must be finite and >= 0, got ", sigma_(i)));
    std::mt19937_64 gen(seed_);
    std::normal_distribution<double> z(0.0, 1.0);
    Matrix out(p, steps);
    for (Index k = 0; k < steps; ++k)
      for (Index i = 0; i < p; ++i) out(i, k) = sigma_(i) * static_cast<Scalar>(z(gen));
    return out;
  }

  detail::Signal<Scalar> r_, du_, dy_, noise_;
  Vector sigma_;
  std::uint64_t seed_ = 0;
  bool measure_state_ = false;
  Scalar h_ = Scalar(0);
  std::vector<std::string> extra_names_;
  Recorder recorder_;
};

/// \brief The time series of a closed-loop run of N steps; column k is step k.
/// \tparam Scalar float or double
template <typename Scalar = double>
struct ClosedLoopLog {
  VectorX<Scalar> T;                     ///< t_k = k h (N)
  MatrixX<Scalar> U;                     ///< u[k], computed from Y.col(k) and applied (m x N)
  MatrixX<Scalar> Y;                     ///< measured y[k] = g(x[k]) + dy[k] + noise[k] (p x N)
  MatrixX<Scalar> X;                     ///< plant state x[k] at t_k, before the step (n x N)
  MatrixX<Scalar> R;                     ///< reference r[k] (p x N)
  std::vector<QpStatus> status;          ///< the controller's status at step k
  std::vector<bool> fallback;            ///< whether step k applied the controller's fallback
  std::vector<double> solve_seconds;     ///< wall time of the controller's step k (steady clock)
  std::vector<std::string> extra_names;  ///< names of the recorded extra columns
  MatrixX<Scalar> extra;                 ///< extra columns (one row per name) x N

  Index steps() const { return T.size(); }  ///< N

  /// How many steps ended with status `s`. \param s the status
  Index count(QpStatus s) const {
    Index c = 0;
    for (QpStatus q : status) c += q == s ? 1 : 0;
    return c;
  }
  /// How many steps applied the fallback.
  Index fallbacks() const {
    Index c = 0;
    for (bool f : fallback) c += f ? 1 : 0;
    return c;
  }
  /// max |y_i[k] − r_i[k]| over the steps k >= k0 (0 when there are none). \param k0 first step
  Scalar max_abs_error_after(Index k0) const {
    Scalar e(0);
    for (Index k = k0 < 0 ? 0 : k0; k < steps(); ++k)
      e = std::max(e, detail::max_abs(Y.col(k) - R.col(k)));
    return e;
  }
};

namespace detail {
/// The log's storage for n states, m inputs, p outputs, N steps and the scenario's extras.
template <typename Scalar>
ClosedLoopLog<Scalar> sized_log(Index n, Index m, Index p, Index steps,
                                const std::vector<std::string>& extra) {
  ClosedLoopLog<Scalar> log;
  log.T.resize(steps);
  log.U.resize(m, steps);
  log.Y.resize(p, steps);
  log.X.resize(n, steps);
  log.R.resize(p, steps);
  log.status.reserve(static_cast<std::size_t>(steps));
  log.fallback.reserve(static_cast<std::size_t>(steps));
  log.solve_seconds.reserve(static_cast<std::size_t>(steps));
  log.extra_names = extra;
  log.extra.resize(static_cast<Index>(extra.size()), steps);
  return log;
}

/// Step k of the controller on `meas` and r[k], timed (steady clock); its status, fallback
/// flag, time and input u[k] into the log.
template <typename Ctrl, typename Vec, typename Ref, typename Scalar>
void control_step(Ctrl& controller, const Vec& meas, const Ref& r, Index k,
                  ClosedLoopLog<Scalar>& log) {
  const auto t0 = std::chrono::steady_clock::now();
  const QpStatus s = controller.step(meas, r);
  const auto t1 = std::chrono::steady_clock::now();
  log.status.push_back(s);
  log.fallback.push_back(controller.used_fallback());
  log.solve_seconds.push_back(std::chrono::duration<double>(t1 - t0).count());
  log.U.col(k) = controller.input();
}

/// y_meas[k] = plant output + dy[k] + noise[k], evaluated left to right.
template <typename Plant, typename Resolved, typename Vec>
void measure(const Plant& plant, const Resolved& s, Index k, Vec& y) {
  y = plant.output();
  y += s.dy.col(k);
  y += s.noise.col(k);
}

/// The log's sample time: the scenario's, else the plant's, else 1 (t counts samples).
template <typename Scalar, typename Plant>
Scalar log_sample_time(const Scenario<Scalar>& sc, const Plant& plant) {
  if (sc.sample_time() > Scalar(0)) return sc.sample_time();
  return plant.sample_time() > Scalar(0) ? Scalar(plant.sample_time()) : Scalar(1);
}

/// The scenario's extra columns at step k into log.extra.
template <typename Scalar>
void record_extra(const Scenario<Scalar>& sc, Index k, ClosedLoopLog<Scalar>& log) {
  if (!sc.recorder()) return;
  const VectorX<Scalar> v = sc.recorder()(k);
  check_size(v, log.extra.rows(), 1, cat("simulate_loop: scenario.record(k) at k = ", k));
  log.extra.col(k) = v;
}
}  // namespace detail

/// The scalar type of a plant: that of its `state()`.
template <typename Plant>
using PlantScalar = typename std::decay_t<decltype(std::declval<const Plant&>().state())>::Scalar;

/// \brief Runs `controller` against `plant` for `steps` samples under `scenario` and returns the
/// log. For k = 0..N−1: y_meas[k] = plant.output() + dy[k] + noise[k] (left to right);
/// `controller.step(y_meas[k], r[k])` (or `step(x[k], r[k])` with Scenario::measure_state());
/// u[k] = controller.input(); the plant steps with u[k] + du[k] held over [k h, (k+1) h).
/// Afterwards the plant holds x[N].
///
/// The plant is any type with `states()`, `inputs()`, `outputs()`, `sample_time()`,
/// `state()`, `output()`, `step(u)` (LinearPlant, NonlinearPlant); the controller any type with
/// `step(meas, r)` returning a QpStatus, `input()` and `used_fallback()` (Controller,
/// TrackingMpc). \param controller it \param plant it \param steps N >= 0 \param scenario it
/// \throws std::invalid_argument naming the argument (steps < 0, a controller input size other
/// than the plant's m, a scenario signal of wrong size) before the first step
template <typename Ctrl, typename Plant>
ClosedLoopLog<PlantScalar<Plant>> simulate_loop(Ctrl& controller, Plant& plant, Index steps,
                                                const Scenario<PlantScalar<Plant>>& scenario = {}) {
  using Scalar = PlantScalar<Plant>;
  const Index n = plant.states(), m = plant.inputs(), p = plant.outputs();
  detail::require(steps >= 0, detail::cat("simulate_loop: steps: must be >= 0, got ", steps));
  detail::require(controller.input().size() == m,
                  detail::cat("simulate_loop: controller: input() has ", controller.input().size(),
                              " entries, expected ", m, " (the plant's inputs)"));
  const auto s = scenario.resolve(m, p, steps);
  ClosedLoopLog<Scalar> log = detail::sized_log<Scalar>(n, m, p, steps, scenario.extra_names());
  const Scalar h = detail::log_sample_time(scenario, plant);
  VectorX<Scalar> y(p), u(m);
  for (Index k = 0; k < steps; ++k) {
    log.T(k) = Scalar(k) * h;
    log.X.col(k) = plant.state();
    log.R.col(k) = s.r.col(k);
    detail::measure(plant, s, k, y);
    log.Y.col(k) = y;
    if (scenario.state_measured())
      detail::control_step(controller, plant.state(), s.r.col(k), k, log);
    else
      detail::control_step(controller, y, s.r.col(k), k, log);
    detail::record_extra(scenario, k, log);
    u = controller.input();
    u += s.du.col(k);
    plant.step(u);
  }
  return log;
}

}  // namespace dmpc
