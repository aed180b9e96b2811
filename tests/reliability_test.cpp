// Reliability (issue 7): validated inputs, step-time faults and the fallback policies,
// numerical hard cases, a 10^6-step soak, and regressions of the fuzzer's findings.
// docs/reliability.md lists every case with the test that checks it.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdio>
#include <initializer_list>
#include <limits>
#include <string>
#include <vector>

#include <dmpc/dmpc.hpp>

#include "reliability_soak.hpp"
#include "test_helpers.hpp"
#define DMPC_FUZZ_NO_ENTRY
#include "fuzz/fuzz_controller.cpp"

using dmpc_test::random_matrix;
using dmpc_test::thrown_message;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

const double kNan = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

/// Every part must occur in the message (the argument's name and the fault).
void expect_message(const std::string& msg, std::initializer_list<const char*> parts) {
  EXPECT_EQ(msg.rfind("dmpc: ", 0), 0u) << msg;
  for (const char* part : parts) EXPECT_NE(msg.find(part), std::string::npos) << msg;
}
#define EXPECT_INVALID(expr, ...) expect_message(thrown_message([&] { expr; }), {__VA_ARGS__})

MatrixXd mat(Eigen::Index r, Eigen::Index c, std::initializer_list<double> v) {
  MatrixXd M(r, c);
  auto it = v.begin();
  for (Eigen::Index i = 0; i < r; ++i)
    for (Eigen::Index j = 0; j < c; ++j) M(i, j) = *it++;
  return M;
}

MatrixXd I(Eigen::Index n) {
  return MatrixXd::Identity(n, n);
}

/// Wang's plant (24) sampled at h = 0.1 s (Example 2), dynamic sizes.
dmpc::DiscreteModel<double> wang() {
  const MatrixXd A = mat(2, 2, {-0.1, -3.0, 1.0, 0.0});
  return dmpc::c2d(A, mat(2, 1, {1, 0}), mat(1, 2, {0, 10}), 0.1);
}

/// Max over the KKT residuals (relative) of the controller's last QP, formed independently:
/// H from qp_hessian(), f, A, b; b_eq = b_eq0 + B_eq_x x computed here.
double controller_kkt(const dmpc::Controller<double>& c, const VectorXd& x) {
  const auto& s = c.constraints();
  const VectorXd beq = s.b_eq0 + s.B_eq_x * x;
  return dmpc::kkt_residuals_relative(c.qp_hessian(), c.f(), s.A, c.b(), s.A_eq, beq,
                                      c.solver().solution(), c.solver().multipliers(),
                                      c.solver().eq_multipliers())
      .max();
}

/// The input each fallback policy must apply, computed here from the FallbackPolicy contract:
/// candidate (shifted plan / held / zero), clipped to the rate window around u[k−1], then to
/// the magnitude limits.
double expected_fallback(dmpc::FallbackPolicy p, double plan_next, double u_prev, double lo,
                         double hi, double dlo, double dhi) {
  double v = p == dmpc::FallbackPolicy::shifted_plan ? plan_next
             : p == dmpc::FallbackPolicy::hold_input ? u_prev
                                                     : 0.0;
  v = std::min(std::max(v, u_prev + dlo), u_prev + dhi);
  return std::min(std::max(v, lo), hi);
}

const dmpc::FallbackPolicy kPolicies[3] = {dmpc::FallbackPolicy::shifted_plan,
                                           dmpc::FallbackPolicy::hold_input,
                                           dmpc::FallbackPolicy::zero_input};

}  // namespace

// ---------------------------------------------------------------------------------------------
// Build-time validation: every fault throws std::invalid_argument naming argument and fault.
// ---------------------------------------------------------------------------------------------

TEST(Validation, DiscreteModel) {
  using M = dmpc::DiscreteModel<double>;
  const MatrixXd P = I(2), G = mat(2, 1, {1, 0}), C = mat(1, 2, {1, 0});
  EXPECT_INVALID(M(MatrixXd(2, 3), G, C), "DiscreteModel: Phi", "must be square");
  EXPECT_INVALID(M(MatrixXd(0, 0), MatrixXd(0, 1), MatrixXd(1, 0)), "DiscreteModel: Phi",
                 "at least one state");
  EXPECT_INVALID(M(P, MatrixXd::Ones(3, 1), C), "DiscreteModel: Gamma",
                 "wrong number of rows: expected 2");
  EXPECT_INVALID(M(P, MatrixXd(2, 0), C), "DiscreteModel: Gamma", "at least one input");
  EXPECT_INVALID(M(P, G, MatrixXd::Ones(1, 3)), "DiscreteModel: C",
                 "wrong number of columns: expected 2");
  EXPECT_INVALID(M(P, G, MatrixXd(0, 2)), "DiscreteModel: C", "at least one output");
  MatrixXd bad = P;
  bad(1, 0) = kNan;
  EXPECT_INVALID(M(bad, G, C), "DiscreteModel: Phi", "non-finite entry", "(1,0)");
  MatrixXd badG = G;
  badG(0, 0) = kInf;
  EXPECT_INVALID(M(P, badG, C), "DiscreteModel: Gamma", "non-finite entry");
  MatrixXd badC = C;
  badC(0, 1) = -kInf;
  EXPECT_INVALID(M(P, G, badC), "DiscreteModel: C", "non-finite entry");
  EXPECT_INVALID(M(P, G, C, -0.1), "DiscreteModel: h", "finite and >= 0");
  EXPECT_INVALID(M(P, G, C, kNan), "DiscreteModel: h", "finite and >= 0");
  EXPECT_INVALID(M(P, G, C, kInf), "DiscreteModel: h", "finite and >= 0");
  using Fixed = dmpc::DiscreteModel<double, 2, 1, 1>;
  EXPECT_INVALID(Fixed(I(3), MatrixXd::Ones(3, 1), MatrixXd::Ones(1, 3)), "DiscreteModel: Phi",
                 "2 states at compile time, got 3");
  EXPECT_INVALID(Fixed(P, MatrixXd::Ones(2, 2), C), "DiscreteModel: Gamma",
                 "1 inputs at compile time, got 2");
  EXPECT_INVALID(Fixed(P, G, MatrixXd::Ones(2, 2)), "DiscreteModel: C",
                 "1 outputs at compile time, got 2");
}

TEST(Validation, C2d) {
  const MatrixXd A = I(2), B = mat(2, 1, {0, 1});
  EXPECT_INVALID(dmpc::c2d(MatrixXd(2, 3), B, 0.1), "c2d: A", "must be square");
  EXPECT_INVALID(dmpc::c2d(A, MatrixXd::Ones(3, 1), 0.1), "c2d: B", "wrong number of rows");
  MatrixXd An = A;
  An(0, 0) = kNan;
  EXPECT_INVALID(dmpc::c2d(An, B, 0.1), "c2d: A", "non-finite entry");
  MatrixXd Bn = B;
  Bn(1, 0) = kInf;
  EXPECT_INVALID(dmpc::c2d(A, Bn, 0.1), "c2d: B", "non-finite entry");
  EXPECT_INVALID(dmpc::c2d(A, B, 0.0), "c2d: h", "finite and > 0");
  EXPECT_INVALID(dmpc::c2d(A, B, -1.0), "c2d: h", "finite and > 0");
  EXPECT_INVALID(dmpc::c2d(A, B, kNan), "c2d: h", "finite and > 0");
  EXPECT_INVALID(dmpc::c2d(A, B, mat(1, 2, {1, 0}), kInf), "c2d: h", "finite and > 0");
  // The 4-argument form also validates C (through DiscreteModel).
  EXPECT_INVALID(dmpc::c2d(A, B, MatrixXd::Ones(1, 3), 0.1), "DiscreteModel: C",
                 "wrong number of columns");
}

TEST(Validation, PredictionHorizonsAndOutputMap) {
  const auto m = wang();
  EXPECT_INVALID(dmpc::predict_outputs(m, 0, 0), "prediction: Np", ">= 1, got 0");
  EXPECT_INVALID(dmpc::predict_outputs(m, -3, 1), "prediction: Np", ">= 1, got -3");
  EXPECT_INVALID(dmpc::predict_outputs(m, 5, 0), "prediction: Nu", ">= 1, got 0");
  EXPECT_INVALID(dmpc::predict_outputs(m, 5, 6), "prediction: Nu", "must not exceed",
                 "Nu = 6, Np = 5");
  EXPECT_INVALID(dmpc::predict_map(m, MatrixXd::Ones(1, 3), 5, 5), "prediction: output map",
                 "wrong number of columns: expected 2");
  EXPECT_INVALID(dmpc::predict_map(m, MatrixXd(0, 2), 5, 5), "prediction: output map",
                 "at least one row");
  EXPECT_INVALID(dmpc::predict_map(m, mat(1, 2, {kNan, 0}), 5, 5), "prediction: output map",
                 "non-finite entry");
}

TEST(Validation, Weights) {
  // Q: p x p or stacked (Np p)², symmetric, finite, ⪰ 0.
  EXPECT_INVALID(dmpc::output_weight(I(3), 2, 4), "Q: wrong size",
                 "expected 2x2 (per step) or 8x8 (stacked), got 3x3");
  EXPECT_INVALID(dmpc::output_weight(MatrixXd::Ones(2, 3), 2, 4), "Q: wrong size");
  EXPECT_INVALID(dmpc::output_weight(mat(2, 2, {1, 0.5, 0, 1}), 2, 4), "Q: not symmetric");
  EXPECT_INVALID(dmpc::output_weight(mat(2, 2, {1, kNan, kNan, 1}), 2, 4), "Q: non-finite entry");
  EXPECT_INVALID(dmpc::output_weight(mat(2, 2, {1, 0, 0, kInf}), 2, 4), "Q: non-finite entry");
  EXPECT_INVALID(dmpc::output_weight(mat(2, 2, {1, 2, 2, 1}), 2, 4), "Q: not positive semidefinite",
                 "smallest eigenvalue -1");
  EXPECT_NO_THROW(dmpc::output_weight(mat(2, 2, {1, 1, 1, 1}), 2, 4));  // singular Q is allowed
  // R: m x m or stacked, symmetric, finite, ≻ 0 (indefinite and singular both rejected).
  EXPECT_INVALID(dmpc::input_weight(I(2), 1, 3), "R: wrong size");
  EXPECT_INVALID(dmpc::input_weight(mat(2, 2, {1, 0, 1e-3, 1}), 2, 3), "R: not symmetric");
  EXPECT_INVALID(dmpc::input_weight(mat(2, 2, {1, 0, 0, kNan}), 2, 3), "R: non-finite entry");
  EXPECT_INVALID(dmpc::input_weight(mat(2, 2, {1, 2, 2, 1}), 2, 3), "R: not positive definite",
                 "smallest eigenvalue -1");
  EXPECT_INVALID(dmpc::input_weight(mat(2, 2, {1, 1, 1, 1}), 2, 3), "R: not positive definite");
  EXPECT_INVALID(dmpc::input_weight(MatrixXd::Zero(1, 1), 1, 3), "R: not positive definite");
  EXPECT_INVALID(dmpc::input_weight(-I(1), 1, 3), "R: not positive definite");
  EXPECT_INVALID(dmpc::input_weight(1e-20 * I(2), 2, 3), "R: not positive definite");
  EXPECT_NO_THROW(dmpc::input_weight(1e-8 * I(2), 2, 3));
  MatrixXd stacked = I(6);
  stacked(5, 5) = 0;
  EXPECT_INVALID(dmpc::input_weight(stacked, 2, 3), "R: not positive definite");
}

TEST(Validation, ConstraintBuilderHorizonsAndLimits) {
  const auto m = wang();
  using CB = dmpc::ConstraintBuilder<double>;
  EXPECT_INVALID(CB(m, 0, 1), "prediction: Np", ">= 1");
  EXPECT_INVALID(CB(m, 4, 5), "prediction: Nu", "must not exceed");
  EXPECT_INVALID(CB(m, 4, 0), "prediction: Nu", ">= 1");
  CB cb(m, 4, 2);
  // min > max (scalar, per channel, per step), wrong sizes, NaN.
  EXPECT_INVALID(cb.input_limits(1.0, -1.0), "input_limits", "min > max at entry 0", "(1 > -1)");
  EXPECT_INVALID(cb.input_limits(VectorXd::Constant(2, -1), (VectorXd(2) << 1, -2).finished()),
                 "input_limits", "min > max at entry 1");
  EXPECT_INVALID(cb.input_limits(VectorXd::Zero(3), 1.0), "input_limits: min",
                 "wrong size: expected 1 (scalar), 1 (per channel) or 2 (per step), got 3");
  EXPECT_INVALID(cb.input_limits(-1.0, kNan), "input_limits: max", "NaN entry");
  EXPECT_INVALID(cb.input_rate_limits(0.5, 0.1), "input_rate_limits", "min > max");
  EXPECT_INVALID(cb.input_rate_limits(kNan, 1.0), "input_rate_limits: min", "NaN entry");
  EXPECT_INVALID(cb.input_rate_limits(-1.0, VectorXd::Ones(5)), "input_rate_limits: max",
                 "wrong size");
  EXPECT_INVALID(cb.output_limits(2.0, 1.0), "output_limits", "min > max");
  EXPECT_INVALID(cb.output_limits(-1.0, VectorXd::Ones(3)), "output_limits: max", "wrong size");
  EXPECT_INVALID(cb.state_limits(VectorXd::Zero(3), 1.0), "state_limits: min", "wrong size");
  EXPECT_INVALID(cb.state_limits(1.0, 0.0), "state_limits", "min > max");
  EXPECT_INVALID(cb.auxiliary_limits(mat(1, 2, {1, 0}), 1.0, 0.0), "auxiliary_limits", "min > max");
  EXPECT_INVALID(cb.auxiliary_limits(mat(1, 2, {kNan, 0}), -1.0, 1.0), "non-finite entry");
}

TEST(Validation, ConstraintBuilderSoftWeightsLinearAndEqualities) {
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 4, 2);
  EXPECT_INVALID(cb.soft_output_limits(-1.0, 1.0, {1.0, 0.0}), "output_limits: soft weights",
                 "l2 > 0", "l2 = 0");
  EXPECT_INVALID(cb.soft_output_limits(-1.0, 1.0, {-1.0, 1.0}), "output_limits: soft weights",
                 "l1 >= 0", "l1 = -1");
  EXPECT_INVALID(cb.soft_output_limits(-1.0, 1.0, {kInf, 1.0}), "soft weights", "finite");
  EXPECT_INVALID(cb.soft_output_limits(-1.0, 1.0, {1.0, kNan}), "soft weights", "finite");
  EXPECT_INVALID(cb.soft_auxiliary_limits(mat(1, 2, {1, 0}), -1.0, 1.0, {1.0, -2.0}),
                 "auxiliary_limits: soft weights");
  EXPECT_INVALID(cb.linear(MatrixXd::Ones(1, 3), -1.0, 1.0), "linear: G", "wrong size",
                 "expected anyx2", "got 1x3");
  EXPECT_INVALID(cb.linear(mat(1, 2, {1, kInf}), -1.0, 1.0), "linear: G", "non-finite entry");
  EXPECT_INVALID(cb.linear(MatrixXd::Ones(2, 2), 1.0, -1.0), "linear", "min > max");
  EXPECT_INVALID(cb.linear(MatrixXd::Ones(2, 2), VectorXd::Zero(3), 1.0), "linear: min",
                 "wrong size");
  EXPECT_INVALID(cb.state_equality(I(2), 0.0, 0), "state_equality: step", "1..Np = 4, got 0");
  EXPECT_INVALID(cb.state_equality(I(2), 0.0, 5), "state_equality: step", "got 5");
  EXPECT_INVALID(cb.state_equality(I(2), kInf, 4), "state_equality: value", "non-finite entry");
  EXPECT_INVALID(cb.state_equality(I(2), kNan, 4), "state_equality: value", "NaN entry");
  EXPECT_INVALID(cb.state_equality(I(2), VectorXd::Zero(3), 4), "state_equality: value",
                 "wrong size");
  EXPECT_INVALID(cb.terminal_state(kNan), "state_equality: value", "NaN");
  EXPECT_INVALID(cb.linear_equality(MatrixXd::Ones(1, 5), 0.0), "linear_equality: G", "wrong size");
  EXPECT_INVALID(cb.linear_equality(mat(1, 2, {1, kNan}), 0.0), "linear_equality: G", "non-finite");
  EXPECT_INVALID(cb.linear_equality(MatrixXd::Ones(1, 2), kInf), "linear_equality: value",
                 "non-finite");
}

// Library finding (reliability): a lower limit of +inf or an upper limit of −inf passes the
// min > max check (+inf > +inf is false) and adds the row a'U ≤ −inf, so every later step
// returns invalid_input (found by the fuzzer: corpus/finding_limit_min_plus_inf). Expected: the
// builder rejects it at build time.
TEST(Validation, LimitMinPlusInfOrMaxMinusInfIsRejected) {
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 4, 2);
  EXPECT_INVALID(cb.input_limits(kInf, kInf), "input_limits: min", "inf");
  EXPECT_INVALID(cb.input_rate_limits(-kInf, -kInf), "input_rate_limits: max", "inf");
  EXPECT_INVALID(cb.output_limits(kInf, kInf), "output_limits: min", "inf");
  EXPECT_INVALID(cb.linear(MatrixXd::Ones(1, 2), -kInf, -kInf), "linear: max", "inf");
}

// Library finding (messages): a wrongly sized c_z for auxiliary_limits / state_equality is
// reported by predict_map as "prediction: output map: ..." — neither the builder method nor the
// argument is named. Expected: "auxiliary_limits: c_z: wrong number of columns ...".
TEST(Validation, AuxiliaryMapSizeErrorNamesTheMethodAndArgument) {
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 4, 2);
  EXPECT_INVALID(cb.auxiliary_limits(MatrixXd::Ones(1, 3), -1.0, 1.0), "auxiliary_limits", "c_z",
                 "wrong number of columns");
  EXPECT_INVALID(cb.state_equality(MatrixXd::Ones(1, 3), 0.0, 4), "state_equality", "c",
                 "wrong number of columns");
}

TEST(Validation, ControllerWeightsAndSolverSettings) {
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 5, 3);
  cb.input_limits(-1.0, 1.0);
  using Ctrl = dmpc::Controller<double>;
  EXPECT_INVALID(Ctrl(cb, I(2), I(1)), "Q: wrong size");
  EXPECT_INVALID(Ctrl(cb, I(1), I(2)), "R: wrong size");
  EXPECT_INVALID(Ctrl(cb, -I(1), I(1)), "Q: not positive semidefinite");
  EXPECT_INVALID(Ctrl(cb, I(1), 0.0 * I(1)), "R: not positive definite");
  EXPECT_INVALID(Ctrl(cb, I(1), -I(1)), "R: not positive definite");
  EXPECT_INVALID(Ctrl(cb, I(1) * kNan, I(1)), "Q: non-finite");
  dmpc::DualActiveSetSettings<double> s;
  s.max_iterations = 0;
  EXPECT_INVALID(Ctrl(cb, I(1), I(1), s), "DualActiveSetSolver: settings.max_iterations", ">= 1");
  s = {};
  s.primal_tolerance = kNan;
  EXPECT_INVALID(Ctrl(cb, I(1), I(1), s), "settings.primal_tolerance", "positive and finite");
  s = {};
  s.dependency_tolerance = 1.0;
  EXPECT_INVALID(Ctrl(cb, I(1), I(1), s), "settings.dependency_tolerance", "(0, 1)");
  s = {};
  s.refresh_rotations = -1;
  EXPECT_INVALID(Ctrl(cb, I(1), I(1), s), "settings.refresh_rotations", ">= 0");
  using Seed = dmpc::Controller<double, dmpc::Dynamic, dmpc::Dynamic, dmpc::Dynamic,
                                dmpc::LagrangianSolver<double>>;
  dmpc::LagrangianSettings<double> ls;
  ls.alpha = 0;
  EXPECT_INVALID(Seed(cb, I(1), I(1), ls), "LagrangianSolver: settings.alpha", "positive");
  ls = {};
  ls.beta = kInf;
  EXPECT_INVALID(Seed(cb, I(1), I(1), ls), "settings.beta", "positive and finite");
  ls = {};
  ls.max_iterations = -1;
  EXPECT_INVALID(Seed(cb, I(1), I(1), ls), "settings.max_iterations", ">= 0");
  ls = {};
  ls.tolerance = -1e-3;
  EXPECT_INVALID(Seed(cb, I(1), I(1), ls), "settings.tolerance", ">= 0");
  ls = {};
  ls.kkt_tolerance = kNan;
  EXPECT_INVALID(Seed(cb, I(1), I(1), ls), "settings.kkt_tolerance", "positive");
  // UnconstrainedMpc validates the same way.
  EXPECT_INVALID(dmpc::UnconstrainedMpc<double>(m, 5, 6, I(1), I(1)), "prediction: Nu");
  EXPECT_INVALID(dmpc::UnconstrainedMpc<double>(m, 5, 3, I(1), -I(1)), "R: not positive definite");
}

// Library finding: set_previous_input does not validate its argument. A wrongly sized u
// resizes u[k−1] (dynamic sizes), after which step() multiplies B_u by a vector of the wrong
// size (an Eigen assertion in debug builds, out-of-bounds reads with NDEBUG); a NaN u[k−1] makes
// the next step invalid_input. Expected: std::invalid_argument naming set_previous_input.
TEST(Validation, SetPreviousInputIsChecked) {
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 5, 3);
  cb.input_limits(-1.0, 1.0);
  dmpc::Controller<double> c(cb, I(1), I(1));
  EXPECT_INVALID(c.set_previous_input(VectorXd::Ones(3)), "set_previous_input", "wrong size");
  EXPECT_INVALID(c.set_previous_input(VectorXd::Constant(1, kNan)), "set_previous_input",
                 "non-finite");
  EXPECT_EQ(c.previous_input().size(), 1);
}

TEST(Validation, NumericallySingularCondensedHessianIsReportedInTermsOfQAndR) {
  // Two inputs, one output, Nu = Np = 4: Z'QZ (8 x 8) has rank <= 4 and entries ~1e3 (Q = 100),
  // so with R = 1e-14 I the Hessian R + Z'QZ is singular to rounding (pivot^2 ~1e-14 against
  // n eps max H_ii ~1e-12), while R alone passes its own test (1e-14 > 2 eps).
  const auto m2 = dmpc::c2d(mat(2, 2, {-0.1, -3.0, 1.0, 0.0}), I(2), mat(1, 2, {0, 10}), 0.1);
  EXPECT_INVALID(dmpc::UnconstrainedMpc<double>(m2, 4, 4, 100 * I(1), 1e-14 * I(2)),
                 "UnconstrainedMpc: H = R + Z'QZ (eq. (11)) is numerically singular",
                 "R is too small relative to Z'QZ");
  dmpc::ConstraintBuilder<double> cb(m2, 4, 4);
  cb.input_limits(-1.0, 1.0);
  EXPECT_INVALID(dmpc::Controller<double>(cb, 100 * I(1), 1e-14 * I(2)),
                 "Controller: H = R + Z'QZ (eq. (11)) is numerically singular",
                 "R is too small relative to Z'QZ");
  // The same design with R = 1e-6 I is accepted (pivot^2 far above n eps max H_ii).
  EXPECT_NO_THROW(dmpc::UnconstrainedMpc<double>(m2, 4, 4, 100 * I(1), 1e-6 * I(2)));
  EXPECT_NO_THROW(dmpc::Controller<double>(cb, 100 * I(1), 1e-6 * I(2)));
  EXPECT_NO_THROW(dmpc::input_weight(MatrixXd(1e-14 * I(2)), 2, 4));  // premise: R accepted
}

TEST(Validation, QpSolvers) {
  const MatrixXd H = mat(2, 2, {2, 0, 0, 1}), A = mat(1, 2, {1, 1}), E = MatrixXd(0, 2);
  using DAS = dmpc::DualActiveSetSolver<double>;
  using LS = dmpc::LagrangianSolver<double>;
  EXPECT_INVALID(DAS(MatrixXd(0, 0), MatrixXd(0, 0)), "DualActiveSetSolver: H", "at least one row");
  EXPECT_INVALID(DAS(MatrixXd::Ones(2, 3), A), "DualActiveSetSolver: H", "must be square");
  EXPECT_INVALID(DAS(mat(2, 2, {2, 1, 0, 1}), A), "DualActiveSetSolver: H", "not symmetric");
  EXPECT_INVALID(DAS(mat(2, 2, {2, kNan, kNan, 1}), A), "DualActiveSetSolver: H", "non-finite");
  EXPECT_INVALID(DAS(mat(2, 2, {1, 2, 2, 1}), A), "DualActiveSetSolver: H",
                 "not positive definite");
  EXPECT_INVALID(DAS(mat(2, 2, {1, 1, 1, 1}), A), "DualActiveSetSolver: H",
                 "not positive definite");
  EXPECT_INVALID(DAS(mat(2, 2, {1, 0, 0, 1e-17}), A), "DualActiveSetSolver: H",
                 "numerically singular");
  EXPECT_INVALID(DAS(H, MatrixXd::Ones(1, 3)), "DualActiveSetSolver: A", "wrong size");
  EXPECT_INVALID(DAS(H, mat(1, 2, {1, kInf})), "DualActiveSetSolver: A", "non-finite");
  EXPECT_INVALID(DAS(H, A, MatrixXd::Ones(1, 1)), "DualActiveSetSolver: A_eq", "wrong size");
  EXPECT_INVALID(DAS(H, A, mat(1, 2, {kNan, 0})), "DualActiveSetSolver: A_eq", "non-finite");
  EXPECT_INVALID(LS(MatrixXd(0, 0), MatrixXd(0, 0)), "LagrangianSolver: H", "at least one row");
  EXPECT_INVALID(LS(mat(2, 2, {2, 1, 0, 1}), A), "LagrangianSolver: H", "not symmetric");
  EXPECT_INVALID(LS(mat(2, 2, {1, 2, 2, 1}), A), "LagrangianSolver: H", "not positive definite");
  EXPECT_INVALID(LS(H, MatrixXd::Ones(1, 3)), "LagrangianSolver: A", "wrong size");
  EXPECT_INVALID(LS(H, A, mat(1, 2, {0, kInf})), "LagrangianSolver: A_eq", "non-finite");
  EXPECT_INVALID(LS::safe_settings(H, A, E, {}, 1.0), "safe_settings: safety", "(0, 1)");
  EXPECT_INVALID(LS::spectrum(mat(2, 2, {1, 2, 2, 1}), A, E), "LagrangianSolver::spectrum: H",
                 "not positive definite");
  LS ls(H, A);
  EXPECT_INVALID(ls.set_start(VectorXd::Zero(3), VectorXd::Zero(1)), "set_start: U0", "wrong size");
  EXPECT_INVALID(ls.set_start(VectorXd::Zero(2), VectorXd::Constant(1, kNan)), "set_start: mu0",
                 "non-finite");
  // The independent KKT evaluation names the wrongly sized argument.
  EXPECT_INVALID(dmpc::kkt_residuals(H, VectorXd::Zero(3), A, VectorXd::Zero(1), VectorXd::Zero(2),
                                     VectorXd::Zero(1)),
                 "kkt_residuals: f", "wrong size");
  EXPECT_INVALID(dmpc::kkt_residuals(H, VectorXd::Zero(2), A, VectorXd::Zero(2), VectorXd::Zero(2),
                                     VectorXd::Zero(1)),
                 "kkt_residuals: b", "wrong size");
}

TEST(Validation, ObserversPlaceAndSimulation) {
  const MatrixXd A = mat(2, 2, {0, 1, -2, -3}), B = mat(2, 1, {0, 1}), C = mat(1, 2, {1, 0});
  const MatrixXd L = mat(2, 1, {1, 1});
  using LO = dmpc::LuenbergerObserver<double>;
  using DLO = dmpc::DiscreteLuenbergerObserver<double>;
  EXPECT_INVALID(LO(MatrixXd::Ones(2, 3), B, C, L, 0.1), "LuenbergerObserver: A", "must be square");
  EXPECT_INVALID(LO(A, MatrixXd::Ones(3, 1), C, L, 0.1), "LuenbergerObserver: B", "wrong size");
  EXPECT_INVALID(LO(A, B, MatrixXd::Ones(1, 3), L, 0.1), "LuenbergerObserver: C", "wrong size");
  EXPECT_INVALID(LO(A, B, C, MatrixXd::Ones(2, 2), 0.1), "LuenbergerObserver: L", "wrong size");
  EXPECT_INVALID(LO(A, B, C, mat(2, 1, {kNan, 0}), 0.1), "LuenbergerObserver: L", "non-finite");
  EXPECT_INVALID(LO(A, B, C, L, 0.0), "LuenbergerObserver: h", "finite and > 0");
  EXPECT_INVALID(LO(A, B, C, L, kNan), "LuenbergerObserver: h", "finite and > 0");
  EXPECT_INVALID(LO(A, B, C, L, 0.1, dmpc::Integration::rk4, 0), "substeps must be >= 1");
  LO obs(A, B, C, L, 0.1);
  EXPECT_INVALID(obs.set_offsets(VectorXd::Zero(2), VectorXd::Zero(1)), "LuenbergerObserver: u_e",
                 "wrong size");
  EXPECT_INVALID(obs.set_offsets(VectorXd::Zero(1), VectorXd::Constant(1, kInf)),
                 "LuenbergerObserver: y_e", "non-finite");
  EXPECT_INVALID(obs.reset(VectorXd::Constant(2, kNan)), "LuenbergerObserver: z0", "non-finite");
  EXPECT_INVALID(DLO(A, B, C, MatrixXd::Ones(1, 1)), "DiscreteLuenbergerObserver: L", "wrong size");
  EXPECT_INVALID(DLO(A, MatrixXd(2, 0), C, L), "DiscreteLuenbergerObserver: Gamma", "wrong size");
  // observer_gain and place: Validation.PlaceAndObserverGainNameTheFaultyArgument in
  // place_observer_test.cpp (the translation unit that already instantiates place).
  EXPECT_INVALID(dmpc::OdeIntegrator<double>(0), "OdeIntegrator", "state dimension");
  auto rhs = [](const auto& x, const auto&) { return (-x).eval(); };
  EXPECT_INVALID(dmpc::simulate(rhs, VectorXd::Ones(1), MatrixXd::Zero(1, 3), -0.1), "simulate: h",
                 "finite and > 0");
}

// ---------------------------------------------------------------------------------------------
// Step time: non-finite data, infeasibility, fallback policies, recovery. Never throws.
// ---------------------------------------------------------------------------------------------

TEST(StepTime, QpSolversReportBadDataAndKeepTheirState) {
  const MatrixXd H = mat(2, 2, {2, 0, 0, 1}), A = mat(2, 2, {1, 0, -1, 0});
  const VectorXd f = VectorXd::Ones(2), b = VectorXd::Ones(2), none(0);
  dmpc::DualActiveSetSolver<double> das(H, A);
  dmpc::LagrangianSolver<double> ls(H, A);
  ASSERT_EQ(das.solve(f, b), dmpc::QpStatus::optimal);
  ls.solve(f, b);
  const VectorXd keep = das.solution(), keep_ls = ls.solution();
  const VectorXd fn = (VectorXd(2) << kNan, 0).finished(), fi = (VectorXd(2) << 0, kInf).finished();
  const VectorXd bn = (VectorXd(2) << 1, kNan).finished(),
                 bm = (VectorXd(2) << -kInf, 1).finished();
  for (const VectorXd* ff : {&fn, &fi}) {
    EXPECT_EQ(das.solve(*ff, b), dmpc::QpStatus::invalid_input);
    EXPECT_EQ(ls.solve(*ff, b), dmpc::QpStatus::invalid_input);
  }
  for (const VectorXd* bb : {&bn, &bm}) {
    EXPECT_EQ(das.solve(f, *bb), dmpc::QpStatus::invalid_input);
    EXPECT_EQ(ls.solve(f, *bb), dmpc::QpStatus::invalid_input);
  }
  EXPECT_EQ(das.solve(VectorXd::Ones(3), b), dmpc::QpStatus::invalid_input);
  EXPECT_EQ(das.solve(f, VectorXd::Ones(1)), dmpc::QpStatus::invalid_input);
  EXPECT_EQ(das.solve(f, b, VectorXd::Ones(1)), dmpc::QpStatus::invalid_input);
  EXPECT_EQ(ls.solve(f, b, VectorXd::Ones(1)), dmpc::QpStatus::invalid_input);
  EXPECT_EQ(das.solution(), keep);
  EXPECT_EQ(ls.solution(), keep_ls);
  // +inf in b switches a row off: valid.
  EXPECT_EQ(das.solve(f, (VectorXd(2) << kInf, 1).finished()), dmpc::QpStatus::optimal);
  // u1 ≤ −1 and −u1 ≤ −1 (u1 ≥ 1): infeasible (no point: the two rows add to 0 ≤ −2).
  EXPECT_EQ(das.solve(f, VectorXd::Constant(2, -1.0)), dmpc::QpStatus::infeasible);
  EXPECT_EQ(das.solve(f, b), dmpc::QpStatus::optimal);  // and recovers
}

TEST(StepTime, UnconstrainedLawReportsBadInputAndLeavesTheOutputUnchanged) {
  const auto m = wang();
  const dmpc::UnconstrainedMpc<double> mpc(m, 5, 3, I(1), 0.1 * I(1));
  dmpc::UnconstrainedMpc<double> seq(m, 5, 3, I(1), 0.1 * I(1));
  const VectorXd x = (VectorXd(2) << 0.3, -0.2).finished();
  const VectorXd r = VectorXd::Ones(1), rp = VectorXd::LinSpaced(5, 0.5, 1.5);
  // Valid calls: u = head of U* (independent path: K_U (r_p - W x) vs K_r r_p - K_x x).
  VectorXd u(1), U(3);
  ASSERT_TRUE(mpc.control(x, rp, u));
  ASSERT_TRUE(seq.optimal_sequence(x, rp, U));
  EXPECT_NEAR(u(0), U(0), 1e-12);
  ASSERT_TRUE(mpc.control(x, r, u));
  ASSERT_TRUE(seq.optimal_sequence(x, r, U));
  EXPECT_NEAR(u(0), U(0), 1e-12);
  // Bad input: false, u and U untouched.
  const VectorXd bad_x = (VectorXd(2) << kNan, 0.0).finished();
  const VectorXd inf_r = (VectorXd(1) << kInf).finished();
  u.setConstant(7.0);
  U.setConstant(7.0);
  EXPECT_FALSE(mpc.control(bad_x, r, u));
  EXPECT_FALSE(mpc.control(x, inf_r, u));
  EXPECT_FALSE(mpc.control(VectorXd::Zero(3), r, u));  // x wrong size
  EXPECT_FALSE(mpc.control(x, VectorXd::Ones(2), u));  // r neither p nor Np*p
  EXPECT_FALSE(seq.optimal_sequence(bad_x, r, U));
  EXPECT_FALSE(seq.optimal_sequence(x, VectorXd::Ones(4), U));
  VectorXd U_short(2);
  EXPECT_FALSE(seq.optimal_sequence(x, r, U_short));
  EXPECT_EQ(u(0), 7.0);
  EXPECT_TRUE((U.array() == 7.0).all());
  // The by-value form throws, naming the argument and the fault.
  EXPECT_INVALID(mpc.control(bad_x, r), "UnconstrainedMpc::control: x", "non-finite");
  EXPECT_INVALID(mpc.control(VectorXd::Zero(3), r), "UnconstrainedMpc::control: x", "wrong size");
  EXPECT_INVALID(mpc.control(x, VectorXd::Ones(2)), "UnconstrainedMpc::control: r",
                 "expected 1x1 (target) or 5x1 (preview r_p), got 2x1");
  EXPECT_INVALID(mpc.control(x, inf_r), "UnconstrainedMpc::control: r", "non-finite");
}

TEST(StepTime, ObserverRejectsBadMeasurementsAndKeepsItsEstimate) {
  const MatrixXd A = mat(2, 2, {0, 1, -2, -3}), B = mat(2, 1, {0, 1}), C = mat(1, 2, {1, 0});
  const MatrixXd L = mat(2, 1, {1, 1});
  dmpc::LuenbergerObserver<double> obs(A, B, C, L, 0.1);
  dmpc::DiscreteLuenbergerObserver<double> dobs(A * 0.5, B, C, L);
  ASSERT_EQ(obs.update(VectorXd::Ones(1), VectorXd::Ones(1)), dmpc::ObserverStatus::ok);
  ASSERT_EQ(dobs.update(VectorXd::Ones(1), VectorXd::Ones(1)), dmpc::ObserverStatus::ok);
  const VectorXd z = obs.estimate(), dz = dobs.estimate();
  EXPECT_EQ(obs.update(VectorXd::Ones(1), VectorXd::Constant(1, kNan)),
            dmpc::ObserverStatus::non_finite_input);
  EXPECT_EQ(obs.update(VectorXd::Constant(1, kInf), VectorXd::Ones(1)),
            dmpc::ObserverStatus::non_finite_input);
  EXPECT_EQ(obs.update(VectorXd::Ones(2), VectorXd::Ones(1)), dmpc::ObserverStatus::size_mismatch);
  EXPECT_EQ(dobs.update(VectorXd::Ones(1), VectorXd::Constant(1, -kInf)),
            dmpc::ObserverStatus::non_finite_input);
  EXPECT_EQ(dobs.update(VectorXd::Ones(1), VectorXd::Ones(3)), dmpc::ObserverStatus::size_mismatch);
  EXPECT_EQ(obs.estimate(), z);
  EXPECT_EQ(dobs.estimate(), dz);
}

TEST(StepTime, NonFiniteStateOrReferenceGivesInvalidInputWithEveryPolicy) {
  const auto m = wang();
  const double lo = 0.05, hi = 1.0, dlo = -0.05, dhi = 0.05;
  for (const auto policy : kPolicies) {
    SCOPED_TRACE(dmpc::to_string(policy));
    dmpc::ConstraintBuilder<double> cb(m, 10, 4);
    cb.input_limits(lo, hi).input_rate_limits(dlo, dhi, dmpc::Horizon::first);
    dmpc::Controller<double> c(cb, I(1), 0.01 * I(1));
    c.set_fallback_policy(policy);
    EXPECT_EQ(c.fallback_policy(), policy);
    const VectorXd x0 = (VectorXd(2) << 0.0, 0.02).finished(), r = VectorXd::Constant(1, 0.5);
    c.set_previous_input(VectorXd::Constant(1, 0.1));
    ASSERT_EQ(c.step(x0, r), dmpc::QpStatus::optimal);
    EXPECT_FALSE(c.used_fallback());
    // Bad data: NaN / ±inf in x, NaN / inf in r (target and preview), wrong sizes.
    std::vector<std::pair<VectorXd, VectorXd>> bad = {
        {(VectorXd(2) << kNan, 0).finished(), r},
        {(VectorXd(2) << 0, kInf).finished(), r},
        {(VectorXd(2) << -kInf, 0).finished(), r},
        {x0, VectorXd::Constant(1, kNan)},
        {x0, VectorXd::Constant(1, -kInf)},
        {x0, (VectorXd(10) << VectorXd::Constant(9, 0.5), kInf).finished()},
        {x0, VectorXd::Constant(2, 0.5)},  // neither p nor Np·p entries
        {VectorXd::Zero(3), r},            // wrong state size
    };
    for (std::size_t i = 0; i < bad.size(); ++i) {
      SCOPED_TRACE(i);
      const double u_prev = c.input()(0), plan_next = c.sequence()(1);
      dmpc::QpStatus st = dmpc::QpStatus::not_run;
      EXPECT_NO_THROW(st = c.step(bad[i].first, bad[i].second));
      EXPECT_EQ(st, dmpc::QpStatus::invalid_input);
      EXPECT_EQ(c.status(), dmpc::QpStatus::invalid_input);
      EXPECT_TRUE(c.used_fallback());
      const double u = c.input()(0);
      ASSERT_TRUE(std::isfinite(u));
      EXPECT_DOUBLE_EQ(u, expected_fallback(policy, plan_next, u_prev, lo, hi, dlo, dhi));
      EXPECT_GE(u, lo);
      EXPECT_LE(u, hi);
      EXPECT_LE(std::abs(u - u_prev), dhi + 1e-15);
      EXPECT_TRUE(c.sequence().allFinite());
      EXPECT_DOUBLE_EQ(c.previous_input()(0), u);
    }
    // Recovery: the next good step is solved and applied.
    EXPECT_EQ(c.step(x0, r), dmpc::QpStatus::optimal);
    EXPECT_FALSE(c.used_fallback());
    EXPECT_LT(controller_kkt(c, x0), 1e-9);
  }
}

TEST(StepTime, InfeasibleHardOutputLimitsApplyEachPolicyClippedAndRecover) {
  const auto m = wang();
  const double lo = -0.2, hi = 1.0, dlo = -0.05, dhi = 0.05, ymax = 0.8;
  for (const auto policy : kPolicies) {
    SCOPED_TRACE(dmpc::to_string(policy));
    dmpc::ConstraintBuilder<double> cb(m, 10, 4);
    cb.input_limits(lo, hi).input_rate_limits(dlo, dhi).output_limits(-ymax, ymax);
    dmpc::Controller<double> c(cb, I(1), 0.01 * I(1));
    c.set_fallback_policy(policy);
    const VectorXd r = VectorXd::Constant(1, 0.5);
    VectorXd x = VectorXd::Zero(2);
    int infeasible = 0, optimal_after = 0;
    bool recovered = false;
    for (int k = 0; k < 160; ++k) {
      // A disturbance kicks the output y = 10 x2 up by 1 (outside |y| ≤ 0.8) at k = 20.
      if (k == 20) x(1) += 0.1;
      const double u_prev = c.input()(0), plan_next = c.sequence()(1);
      dmpc::QpStatus st = dmpc::QpStatus::not_run;
      ASSERT_NO_THROW(st = c.step(x, r));
      const double u = c.input()(0);
      ASSERT_TRUE(std::isfinite(u)) << k;
      EXPECT_GE(u, lo - 1e-10) << k;
      EXPECT_LE(u, hi + 1e-10) << k;
      EXPECT_LE(std::abs(u - u_prev), dhi + 1e-10) << k;
      if (st == dmpc::QpStatus::infeasible) {
        ++infeasible;
        EXPECT_GE(k, 20);
        EXPECT_TRUE(c.used_fallback());
        EXPECT_DOUBLE_EQ(u, expected_fallback(policy, plan_next, u_prev, lo, hi, dlo, dhi)) << k;
        // Independent check that the hard QP has no solution: phase 1 (no active-set code)
        // finds no point within 1e-6 of the constraints.
        const dmpc_fuzz::Phase1 ph =
            dmpc_fuzz::phase1(c.constraints().A, c.b(), c.constraints().A_eq, VectorXd(0));
        EXPECT_GT(ph.violation, 1e-6) << k;
      } else {
        ASSERT_EQ(st, dmpc::QpStatus::optimal) << k;
        EXPECT_FALSE(c.used_fallback());
        EXPECT_LT(controller_kkt(c, x), 1e-9) << k;
        EXPECT_LE(c.predicted_outputs().cwiseAbs().maxCoeff(), ymax + 1e-9) << k;
        if (infeasible > 0) {
          recovered = true;
          ++optimal_after;
        }
      }
      x = m.next_state(x, c.input());
    }
    EXPECT_GT(infeasible, 0);
    EXPECT_TRUE(recovered);
    EXPECT_GT(optimal_after, 50);
    EXPECT_EQ(c.status(), dmpc::QpStatus::optimal);
  }
}

TEST(StepTime, IncrementModeFallbackAccumulatesAndIsClipped) {
  const auto base = wang();
  const auto aug = dmpc::augment_incremental(base);
  for (const auto policy : kPolicies) {
    SCOPED_TRACE(dmpc::to_string(policy));
    dmpc::ConstraintBuilder<double> cb(aug, 10, 4, dmpc::DecisionVariable::increment);
    cb.input_limits(-0.3, 0.5).input_rate_limits(-0.05, 0.05).output_limits(-2.0, 2.0);
    dmpc::Controller<double> c(cb, I(1), 0.01 * I(1));
    c.set_fallback_policy(policy);
    c.set_previous_input(VectorXd::Constant(1, 0.4));
    ASSERT_EQ(c.step(VectorXd::Zero(3), VectorXd::Ones(1)), dmpc::QpStatus::optimal);
    for (int k = 0; k < 30; ++k) {
      const double u_prev = c.input()(0), dnext = c.sequence()(1);
      // y = 5 is outside |y| ≤ 2 and the state is not finite alternately.
      const VectorXd xa =
          k % 2 ? (VectorXd(3) << 0, 0, 5.0).finished() : (VectorXd(3) << kNan, 0, 0).finished();
      const dmpc::QpStatus st = c.step(xa, VectorXd::Ones(1));
      EXPECT_EQ(st, k % 2 ? dmpc::QpStatus::infeasible : dmpc::QpStatus::invalid_input);
      const double u = c.input()(0);
      EXPECT_DOUBLE_EQ(u,
                       expected_fallback(policy, u_prev + dnext, u_prev, -0.3, 0.5, -0.05, 0.05));
      EXPECT_DOUBLE_EQ(c.increment()(0), u - u_prev);
      EXPECT_DOUBLE_EQ(c.sequence()(0), u - u_prev);  // the stored plan holds the applied Δu
    }
  }
}

TEST(Validation, DependentEqualitiesAreRejectedAtConstruction) {
  // x(k+Np) = 0 for 2 states with a single move (Nu = 1, m = 1): 2 equations, 1 unknown, so
  // b_eq(x) is outside the range of A_eq for almost every x: every step would be infeasible.
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 5, 1);
  cb.input_limits(-1.0, 1.0).terminal_state();
  EXPECT_TRUE(dmpc_fuzz::dependent_rows(cb.build().A_eq));  // independent check of the premise
  EXPECT_INVALID(dmpc::Controller<double>(cb, I(1), I(1)), "Controller: equality constraints",
                 "linearly dependent", "numerical rank 1", "Nu*m = 1", "n = 2");
  // Every solver type gets the same check (the rank test does not depend on the solver).
  using Gpad = dmpc::Controller<double, dmpc::Dynamic, dmpc::Dynamic, dmpc::Dynamic,
                                dmpc::DualGradientSolver<double>>;
  EXPECT_INVALID(Gpad(cb, I(1), I(1)), "linearly dependent");
  // Fewer rows than variables but a repeated row: rank 1 of 2, without the Nu*m hint.
  dmpc::ConstraintBuilder<double> cr(m, 5, 3);
  const Eigen::RowVector3d e(1.0, 1.0, 0.0);
  cr.linear_equality(e, 0.5).linear_equality(2.0 * e, 1.0);
  EXPECT_INVALID(dmpc::Controller<double>(cr, I(1), I(1)),
                 "the 2 rows of A_eq are linearly dependent", "numerical rank 1");
  // The same model with Nu = 2 >= n is accepted and steps to optimal with x(k+Np) = 0 met.
  dmpc::ConstraintBuilder<double> ok(m, 5, 2);
  ok.terminal_state();
  dmpc::Controller<double> c(ok, I(1), I(1));
  ASSERT_EQ(c.step(VectorXd::Ones(2), VectorXd::Zero(1)), dmpc::QpStatus::optimal);
  const auto& s = c.constraints();
  const VectorXd beq = s.b_eq0 + s.B_eq_x * VectorXd::Ones(2);
  EXPECT_LT((s.A_eq * c.solver().solution() - beq).cwiseAbs().maxCoeff(), 1e-10);
}

// Library finding: the seed's iteration applied at its budget is not clipped, and a divergent
// run (steps too large) is only caught once U overflows. With alpha = beta = 10 the applied
// input is ~1e201 on a plant whose input is limited to [1, 2], with used_fallback() false.
// Expected: an applied max_iterations iterate is clipped to the first-step limits (or the
// divergence is reported and the fallback applied).
TEST(StepTime, SeedIterationNeverAppliesAnInputOutsideTheHardInputLimits) {
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 5, 5);
  cb.input_limits(1.0, 2.0);
  dmpc::LagrangianSettings<double> s;
  s.alpha = 10;
  s.beta = 10;
  dmpc::Controller<double, dmpc::Dynamic, dmpc::Dynamic, dmpc::Dynamic,
                   dmpc::LagrangianSolver<double>>
      c(cb, I(1), 0.01 * I(1), s);
  for (int k = 0; k < 3; ++k) {
    c.step(VectorXd::Zero(2), VectorXd::Ones(1));
    const double u = c.input()(0);
    EXPECT_TRUE(std::isfinite(u));
    EXPECT_TRUE(c.used_fallback() || (u >= 1.0 - 1e-9 && u <= 2.0 + 1e-9))
        << "k " << k << ": applied u = " << u << ", status " << dmpc::to_string(c.status());
  }
}

TEST(StepTime, HugeFiniteStatesAreInvalidInputAndNeverLeaveTheHardLimits) {
  // Input form and Δu form (augmented model): |x| from 1e12 to 1e300 makes b exceed rhs_limit();
  // the step reports invalid_input, applies the clipped fallback, and the next normal step is
  // solved again (u[k-1] stayed finite and within the limits).
  const auto base = wang();
  const auto aug = dmpc::augment_incremental(base);
  const double lo = -2.73, hi = 2.73, dlo = -0.5, dhi = 0.5;
  for (int form = 0; form < 2; ++form) {
    SCOPED_TRACE(form == 0 ? "input form" : "increment form");
    dmpc::ConstraintBuilder<double> cb =
        form == 0 ? dmpc::ConstraintBuilder<double>(base, 10, 4)
                  : dmpc::ConstraintBuilder<double>(aug, 10, 4, dmpc::DecisionVariable::increment);
    cb.input_limits(lo, hi).input_rate_limits(dlo, dhi).soft_output_limits(
        -5.0, 5.0, dmpc::Soft<double>{1e3, 1});
    dmpc::Controller<double> c(cb, I(1), 0.01 * I(1));
    const Eigen::Index n = form == 0 ? 2 : 3;
    EXPECT_NEAR(c.rhs_limit(), 1e-6 / std::numeric_limits<double>::epsilon() * 5.0, 1.0);
    const VectorXd r = VectorXd::Ones(1);
    ASSERT_EQ(c.step(VectorXd::Zero(n), r), dmpc::QpStatus::optimal);
    for (double mag : {1e12, 1e20, 1e60, 1e150, 1e200, 1e300}) {
      for (double sign : {1.0, -1.0}) {
        SCOPED_TRACE(sign * mag);
        const double u_prev = c.input()(0);
        const VectorXd x = VectorXd::Constant(n, sign * mag);
        EXPECT_EQ(c.step(x, r), dmpc::QpStatus::invalid_input);
        EXPECT_TRUE(c.used_fallback());
        const double u = c.input()(0);
        ASSERT_TRUE(std::isfinite(u));
        EXPECT_GE(u, lo);
        EXPECT_LE(u, hi);
        EXPECT_LE(std::abs(u - u_prev), dhi + 1e-15);
        EXPECT_TRUE(c.previous_input().allFinite());
        // The next normal step is solved and within the limits.
        EXPECT_EQ(c.step(VectorXd::Zero(n), r), dmpc::QpStatus::optimal);
        EXPECT_GE(c.input()(0), lo);
        EXPECT_LE(c.input()(0), hi);
      }
    }
    // A large state whose rows stay within the limit is solved (the guard is not too eager).
    const dmpc::QpStatus st = c.step(VectorXd::Constant(n, 1e6), r);
    EXPECT_NE(st, dmpc::QpStatus::invalid_input);
    EXPECT_GE(c.input()(0), lo);
    EXPECT_LE(c.input()(0), hi);
  }
}

TEST(StepTime, FirstOrderSolversAtTheirBudgetsNeverApplyInputsOutsideTheHardLimits) {
  // Budgets far too small to converge: whatever the iterate, the applied input is clipped into
  // the first-step input and rate limits.
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 8, 4);
  cb.input_limits(-0.4, 0.6).input_rate_limits(-0.1, 0.1);
  dmpc::LagrangianSettings<double> ls;
  ls.max_iterations = 3;
  dmpc::Controller<double, dmpc::Dynamic, dmpc::Dynamic, dmpc::Dynamic,
                   dmpc::LagrangianSolver<double>>
      seed(cb, I(1), 0.01 * I(1), ls);
  dmpc::DualGradientSettings<double> gs;
  gs.max_iterations = 2;
  dmpc::Controller<double, dmpc::Dynamic, dmpc::Dynamic, dmpc::Dynamic,
                   dmpc::DualGradientSolver<double>>
      gpad(cb, I(1), 0.01 * I(1), gs);
  double u_seed = 0, u_gpad = 0;
  for (int k = 0; k < 200; ++k) {
    const VectorXd x = (VectorXd(2) << std::sin(0.3 * k), 3.0 * std::cos(0.17 * k)).finished();
    const VectorXd r = VectorXd::Constant(1, k % 40 < 20 ? 4.0 : -4.0);
    seed.step(x, r);
    gpad.step(x, r);
    for (const auto& [u, u_old] :
         {std::pair{seed.input()(0), u_seed}, std::pair{gpad.input()(0), u_gpad}}) {
      ASSERT_TRUE(std::isfinite(u)) << k;
      EXPECT_GE(u, -0.4) << k;
      EXPECT_LE(u, 0.6) << k;
      if (k > 0) {
        EXPECT_LE(std::abs(u - u_old), 0.1 + 1e-12) << k;
      }
    }
    u_seed = seed.input()(0);
    u_gpad = gpad.input()(0);
  }
}

TEST(Validation, UpdateLimitsRejectsInfiniteLimitsOnTheWrongSide) {
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 10, 4);
  cb.input_limits(-1.0, 1.0);
  dmpc::Controller<double> c(cb, I(1), 0.01 * I(1));
  const VectorXd inf1 = VectorXd::Constant(1, kInf), minf1 = VectorXd::Constant(1, -kInf);
  EXPECT_FALSE(c.update_limits(0, inf1, inf1));    // lower limit +inf
  EXPECT_FALSE(c.update_limits(0, minf1, minf1));  // upper limit -inf
  EXPECT_FALSE(c.update_limits(0, inf1, VectorXd::Constant(1, 2.0)));
  EXPECT_TRUE(c.update_limits(0, minf1, inf1));  // both sides off is a valid choice
  EXPECT_TRUE(c.update_limits(0, VectorXd::Constant(1, -1.0), VectorXd::Constant(1, 1.0)));
  EXPECT_EQ(c.step(VectorXd::Zero(2), VectorXd::Ones(1)), dmpc::QpStatus::optimal);
}

TEST(Validation, NonFiniteLagrangianKktToleranceIsRejected) {
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 5, 5);
  cb.input_limits(-1.0, 1.0);
  using Seed = dmpc::Controller<double, dmpc::Dynamic, dmpc::Dynamic, dmpc::Dynamic,
                                dmpc::LagrangianSolver<double>>;
  for (double bad : {kInf, kNan, 0.0}) {
    dmpc::LagrangianSettings<double> s;
    s.kkt_tolerance = bad;
    EXPECT_INVALID(Seed(cb, I(1), 0.01 * I(1), s), "settings.kkt_tolerance", "positive and finite");
  }
  dmpc::DualActiveSetSettings<double> e;
  e.kkt_tolerance = kInf;
  EXPECT_INVALID(dmpc::Controller<double>(cb, I(1), 0.01 * I(1), e), "settings.kkt_tolerance",
                 "positive and finite");
}

TEST(Validation, OverflowingPredictionIsReportedAsOverflow) {
  // An unstable plant (eigenvalue 1.2) with Np = 2000: 1.2^2000 = 1e158, squared in Z'QZ.
  const dmpc::DiscreteModel<double> m((MatrixXd(1, 1) << 1.2).finished(), I(1), I(1));
  EXPECT_INVALID(dmpc::Controller<double>(dmpc::ConstraintBuilder<double>(m, 2000, 5), I(1), I(1)),
                 "overflows", "unstable");
  const dmpc::DiscreteModel<double> m2((MatrixXd(1, 1) << 1.5).finished(), I(1), I(1));
  EXPECT_INVALID(dmpc::predict_outputs(m2, 2000, 5), "prediction: W and Z", "overflow");
}

// ---------------------------------------------------------------------------------------------
// Numerical hard cases: solved to the stated accuracy or reported with a clear status.
// ---------------------------------------------------------------------------------------------

TEST(HardCases, TinyInputWeightR1e8IsSolvedToKktTolerance) {
  // Two inputs, one output: Z'QZ has rank Np < Nu m, so H = 1e-8 I + Z'QZ has condition ~1e10.
  const MatrixXd Phi = mat(3, 3, {0.9, 0.1, 0, 0, 0.8, 0.2, 0, 0, 0.95});
  const MatrixXd G = mat(3, 2, {0.1, 0, 0, 0.1, 0.05, 0.05});
  const dmpc::DiscreteModel<double> m(Phi, G, mat(1, 3, {1, 0.5, 0.2}));
  dmpc::ConstraintBuilder<double> cb(m, 20, 10);
  cb.input_limits(-1.0, 1.0).output_limits(-2.0, 2.0);
  dmpc::Controller<double> c(cb, I(1), 1e-8 * I(2));
  VectorXd x = (VectorXd(3) << 1, -1, 0.5).finished();
  double worst = 0;
  int active = 0;
  for (int k = 0; k < 60; ++k) {
    const VectorXd r = VectorXd::Constant(1, k < 30 ? 1.5 : -1.0);
    ASSERT_EQ(c.step(x, r), dmpc::QpStatus::optimal) << k;
    worst = std::max(worst, controller_kkt(c, x));
    active += c.num_active() > 0;
    EXPECT_LE(c.input().cwiseAbs().maxCoeff(), 1.0 + 1e-10);
    x = m.next_state(x, c.input());
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(active, 10);  // the limits matter
}

TEST(HardCases, LongHorizonNp100IsSolvedToKktTolerance) {
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 100, 100);
  cb.input_limits(-0.3, 0.6).input_rate_limits(-0.1, 0.1).output_limits(-0.2, 1.05);
  dmpc::Controller<double> c(cb, I(1), 0.01 * I(1));
  VectorXd x = VectorXd::Zero(2);
  double worst = 0;
  for (int k = 0; k < 25; ++k) {
    ASSERT_EQ(c.step(x, VectorXd::Ones(1)), dmpc::QpStatus::optimal) << k;
    worst = std::max(worst, controller_kkt(c, x));
    EXPECT_GT(c.num_active(), 0) << k;
    x = m.next_state(x, c.input());
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(HardCases, UnstablePlantRho12Np50SolvedOrReportedInfeasible) {
  // Φ with spectral radius 1.2 (open-loop unstable), Np = 50: W holds 1.2^50 ≈ 9100.
  const MatrixXd Phi = mat(3, 3, {1.2, 0.3, 0, 0, 0.7, 0.2, 0, -0.1, 0.5});
  EXPECT_NEAR(Eigen::EigenSolver<MatrixXd>(Phi).eigenvalues().cwiseAbs().maxCoeff(), 1.2, 1e-12);
  const dmpc::DiscreteModel<double> m(Phi, mat(3, 1, {1, 0.5, 0.2}), mat(1, 3, {1, 0, 0}));
  dmpc::ConstraintBuilder<double> cb(m, 50, 10);
  cb.input_limits(-1.0, 1.0).output_limits(-3.0, 3.0);
  dmpc::Controller<double> c(cb, I(1), 0.1 * I(1));
  // From a recoverable state: every step optimal, KKT to tolerance, the loop is stabilised.
  VectorXd x = (VectorXd(3) << 1.5, 0, 0).finished();
  double worst = 0;
  for (int k = 0; k < 80; ++k) {
    ASSERT_EQ(c.step(x, VectorXd::Zero(1)), dmpc::QpStatus::optimal) << k;
    worst = std::max(worst, controller_kkt(c, x));
    x = m.next_state(x, c.input());
  }
  EXPECT_LT(worst, 1e-8);
  EXPECT_LT(x.norm(), 1e-3);
  // From x1 = 6: even u = −1 forever cannot hold |y| ≤ 3 (x1 grows by 1.2 x1 − 1 > x1): the
  // hard problem is infeasible; reported as such, fallback clipped, no exception, no NaN.
  x << 6, 0, 0;
  for (const auto policy : kPolicies) {
    c.set_fallback_policy(policy);
    dmpc::QpStatus st = dmpc::QpStatus::not_run;
    ASSERT_NO_THROW(st = c.step(x, VectorXd::Zero(1)));
    EXPECT_EQ(st, dmpc::QpStatus::infeasible);
    EXPECT_TRUE(c.used_fallback());
    EXPECT_LE(std::abs(c.input()(0)), 1.0);
    const dmpc_fuzz::Phase1 ph =
        dmpc_fuzz::phase1(c.constraints().A, c.b(), c.constraints().A_eq, VectorXd(0));
    EXPECT_GT(ph.violation, 1e-3);  // independent phase 1 agrees: no point near feasibility
  }
}

TEST(HardCases, NearlyParallelConstraintRowsAreSolvedExactly) {
  // Rows u0 + u1 ≤ 1 and u0 + (1 + δ) u1 ≤ 1 + δ/2 meet at a point (u0, u1) = (0.5, 0.5) that is
  // the optimum of the pull towards (2, 2); for δ down to 1e-9 both are active.
  for (const double delta : {1e-3, 1e-6, 1e-9, 1e-12}) {
    SCOPED_TRACE(delta);
    const MatrixXd H = I(2);
    const MatrixXd A = mat(2, 2, {1, 1, 1, 1 + delta});
    const VectorXd b = (VectorXd(2) << 1, 1 + delta / 2).finished();
    const VectorXd f = (VectorXd(2) << -2, -2).finished();
    dmpc::DualActiveSetSolver<double> s(H, A);
    const dmpc::QpStatus st = s.solve(f, b);
    ASSERT_EQ(st, dmpc::QpStatus::optimal);
    const auto res = dmpc::kkt_residuals(H, f, A, b, s.solution(), s.multipliers());
    EXPECT_LT(res.primal_infeasibility, 1e-10);
    EXPECT_LT(res.dual_infeasibility, 1e-12);
    EXPECT_LT(res.stationarity, 1e-9);
    EXPECT_NEAR(s.solution().sum(), 1.0, 1e-10);  // on the first row
  }
  // Inside an MPC: many nearly parallel rows (a per-step output limit and a linear limit on
  // the summed inputs that differ by 1e-10 relative).
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 8, 4);
  MatrixXd G = MatrixXd::Ones(2, 4);
  G(1, 3) += 1e-10;
  cb.linear(G, -0.5, 0.5).input_limits(-1.0, 1.0);
  dmpc::Controller<double> c(cb, I(1), 0.01 * I(1));
  VectorXd x = VectorXd::Zero(2);
  for (int k = 0; k < 40; ++k) {
    ASSERT_EQ(c.step(x, VectorXd::Constant(1, 2.0)), dmpc::QpStatus::optimal) << k;
    EXPECT_LT(controller_kkt(c, x), 1e-9) << k;
    EXPECT_LE(std::abs((G.row(0) * c.sequence())(0)), 0.5 + 1e-10);
    x = m.next_state(x, c.input());
  }
}

TEST(HardCases, ConstraintsActiveAtEveryStep) {
  // r = 10 is far beyond what |u| ≤ 0.3 can reach: the input limit is active at every step,
  // with output and rate limits joining during the transient.
  const auto m = wang();
  dmpc::ConstraintBuilder<double> cb(m, 15, 5);
  cb.input_limits(-0.3, 0.3).input_rate_limits(-0.2, 0.2).output_limits(-5.0, 5.0);
  dmpc::Controller<double> c(cb, I(1), 0.01 * I(1));
  VectorXd x = VectorXd::Zero(2);
  double worst = 0;
  for (int k = 0; k < 300; ++k) {
    ASSERT_EQ(c.step(x, VectorXd::Constant(1, 10.0)), dmpc::QpStatus::optimal) << k;
    ASSERT_GT(c.num_active(), 0) << k;
    worst = std::max(worst, controller_kkt(c, x));
    EXPECT_LE(c.input()(0), 0.3 + 1e-10);
    x = m.next_state(x, c.input());
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_NEAR(c.input()(0), 0.3, 1e-10);
}

// ---------------------------------------------------------------------------------------------
// Soak: 10^6 checked steps (DMPC_SOAK_STEPS), identical on a rerun.
// ---------------------------------------------------------------------------------------------

TEST(Soak, MillionDisturbedConstrainedStepsAllCheckedAndRepeatable) {
  const long steps = dmpc_test::soak_steps();
  const auto t0 = std::chrono::steady_clock::now();
  dmpc_test::Soak first;
  dmpc_test::SoakCounts a;
  first.run(steps, a);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(a.steps, steps);
  EXPECT_EQ(a.unexpected_status, 0);
  EXPECT_EQ(a.fallbacks, 0);
  EXPECT_EQ(a.non_finite, 0);
  EXPECT_EQ(a.input_violations, 0);
  EXPECT_EQ(a.soft_violations, 0);
  EXPECT_EQ(a.slack_inconsistent, 0);
  EXPECT_EQ(a.kkt_failures, 0);
  EXPECT_LE(a.max_abs_u, dmpc_test::Soak::u_max + dmpc_test::Soak::tol);
  // The run exercises both kinds of limits (so the checks above are not vacuous).
  EXPECT_GT(a.soft_active_steps, steps / 20);
  EXPECT_GT(a.saturated_steps, steps / 20);
  EXPECT_GT(a.max_abs_y, dmpc_test::Soak::y_max);  // the disturbance does push y out
  // A fresh controller on the same disturbance reproduces every step bit for bit.
  dmpc_test::Soak second;
  dmpc_test::SoakCounts b;
  second.run(steps, b);
  EXPECT_TRUE(a == b) << std::hex << a.hash << " vs " << b.hash;
  std::printf(
      "[ soak     ] %ld steps in %.2f s (first run), soft active %ld, saturated %ld, "
      "max KKT %.2e, max slack %.3f, hash %016llx\n",
      steps, seconds, a.soft_active_steps, a.saturated_steps, a.max_kkt, a.max_slack,
      static_cast<unsigned long long>(a.hash));
}

// ---------------------------------------------------------------------------------------------
// Fuzzer: the seed corpus replays clean (apart from the reported findings), and each finding's
// minimized reproducer is a regression test.
// ---------------------------------------------------------------------------------------------

namespace {
dmpc_fuzz::Outcome replay(std::initializer_list<std::uint8_t> bytes) {
  const std::vector<std::uint8_t> v(bytes);
  return dmpc_fuzz::run_one(v.data(), v.size());
}
// A replayed finding that is fixed: no invariant violated, the controller built, at least one
// step `optimal` and no step with another status.
::testing::AssertionResult optimal_run(const dmpc_fuzz::Outcome& o) {
  if (!o.failure.empty()) return ::testing::AssertionFailure() << o.failure;
  if (!o.built) return ::testing::AssertionFailure() << "the controller was not built";
  if (o.optimal <= 0) return ::testing::AssertionFailure() << "no step was optimal";
  if (o.other != 0) return ::testing::AssertionFailure() << o.other << " step(s) ended otherwise";
  return ::testing::AssertionSuccess();
}
// Replays each input: no invariant violated, the controller built.
void expect_clean_replays(std::initializer_list<std::vector<std::uint8_t>> inputs) {
  for (const std::vector<std::uint8_t>& bytes : inputs) {
    const dmpc_fuzz::Outcome o = dmpc_fuzz::run_one(bytes.data(), bytes.size());
    EXPECT_TRUE(o.failure.empty()) << o.failure;
    EXPECT_TRUE(o.built);
  }
}
}  // namespace

// tests/fuzz/corpus/finding_limit_max_minus_inf: input_limits(min = −inf, max = −inf) on a
// 1-state model is accepted and gives the row u ≤ −inf (see
// LimitMinPlusInfOrMaxMinusInfIsRejected).
TEST(FuzzRegression, LimitMaxMinusInfReproducer) {
  const dmpc_fuzz::Outcome o =
      replay({0, 0, 0, 0, 0, 0, 0, 200, 200, 200, 0, 0, 1, 128, 1, 0, 8, 0, 240, 0, 0, 0, 0});
  EXPECT_TRUE(o.failure.empty()) << o.failure;
  EXPECT_FALSE(o.built) << "expected std::invalid_argument naming input_limits: max";
  EXPECT_NE(o.exception.find("input_limits"), std::string::npos) << o.exception;
}

// Library finding (fuzzer, seed_large_scale; then isolated here): with the output expressed in
// units that make |b| ~ 1e6 or more (the plant of InfeasibleHardOutputLimitsApplyEachPolicy...
// with y scaled by s, Q by 1/s²), feasible steps are still solved, but the infeasible ones cycle
// to the iteration budget: max_iterations after 1000 active-set changes per step instead of
// infeasible. Making the primal tolerance relative to max(1, |b_i|) does not cure it; with
// unit-norm rows a cold solve is infeasible in 3 changes (s = 1e6). Expected: infeasible.
TEST(HardCases, LargeDataScaleInfeasibilityGetsAClearStatus) {
  const MatrixXd A = mat(2, 2, {-0.1, -3.0, 1.0, 0.0});
  for (const double s : {1.0, 1e4, 1e6, 1e10}) {
    SCOPED_TRACE(s);
    const auto m = dmpc::c2d(A, mat(2, 1, {1, 0}), mat(1, 2, {0, 10 * s}), 0.1);
    dmpc::ConstraintBuilder<double> cb(m, 10, 4);
    cb.input_limits(-0.2, 1.0).input_rate_limits(-0.05, 0.05).output_limits(-0.8 * s, 0.8 * s);
    dmpc::Controller<double> c(cb, I(1) / (s * s), 0.01 * I(1));
    VectorXd x = VectorXd::Zero(2);
    int infeasible = 0, budget = 0, optimal = 0;
    for (int k = 0; k < 60; ++k) {
      if (k == 20) x(1) += 0.1;
      const dmpc::QpStatus st = c.step(x, VectorXd::Constant(1, 0.5 * s));
      infeasible += st == dmpc::QpStatus::infeasible;
      // max_iterations or inaccurate: an honest "not solved" with the fallback applied.
      budget += st == dmpc::QpStatus::max_iterations || st == dmpc::QpStatus::inaccurate;
      optimal += st == dmpc::QpStatus::optimal;
      EXPECT_EQ(c.used_fallback(), st != dmpc::QpStatus::optimal);
      EXPECT_GE(c.input()(0), -0.2);
      EXPECT_LE(c.input()(0), 1.0);
      x = m.next_state(x, c.input());
    }
    EXPECT_EQ(optimal + infeasible + budget, 60);
    if (s <= 1e4) {  // infeasibility is certified where the tolerance resolves the data
      EXPECT_EQ(budget, 0);
      EXPECT_GT(infeasible, 0);
    } else {  // known limitation (docs/reliability.md): a clear status, never a wrong optimum
      EXPECT_GT(infeasible + budget, 0);
    }
  }
}

// tests/fuzz/corpus/finding_inputs_pinned_at_zero (fuzzer, CI seed 1, invariant 7): Δu form
// with the input pinned by min = max = 0; the QP's optimum is U = 0 with every row active and
// was `inaccurate` (see ReliabilityFiles.InputsPinnedAtZeroAreOptimal in qp_test).
TEST(FuzzRegression, InputsPinnedAtZeroReproducer) {
  const dmpc_fuzz::Outcome o =
      replay({16,  0,   2,   0,   0,   7,   3,   214, 189, 163, 64,  27,  233, 200, 203, 204,
              201, 53,  246, 205, 31,  97,  34,  106, 225, 83,  1,   0,   0,   0,   0,   0,
              0,   9,   13,  36,  106, 192, 76,  129, 177, 186, 242, 62,  59,  249, 238, 245,
              133, 187, 85,  182, 114, 168, 114, 99,  122, 205, 116, 102, 252, 182, 14,  14,
              143, 241, 132, 99,  176, 228, 178, 186, 41,  112, 52,  116, 240, 100, 172, 104,
              247, 0,   245, 176, 43,  61,  198, 102, 244, 91,  222, 170, 44,  202, 237, 205,
              43,  81,  87,  65,  14,  77,  238, 74,  242, 179, 79,  67,  10,  7,   52});
  EXPECT_TRUE(optimal_run(o));
}

// tests/fuzz/corpus/finding_cancelling_hessian_product (fuzzer, seed 7, invariant 7): f = 0
// and an optimum along a nearly flat direction of H; H U cancels and the stationarity check
// could not be met (`inaccurate`, see ReliabilityFiles.CancellingHessianProductIsOptimal...).
TEST(FuzzRegression, CancellingHessianProductReproducer) {
  const dmpc_fuzz::Outcome o = replay(
      {1,   164, 114, 234, 205, 24,  241, 223, 29,  166, 0,   0,   0,   59,  14,  0,   0,   0,
       0,   64,  0,   2,   1,   255, 255, 9,   71,  222, 99,  108, 14,  128, 108, 149, 123, 166,
       132, 214, 67,  31,  181, 234, 61,  215, 66,  77,  9,   225, 93,  2,   76,  88,  72,  242,
       61,  31,  166, 247, 54,  29,  127, 164, 114, 234, 205, 24,  241, 223, 29,  166, 102, 141,
       231, 244, 126, 132, 103, 229, 70,  213, 62,  200, 226, 161, 37,  123, 219, 37,  108, 155,
       62,  79,  187, 175, 126, 185, 16,  143, 207, 52,  6,   83,  114, 82,  220, 206, 9,   97,
       243, 125, 228, 54,  221, 253, 201, 157, 110, 117, 175, 101, 71,  207, 177, 27,  66,  7,
       36,  130, 220, 83,  28,  43,  195, 144, 124, 150, 23,  235, 94,  80,  137, 228, 1,   198,
       134, 186, 168, 165, 125, 17,  158, 111, 182, 93,  0});
  EXPECT_TRUE(optimal_run(o));
}

// tests/fuzz/corpus/finding_nearly_dependent_terminal_rows (fuzzer, CI run at 781ac33,
// invariant 7): a terminal-state constraint with Nu·m = n = 4, so U is fixed by four equality
// rows whose singular values reach 1.5e-8 (cond 6e8, cond(H) = 43). The multipliers are 5e9
// and A_eq'λ cancels to |HU + f| = 227: no evaluation of the stationarity residual resolves less
// than its rounding (≈ 1e-6 here, 4e-9 relative), which the exact solver's rounding-level check
// left out (`inaccurate`). Now that check counts the rounding of A_eq'λ, as of H U.
TEST(FuzzRegression, NearlyDependentTerminalRowsAreOptimal) {
  const dmpc_fuzz::Outcome o = replay(
      {17,  44,  147, 244, 237, 237, 237, 237, 237, 237, 0,   87,  14,  128, 112, 149, 123, 166,
       132, 214, 67,  31,  181, 234, 215, 66,  43,  77,  9,   225, 93,  2,   76,  88,  72,  242,
       61,  31,  166, 247, 54,  29,  127, 97,  254, 255, 255, 255, 255, 255, 255, 255, 141, 71,
       222, 99,  108, 14,  128, 112, 149, 123, 166, 132, 214, 67,  31,  181, 234, 215, 66,  43,
       77,  9,   225, 93,  2,   76,  88,  72,  242, 61,  31,  166, 247, 54,  29,  127, 97,  254,
       255, 255, 255, 255, 255, 255, 255, 141, 21,  50,  231, 14,  32,  226, 166, 102, 141, 231,
       244, 126, 132, 103, 229, 70,  213, 62,  200, 226, 161, 37,  123, 219, 37,  108, 155, 62,
       79,  187, 73,  129, 70,  239, 112, 48,  203, 249, 83,  114, 82,  220, 206, 173, 215, 100,
       182, 163, 47,  187, 9,   173, 234, 93,  9,   237, 233, 237, 237, 237, 237, 237, 237, 237,
       237, 237, 237, 196, 169, 151, 32,  43,  53,  237, 237, 237, 106, 92,  52,  32,  117});
  EXPECT_TRUE(optimal_run(o));
}

// A bounded in-suite fuzz: 150 deterministic pseudo-random inputs through the fuzzer's own
// invariants (so the suite checks them without clang/libFuzzer). The known finding of
// LimitMinPlusInfOrMaxMinusInfIsRejected is tracked there, not here.
TEST(FuzzRegression, DeterministicInputsMeetTheFuzzInvariants) {
  dmpc_test::SoakRandom rng(12345);
  int built = 0, stepped = 0;
  for (int i = 0; i < 150; ++i) {
    std::vector<std::uint8_t> v(16 + rng.next() % 400);
    for (auto& b : v) b = static_cast<std::uint8_t>(rng.next() >> 56);
    const dmpc_fuzz::Outcome o = dmpc_fuzz::run_one(v.data(), v.size());
    if (o.failure.find("accepted constraints contain") != std::string::npos) continue;
    EXPECT_TRUE(o.failure.empty()) << "input " << i << ": " << o.failure;
    built += o.built;
    stepped += o.steps;
  }
  EXPECT_GT(built, 20);
  EXPECT_GT(stepped, 100);
}

// tests/fuzz/corpus/finding_cycling_bad_scale (fuzzer, invariant 8): an unstable 3-state model
// with a large entry (Φ^7 entries ~1e21) and a soft output limit gives a feasible QP in 2
// variables (u, ε) whose rows span 21 orders of magnitude; the exact solver cycles through its
// 1000-change budget and returns max_iterations (the fallback is applied, so the input is safe,
// but the step costs the whole budget). Expected: optimal (ε is free to grow, so the QP is
// feasible) in a few changes.
TEST(FuzzRegression, BadlyScaledSoftQpGetsAClearStatus) {
  const dmpc_fuzz::Outcome o = replay(
      {16,  0,   2,  0,  0,   246, 7,   3,   214, 255, 255, 255, 0,   0,  255, 255, 0,   0, 128,
       0,   0,   4,  2,  66,  150, 180, 170, 140, 46,  128, 1,   0,   1,  61,  100, 120, 0, 3,
       165, 109, 19, 44, 222, 214, 104, 104, 104, 122, 126, 105, 114, 31, 203, 58,  104});
  EXPECT_TRUE(o.failure.empty()) << o.failure;
  EXPECT_TRUE(o.built);
  // The QP of its first step (printed to 17 digits by the fuzzer), solved directly. It is
  // feasible: every soft row a'u − ε ≤ b is met for ε large, and |u| ≤ 2.5 is free.
  const MatrixXd H = mat(2, 2, {1.737851351378465, 0, 0, 0.76269858590234441});
  const VectorXd f = (VectorXd(2) << 0, 0.011764899870201864).finished();
  const double rows[17][3] = {{0, -1, 4223.4930555555547},
                              {0, -1, 4000366.7029320984},
                              {-1234567.9012345676, -1, -52205930039.881416},
                              {-12346913580.24691, -1, -94349278583446.484},
                              {-92609169044352.984, -1, 8.6145376577922253e+17},
                              {-7.7176099051335155e+17, -1, 4.4480994018408939e+21},
                              {-6.9458506506520641e+21, -1, 1.1155557495985542e+25},
                              {0, -1, -4223.4930555555547},
                              {0, -1, -4000366.7029320984},
                              {1234567.9012345676, -1, 52205930039.881416},
                              {12346913580.24691, -1, 94349278583446.484},
                              {92609169044352.984, -1, -8.6145376577922253e+17},
                              {7.7176099051335155e+17, -1, -4.4480994018408939e+21},
                              {6.9458506506520641e+21, -1, -1.1155557495985542e+25},
                              {1.7777777777777777, 0, 4.458333333333333},
                              {-1.7777777777777777, 0, 2.1666666666666665},
                              {0, -1, 0}};
  MatrixXd A(17, 2);
  VectorXd b(17);
  for (int i = 0; i < 17; ++i) {
    A(i, 0) = rows[i][0];
    A(i, 1) = rows[i][1];
    b(i) = rows[i][2];
  }
  // A feasible point, shown here: u = 0, ε = 2e25.
  EXPECT_LE(dmpc_fuzz::violation(A, b, MatrixXd(0, 2), VectorXd(0),
                                 (VectorXd(2) << 0, 2e25).finished(), nullptr),
            0.0);
  // Known limitation (docs/reliability.md): on rows spanning 21 orders of magnitude the method
  // may exhaust its budget; it must then say so, and an `optimal` must be a true optimum.
  dmpc::DualActiveSetSolver<double> s(H, A);
  const dmpc::QpStatus st = s.solve(f, b);
  ASSERT_TRUE(st == dmpc::QpStatus::optimal || st == dmpc::QpStatus::max_iterations ||
              st == dmpc::QpStatus::inaccurate)
      << dmpc::to_string(st);
  if (st == dmpc::QpStatus::optimal) {
    EXPECT_LE(dmpc_fuzz::violation(A, b, MatrixXd(0, 2), VectorXd(0), s.solution(), nullptr),
              1e-10 * 1.2e25);
  }
}

// tests/fuzz/corpus/finding_warm_start_primal_drift (fuzzer, invariant 4): a very
// ill-conditioned controller (cond(H) = 3e14, n = 4, p = 2, Np = 13, Nu = 4) run for 5 steps;
// at step 4 the warm-started exact solver returns optimal with a hard-constraint violation of
// 3.8e-5 (its stated tolerance is 1e-10); a cold solve of the same QP is accurate (2.8e-13).
// The active rows are held as equalities in the updated factorization and are not re-checked
// before optimality is declared. Expected: the violation within tolerance (or a non-optimal
// status).
TEST(FuzzRegression, WarmStartOnIllConditionedHessianKeepsPrimalTolerance) {
  const dmpc_fuzz::Outcome o =
      replay({17,  44,  147, 244, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 237, 237, 255, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              255, 255, 255, 255, 255, 1,   0,   0,   0,   0,   0,   0,   0,   255, 255, 255, 5,
              34,  106, 225, 83,  56,  174, 26,  52,  0,   77,  51,  186, 13,  36,  50,  106, 92,
              52,  32,  49,  96,  190, 30,  105, 254, 239, 255, 255, 255, 255, 255, 255, 0,   0,
              0,   4,   255, 255, 5,   255, 255, 255, 34,  255, 255});
  EXPECT_TRUE(o.failure.empty()) << o.failure;
  EXPECT_TRUE(o.built);
}

// tests/fuzz/corpus/finding_warm_start_false_infeasible (fuzzer, invariant 4, found after the
// fix above): a mutation of the same cond(H) = 3e14 controller; the warm-started solve reported
// `infeasible` although phase 1 finds a point violating the constraints by 9e-16. Fixed by one
// cold restart before a warm-started solve reports infeasibility (or an inaccurate optimum).
TEST(FuzzRegression, WarmStartOnIllConditionedHessianDoesNotFakeInfeasibility) {
  const dmpc_fuzz::Outcome o =
      replay({17,  44,  147, 244, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 10,  18,  0,   18,  237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237, 237,
              255, 255, 255, 255, 255, 1,   0,   0,   0,   0,   0,   0,   0,   255, 255, 255, 5,
              34,  106, 225, 83,  56,  174, 26,  52,  0,   77,  51,  186, 13,  36,  50,  106, 92,
              52,  32,  49,  96,  190, 30,  105, 254, 239, 255, 255, 255, 255, 255, 255, 0,   0,
              0,   4,   255, 255, 5,   255, 255, 255, 34,  255, 255});
  EXPECT_TRUE(o.failure.empty()) << o.failure;
  EXPECT_TRUE(o.built);
}

// tests/fuzz/corpus/finding_cycling_large_f (fuzzer, invariant 7): 40 variables, 94 rows,
// cond(H) = 1.5e10, |f| = 3.8e9: the exact solver cycles (still max_iterations with a 20 000
// change budget). Known limitation (docs/reliability.md; no anti-cycling rule yet): the status
// says so and the fallback is applied, which the replay checks.
TEST(FuzzRegression, CyclingOnLargeLinearTermGetsAClearStatus) {
  const dmpc_fuzz::Outcome o = replay(
      {0,   87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,
       87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,
       64,  0,   2,   1,   1,   10,  9,   71,  222, 99,  108, 14,  128, 108, 149, 123, 166, 132,
       214, 67,  31,  181, 234, 215, 66,  43,  77,  9,   225, 93,  2,   76,  88,  72,  242, 61,
       31,  166, 247, 54,  29,  127, 97,  141, 21,  50,  231, 14,  32,  226, 166, 102, 141, 231,
       244, 126, 132, 103, 229, 70,  213, 62,  200, 226, 161, 37,  123, 219, 37,  108, 155, 62,
       79,  187, 73,  129, 70,  239, 112, 48,  203, 249, 83,  114, 82,  220, 206, 173, 215, 100,
       182, 163, 47,  187, 9,   173, 234, 93,  9,   196, 169, 151, 32,  43,  53,  117, 137, 66,
       22,  122, 57,  82,  134, 25,  0,   1,   0,   0,   3,   3,   21,  70,  21,  34,  23,  33,
       186, 102, 33,  196, 255, 255, 255, 255, 255, 255, 255, 255, 255, 244, 0,   0,   0,   0,
       0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,
       0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,
       0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,
       0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,
       0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   255, 255, 255, 255, 255, 255,
       255, 255, 255, 255, 255, 255, 255, 255, 92,  103, 159, 156, 105, 148, 228, 91,  138, 177,
       9,   128, 18,  7,   9,   97,  243, 125, 228, 54,  221, 255, 255, 255, 255, 255, 255, 255,
       255, 253, 201, 157, 110, 117, 175, 101, 71,  207, 177, 27,  66,  7,   36,  130, 220, 83,
       28,  43,  195, 144, 124, 150, 255, 255, 255, 255, 255, 255, 23,  235, 94,  80,  137, 228,
       1,   223, 134, 186, 168, 165, 125, 17,  158, 255, 111, 182, 93,  0});
  EXPECT_TRUE(o.failure.empty()) << o.failure;
  EXPECT_TRUE(o.built);
}

// tests/fuzz/corpus/finding_nearly_dependent_row_step (fuzzer, invariant 8; CI seed 1): a Δu
// controller whose two inputs act identically (n = 20, 48 rows of rank 10, cond(H) = 6e6); its
// first QP is infeasible by 5e-7 through eleven exactly dependent output rows with cancelling
// coefficients up to 8e3. The exact solver took the last of them as independent (rounding made
// |d2| / |d| = 8e-10) and answered `inaccurate` after a step of 4e16. Expected: `infeasible`
// (checked against the harness's independent phase 1) and the fallback; the QP itself is
// ReliabilityFiles.DependentRowsWithCancellingCoefficientsAreInfeasible (qp_test).
TEST(FuzzRegression, DependentOutputRowsAreInfeasible) {
  const dmpc_fuzz::Outcome o = replay(
      {64,  0,   2,   1,   1,   10,  9,   71,  0,   87,  87,  87,  87,  87,  87,  87,  87,  87,
       87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  222, 0,   2,   1,   1,   10,  9,   71,
       222, 99,  108, 14,  128, 108, 149, 123, 166, 132, 214, 67,  31,  181, 234, 215, 66,  77,
       9,   225, 93,  2,   76,  88,  72,  242, 61,  29,  166, 247, 54,  29,  127, 97,  141, 21,
       50,  231, 14,  32,  226, 166, 102, 141, 231, 244, 126, 132, 103, 229, 70,  213, 62,  200,
       226, 161, 37,  123, 54,  219, 37,  108, 155, 62,  79,  187, 73,  129, 78,  239, 112, 48,
       203, 249, 83,  114, 82,  220, 206, 173, 215, 0,   30,  0,   47,  100, 163, 0,   182, 0,
       0,   0,   0,   151, 32,  56,  117, 53,  43,  135, 139, 20,  92,  138, 66,  216, 132, 207,
       76,  253, 167, 45,  142, 29,  93,  217, 37,  137, 8,   45,  133, 42,  113, 34,  135, 62,
       232, 5,   173, 213, 137, 66,  22,  122, 56,  82,  134, 25,  92,  103, 159, 156, 105, 148,
       228, 91,  130, 177, 9,   128, 18,  7,   9,   97,  243, 125, 228, 56,  221, 253, 201, 157,
       110, 117, 175, 101, 71,  207, 177, 27,  66,  7,   36,  130, 220, 83,  28,  43,  195, 144,
       124, 150, 23,  235, 94,  80,  137, 228, 99,  108, 14,  128, 108, 149, 123, 166, 132, 214,
       67,  31,  181, 234, 215, 66,  77,  9,   225, 93,  2,   76,  88,  255, 255, 255, 255, 72,
       242, 61,  29,  166, 247, 54,  29,  127, 97,  141, 21,  50,  231, 14,  32,  226, 166, 102,
       141, 231, 244, 126, 132, 103, 229, 70,  213, 62,  200, 226, 161, 37,  123, 54,  219, 37,
       108, 155, 62,  79,  187, 73,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,  87,
       87,  87,  87,  87,  64,  0,   2,   1,   1,   10,  9,   71,  222, 99,  108, 14,  128, 108,
       149, 123, 166, 132, 129});
  EXPECT_TRUE(o.failure.empty()) << o.failure;
  EXPECT_TRUE(o.built);
  EXPECT_GE(o.infeasible, 1);
}

// tests/fuzz/corpus/finding_decoupled_slack_huge_input (fuzz seed 7, invariant 4) and
// finding_opposite_bounds_huge_f (seed 3): states so large that |f| = 3.5e29 and 1.3e45 while
// the limits are ~4: `optimal` with a soft slack at -100 (its bound U >= 0) and with an input 4e-7
// outside its bounds, accepted by the global rounding term of the rows' tolerance. The QPs are
// ReliabilityFiles.DecoupledSlackBesideAHugeInputKeepsItsBound / OppositeBoundsPinAVariableExactly
// (qp_test).
TEST(FuzzRegression, HugeLinearTermDoesNotLoosenTheRows) {
  expect_clean_replays(
      {std::vector<std::uint8_t>{
           16,  0,   2,   0,   0,   246, 246, 7,   3,   214, 255, 255, 255, 0,   0,   255, 255, 0,
           0,   128, 0,   0,   4,   2,   150, 180, 170, 140, 46,  0,   0,   0,   0,   0,   0,   0,
           0,   0,   0,   0,   0,   0,   0,   0,   200, 200, 200, 0,   0,   1,   240, 0,   0,   0,
           0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,   0,
           0,   0,   0,   0,   0,   0,   0,   0,   200, 200, 0,   0,   1,   0,   0,   43,  195, 144,
           124, 150, 23,  235, 94,  80,  137, 128, 1,   0,   1,   61,  100, 120, 0,   3,   165, 109,
           19,  44,  222, 214, 104, 104, 104, 122, 126, 36,  105, 114, 31,  203, 58,  104},
       std::vector<std::uint8_t>{16,  0,   2,   0,   0,   246, 7,   3,   214, 1,   255,
                                 255, 0,   0,   255, 255, 128, 18,  7,   9,   97,  243,
                                 125, 228, 50,  221, 253, 201, 157, 110, 117, 175, 101,
                                 71,  207, 177, 27,  66,  7,   36,  31,  203, 58,  104}});
}

// tests/fuzz/corpus/seed_pinned_rows_after_steps{,_2} (found on a first version of the fix
// above, seeds 7 and 3): Δu controllers with the input pinned (min = max = 0), so the optimum is
// U = 0 on rows ±(cumulative sums) <= 0 — the case the global term exists for. A warm-started
// solve reaches U ~ 1e-16 by steps; holding the rows to their own rounding there (1e-30) made
// refinement chase U towards 0 and ended `inaccurate`. Now U is first formed anew from the
// working set (exactly 0) before any row is held to its own rounding.
TEST(FuzzRegression, PinnedRowsReachedByStepsStayOptimal) {
  expect_clean_replays(
      {std::vector<std::uint8_t>{
           16,  0,   2,   0,   0,   7,   3,   214, 189, 163, 64,  27,  233, 200, 203, 204, 201, 53,
           246, 205, 31,  97,  34,  106, 225, 83,  1,   0,   0,   0,   0,   0,   0,   9,   13,  36,
           106, 192, 76,  129, 177, 186, 242, 62,  59,  204, 201, 53,  246, 205, 31,  97,  34,  106,
           225, 83,  1,   0,   0,   0,   0,   0,   0,   9,   13,  36,  106, 192, 76,  129, 177, 186,
           242, 62,  59,  249, 238, 245, 133, 187, 85,  182, 114, 168, 114, 99,  122, 205, 116, 102,
           252, 182, 14,  14,  143, 241, 132, 99,  176, 228, 178, 186, 41,  112, 52,  116, 240, 100,
           172, 104, 247, 0,   245, 176, 43,  61,  198, 102, 244, 91,  222, 170, 44,  202, 237, 205,
           43,  81,  87,  249, 238, 245, 133, 187, 85,  182, 114, 168, 114, 99,  122, 205, 116, 102,
           252, 182, 14,  14,  143, 241, 132, 99,  176, 228, 178, 186, 41,  112, 52,  116, 240, 100,
           172, 104, 247, 0,   245, 176, 43,  61,  198, 102, 244, 91,  222, 170, 44,  202, 237, 205,
           43,  81,  87,  65,  14,  77,  238, 74,  242, 179, 79,  67,  10,  7,   52},
       std::vector<std::uint8_t>{
           16,  0,   2,   0,   0,   7,   3,   214, 189, 163, 64,  27,  233, 200, 203, 204, 201,
           53,  246, 205, 31,  97,  34,  106, 225, 83,  1,   0,   0,   0,   0,   0,   0,   9,
           13,  36,  106, 192, 76,  129, 177, 186, 242, 62,  59,  249, 238, 245, 133, 187, 85,
           182, 114, 168, 114, 99,  132, 99,  176, 228, 178, 186, 41,  112, 52,  116, 240, 100,
           172, 104, 247, 0,   245, 176, 43,  61,  198, 102, 244, 91,  222, 170, 44,  202, 237,
           205, 0,   0,   0,   0,   0,   0,   1,   66,  242, 179, 79,  67,  10,  7,   56}});
}

// Two more inputs found on first versions of the fixes above (tests/fuzz/corpus/ and, kept out of
// the replayed corpus because its mutations reach a known open cycling case, tests/fuzz/open/):
// seed_degenerate_working_set (seed 7: 33 variables, 198 rows, a nearly degenerate working set
// with projection coefficients ~1e8 |d|) cycled to max_iterations when every row whose part
// outside the active span is at the combination's rounding level was taken for dependent — now
// only when the step it implies is absurd; seed_equality_pins_rounding_rhs (seed 3: n = 1,
// bounds 0 <= U <= 0 and an equality 1.08 U = -2.3e-23, rounding of B_eq x) was `infeasible`
// when the rows' own rounding counted |J1'HU| only — now the unconstrained terms |J||J|'|f| too.
TEST(FuzzRegression, FirstVersionsOfTheRoundingFixes) {
  expect_clean_replays(
      {std::vector<std::uint8_t>{87,  87,  66,  22,  122, 56,  82,  134, 25,  92,  103, 159,
                                 156, 105, 148, 228, 91,  138, 177, 9,   128, 18,  220, 173,
                                 227, 213, 255, 255, 255, 255, 249, 0,   0,   80,  137, 228,
                                 122, 56,  82,  134, 25,  92,  103, 158, 111, 166, 89,  0},
       std::vector<std::uint8_t>{1, 0,   0,  0, 0, 59, 0, 137, 200, 200, 0, 0,
                                 1, 128, 58, 1, 0, 8,  0, 240, 0,   0,   0, 198}});
}
