#pragma once
/// \file
/// \brief Constraint stacking (seed §2, eqs. (13)–(23), SPP3 eq. (29)): any mix of input
/// magnitude, input rate, output, auxiliary-output / state and general linear limits, collected
/// into one `A U ≤ b` with A fixed at build time and b = b0 + B_x x[k] + B_u u[k−1], plus
/// equalities `A_eq U = b_eq0 + B_eq_x x[k]` (Theorem 1's terminal condition) and soft
/// (slack-relaxed) output constraints.

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "dmpc/detail/check.hpp"
#include "dmpc/detail/linalg.hpp"
#include "dmpc/model.hpp"
#include "dmpc/prediction.hpp"
#include "dmpc/types.hpp"

namespace dmpc {

/// Which steps of the horizon a limit applies to.
enum class Horizon {
  all,   ///< every step of the horizon (eqs. (16), (21), (23))
  first  ///< the first step only (the seed's "first component", eq. (22))
};

/// What the decision vector U stacks.
enum class DecisionVariable {
  input,     ///< U = [u[k]; …; u[k+Nu−1]] (§1–§2)
  increment  ///< U = [Δu[k]; …; Δu[k+Nu−1]] of the augmented model (Example 4)
};

/// \brief A limit given as a scalar (every channel and step), a per-channel vector, or a per-step
/// stack (steps × channels, step-major). ±∞ means "no limit" and adds no row.
template <typename Scalar>
class Limit {
 public:
  /// The same value for every channel and step (implicit, so `input_limits(-1.0, 1.0)` reads
  /// as the seed writes it).
  Limit(Scalar value) : v_(VectorX<Scalar>::Constant(1, value)) {}  // NOLINT: implicit by design
  /// Per channel (size = channels) or per step (size = steps × channels, step-major).
  template <typename D>
  Limit(const Eigen::MatrixBase<D>& v) : v_(v) {}  // NOLINT: implicit by design
  /// +∞: no upper limit.
  static Limit none_above() { return Limit(std::numeric_limits<Scalar>::infinity()); }
  /// −∞: no lower limit.
  static Limit none_below() { return Limit(-std::numeric_limits<Scalar>::infinity()); }

  /// Expands to steps × channels values; throws naming `name` if the size fits none of the forms.
  VectorX<Scalar> expand(Index channels, Index steps, const std::string& name) const;

 private:
  VectorX<Scalar> v_;
};

template <typename Scalar>
VectorX<Scalar> Limit<Scalar>::expand(Index channels, Index steps, const std::string& name) const {
  detail::check_not_nan(v_, name);
  if (v_.size() == 1) return VectorX<Scalar>::Constant(channels * steps, v_(0));
  if (v_.size() == channels) {  // the per-channel values repeated on every step
    VectorX<Scalar> e(channels * steps);
    for (Index s = 0; s < steps; ++s) e.segment(s * channels, channels) = v_;
    return e;
  }
  detail::require(
      v_.size() == channels * steps,
      detail::cat(name, ": wrong size: expected 1 (scalar), ", channels, " (per channel) or ",
                  channels * steps, " (per step), got ", v_.size()));
  return v_;
}

/// Weights of a soft constraint's slack ε ≥ 0: cost l1·ε + ½·l2·ε² (exact ℓ1 penalty plus a
/// quadratic term, as MATLAB's MPC toolbox relaxes output constraints).
template <typename Scalar>
struct Soft {
  Scalar l1 = Scalar(0);  ///< exact-penalty weight (≥ the constraints' multipliers for exactness)
  Scalar l2 = Scalar(1);  ///< quadratic weight, > 0 (keeps the QP strictly convex)
};

/// Kind of a stacked row (for reporting active constraints).
enum class ConstraintKind { input, input_rate, output, auxiliary, linear, slack };

/// Where a row of A U ≤ b comes from.
struct ConstraintRow {
  ConstraintKind kind;  ///< which declaration type produced the row
  Index group;          ///< index of the declaration (the builder call) it belongs to
  Index step;           ///< horizon step (0 = first) or the row of a linear constraint
  Index channel;        ///< input/output channel
  bool upper;           ///< upper (≤ max) or lower (≥ min) side
  bool soft = false;    ///< relaxed by a slack (a soft declaration): not a hard limit
};

/// \brief Names one limit declaration (one builder call) so that its limits can be changed
/// online (Controller::update_limits); returned by ConstraintBuilder::last_limits().
struct LimitHandle {
  Index group = -1;  ///< index of the declaration among the builder's limit declarations
};

namespace detail {
/// A block of equality rows from state_equality(): rows first_row … first_row + map.rows() − 1
/// are c x(k+step|k) = value.
template <typename Scalar>
struct EqualityBlock {
  MatrixX<Scalar> map;  ///< c
  Index step;           ///< horizon step, 1..Np
  Index first_row;      ///< first row in A_eq
};
}  // namespace detail

/// \brief The stacked constraints of one controller: A z ≤ b0 + B_x x + B_u u[k−1] and
/// A_eq z = b_eq0 + B_eq_x x, with z = [U; ε] (ε: one slack per soft declaration).
template <typename Scalar, int N = Dynamic, int M = Dynamic>
struct StackedConstraints {
  MatrixX<Scalar> A;                         ///< rows × (Nu m + slacks)
  VectorX<Scalar> b0;                        ///< constant part of b
  Eigen::Matrix<Scalar, Dynamic, N> B_x;     ///< rows × n
  Eigen::Matrix<Scalar, Dynamic, M> B_u;     ///< rows × m (u[k−1] terms, eqs. (21)–(22))
  MatrixX<Scalar> A_eq;                      ///< equality rows × (Nu m + slacks)
  VectorX<Scalar> b_eq0;                     ///< constant part of b_eq
  Eigen::Matrix<Scalar, Dynamic, N> B_eq_x;  ///< equality rows × n
  VectorX<Scalar> slack_l1;                  ///< per slack: ℓ1 (exact-penalty) weight
  VectorX<Scalar> slack_l2;                  ///< per slack: quadratic weight (> 0)
  std::vector<ConstraintRow> rows;           ///< provenance of each inequality row
  /// Channels of each declaration (builder call, index = ConstraintRow::group), so that its
  /// limits can be changed online (Controller::update_limits).
  std::vector<Index> group_channels;
  /// Horizon steps of each declaration (1 for Horizon::first; rows of G for `linear`).
  std::vector<Index> group_steps;
  /// The predicted map c_z of each declaration whose rows come from the model (output limits:
  /// C; auxiliary and state limits: c_z), empty for the others; Controller::update_model
  /// restacks those rows from it. `group_uses_C` marks output limits (the model's own C).
  std::vector<MatrixX<Scalar>> group_maps;
  std::vector<char> group_uses_C;  ///< per declaration: its map is the model's C
  /// A block of equality rows from state_equality() (see detail::EqualityBlock).
  using EqualityBlock = detail::EqualityBlock<Scalar>;
  std::vector<EqualityBlock> eq_blocks;  ///< model-dependent equality rows
  Index decision_size = 0;               ///< Nu m (without slacks)

  /// Number of slack variables ε (one per soft declaration).
  Index slacks() const { return slack_l1.size(); }
  /// Size of the QP variable z = [U; ε].
  Index variables() const { return decision_size + slacks(); }

  /// b = b0 + B_x x + B_u u[k−1] (eqs. (13)–(23)), into preallocated `b`. Allocation-free for
  /// vectors with contiguous storage (an expression argument is evaluated into a temporary).
  void rhs(const Eigen::Ref<const VectorX<Scalar>>& x,
           const Eigen::Ref<const VectorX<Scalar>>& u_prev, Eigen::Ref<VectorX<Scalar>> b) const {
    eigen_assert(x.size() == B_x.cols() && u_prev.size() == B_u.cols() && b.size() == b0.size());
    rhs_into(x.data(), u_prev.data(), b.data());
  }
  /// b_eq = b_eq0 + B_eq_x x (Theorem 1's terminal equality), into preallocated `b_eq`
  /// (allocation-free as rhs).
  void eq_rhs(const Eigen::Ref<const VectorX<Scalar>>& x, Eigen::Ref<VectorX<Scalar>> b_eq) const {
    eigen_assert(x.size() == B_eq_x.cols() && b_eq.size() == b_eq0.size());
    eq_rhs_into(x.data(), b_eq.data());
  }
  /// rhs() on raw contiguous storage: x (n), u_prev (m), b (rows). Controller::step's form.
  /// x_cols, u_cols (optional): columns of B_x, B_u after which all are zero (detail::used_cols,
  /// which the Controller keeps for its rows; −1: all) — the products skip them (x and u_prev
  /// finite: the result is the same).
  void rhs_into(const Scalar* x, const Scalar* u_prev, Scalar* b, Index x_cols = -1,
                Index u_cols = -1) const {
    const Index nb = b0.size();
    for (Index i = 0; i < nb; ++i) b[i] = b0(i);
    detail::gemv(nb, x_cols < 0 ? B_x.cols() : x_cols, B_x.data(), B_x.rows(), x, b, Scalar(1),
                 true);
    detail::gemv(nb, u_cols < 0 ? B_u.cols() : u_cols, B_u.data(), B_u.rows(), u_prev, b, Scalar(1),
                 true);
  }
  /// eq_rhs() on raw contiguous storage: x (n), b_eq (equality rows); x_cols as in rhs_into.
  void eq_rhs_into(const Scalar* x, Scalar* b_eq, Index x_cols = -1) const {
    const Index ne = b_eq0.size();
    for (Index i = 0; i < ne; ++i) b_eq[i] = b_eq0(i);
    detail::gemv(ne, x_cols < 0 ? B_eq_x.cols() : x_cols, B_eq_x.data(), B_eq_x.rows(), x, b_eq,
                 Scalar(1), true);
  }
};

namespace detail {
/// The part of ConstraintBuilder that does not depend on the model's compile-time sizes: the
/// declared rows with their bookkeeping, and their stacking into run-time sized matrices. One
/// instantiation per Scalar whatever the model's sizes (compiled once for double under
/// DMPC_SEPARATE_COMPILATION).
template <typename Scalar>
class ConstraintRows {
 protected:
  struct Row {
    VectorX<Scalar> a, bx, bu;
    Scalar b0 = 0;
    Index slack = -1;
    ConstraintRow info;
  };

  static void check_order(const VectorX<Scalar>& l, const VectorX<Scalar>& u, const char* name);
  // A zero row for nU decision variables, n states and m inputs.
  static Row zero_row(ConstraintKind kind, Index group, Index step, Index channel, Index nU,
                      Index n, Index m);
  // Registers the slack of a soft declaration (group g) and returns its index, -1 if hard.
  Index new_slack(const Soft<Scalar>* soft, Index g, const char* name);
  // Registers a declaration of `channels` × `steps` limits and returns its group index.
  Index new_group(Index channels, Index steps);
  // Appends a'U ≤ hi (+ terms) to `up` and −a'U ≤ −lo (− terms) to `dn`, lower side first as
  // the seed's [−I; I] (eq. (15)); an infinite side adds no row.
  static void two_sided(const Row& row, Scalar lo, Scalar hi, std::vector<Row>& dn,
                        std::vector<Row>& up);
  // Interleaved per row: [−a1; a1; −a2; a2; …] (eq. (16)).
  void add_two_sided(const Row& row, Scalar lo, Scalar hi) { two_sided(row, lo, hi, rows_, rows_); }
  // Block order [−A; A] (eqs. (21), (23)): lower rows first, then upper rows.
  void add_blocks(std::vector<Row>& dn, std::vector<Row>& up);
  // Everything declared so far, stacked (nU = Nu m decision variables, n states, m inputs).
  void stack_into(StackedConstraints<Scalar>& s, Index nU, Index n, Index m) const;

  Index groups_ = 0;
  std::vector<Index> group_channels_, group_steps_;
  std::vector<MatrixX<Scalar>> group_maps_;
  std::vector<char> group_uses_C_;
  std::vector<EqualityBlock<Scalar>> eq_blocks_;
  std::vector<Row> rows_;
  std::vector<Scalar> slack_l1_, slack_l2_;
  std::vector<Index> slack_group_;
  std::vector<VectorX<Scalar>> eq_a_, eq_bx_;
  std::vector<Scalar> eq_b0_;
};

template <typename Scalar>
void ConstraintRows<Scalar>::check_order(const VectorX<Scalar>& l, const VectorX<Scalar>& u,
                                         const char* name) {
  const Scalar inf = std::numeric_limits<Scalar>::infinity();
  for (Index i = 0; i < l.size(); ++i) {
    if (l(i) == inf)
      require(false, cat(name, ": min: +inf at entry ", i,
                         " (no value satisfies it; use -inf for no lower limit)"));
    if (u(i) == -inf)
      require(false, cat(name, ": max: -inf at entry ", i,
                         " (no value satisfies it; use +inf for no upper limit)"));
    if (l(i) > u(i))
      require(false, cat(name, ": min > max at entry ", i, " (", l(i), " > ", u(i), ")"));
  }
}

template <typename Scalar>
typename ConstraintRows<Scalar>::Row ConstraintRows<Scalar>::zero_row(ConstraintKind kind,
                                                                      Index group, Index step,
                                                                      Index channel, Index nU,
                                                                      Index n, Index m) {
  Row r;
  r.a = VectorX<Scalar>::Zero(nU);
  r.bx = VectorX<Scalar>::Zero(n);
  r.bu = VectorX<Scalar>::Zero(m);
  r.info = {kind, group, step, channel, true};
  return r;
}

template <typename Scalar>
Index ConstraintRows<Scalar>::new_slack(const Soft<Scalar>* soft, Index g, const char* name) {
  if (!soft) return -1;
  require(std::isfinite(double(soft->l1)) && soft->l1 >= 0 && std::isfinite(double(soft->l2)) &&
              soft->l2 > 0,
          cat(name, ": soft weights: need finite l1 >= 0 and l2 > 0 (l2 keeps ",
              "the QP strictly convex), got l1 = ", soft->l1, ", l2 = ", soft->l2));
  slack_l1_.push_back(soft->l1);
  slack_l2_.push_back(soft->l2);
  slack_group_.push_back(g);
  return Index(slack_l1_.size()) - 1;
}

template <typename Scalar>
Index ConstraintRows<Scalar>::new_group(Index channels, Index steps) {
  group_channels_.push_back(channels);
  group_steps_.push_back(steps);
  group_maps_.emplace_back();
  group_uses_C_.push_back(0);
  return groups_++;
}

template <typename Scalar>
void ConstraintRows<Scalar>::two_sided(const Row& row, Scalar lo, Scalar hi, std::vector<Row>& dn,
                                       std::vector<Row>& up) {
  if (lo > -std::numeric_limits<Scalar>::infinity()) {
    Row r = row;
    r.a = Scalar(0) - row.a.array();  // 0 − a, so zeros stay +0 when printed
    r.bx = Scalar(0) - row.bx.array();
    r.bu = Scalar(0) - row.bu.array();
    r.b0 = -lo;
    r.info.upper = false;
    dn.push_back(r);
  }
  if (hi < std::numeric_limits<Scalar>::infinity()) {
    Row r = row;
    r.b0 = hi;
    r.info.upper = true;
    up.push_back(r);
  }
}

template <typename Scalar>
void ConstraintRows<Scalar>::add_blocks(std::vector<Row>& dn, std::vector<Row>& up) {
  rows_.insert(rows_.end(), dn.begin(), dn.end());
  rows_.insert(rows_.end(), up.begin(), up.end());
}

template <typename Scalar>
void ConstraintRows<Scalar>::stack_into(StackedConstraints<Scalar>& s, Index nU, Index n,
                                        Index m) const {
  const Index ns = Index(slack_l1_.size()), nz = nU + ns;
  const Index r = Index(rows_.size()) + ns;
  s.decision_size = nU;
  s.A.setZero(r, nz);
  s.b0.setZero(r);
  s.B_x.setZero(r, n);
  s.B_u.setZero(r, m);
  for (Index i = 0; i < Index(rows_.size()); ++i) {
    const Row& row = rows_[std::size_t(i)];
    for (Index j = 0; j < nU; ++j) s.A(i, j) = row.a(j);
    if (row.slack >= 0) s.A(i, nU + row.slack) = -1;  // a'U − ε ≤ b
    s.b0(i) = row.b0;
    for (Index j = 0; j < n; ++j) s.B_x(i, j) = row.bx(j);
    for (Index j = 0; j < m; ++j) s.B_u(i, j) = row.bu(j);
    s.rows.push_back(row.info);
    s.rows.back().soft = row.slack >= 0;
  }
  s.group_channels = group_channels_;
  s.group_steps = group_steps_;
  s.group_maps = group_maps_;
  s.group_uses_C = group_uses_C_;
  s.eq_blocks = eq_blocks_;
  for (Index k = 0; k < ns; ++k) {  // ε ≥ 0
    s.A(Index(rows_.size()) + k, nU + k) = -1;
    s.rows.push_back({ConstraintKind::slack, slack_group_[std::size_t(k)], 0, k, false, false});
  }
  const Index re = Index(eq_a_.size());
  s.A_eq.setZero(re, nz);
  s.b_eq0.resize(re);
  s.B_eq_x.resize(re, n);
  for (Index i = 0; i < re; ++i) {
    for (Index j = 0; j < nU; ++j) s.A_eq(i, j) = eq_a_[std::size_t(i)](j);
    s.b_eq0(i) = eq_b0_[std::size_t(i)];
    for (Index j = 0; j < n; ++j) s.B_eq_x(i, j) = eq_bx_[std::size_t(i)](j);
  }
  s.slack_l1 = Eigen::Map<const VectorX<Scalar>>(slack_l1_.data(), ns);
  s.slack_l2 = Eigen::Map<const VectorX<Scalar>>(slack_l2_.data(), ns);
}
}  // namespace detail

/// \brief Collects constraints of a condensed MPC problem into StackedConstraints.
///
/// \code
/// dmpc::ConstraintBuilder<double> cb(model, Np, Nu);
/// cb.input_limits(-0.3, 0.5, dmpc::Horizon::first)      // eq. (22)'s magnitude form
///   .input_rate_limits(-2.0, 1.0, dmpc::Horizon::first)  // eq. (22)
///   .output_limits(Ymin, Ymax);                          // eq. (23)
/// auto stacked = cb.build();
/// \endcode
template <typename Scalar = double, int N = Dynamic, int M = Dynamic, int P = Dynamic>
class ConstraintBuilder : private detail::ConstraintRows<Scalar> {
  using Rows = detail::ConstraintRows<Scalar>;
  using Rows::add_blocks;
  using Rows::add_two_sided;
  using Rows::check_order;
  using Rows::eq_a_;
  using Rows::eq_b0_;
  using Rows::eq_blocks_;
  using Rows::eq_bx_;
  using Rows::group_maps_;
  using Rows::group_uses_C_;
  using Rows::groups_;
  using Rows::new_group;
  using Rows::new_slack;
  using Rows::two_sided;
  using typename Rows::Row;

 public:
  using Model = DiscreteModel<Scalar, N, M, P>;  ///< the prediction model's type
  using L = Limit<Scalar>;                       ///< limit argument (scalar, per channel, per step)

  /// \param model the discrete model predictions use (the augmented model for increments)
  /// \param Np prediction horizon (≥ 1); \param Nu control horizon (1 ≤ Nu ≤ Np, PP10)
  /// \param decision whether U stacks inputs (§2) or increments Δu (augmented model)
  /// \throws std::invalid_argument on Np < 1, Nu < 1 or Nu > Np
  ConstraintBuilder(const Model& model, Index Np, Index Nu,
                    DecisionVariable decision = DecisionVariable::input)
      : model_(model), Np_(Np), Nu_(Nu), decision_(decision) {
    detail::check_horizons(Np, Nu);
  }

  /// The handle of the last limit declaration (for Controller::update_limits); throws if none
  /// was made yet. Equalities are not limit declarations.
  LimitHandle last_limits() const {
    detail::require(groups_ > 0, "ConstraintBuilder: last_limits: no limits declared yet");
    return LimitHandle{groups_ - 1};
  }
  Index Np() const { return Np_; }                         ///< prediction horizon
  Index Nu() const { return Nu_; }                         ///< control horizon
  DecisionVariable decision() const { return decision_; }  ///< what U stacks
  const Model& model() const { return model_; }            ///< the prediction model

  /// u_min ≤ u ≤ u_max on all Nu steps of U (eq. (16)) or the first (§2.1). With increments,
  /// u[k+j] = u[k−1] + Σ_{i≤j} Δu[k+i]. With `soft`, relaxed by one slack ε ≥ 0 (hard limits
  /// are the rule for inputs: an actuator cannot exceed its range).
  ConstraintBuilder& input_limits(const L& lo, const L& hi, Horizon steps = Horizon::all,
                                  const Soft<Scalar>* soft = nullptr) {
    const Index m = model_.inputs(), ns = count(steps, Nu_);
    const VectorX<Scalar> l = lo.expand(m, ns, "input_limits: min");
    const VectorX<Scalar> u = hi.expand(m, ns, "input_limits: max");
    check_order(l, u, "input_limits");
    const Index g = new_group(m, ns);
    const Index slack = new_slack(soft, g, "input_limits");
    for (Index j = 0; j < ns; ++j)
      for (Index c = 0; c < m; ++c) {
        Row row = new_row(ConstraintKind::input, g, j, c);
        row.slack = slack;
        if (decision_ == DecisionVariable::input) {
          row.a(j * m + c) = 1;
        } else {
          for (Index i = 0; i <= j; ++i) row.a(i * m + c) = 1;
          row.bu(c) = -1;  // u[k−1] + Σ Δu ≤ max  ⇔  Σ Δu ≤ max − u[k−1]
        }
        add_two_sided(row, l(j * m + c), u(j * m + c));
      }
    return *this;
  }

  /// Δu_min ≤ Δu ≤ Δu_max on all steps (eqs. (18)–(21), G and K) or the first (eq. (22));
  /// optionally soft.
  ConstraintBuilder& input_rate_limits(const L& lo, const L& hi, Horizon steps = Horizon::all,
                                       const Soft<Scalar>* soft = nullptr) {
    const Index m = model_.inputs(), ns = count(steps, Nu_);
    const VectorX<Scalar> l = lo.expand(m, ns, "input_rate_limits: min");
    const VectorX<Scalar> u = hi.expand(m, ns, "input_rate_limits: max");
    check_order(l, u, "input_rate_limits");
    const Index g = new_group(m, ns);
    const Index slack = new_slack(soft, g, "input_rate_limits");
    std::vector<Row> dn, up;
    for (Index j = 0; j < ns; ++j)
      for (Index c = 0; c < m; ++c) {
        Row row = new_row(ConstraintKind::input_rate, g, j, c);
        row.slack = slack;
        row.a(j * m + c) = 1;
        if (decision_ == DecisionVariable::input) {
          if (j > 0)
            row.a((j - 1) * m + c) = -1;  // G of eq. (19)
          else
            row.bu(c) = 1;  // K u[k−1] of eq. (21)
        }
        two_sided(row, l(j * m + c), u(j * m + c), dn, up);
      }
    add_blocks(dn, up);  // [−G; G], eq. (21)
    return *this;
  }

  /// Y_min ≤ Y ≤ Y_max on the predicted outputs, eq. (23); optionally soft.
  ConstraintBuilder& output_limits(const L& lo, const L& hi, Horizon steps = Horizon::all,
                                   const Soft<Scalar>* soft = nullptr) {
    return predicted_limits(ConstraintKind::output, model_.C(), lo, hi, steps, soft,
                            "output_limits");
  }
  /// Soft output limits: Y_min − ε ≤ Y ≤ Y_max + ε, ε ≥ 0 with cost l1 ε + ½ l2 ε².
  ConstraintBuilder& soft_output_limits(const L& lo, const L& hi, const Soft<Scalar>& soft,
                                        Horizon steps = Horizon::all) {
    return output_limits(lo, hi, steps, &soft);
  }

  /// z_min ≤ z ≤ z_max for an auxiliary output z = c_z x (state limits, SPP3 eq. (29)).
  template <typename DC>
  ConstraintBuilder& auxiliary_limits(const Eigen::MatrixBase<DC>& c_z, const L& lo, const L& hi,
                                      Horizon steps = Horizon::all,
                                      const Soft<Scalar>* soft = nullptr) {
    return predicted_limits(ConstraintKind::auxiliary, c_z, lo, hi, steps, soft,
                            "auxiliary_limits");
  }
  /// Soft auxiliary-output limits.
  template <typename DC>
  ConstraintBuilder& soft_auxiliary_limits(const Eigen::MatrixBase<DC>& c_z, const L& lo,
                                           const L& hi, const Soft<Scalar>& soft,
                                           Horizon steps = Horizon::all) {
    return auxiliary_limits(c_z, lo, hi, steps, &soft);
  }
  /// x_min ≤ x ≤ x_max on the predicted states (c_z = I).
  ConstraintBuilder& state_limits(const L& lo, const L& hi, Horizon steps = Horizon::all,
                                  const Soft<Scalar>* soft = nullptr) {
    const MatrixX<Scalar> I = MatrixX<Scalar>::Identity(model_.states(), model_.states());
    return predicted_limits(ConstraintKind::auxiliary, I, lo, hi, steps, soft, "state_limits");
  }

  /// General linear constraints lo ≤ G U ≤ hi (e.g. PP3's |u[k] + u[k+1] + u[k+2]| ≤ 10).
  template <typename DG>
  ConstraintBuilder& linear(const Eigen::MatrixBase<DG>& G, const L& lo, const L& hi) {
    detail::check_size(G, -1, Nu_ * model_.inputs(), "linear: G");
    detail::check_finite(G, "linear: G");
    const VectorX<Scalar> l = lo.expand(G.rows(), 1, "linear: min");
    const VectorX<Scalar> u = hi.expand(G.rows(), 1, "linear: max");
    check_order(l, u, "linear");
    const Index g = new_group(1, G.rows());  // row i of G is "step" i
    for (Index i = 0; i < G.rows(); ++i) {
      Row row = new_row(ConstraintKind::linear, g, i, 0);
      row.a = G.row(i).transpose();
      add_two_sided(row, l(i), u(i));
    }
    return *this;
  }

  /// Equality c x(k+j|k) = value at horizon step `step` (1-based, 1..Np): with c = I and
  /// step = Np this is Theorem 1's terminal condition x(k+Np|k) = value (0 by default).
  template <typename DC>
  ConstraintBuilder& state_equality(const Eigen::MatrixBase<DC>& c, const L& value, Index step) {
    detail::require(step >= 1 && step <= Np_,
                    detail::cat("state_equality: step: must be in 1..Np = ", Np_, ", got ", step));
    check_map(c, "state_equality", "c");
    const Prediction<Scalar, N> pr = predict_map(model_, c, Np_, Nu_);
    const Index q = c.rows();
    const VectorX<Scalar> v = value.expand(q, 1, "state_equality: value");
    detail::check_finite(v, "state_equality: value");
    eq_blocks_.push_back({detail::dynamic_copy(c), step, Index(eq_a_.size())});
    for (Index i = 0; i < q; ++i) {
      eq_a_.push_back(pr.Z.row((step - 1) * q + i).transpose());
      eq_b0_.push_back(v(i));
      eq_bx_.push_back(Scalar(0) - pr.W.row((step - 1) * q + i).transpose().array());
    }
    return *this;
  }
  /// Theorem 1: x(k+Np|k) = 0 (or `value`).
  ConstraintBuilder& terminal_state(const L& value = L(Scalar(0))) {
    const MatrixX<Scalar> I = MatrixX<Scalar>::Identity(model_.states(), model_.states());
    return state_equality(I, value, Np_);
  }
  /// Constant equalities G U = value.
  template <typename DG>
  ConstraintBuilder& linear_equality(const Eigen::MatrixBase<DG>& G, const L& value) {
    detail::check_size(G, -1, Nu_ * model_.inputs(), "linear_equality: G");
    detail::check_finite(G, "linear_equality: G");
    const VectorX<Scalar> v = value.expand(G.rows(), 1, "linear_equality: value");
    detail::check_finite(v, "linear_equality: value");
    for (Index i = 0; i < G.rows(); ++i) {
      eq_a_.push_back(G.row(i).transpose());
      eq_b0_.push_back(v(i));
      eq_bx_.push_back(VectorX<Scalar>::Zero(model_.states()));
    }
    return *this;
  }

  /// Stacks everything declared so far.
  StackedConstraints<Scalar, N, M> build() const {
    StackedConstraints<Scalar> d;
    this->stack_into(d, Nu_ * model_.inputs(), model_.states(), model_.inputs());
    if constexpr (N == Dynamic && M == Dynamic) {
      return d;
    } else {  // the same data with B_x, B_u, B_eq_x of the model's fixed column counts
      StackedConstraints<Scalar, N, M> s;
      s.A = std::move(d.A);
      s.b0 = std::move(d.b0);
      s.B_x = d.B_x;
      s.B_u = d.B_u;
      s.A_eq = std::move(d.A_eq);
      s.b_eq0 = std::move(d.b_eq0);
      s.B_eq_x = d.B_eq_x;
      s.slack_l1 = std::move(d.slack_l1);
      s.slack_l2 = std::move(d.slack_l2);
      s.rows = std::move(d.rows);
      s.group_channels = std::move(d.group_channels);
      s.group_steps = std::move(d.group_steps);
      s.group_maps = std::move(d.group_maps);
      s.group_uses_C = std::move(d.group_uses_C);
      s.eq_blocks = std::move(d.eq_blocks);
      s.decision_size = d.decision_size;
      return s;
    }
  }

 private:
  static Index count(Horizon steps, Index horizon) { return steps == Horizon::all ? horizon : 1; }

  // The map c of a predicted quantity z = c x must have one column per state.
  template <typename DC>
  void check_map(const Eigen::MatrixBase<DC>& c, const char* name, const char* arg) const {
    if (c.cols() != model_.states())
      detail::require(false, detail::cat(name, ": ", arg, ": wrong number of columns: expected ",
                                         model_.states(), " (states), got ", c.cols()));
  }

  Row new_row(ConstraintKind kind, Index group, Index step, Index channel) const {
    return Rows::zero_row(kind, group, step, channel, Nu_ * model_.inputs(), model_.states(),
                          model_.inputs());
  }

  template <typename DC>
  ConstraintBuilder& predicted_limits(ConstraintKind kind, const Eigen::MatrixBase<DC>& c,
                                      const L& lo, const L& hi, Horizon steps,
                                      const Soft<Scalar>* soft, const char* name) {
    check_map(c, name, "c_z");
    const Prediction<Scalar, N> pr = predict_map(model_, c, Np_, Nu_);
    const Index q = c.rows(), ns = count(steps, Np_);
    const VectorX<Scalar> l = lo.expand(q, ns, detail::cat(name, ": min"));
    const VectorX<Scalar> u = hi.expand(q, ns, detail::cat(name, ": max"));
    check_order(l, u, name);
    const Index g = new_group(q, ns);
    group_maps_.back() = detail::dynamic_copy(c);
    group_uses_C_.back() = kind == ConstraintKind::output ? 1 : 0;
    const Index slack = new_slack(soft, g, name);
    std::vector<Row> dn, up;
    for (Index j = 0; j < ns; ++j)
      for (Index i = 0; i < q; ++i) {
        Row row = new_row(kind, g, j, i);
        row.a = pr.Z.row(j * q + i).transpose();  // Y = W x + Z U, eq. (23)
        row.bx = Scalar(0) - pr.W.row(j * q + i).transpose().array();
        row.slack = slack;
        two_sided(row, l(j * q + i), u(j * q + i), dn, up);
      }
    add_blocks(dn, up);  // [−Z; Z], eq. (23)
    return *this;
  }

  Model model_;
  Index Np_, Nu_;
  DecisionVariable decision_;
};

// Compiled once for double under DMPC_SEPARATE_COMPILATION (detail/instantiation.hpp).
DMPC_EXTERN_TEMPLATE(class Limit<double>)
DMPC_EXTERN_TEMPLATE(class detail::ConstraintRows<double>)

}  // namespace dmpc
