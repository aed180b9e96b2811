#pragma once
/// \file
/// \brief Internals of state_space.hpp and transfer_function.hpp: the orthogonal staircase of
/// minreal, steady-state gains, and the one assembly of blocks with input delays, input shift
/// registers and output shift registers into a DiscreteModel (c2d with delays, absorb_delay).

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/detail/svd.hpp"
#include "dmpc/model.hpp"
#include "dmpc/types.hpp"

namespace dmpc {
namespace detail {

/// One linear block of a model with delays: states x_b, driven by the model's inputs, each
/// delayed by its own number of samples, and adding C x_b + D u to the model's outputs.
template <typename Scalar>
struct DelayBlock {
  MatrixX<Scalar> A;            ///< n_b x n_b (continuous, or discrete when assembled so)
  MatrixX<Scalar> B;            ///< n_b x m (every input of the model)
  MatrixX<Scalar> C;            ///< p x n_b (every output of the model)
  MatrixX<Scalar> D;            ///< p x m
  VectorX<Scalar> input_delay;  ///< m, in samples (fractional only for a continuous block)
};

/// Whether two delays are equal to rounding: |a − b| ≤ 64 ε max(1, |b|).
template <typename Scalar>
bool same_delay(Scalar a, Scalar b) {
  return std::abs(a - b) <=
         Scalar(64) * std::numeric_limits<Scalar>::epsilon() * std::max(Scalar(1), std::abs(b));
}

/// A delay in samples as whole + fraction (0 ≤ fraction < 1); within rounding of a whole
/// number it is that number.
template <typename Scalar>
void split_delay(Scalar samples, Index& whole, Scalar& fraction) {
  const Scalar nearest = std::round(samples);
  if (same_delay(nearest, samples)) {
    whole = static_cast<Index>(nearest);
    fraction = Scalar(0);
    return;
  }
  const Scalar below = std::floor(samples);
  whole = static_cast<Index>(below);
  fraction = samples - below;
}

/// Orthonormal basis (columns) of the subspace reachable from (A, B): Krylov blocks
/// orthogonalised (twice) against the basis so far, each one's rank from its SVD with the
/// threshold tol · ‖[A B]‖_F.
template <typename Scalar>
MatrixX<Scalar> reachable_basis(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B, Scalar tol) {
  const Index n = A.rows();
  MatrixX<Scalar> V(n, 0);
  if (n == 0 || B.cols() == 0) return V;
  const Scalar threshold = tol * std::sqrt(A.squaredNorm() + B.squaredNorm());
  MatrixX<Scalar> K = B;
  while (V.cols() < n) {
    for (int pass = 0; pass < 2 && V.cols() > 0; ++pass) K -= V * (V.transpose() * K);
    const FullSvd<Scalar> f = full_svd<Scalar>(K);
    const Index r = std::min(count_above<Scalar>(f.s, threshold), n - V.cols());
    if (r == 0) break;
    MatrixX<Scalar> grown(n, V.cols() + r);
    grown << V, f.U.leftCols(r);
    V.swap(grown);
    K = A * V.rightCols(r);
  }
  return V;
}

/// (A, B, C) restricted to its reachable and observable part.
template <typename Scalar>
struct MinimalPart {
  MatrixX<Scalar> A;  ///< n_min x n_min
  MatrixX<Scalar> B;  ///< n_min x m
  MatrixX<Scalar> C;  ///< p x n_min
};

/// The reachable part of (A, B, C), then the observable part of that (the reachable part of the
/// dual): an orthogonal similarity of the minimal part of the model.
template <typename Scalar>
MinimalPart<Scalar> minimal_part(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B,
                                 const MatrixX<Scalar>& C, Scalar tol) {
  const MatrixX<Scalar> V = reachable_basis<Scalar>(A, B, tol);
  const MatrixX<Scalar> A1 = V.transpose() * A * V, B1 = V.transpose() * B, C1 = C * V;
  const MatrixX<Scalar> W = reachable_basis<Scalar>(MatrixX<Scalar>(A1.transpose()),
                                                    MatrixX<Scalar>(C1.transpose()), tol);
  return {W.transpose() * A1 * W, W.transpose() * B1, C1 * W};
}

/// D − C A⁻¹ B (continuous) or D + C (I − A)⁻¹ B (discrete) of the minimal part; false when the
/// minimal part has a pole at s = 0 (z = 1).
template <typename Scalar>
bool finite_gain(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B, const MatrixX<Scalar>& C,
                 const MatrixX<Scalar>& D, bool discrete, MatrixX<Scalar>& G) {
  const MinimalPart<Scalar> mp =
      minimal_part<Scalar>(A, B, C, std::sqrt(std::numeric_limits<Scalar>::epsilon()));
  G = D;
  const Index n = mp.A.rows();
  if (n == 0) return true;
  MatrixX<Scalar> M = -mp.A;
  if (discrete) M.diagonal().array() += Scalar(1);
  // M⁻¹ B = V diag(1/s) U' B from the SVD that tells whether M is singular.
  const FullSvd<Scalar> f = full_svd<Scalar>(M);
  if (!(f.s(n - 1) > Scalar(n) * std::numeric_limits<Scalar>::epsilon() * f.s(0))) return false;
  const MatrixX<Scalar> X = f.V * (f.s.cwiseInverse().asDiagonal() * (f.U.transpose() * mp.B));
  G += mp.C * X;
  return all_finite(G);
}

/// The steady-state gain, p x m; an entry whose channel has a pole at s = 0 (z = 1) is +Inf.
template <typename Scalar>
MatrixX<Scalar> steady_gain(const MatrixX<Scalar>& A, const MatrixX<Scalar>& B,
                            const MatrixX<Scalar>& C, const MatrixX<Scalar>& D, bool discrete) {
  MatrixX<Scalar> G;
  if (finite_gain<Scalar>(A, B, C, D, discrete, G)) return G;
  G.resize(D.rows(), D.cols());
  for (Index i = 0; i < D.rows(); ++i)
    for (Index j = 0; j < D.cols(); ++j) {
      MatrixX<Scalar> g;
      const bool ok = finite_gain<Scalar>(A, MatrixX<Scalar>(B.col(j)), MatrixX<Scalar>(C.row(i)),
                                          MatrixX<Scalar>(D.block(i, j, 1, 1)), discrete, g);
      G(i, j) = ok ? g(0, 0) : std::numeric_limits<Scalar>::infinity();
    }
  return G;
}

/// The assembly of DelayBlocks and output delays into one DiscreteModel (see c2d in
/// state_space.hpp for the state layout and the delay handling).
template <typename Scalar>
class DelayAssembly {
 public:
  /// A term of a linear map: coefficients (of a block's states or of the outputs) times
  /// u_j[k − lag].
  struct Term {
    Index block;           ///< the block whose rows it feeds (-1: an output row)
    Index input;           ///< j
    Index lag;             ///< samples back; 0 is u[k] itself, ≥ 1 a shift state
    VectorX<Scalar> coef;  ///< n_b (block) or 1 (output) coefficients
  };

  DelayAssembly(const std::vector<DelayBlock<Scalar>>& blocks, const VectorX<Scalar>& out_delay,
                Scalar h, bool continuous, const char* who)
      : blocks_(blocks), h_(h), continuous_(continuous), who_(who) {
    m_ = blocks.front().B.cols();
    p_ = blocks.front().C.rows();
    discretise_blocks();
    for (Index i = 0; i < p_; ++i) output_row(i, out_delay(i));
  }

  /// Φ, Γ, C with the layout [block states; input shift registers; output shift registers].
  DiscreteModel<Scalar> model() const {
    std::vector<Index> line(static_cast<std::size_t>(m_), 0);
    for (const Term& t : input_terms_)
      line[std::size_t(t.input)] = std::max(line[std::size_t(t.input)], t.lag);
    for (const auto& row : out_rows_)
      for (const Term& t : row.terms)
        line[std::size_t(t.input)] = std::max(line[std::size_t(t.input)], t.lag);
    Index n = block_offset_.back();
    std::vector<Index> line_off(static_cast<std::size_t>(m_));
    for (Index j = 0; j < m_; ++j) {
      line_off[std::size_t(j)] = n;
      n += line[std::size_t(j)];
    }
    std::vector<Index> chain_off(static_cast<std::size_t>(p_));
    for (Index i = 0; i < p_; ++i) {
      chain_off[std::size_t(i)] = n;
      n += out_rows_[std::size_t(i)].chain;
    }
    require(n >= 1, cat(who_, ": the model has no state (a static gain); dmpc's DiscreteModel ",
                        "needs at least one"));
    MatrixX<Scalar> Phi = MatrixX<Scalar>::Zero(n, n), Gamma = MatrixX<Scalar>::Zero(n, m_);
    MatrixX<Scalar> C = MatrixX<Scalar>::Zero(p_, n);
    // Adds coef · u_j[k − lag] to the rows starting at `row`.
    auto feed = [&](Index row, const Term& t) {
      if (t.lag == 0)
        Gamma.block(row, t.input, t.coef.size(), 1) += t.coef;
      else
        Phi.block(row, line_off[std::size_t(t.input)] + t.lag - 1, t.coef.size(), 1) += t.coef;
    };
    for (std::size_t b = 0; b < blocks_.size(); ++b) {
      const Index o = block_offset_[b], nb = block_offset_[b + 1] - o;
      Phi.block(o, o, nb, nb) = Phi_b_[b];
    }
    for (const Term& t : input_terms_) feed(block_offset_[std::size_t(t.block)], t);
    for (Index j = 0; j < m_; ++j)
      for (Index s = 0; s < line[std::size_t(j)]; ++s) {
        const Index row = line_off[std::size_t(j)] + s;
        if (s == 0)
          Gamma(row, j) = Scalar(1);  // u_j[k−1]⁺ = u_j[k]
        else
          Phi(row, row - 1) = Scalar(1);  // u_j[k−s−1]⁺ = u_j[k−s]
      }
    for (Index i = 0; i < p_; ++i) {
      const OutputRow& r = out_rows_[std::size_t(i)];
      if (r.chain == 0) {
        C.row(i).head(r.states.size()) = r.states;
        for (const Term& t : r.terms) {
          require(t.lag >= 1, feedthrough_message(i, t.input));
          C(i, line_off[std::size_t(t.input)] + t.lag - 1) += t.coef(0);
        }
        continue;
      }
      const Index c0 = chain_off[std::size_t(i)];
      Phi.row(c0).head(r.states.size()) = r.states;  // the output before its delay
      for (const Term& t : r.terms) feed(c0, t);
      for (Index s = 1; s < r.chain; ++s) Phi(c0 + s, c0 + s - 1) = Scalar(1);
      C(i, c0 + r.chain - 1) = Scalar(1);
    }
    return DiscreteModel<Scalar>(Phi, Gamma, C, h_);
  }

 private:
  using RowVectorX = Eigen::Matrix<Scalar, 1, Dynamic>;
  struct OutputRow {
    RowVectorX states;        // coefficients of the block states
    std::vector<Term> terms;  // coefficients of delayed inputs
    Index chain = 0;          // output shift states
  };

  // [Φ(s), Γ(s)] of block b for the input column j (ZOH over s seconds).
  MatrixX<Scalar> zoh(std::size_t b, Index j, Scalar s) const {
    return zoh_exponential<Scalar>(blocks_[b].A, MatrixX<Scalar>(blocks_[b].B.col(j)), s);
  }

  void discretise_blocks() {
    block_offset_.assign(1, 0);
    for (std::size_t b = 0; b < blocks_.size(); ++b) {
      const DelayBlock<Scalar>& blk = blocks_[b];
      const Index nb = blk.A.rows();
      block_offset_.push_back(block_offset_.back() + nb);
      Phi_b_.push_back(continuous_ && nb > 0 ? MatrixX<Scalar>(expm<Scalar>(blk.A * h_)) : blk.A);
      for (Index j = 0; j < m_; ++j) {
        Index d;
        Scalar f;
        split_delay(blk.input_delay(j), d, f);
        if (f > Scalar(0)) fractional_inputs_ = true;
        if (nb > 0 && blk.B.col(j).cwiseAbs().maxCoeff() > Scalar(0)) add_input(b, j, d, f);
      }
    }
  }

  // The contribution of u_j, delayed d + f samples, to block b's update.
  void add_input(std::size_t b, Index j, Index d, Scalar f) {
    const Index nb = blocks_[b].A.rows(), ib = Index(b);
    if (!continuous_) {
      input_terms_.push_back({ib, j, d, blocks_[b].B.col(j)});
    } else if (f == Scalar(0)) {
      input_terms_.push_back({ib, j, d, zoh(b, j, h_).topRightCorner(nb, 1)});
    } else {  // modified z-transform: u_j[k−d−1] on [0, f h), u_j[k−d] on [f h, h)
      const MatrixX<Scalar> late = zoh(b, j, (Scalar(1) - f) * h_);
      const MatrixX<Scalar> early = zoh(b, j, f * h_);
      input_terms_.push_back({ib, j, d, late.topRightCorner(nb, 1)});
      input_terms_.push_back(
          {ib, j, d + 1, late.topLeftCorner(nb, nb) * early.topRightCorner(nb, 1)});
    }
  }

  // Output i's map before its delay: C x + D u (delayed inputs), or for a fractional output
  // delay its value (1 − g) h into the sample.
  void output_row(Index i, Scalar delay) {
    OutputRow r;
    r.states = RowVectorX::Zero(block_offset_.back());
    Index d;
    Scalar g;
    split_delay(delay, d, g);
    r.chain = d + (g > Scalar(0) ? 1 : 0);
    for (std::size_t b = 0; b < blocks_.size(); ++b) {
      const DelayBlock<Scalar>& blk = blocks_[b];
      const Index o = block_offset_[b], nb = blk.A.rows();
      if (g == Scalar(0)) {
        r.states.segment(o, nb) = blk.C.row(i);
      } else {
        fractional_output_row(b, i, g, r);
      }
      for (Index j = 0; j < m_; ++j) {
        if (blk.D(i, j) == Scalar(0)) continue;
        require(g == Scalar(0), cat(who_, ": output ", i, " has a fractional delay and a direct ",
                                    "feedthrough D: not supported (delay its inputs instead)"));
        Index dj;
        Scalar fj;
        split_delay(blk.input_delay(j), dj, fj);
        r.terms.push_back(
            {-1, j, dj + (fj > Scalar(0) ? 1 : 0), VectorX<Scalar>::Constant(1, blk.D(i, j))});
      }
    }
    out_rows_.push_back(r);
  }

  // C_i x((k + 1 − g) h) of block b: C_i Φ((1 − g) h) x[k] + C_i Γ((1 − g) h) B u (inputs with
  // whole delays only).
  void fractional_output_row(std::size_t b, Index i, Scalar g, OutputRow& r) const {
    require(continuous_ && !fractional_inputs_,
            cat(who_, ": output ", i, " has a fractional delay while an input's delay is ",
                "fractional too: not supported (move the fraction to the inputs or the outputs)"));
    const DelayBlock<Scalar>& blk = blocks_[b];
    const Index o = block_offset_[b], nb = blk.A.rows();
    if (nb == 0) return;
    const Scalar s = (Scalar(1) - g) * h_;
    const MatrixX<Scalar> E = zoh_exponential<Scalar>(blk.A, blk.B, s);
    r.states.segment(o, nb) = blk.C.row(i) * E.topLeftCorner(nb, nb);
    const RowVectorX cg = blk.C.row(i) * E.topRightCorner(nb, m_);
    for (Index j = 0; j < m_; ++j) {
      if (cg(j) == Scalar(0)) continue;
      Index dj;
      Scalar fj;
      split_delay(blk.input_delay(j), dj, fj);
      r.terms.push_back({-1, j, dj, VectorX<Scalar>::Constant(1, cg(j))});
    }
  }

  std::string feedthrough_message(Index i, Index j) const {
    return cat(who_, ": output ", i, " depends on input ", j, " with no delay (a direct ",
               "feedthrough D): dmpc's DiscreteModel has no D; a channel that is proper but not ",
               "strictly proper needs a delay of at least one sample");
  }

  const std::vector<DelayBlock<Scalar>>& blocks_;
  Scalar h_;
  bool continuous_;
  const char* who_;
  Index m_ = 0, p_ = 0;
  bool fractional_inputs_ = false;
  std::vector<Index> block_offset_;
  std::vector<MatrixX<Scalar>> Phi_b_;
  std::vector<Term> input_terms_;
  std::vector<OutputRow> out_rows_;
};

/// The DiscreteModel of `blocks` with output delays `out_delay` (p, samples), sample time h;
/// `continuous`: the blocks are continuous and discretised with a zero-order hold.
template <typename Scalar>
DiscreteModel<Scalar> assemble_delays(const std::vector<DelayBlock<Scalar>>& blocks,
                                      const VectorX<Scalar>& out_delay, Scalar h, bool continuous,
                                      const char* who) {
  return DelayAssembly<Scalar>(blocks, out_delay, h, continuous, who).model();
}

}  // namespace detail

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
// clang-format off
DMPC_EXTERN_TEMPLATE(MatrixX<double> detail::reachable_basis<double>(const MatrixX<double>&, const MatrixX<double>&, double))
DMPC_EXTERN_TEMPLATE(detail::MinimalPart<double> detail::minimal_part<double>(const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, double))
DMPC_EXTERN_TEMPLATE(MatrixX<double> detail::steady_gain<double>(const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, const MatrixX<double>&, bool))
DMPC_EXTERN_TEMPLATE(DiscreteModel<double> detail::assemble_delays<double>(const std::vector<detail::DelayBlock<double>>&, const VectorX<double>&, double, bool, const char*))
// clang-format on

}  // namespace dmpc
