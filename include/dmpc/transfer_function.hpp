#pragma once
/// \file
/// \brief Transfer functions with dead time (MATLAB's `tf(num, den, 'IODelay', θ)`), matrices of
/// them, their state-space realisation (`ss`, minimal, with shared dead time), `dcgain`, poles
/// and zeros, and the zero-order-hold discretisation of a transfer-function matrix with every
/// delay absorbed into shift states (`absorbDelay(c2d(G, h))`).
///
/// A design-time header: every function allocates.

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>
#include <initializer_list>
#include <limits>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/delay_assembly.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/model.hpp"
#include "dmpc/state_space.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// \brief A SISO transfer function G = num / den · e^{−θ s} (continuous, sample time 0; θ in
/// seconds) or G = num / den · z^{−d} (discrete, sample time T > 0; d whole samples).
///
/// Coefficients are in descending powers of s (or z), as MATLAB's `tf(num, den)`:
/// `TransferFunction<double>({12.8}, {16.7, 1}, 1.0)` is 12.8 e^{−s} / (16.7 s + 1). They are
/// stored normalised: den monic of degree n = order(), num padded to n + 1 coefficients.
template <typename Scalar = double>
class TransferFunction {
 public:
  using Vector = VectorX<Scalar>;  ///< coefficient vector

  /// \throws std::invalid_argument for an empty or zero denominator, non-finite coefficients,
  /// a numerator of higher degree than the denominator (not proper), a negative or non-finite
  /// delay, a negative sample time, or a discrete delay that is not a whole number of samples
  TransferFunction(const std::vector<Scalar>& num, const std::vector<Scalar>& den,
                   Scalar delay = Scalar(0), Scalar sample_time = Scalar(0))
      : delay_(delay), Ts_(sample_time) {
    detail::require(std::isfinite(double(sample_time)) && sample_time >= Scalar(0),
                    detail::cat("TransferFunction: sample time must be finite and >= 0 (0: ",
                                "continuous), got ", sample_time));
    detail::require(std::isfinite(double(delay)) && delay >= Scalar(0),
                    detail::cat("TransferFunction: delay must be finite and >= 0, got ", delay));
    detail::require(Ts_ == Scalar(0) || delay == std::round(delay),
                    detail::cat("TransferFunction: a discrete delay is a whole number of ",
                                "samples, got ", delay));
    const std::vector<Scalar> d = trimmed(den, "denominator");
    detail::require(!d.empty(),
                    "TransferFunction: denominator: zero polynomial (all "
                    "coefficients 0)");
    const std::vector<Scalar> n = trimmed(num, "numerator");
    detail::require(
        n.size() <= d.size(),
        detail::cat("TransferFunction: not proper: numerator degree ", Index(n.size()) - 1,
                    " exceeds denominator degree ", Index(d.size()) - 1));
    const Index order = Index(d.size()) - 1;
    den_ = Vector(order + 1);
    num_ = Vector::Zero(order + 1);
    for (Index k = 0; k <= order; ++k) den_(k) = d[std::size_t(k)] / d[0];
    const Index shift = order + 1 - Index(n.size());
    for (std::size_t k = 0; k < n.size(); ++k) num_(shift + Index(k)) = n[k] / d[0];
  }

  const Vector& numerator() const { return num_; }      ///< n + 1 coefficients (den monic)
  const Vector& denominator() const { return den_; }    ///< n + 1 coefficients, den(0) = 1
  Scalar delay() const { return delay_; }               ///< θ (seconds) or d (samples)
  Scalar sample_time() const { return Ts_; }            ///< 0 for a continuous G
  bool is_discrete() const { return Ts_ > Scalar(0); }  ///< sample time > 0
  Index order() const { return den_.size() - 1; }       ///< n, the degree of den
  bool is_zero() const { return !(num_.cwiseAbs().maxCoeff() > Scalar(0)); }  ///< num = 0
  /// Whether the numerator's degree is below the denominator's (no direct feedthrough).
  bool is_strictly_proper() const { return num_(0) == Scalar(0); }

 private:
  // The coefficients without leading zeros; each must be finite.
  static std::vector<Scalar> trimmed(const std::vector<Scalar>& c, const char* what) {
    detail::require(!c.empty(), detail::cat("TransferFunction: ", what, ": no coefficients"));
    for (std::size_t k = 0; k < c.size(); ++k)
      detail::require(
          std::isfinite(double(c[k])),
          detail::cat("TransferFunction: ", what, ": non-finite coefficient ", c[k], " at ", k));
    std::size_t first = 0;
    while (first < c.size() && c[first] == Scalar(0)) ++first;
    return std::vector<Scalar>(c.begin() + std::ptrdiff_t(first), c.end());
  }

  Vector num_, den_;
  Scalar delay_, Ts_;
};

/// \brief A p x m matrix of transfer functions G_ij from input j to output i, all continuous or
/// all with the same sample time (MATLAB's `tf` with cell arrays and an `IODelay` matrix).
template <typename Scalar = double>
class TransferMatrix {
 public:
  using Entry = TransferFunction<Scalar>;  ///< one channel G_ij

  /// From its rows: `{{G11, G12}, {G21, G22}}`.
  /// \throws std::invalid_argument for no rows, rows of different lengths or mixed sample times
  TransferMatrix(std::initializer_list<std::initializer_list<Entry>> rows)
      : TransferMatrix(to_rows(rows)) {}
  /// From its rows (each of m entries).
  explicit TransferMatrix(const std::vector<std::vector<Entry>>& rows) : rows_(rows) {
    detail::require(!rows.empty() && !rows[0].empty(),
                    "TransferMatrix: needs at least one row and one column");
    for (std::size_t i = 0; i < rows.size(); ++i) {
      detail::require(rows[i].size() == rows[0].size(),
                      detail::cat("TransferMatrix: row ", i, " has ", rows[i].size(),
                                  " entries, expected ", rows[0].size(), " (the inputs m)"));
      for (std::size_t j = 0; j < rows[i].size(); ++j)
        detail::require(rows[i][j].sample_time() == rows[0][0].sample_time(),
                        detail::cat("TransferMatrix: entry (", i, ",", j, ") has sample time ",
                                    rows[i][j].sample_time(), ", entry (0,0) ",
                                    rows[0][0].sample_time(), ": all must be the same"));
    }
  }
  /// The 1 x 1 matrix of one transfer function.
  TransferMatrix(const Entry& g)
      : TransferMatrix(std::vector<std::vector<Entry>>{{g}}) {}  // NOLINT

  Index outputs() const { return Index(rows_.size()); }    ///< p
  Index inputs() const { return Index(rows_[0].size()); }  ///< m
  /// G_ij, the channel from input j to output i.
  const Entry& operator()(Index i, Index j) const { return rows_[std::size_t(i)][std::size_t(j)]; }
  Scalar sample_time() const { return rows_[0][0].sample_time(); }  ///< 0 when continuous
  bool is_discrete() const { return sample_time() > Scalar(0); }    ///< sample time > 0
  /// θ_ij of every channel (p x m; seconds, or samples when discrete).
  MatrixX<Scalar> delays() const {
    MatrixX<Scalar> T(outputs(), inputs());
    for (Index i = 0; i < outputs(); ++i)
      for (Index j = 0; j < inputs(); ++j) T(i, j) = (*this)(i, j).delay();
    return T;
  }

 private:
  static std::vector<std::vector<Entry>> to_rows(
      std::initializer_list<std::initializer_list<Entry>> rows) {
    std::vector<std::vector<Entry>> out;
    for (const auto& r : rows) out.emplace_back(r);
    return out;
  }
  std::vector<std::vector<Entry>> rows_;
};

namespace detail {

/// Controllable canonical form of one channel placed in a block: x' = A x + B u, the channel's
/// states appended to `blk` (rows of B for its input j, a row of C for its output i, D(i, j)).
template <typename Scalar>
void append_channel(DelayBlock<Scalar>& blk, const TransferFunction<Scalar>& g, Index i, Index j) {
  const Index n = g.order(), o = blk.A.rows();
  const auto& a = g.denominator();
  const auto& b = g.numerator();
  MatrixX<Scalar> A = MatrixX<Scalar>::Zero(o + n, o + n);
  A.topLeftCorner(o, o) = blk.A;
  MatrixX<Scalar> B = MatrixX<Scalar>::Zero(o + n, blk.B.cols());
  B.topRows(o) = blk.B;
  MatrixX<Scalar> C = MatrixX<Scalar>::Zero(blk.C.rows(), o + n);
  C.leftCols(o) = blk.C;
  for (Index k = 0; k < n; ++k) {
    A(o, o + k) = -a(k + 1);                         // x1' = −a1 x1 − … − an xn + u
    if (k + 1 < n) A(o + k + 1, o + k) = Scalar(1);  // x_{k+1}' = x_k
    C(i, o + k) = b(k + 1) - b(0) * a(k + 1);        // num − b0 den, degree n − 1
  }
  if (n > 0) B(o, j) = Scalar(1);
  blk.A.swap(A);
  blk.B.swap(B);
  blk.C.swap(C);
  blk.D(i, j) += b(0);
}

/// An empty block with m inputs and p outputs, every input delayed by `delay` samples.
template <typename Scalar>
DelayBlock<Scalar> empty_block(Index p, Index m, Scalar delay) {
  return {MatrixX<Scalar>(0, 0), MatrixX<Scalar>(0, m), MatrixX<Scalar>(p, 0),
          MatrixX<Scalar>::Zero(p, m), VectorX<Scalar>::Constant(m, delay)};
}

/// Shift states a delay of `samples` needs on its line: d, or d + 1 with a fraction.
template <typename Scalar>
Index line_length(Scalar samples) {
  Index d;
  Scalar f;
  split_delay(samples, d, f);
  return d + (f > Scalar(0) ? 1 : 0);
}

/// Where the dead time of a transfer matrix goes: whole-sample output delays (p) and the rest
/// of each channel's delay (p x m samples), taken on the inputs' shared shift registers.
template <typename Scalar>
struct DelayPlan {
  VectorX<Scalar> output;    ///< p, whole samples
  MatrixX<Scalar> residual;  ///< p x m samples
};

/// Chooses the output delays: each output's smallest channel delay (whole samples) when that
/// needs fewer shift states than delaying the inputs alone (a tapped line per input, as long as
/// its largest channel delay), else none.
template <typename Scalar>
DelayPlan<Scalar> plan_delays(const TransferMatrix<Scalar>& G, Scalar samples_per_unit) {
  const Index p = G.outputs(), m = G.inputs();
  const MatrixX<Scalar> T = G.delays() * samples_per_unit;
  auto line_cost = [&](const VectorX<Scalar>& out) {
    Index cost = 0;
    for (Index i = 0; i < p; ++i) cost += static_cast<Index>(out(i));
    for (Index j = 0; j < m; ++j) {
      Index longest = 0;
      for (Index i = 0; i < p; ++i)
        if (!G(i, j).is_zero()) longest = std::max(longest, line_length(T(i, j) - out(i)));
      cost += longest;
    }
    return cost;
  };
  VectorX<Scalar> out = VectorX<Scalar>::Zero(p);
  for (Index i = 0; i < p; ++i) {
    Scalar least = std::numeric_limits<Scalar>::infinity();
    for (Index j = 0; j < m; ++j)
      if (!G(i, j).is_zero()) least = std::min(least, T(i, j));
    if (std::isfinite(double(least))) {
      Index d;
      Scalar f;
      split_delay(least, d, f);
      out(i) = Scalar(d);
    }
  }
  if (!(line_cost(out) < line_cost(VectorX<Scalar>::Zero(p)))) out.setZero();
  return {out, T.colwise() - out};
}

/// The channels grouped by equal residual delay, each group one block realised channel by
/// channel and reduced by minreal (delay-free, so the reduction is exact).
template <typename Scalar>
std::vector<DelayBlock<Scalar>> delay_blocks(const TransferMatrix<Scalar>& G,
                                             const MatrixX<Scalar>& residual, Scalar tol) {
  const Index p = G.outputs(), m = G.inputs();
  std::vector<DelayBlock<Scalar>> blocks;
  for (Index i = 0; i < p; ++i)
    for (Index j = 0; j < m; ++j) {
      if (G(i, j).is_zero()) continue;
      const Scalar tau = residual(i, j);
      auto same = [&](const DelayBlock<Scalar>& b) { return same_delay(b.input_delay(0), tau); };
      auto it = std::find_if(blocks.begin(), blocks.end(), same);
      if (it == blocks.end()) {
        blocks.push_back(empty_block<Scalar>(p, m, tau));
        it = blocks.end() - 1;
      }
      append_channel(*it, G(i, j), i, j);
    }
  if (blocks.empty()) blocks.push_back(empty_block<Scalar>(p, m, Scalar(0)));
  for (auto& b : blocks) {
    MinimalPart<Scalar> mp = minimal_part<Scalar>(b.A, b.B, b.C, tol);
    b.A.swap(mp.A);
    b.B.swap(mp.B);
    b.C.swap(mp.C);
  }
  return blocks;
}

/// The delay-free part of G as one minimal block.
template <typename Scalar>
DelayBlock<Scalar> delay_free_block(const TransferMatrix<Scalar>& G, Scalar tol) {
  return delay_blocks(G, MatrixX<Scalar>(MatrixX<Scalar>::Zero(G.outputs(), G.inputs())), tol)
      .front();
}

/// Roots of the polynomial c (descending powers, c(0) ≠ 0) from its companion matrix.
template <typename Scalar>
Eigen::Matrix<std::complex<Scalar>, Dynamic, 1> polynomial_roots(const VectorX<Scalar>& c) {
  const Index n = c.size() - 1;
  if (n <= 0) return Eigen::Matrix<std::complex<Scalar>, Dynamic, 1>(0);
  MatrixX<Scalar> K = MatrixX<Scalar>::Zero(n, n);
  for (Index k = 0; k < n; ++k) K(0, k) = -c(k + 1) / c(0);
  for (Index k = 1; k < n; ++k) K(k, k - 1) = Scalar(1);
  return general_eigenvalues<Scalar>(K);
}

}  // namespace detail

/// Steady-state gain of one channel (MATLAB's `dcgain`): G(0), or G(1) when discrete, after
/// cancelling the poles and zeros that coincide there; +Inf with a pole at s = 0 (z = 1).
template <typename Scalar>
Scalar dcgain(const TransferFunction<Scalar>& g) {
  detail::DelayBlock<Scalar> b = detail::empty_block<Scalar>(1, 1, Scalar(0));
  detail::append_channel(b, g, 0, 0);
  return detail::steady_gain<Scalar>(b.A, b.B, b.C, b.D, g.is_discrete())(0, 0);
}

/// Roots of the denominator (MATLAB's `pole` of a tf, no cancellation).
template <typename Scalar>
Eigen::Matrix<std::complex<Scalar>, Dynamic, 1> poles(const TransferFunction<Scalar>& g) {
  return detail::polynomial_roots<Scalar>(g.denominator());
}

/// Roots of the numerator (MATLAB's `zero` of a SISO tf).
template <typename Scalar>
Eigen::Matrix<std::complex<Scalar>, Dynamic, 1> zeros(const TransferFunction<Scalar>& g) {
  const auto& c = g.numerator();
  Index first = 0;
  while (first < c.size() && c(first) == Scalar(0)) ++first;
  if (first >= c.size()) return Eigen::Matrix<std::complex<Scalar>, Dynamic, 1>(0);
  return detail::polynomial_roots<Scalar>(c.tail(c.size() - first));
}

/// \brief Minimal state-space realisation of G (MATLAB's `ss` then `minreal`), with its dead
/// time as input and output delays.
///
/// The channels are realised in controllable canonical form and reduced by minreal (tolerance
/// `tol`, see minreal()). The delays must split as θ_ij = τ_in,j + τ_out,i (the outputs take
/// each row's smallest delay, the inputs the rest); otherwise no such model exists and ss()
/// throws — c2d(G, h) realises any delays as shift states.
template <typename Scalar>
StateSpace<Scalar> ss(const TransferMatrix<Scalar>& G,
                      Scalar tol = std::sqrt(std::numeric_limits<Scalar>::epsilon())) {
  const Index p = G.outputs(), m = G.inputs();
  const MatrixX<Scalar> T = G.delays();
  VectorX<Scalar> out = VectorX<Scalar>::Zero(p), in = VectorX<Scalar>::Zero(m);
  for (Index i = 0; i < p; ++i) out(i) = T.row(i).minCoeff();
  for (Index j = 0; j < m; ++j) in(j) = (T.col(j) - out).minCoeff();
  for (Index i = 0; i < p; ++i)
    for (Index j = 0; j < m; ++j)
      detail::require(G(i, j).is_zero() || detail::same_delay(out(i) + in(j), T(i, j)),
                      detail::cat("ss: the delay of channel (", i, ",", j, ") is not its ",
                                  "input's plus its output's delay; c2d(G, h) absorbs such ",
                                  "input-output delays into shift states"));
  const detail::DelayBlock<Scalar> b = detail::delay_free_block(G, tol);
  StateSpace<Scalar> sys(b.A, b.B, b.C, b.D, G.sample_time());
  sys.input_delay(in);
  sys.output_delay(out);
  return sys;
}

/// Steady-state gains of every channel (p x m; +Inf where a channel has a pole at s = 0, z = 1).
template <typename Scalar>
MatrixX<Scalar> dcgain(const TransferMatrix<Scalar>& G) {
  MatrixX<Scalar> K(G.outputs(), G.inputs());
  for (Index i = 0; i < G.outputs(); ++i)
    for (Index j = 0; j < G.inputs(); ++j) K(i, j) = dcgain(G(i, j));
  return K;
}

/// Poles of G: the eigenvalues of its minimal delay-free realisation.
template <typename Scalar>
Eigen::Matrix<std::complex<Scalar>, Dynamic, 1> poles(const TransferMatrix<Scalar>& G) {
  const detail::DelayBlock<Scalar> b =
      detail::delay_free_block(G, std::sqrt(std::numeric_limits<Scalar>::epsilon()));
  if (b.A.rows() == 0) return Eigen::Matrix<std::complex<Scalar>, Dynamic, 1>(0);
  return detail::general_eigenvalues<Scalar>(b.A);
}

/// \brief Transmission zeros of a square G (MATLAB's `tzero`): the finite generalised
/// eigenvalues of the pencil ([A B; C D], [I 0; 0 0]) of its minimal delay-free realisation. An
/// eigenvalue counts as infinite when |β| ≤ √ε · |α| (Eigen's generalised eigensolver, real QZ).
/// \throws std::invalid_argument for a G that is not square
template <typename Scalar>
Eigen::Matrix<std::complex<Scalar>, Dynamic, 1> zeros(const TransferMatrix<Scalar>& G) {
  detail::require(G.outputs() == G.inputs(), detail::cat("zeros: G must be square (p = m), got ",
                                                         G.outputs(), "x", G.inputs()));
  const detail::DelayBlock<Scalar> b =
      detail::delay_free_block(G, std::sqrt(std::numeric_limits<Scalar>::epsilon()));
  const Index n = b.A.rows(), m = G.inputs();
  MatrixX<Scalar> M(n + m, n + m), N = MatrixX<Scalar>::Zero(n + m, n + m);
  M << b.A, b.B, b.C, b.D;
  N.topLeftCorner(n, n).setIdentity();
  Eigen::GeneralizedEigenSolver<MatrixX<Scalar>> ges(M, N, false);
  std::vector<std::complex<Scalar>> z;
  const Scalar tol = std::sqrt(std::numeric_limits<Scalar>::epsilon());
  for (Index k = 0; k < n + m; ++k) {
    const std::complex<Scalar> alpha = ges.alphas()(k);
    const Scalar beta = ges.betas()(k);
    if (std::abs(beta) > tol * std::abs(alpha)) z.push_back(alpha / beta);
  }
  Eigen::Matrix<std::complex<Scalar>, Dynamic, 1> out(Index(z.size()));
  for (std::size_t k = 0; k < z.size(); ++k) out(Index(k)) = z[k];
  return out;
}

/// \brief Zero-order-hold discretisation of a continuous G with sample time h, every delay
/// absorbed into shift states (MATLAB's `absorbDelay(c2d(ss(G), h))`), as one DiscreteModel.
///
/// Dead time is shared where the channels allow: each output takes the smallest delay of its
/// row (whole samples) when that saves states, and each input has one tapped line of shift
/// states, as long as its largest remaining channel delay, from which every channel of its
/// column takes its delay (a fraction f of a sample: the modified z-transform, one state more).
/// Channels with equal remaining delay form one block, realised minimally (minreal with `tol`).
/// State order: [the blocks' states; input shift registers (per input, u_j[k−1] first); output
/// shift registers]. Each channel's response at the sample instants is exactly the continuous
/// one under a zero-order hold. A channel with a direct feedthrough needs a delay ≥ h.
template <typename Scalar>
DiscreteModel<Scalar> c2d(const TransferMatrix<Scalar>& G, Scalar h,
                          Scalar tol = std::sqrt(std::numeric_limits<Scalar>::epsilon())) {
  detail::require(!G.is_discrete(), "c2d: G is already discrete (absorb_delay realises it)");
  detail::require(std::isfinite(double(h)) && h > Scalar(0),
                  detail::cat("c2d: h: sampling time must be finite and > 0, got ", h));
  const detail::DelayPlan<Scalar> plan = detail::plan_delays(G, Scalar(1) / h);
  return detail::assemble_delays<Scalar>(detail::delay_blocks(G, plan.residual, tol), plan.output,
                                         h, true, "c2d");
}

/// c2d of one transfer function.
template <typename Scalar>
DiscreteModel<Scalar> c2d(const TransferFunction<Scalar>& g, Scalar h) {
  return c2d(TransferMatrix<Scalar>(g), h);
}

/// \brief A discrete G (delays in samples) as one DiscreteModel with its delays as shift states
/// (MATLAB's `absorbDelay(ss(G))`), shared as in c2d.
template <typename Scalar>
DiscreteModel<Scalar> absorb_delay(const TransferMatrix<Scalar>& G,
                                   Scalar tol = std::sqrt(std::numeric_limits<Scalar>::epsilon())) {
  detail::require(G.is_discrete(), "absorb_delay: G is continuous (c2d discretises it)");
  const detail::DelayPlan<Scalar> plan = detail::plan_delays(G, Scalar(1));
  return detail::assemble_delays<Scalar>(detail::delay_blocks(G, plan.residual, tol), plan.output,
                                         G.sample_time(), false, "absorb_delay");
}

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(detail::DelayPlan<double> detail::plan_delays<double>(const TransferMatrix<double>&, double))
DMPC_EXTERN_TEMPLATE(std::vector<detail::DelayBlock<double>> detail::delay_blocks<double>(const TransferMatrix<double>&, const MatrixX<double>&, double))
DMPC_EXTERN_TEMPLATE(Eigen::Matrix<std::complex<double>, Dynamic, 1> zeros<double>(const TransferMatrix<double>&))
DMPC_EXTERN_TEMPLATE(Eigen::Matrix<std::complex<double>, Dynamic, 1> detail::polynomial_roots<double>(const VectorX<double>&))
// clang-format on

}  // namespace dmpc
