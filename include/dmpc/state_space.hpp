#pragma once
/// \file
/// \brief Linear state-space models with dead time — MATLAB's `ss(A, B, C, D)` with `InputDelay`
/// and `OutputDelay` — their minimal realisation (`minreal`), `dcgain` and poles, and the
/// zero-order-hold discretisation with every delay absorbed into shift states (`c2d` followed
/// by `absorbDelay`), exact for delays that are not multiples of the sample time.
///
/// A design-time header: every matrix is run-time sized and every function allocates.

#include <Eigen/Core>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/delay_assembly.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/model.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// \brief A linear model x' = A x + B u (continuous, sample time 0) or x⁺ = A x + B u (discrete,
/// sample time T > 0), y = C x + D u, with dead time on each input and each output: the input
/// j reaches the dynamics τ_in,j late and the output i is measured τ_out,i late (MATLAB's
/// `InputDelay`, `OutputDelay`).
///
/// Delays are in seconds for a continuous model and in samples (whole numbers) for a discrete
/// one. A model may have no state (n = 0, a static gain D).
template <typename Scalar = double>
class StateSpace {
 public:
  using Matrix = MatrixX<Scalar>;  ///< run-time sized matrix
  using Vector = VectorX<Scalar>;  ///< run-time sized vector

  /// \brief From A (n x n), B (n x m), C (p x n), D (p x m) and the sample time (0: continuous).
  /// \throws std::invalid_argument naming the matrix whose size or entries are wrong
  StateSpace(const Matrix& A, const Matrix& B, const Matrix& C, const Matrix& D,
             Scalar sample_time = Scalar(0))
      : A_(A), B_(B), C_(C), D_(D), Ts_(sample_time) {
    detail::check_square(A, "StateSpace: A");
    const Index n = A.rows();
    detail::require(D.rows() >= 1 && D.cols() >= 1,
                    detail::cat("StateSpace: D: must be p x m with p, m >= 1 (it sets the ",
                                "numbers of outputs and inputs), got ", D.rows(), "x", D.cols()));
    detail::check_size(B, n, D.cols(), "StateSpace: B (n x m: rows of A, columns of D)");
    detail::check_size(C, D.rows(), n, "StateSpace: C (p x n: rows of D, rows of A)");
    detail::check_finite(A, "StateSpace: A");
    detail::check_finite(B, "StateSpace: B");
    detail::check_finite(C, "StateSpace: C");
    detail::check_finite(D, "StateSpace: D");
    detail::require(std::isfinite(double(sample_time)) && sample_time >= Scalar(0),
                    detail::cat("StateSpace: sample time must be finite and >= 0 (0: ",
                                "continuous), got ", sample_time));
    in_delay_ = Vector::Zero(D.cols());
    out_delay_ = Vector::Zero(D.rows());
  }

  /// Dead time of each input (m entries, ≥ 0; seconds, or whole samples when discrete).
  StateSpace& input_delay(const Vector& tau) {
    in_delay_ = checked_delays(tau, inputs(), "input_delay (one per input)");
    return *this;
  }
  /// Dead time of each output (p entries, ≥ 0; seconds, or whole samples when discrete).
  StateSpace& output_delay(const Vector& tau) {
    out_delay_ = checked_delays(tau, outputs(), "output_delay (one per output)");
    return *this;
  }

  const Matrix& A() const { return A_; }                      ///< A, n x n
  const Matrix& B() const { return B_; }                      ///< B, n x m
  const Matrix& C() const { return C_; }                      ///< C, p x n
  const Matrix& D() const { return D_; }                      ///< D, p x m
  const Vector& input_delays() const { return in_delay_; }    ///< τ_in, m entries
  const Vector& output_delays() const { return out_delay_; }  ///< τ_out, p entries
  Scalar sample_time() const { return Ts_; }                  ///< 0 for a continuous model
  bool is_discrete() const { return Ts_ > Scalar(0); }        ///< sample time > 0
  Index states() const { return A_.rows(); }                  ///< n
  Index inputs() const { return D_.cols(); }                  ///< m
  Index outputs() const { return D_.rows(); }                 ///< p
  /// Whether any input or output delay is nonzero.
  bool has_delays() const {
    return (in_delay_.array() != Scalar(0)).any() || (out_delay_.array() != Scalar(0)).any();
  }

 private:
  Vector checked_delays(const Vector& tau, Index size, const char* what) const {
    detail::check_size(tau, size, 1, detail::cat("StateSpace: ", what));
    for (Index i = 0; i < tau.size(); ++i) {
      detail::require(std::isfinite(double(tau(i))) && tau(i) >= Scalar(0),
                      detail::cat("StateSpace: ", what, ": a delay must be finite and >= 0, got ",
                                  tau(i), " at ", i));
      detail::require(!is_discrete() || tau(i) == std::round(tau(i)),
                      detail::cat("StateSpace: ", what, ": a discrete model's delay is a whole ",
                                  "number of samples, got ", tau(i), " at ", i));
    }
    return tau;
  }

  Matrix A_, B_, C_, D_;
  Vector in_delay_, out_delay_;
  Scalar Ts_;
};

/// \brief Minimal realisation (MATLAB's `minreal`): removes the states that are not reachable
/// from u or not observable from y, keeping the delays.
///
/// Orthogonal staircase reductions (the reachable subspace of (A, B), then the observable
/// subspace of what is left, each built from orthonormal Krylov blocks): a direction counts as
/// absent when its singular value is at most tol · ‖[A B]‖_F (reachability) or
/// tol · ‖[A; C]‖_F (observability). The result is similar to the reachable and observable
/// part of the model, so its transfer function is the same.
template <typename Scalar>
StateSpace<Scalar> minreal(const StateSpace<Scalar>& sys,
                           Scalar tol = std::sqrt(std::numeric_limits<Scalar>::epsilon())) {
  detail::require(std::isfinite(double(tol)) && tol > Scalar(0) && tol < Scalar(1),
                  detail::cat("minreal: tol must be in (0, 1), got ", tol));
  const auto r = detail::minimal_part<Scalar>(sys.A(), sys.B(), sys.C(), tol);
  StateSpace<Scalar> out(r.A, r.B, r.C, sys.D(), sys.sample_time());
  out.input_delay(sys.input_delays());
  out.output_delay(sys.output_delays());
  return out;
}

/// \brief Steady-state gain (MATLAB's `dcgain`): D − C A⁻¹ B (continuous) or D + C (I − A)⁻¹ B
/// (discrete), delays ignored, p x m. A model with a pole at s = 0 (z = 1) that its reachable
/// and observable part keeps has an infinite gain: those entries are +Inf (sign lost, as a
/// limit has none).
template <typename Scalar>
MatrixX<Scalar> dcgain(const StateSpace<Scalar>& sys) {
  return detail::steady_gain<Scalar>(sys.A(), sys.B(), sys.C(), sys.D(), sys.is_discrete());
}

/// Eigenvalues of A (MATLAB's `pole` of the model as given; `minreal` first for the poles of
/// its transfer function).
template <typename Scalar>
Eigen::Matrix<std::complex<Scalar>, Dynamic, 1> poles(const StateSpace<Scalar>& sys) {
  if (sys.states() == 0) return Eigen::Matrix<std::complex<Scalar>, Dynamic, 1>(0);
  return detail::general_eigenvalues<Scalar>(sys.A());
}

/// \brief Zero-order-hold discretisation with sample time h of a continuous model with delays,
/// every delay absorbed into the states (MATLAB's `absorbDelay(c2d(sys, h))`).
///
/// An input delay τ = (d + f) h (d whole, 0 ≤ f < 1) becomes d shift states of that input
/// (d + 1 when f > 0: the modified z-transform, the input of the last sample and the one before
/// it enter the dynamics split at f h), exact at the sample instants for every f. An output
/// delay of d whole samples becomes d shift states of that output; a fractional output delay
/// needs one state more and is supported when no input delay is fractional and the output has
/// no direct feedthrough. The states are ordered [x; input shift registers (per input, newest
/// first); output shift registers]. The result must have no direct feedthrough from u[k] to
/// y[k] (dmpc's DiscreteModel has no D): a D ≠ 0 needs a delay of at least one sample.
/// \throws std::invalid_argument for a discrete sys, h ≤ 0, or a feedthrough that remains
template <typename Scalar>
DiscreteModel<Scalar> c2d(const StateSpace<Scalar>& sys, Scalar h) {
  detail::require(!sys.is_discrete(),
                  "c2d: the model is already discrete (use absorb_delay for its delays)");
  detail::require(std::isfinite(double(h)) && h > Scalar(0),
                  detail::cat("c2d: h: sampling time must be finite and > 0, got ", h));
  detail::DelayBlock<Scalar> blk{sys.A(), sys.B(), sys.C(), sys.D(), sys.input_delays() / h};
  return detail::assemble_delays<Scalar>({blk}, sys.output_delays() / h, h, true, "c2d");
}

/// \brief A discrete model's input and output delays as shift states (MATLAB's `absorbDelay`):
/// d samples of delay on an input or output become d states. Without delays this is the model
/// itself. The states are ordered as for c2d.
/// \throws std::invalid_argument for a continuous sys or a feedthrough D that remains
template <typename Scalar>
DiscreteModel<Scalar> absorb_delay(const StateSpace<Scalar>& sys) {
  detail::require(sys.is_discrete(), "absorb_delay: the model is continuous (use c2d)");
  detail::DelayBlock<Scalar> blk{sys.A(), sys.B(), sys.C(), sys.D(), sys.input_delays()};
  return detail::assemble_delays<Scalar>({blk}, sys.output_delays(), sys.sample_time(), false,
                                         "absorb_delay");
}

}  // namespace dmpc
