// Constraint stacking (eqs. (13)–(23), SPP3) and the receding-horizon controller.
#include <gtest/gtest.h>

#include <dmpc/dmpc.hpp>

#include "test_helpers.hpp"

using dmpc_test::random_matrix;
using dmpc_test::rel_diff;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

MatrixXd kron_eye(int n, const MatrixXd& B) {
  MatrixXd K = MatrixXd::Zero(n * B.rows(), n * B.cols());
  for (int i = 0; i < n; ++i) K.block(i * B.rows(), i * B.cols(), B.rows(), B.cols()) = B;
  return K;
}

dmpc::DiscreteModel<double> random_model(int n, int m, int p, double radius = 0.95) {
  return {dmpc_test::random_dynamics(n, radius), random_matrix(n, m), random_matrix(p, n)};
}

dmpc::DiscreteModel<double> example1_model() {
  MatrixXd Phi(2, 2), Gamma(2, 1), C(1, 2);
  Phi << 1, -1, 1, -1;
  Gamma << 2, 1;
  C << 1, 0;
  return {Phi, Gamma, C};
}

dmpc::DiscreteModel<double, 2, 1, 1> wang_model() {
  Eigen::Matrix2d A;
  A << -0.1, -3.0, 1.0, 0.0;
  return dmpc::c2d(A, Eigen::Vector2d(1, 0), Eigen::RowVector2d(0, 10), 0.1);
}

// W and Z of eq. (9) by brute-force rollout: column i of W is the output response to x = e_i
// with U = 0, column c of Z the response to U = e_c from x = 0, inputs held after step Nu.
std::pair<MatrixXd, MatrixXd> rollout_prediction(const dmpc::DiscreteModel<double>& model, int Np,
                                                 int Nu) {
  const Eigen::Index n = model.states(), m = model.inputs(), p = model.outputs();
  MatrixXd Wb(Np * p, n), Zb(Np * p, Nu * m);
  for (Eigen::Index i = 0; i < n; ++i) {
    VectorXd xx = VectorXd::Unit(n, i);
    for (int j = 0; j < Np; ++j) xx = model.Phi() * xx, Wb.block(j * p, i, p, 1) = model.C() * xx;
  }
  for (Eigen::Index c = 0; c < Nu * m; ++c) {
    VectorXd xx = VectorXd::Zero(n), U = VectorXd::Unit(Nu * m, c);
    for (int j = 0; j < Np; ++j) {
      xx = model.Phi() * xx + model.Gamma() * U.segment(std::min(j, Nu - 1) * m, m);
      Zb.block(j * p, c, p, 1) = model.C() * xx;
    }
  }
  return {Wb, Zb};
}

}  // namespace

TEST(Constraints, Example1StackAsTheSeedWritesIt) {
  dmpc::ConstraintBuilder<double> cb(example1_model(), 2, 2);
  cb.input_limits(-3.0, 5.0, dmpc::Horizon::first)
      .input_rate_limits(-2.0, 1.0, dmpc::Horizon::first);
  const auto s = cb.build();
  MatrixXd A(4, 2);
  A << -1, 0, 1, 0, -1, 0, 1, 0;
  EXPECT_EQ(s.A, A);
  for (double uprev : {0.0, 0.7, -1.3}) {  // b = [3; 5; 2 − u[k−1]; 1 + u[k−1]]
    VectorXd b(4);
    s.rhs(VectorXd::Random(2), VectorXd::Constant(1, uprev), b);
    EXPECT_EQ(b, (VectorXd(4) << 3, 5, 2 - uprev, 1 + uprev).finished());
  }
}

TEST(Constraints, InputMagnitudeAllStepsIsEq16) {
  const int m = 2, Np = 4;
  dmpc::ConstraintBuilder<double> cb(random_model(3, m, 1), Np, Np);
  const VectorXd umin = (VectorXd(2) << -1, -2).finished(), umax = (VectorXd(2) << 3, 4).finished();
  cb.input_limits(umin, umax);
  const auto s = cb.build();
  MatrixXd A(2 * m * Np, m * Np);
  VectorXd b(2 * m * Np);
  A.setZero();
  for (int j = 0; j < Np; ++j) {  // eq. (16): [−I; I] per step, interleaved
    A.block(2 * m * j, m * j, m, m) = -MatrixXd::Identity(m, m);
    A.block(2 * m * j + m, m * j, m, m) = MatrixXd::Identity(m, m);
    b.segment(2 * m * j, m) = -umin;
    b.segment(2 * m * j + m, m) = umax;
  }
  // The builder interleaves per channel row ([−a; a] per entry); compare as sets of rows by
  // checking that every hand row appears with the same right-hand side.
  ASSERT_EQ(s.A.rows(), A.rows());
  for (int i = 0; i < A.rows(); ++i) {
    bool found = false;
    for (int k = 0; k < s.A.rows(); ++k)
      found |= (s.A.row(k) == A.row(i)) && s.b0(k) == b(i) && s.B_x.row(k).isZero() &&
               s.B_u.row(k).isZero();
    EXPECT_TRUE(found) << "row " << i;
  }
}

TEST(Constraints, InputRateAllStepsIsEq21AndFirstIsEq22) {
  const int m = 2, Np = 3;
  const auto model = random_model(3, m, 1);
  const VectorXd dmin = (VectorXd(2) << -0.5, -1).finished(),
                 dmax = (VectorXd(2) << 0.25, 2).finished();
  MatrixXd G = MatrixXd::Identity(m * Np, m * Np), K = MatrixXd::Zero(m * Np, m);
  for (int j = 1; j < Np; ++j) G.block(m * j, m * (j - 1), m, m) = -MatrixXd::Identity(m, m);
  K.topRows(m).setIdentity();
  const VectorXd Dmin = dmin.replicate(Np, 1), Dmax = dmax.replicate(Np, 1);
  dmpc::ConstraintBuilder<double> cb(model, Np, Np);
  cb.input_rate_limits(dmin, dmax);
  const auto s = cb.build();
  MatrixXd A(2 * m * Np, m * Np);
  A << -G, G;  // eq. (21)
  EXPECT_EQ(s.A, A);
  const VectorXd uprev = random_matrix(m, 1), x = random_matrix(3, 1);
  VectorXd b(2 * m * Np);
  s.rhs(x, uprev, b);
  VectorXd b_hand(2 * m * Np);
  b_hand << -Dmin - K * uprev, Dmax + K * uprev;
  EXPECT_LT(rel_diff(b, b_hand), 1e-15);

  dmpc::ConstraintBuilder<double> cb1(model, Np, Np);
  cb1.input_rate_limits(dmin, dmax, dmpc::Horizon::first);
  const auto s1 = cb1.build();
  MatrixXd A1 = MatrixXd::Zero(2 * m, m * Np);  // eq. (22)
  A1.block(0, 0, m, m) = -MatrixXd::Identity(m, m);
  A1.block(m, 0, m, m) = MatrixXd::Identity(m, m);
  EXPECT_EQ(s1.A, A1);
  VectorXd b1(2 * m);
  s1.rhs(x, uprev, b1);
  EXPECT_LT(rel_diff(b1, (VectorXd(2 * m) << -dmin - uprev, dmax + uprev).finished()), 1e-15);
}

TEST(Constraints, OutputStackIsEq23AndAuxiliaryIsEq29) {
  const int n = 4, m = 2, p = 2, Np = 5, Nu = 3;
  const auto model = random_model(n, m, p);
  const auto pr = dmpc::predict_outputs(model, Np, Nu);
  const VectorXd ymin = VectorXd::Constant(p * Np, -1.5),
                 ymax = random_matrix(p * Np, 1).cwiseAbs();
  dmpc::ConstraintBuilder<double> cb(model, Np, Nu);
  cb.output_limits(ymin, ymax);
  const auto s = cb.build();
  MatrixXd A(2 * p * Np, m * Nu);
  A << -pr.Z, pr.Z;
  EXPECT_EQ(s.A, A);
  const VectorXd x = random_matrix(n, 1);
  VectorXd b(2 * p * Np);
  s.rhs(x, VectorXd::Zero(m), b);
  VectorXd b_hand(2 * p * Np);
  b_hand << -ymin + pr.W * x, ymax - pr.W * x;  // eq. (23)
  EXPECT_LT(rel_diff(b, b_hand), 1e-13);

  const MatrixXd cz = random_matrix(1, n);
  const auto az = dmpc::predict_auxiliary(model, cz, Np, Nu);
  dmpc::ConstraintBuilder<double> cbz(model, Np, Nu);
  cbz.auxiliary_limits(cz, -std::numeric_limits<double>::infinity(), 5.0);  // one-sided
  const auto sz = cbz.build();
  EXPECT_EQ(sz.A, az.Z);  // eq. (29): W_z x + Z_z U ≤ 5
  VectorXd bz(Np);
  sz.rhs(x, VectorXd::Zero(m), bz);
  EXPECT_LT(rel_diff(bz, VectorXd::Constant(Np, 5.0) - az.W * x), 1e-13);
}

TEST(Constraints, IncrementModeInputLimitsUseCumulativeSums) {
  const int m = 2, Nu = 3, Np = 5;
  const auto model = random_model(3, m, 1);
  dmpc::ConstraintBuilder<double> cb(model, Np, Nu, dmpc::DecisionVariable::increment);
  cb.input_limits(-1.0, 2.0).input_rate_limits(-0.1, 0.2);
  const auto s = cb.build();
  // Check semantically: for random ΔU and u[k−1], A ΔU ≤ b ⇔ every u[k+j] and Δu[k+j] in range.
  for (int t = 0; t < 200; ++t) {
    const VectorXd dU = 0.3 * random_matrix(m * Nu, 1), uprev = 1.5 * random_matrix(m, 1);
    VectorXd b(s.A.rows());
    s.rhs(VectorXd::Zero(3), uprev, b);
    const bool stacked_ok = ((s.A * dU - b).array() <= 0).all();
    bool ok = true;
    VectorXd u = uprev;
    for (int j = 0; j < Nu; ++j) {
      const VectorXd du = dU.segment(j * m, m);
      u += du;
      ok = ok && (u.array() >= -1).all() && (u.array() <= 2).all() && (du.array() >= -0.1).all() &&
           (du.array() <= 0.2).all();
    }
    EXPECT_EQ(stacked_ok, ok);
  }
}

TEST(Constraints, LimitFormsAndOneSidedRows) {
  const auto model = random_model(2, 2, 1);
  const double inf = std::numeric_limits<double>::infinity();
  dmpc::ConstraintBuilder<double> a(model, 3, 3), b(model, 3, 3), c(model, 3, 3);
  a.input_limits(-1.0, 1.0);                                            // scalar
  b.input_limits(VectorXd::Constant(2, -1), VectorXd::Constant(2, 1));  // per channel
  c.input_limits(VectorXd::Constant(6, -1), VectorXd::Constant(6, 1));  // per step
  EXPECT_EQ(a.build().A, b.build().A);
  EXPECT_EQ(a.build().A, c.build().A);
  dmpc::ConstraintBuilder<double> d(model, 3, 3);
  d.input_limits(-inf, (VectorXd(2) << 1, inf).finished());
  EXPECT_EQ(d.build().A.rows(), 3);  // only u1 ≤ 1 on three steps
  EXPECT_THROW(dmpc::ConstraintBuilder<double>(model, 3, 3).input_limits(2.0, 1.0),
               std::invalid_argument);
  EXPECT_THROW(dmpc::ConstraintBuilder<double>(model, 3, 3).input_limits(VectorXd::Zero(4), 1.0),
               std::invalid_argument);
  EXPECT_THROW(dmpc::ConstraintBuilder<double>(model, 3, 3).output_limits(std::nan(""), 1.0),
               std::invalid_argument);
}

TEST(Constraints, Pp3StackedConstraints) {
  const dmpc_test::Pp3 pp3;
  const MatrixXd& cz = pp3.c_z;
  const dmpc::DiscreteModel<double> model(pp3.Phi, pp3.Gamma, pp3.c);
  dmpc::ConstraintBuilder<double> cb(model, 3, 3);
  cb.linear(MatrixXd::Ones(1, 3), -10.0, 10.0)
      .auxiliary_limits(cz, -std::numeric_limits<double>::infinity(), 5.0);
  const auto s = cb.build();
  MatrixXd A(5, 3);  // SPP3's stack with the correct Z_z in the last three rows
  A << -1, -1, -1, 1, 1, 1, 1, 0, 0, 1, 1, 0, -4, 1, 1;
  EXPECT_EQ(s.A, A);
}

TEST(Controller, WangClosedLoopRespectsInputLimitsExactly) {
  const auto model = wang_model();
  for (auto steps : {dmpc::Horizon::first, dmpc::Horizon::all}) {
    dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, 3, 3);
    cb.input_limits(-0.3, 0.5, steps);
    dmpc::Controller<double, 2, 1, 1> mpc(cb, Eigen::Matrix<double, 1, 1>::Identity(),
                                          Eigen::Matrix<double, 1, 1>::Constant(0.01));
    Eigen::Vector2d x = Eigen::Vector2d::Zero();
    int saturated = 0;
    for (int k = 0; k < 100; ++k) {
      ASSERT_EQ(mpc.step(x, Eigen::Matrix<double, 1, 1>::Ones()), dmpc::QpStatus::optimal);
      const double u = mpc.input()(0);
      EXPECT_GE(u, -0.3);
      EXPECT_LE(u, 0.5);
      saturated += (u == 0.5 || u == -0.3);
      x = model.next_state(x, mpc.input());
    }
    EXPECT_GT(saturated, 0);  // the limits are really at work
    EXPECT_NEAR(model.output(x)(0), 1.0, 0.05);
  }
}

TEST(Controller, SolutionMeetsKktOfTheIndependentlyFormedQp) {
  const int n = 4, m = 2, p = 2, Np = 8, Nu = 4;
  const auto model = random_model(n, m, p, 1.05);
  const MatrixXd Q = dmpc_test::random_spd(p), R = dmpc_test::random_spd(m);
  dmpc::ConstraintBuilder<double> cb(model, Np, Nu);
  cb.input_limits(-0.5, 0.5).input_rate_limits(-0.2, 0.2).output_limits(-1.0, 1.0);
  dmpc::Controller<double> mpc(cb, Q, R);
  // Independent QP: prediction by brute-force rollout columns, constraints written out.
  MatrixXd Wb(Np * p, n), Zb(Np * p, Nu * m);
  for (int i = 0; i < n; ++i) {  // W column i: response to x = e_i, U = 0
    VectorXd xx = VectorXd::Unit(n, i);
    for (int j = 0; j < Np; ++j) xx = model.Phi() * xx, Wb.block(j * p, i, p, 1) = model.C() * xx;
  }
  for (int c = 0; c < Nu * m; ++c) {  // Z column c: response to U = e_c with the hold after Nu
    VectorXd xx = VectorXd::Zero(n), U = VectorXd::Unit(Nu * m, c);
    for (int j = 0; j < Np; ++j) {
      xx = model.Phi() * xx + model.Gamma() * U.segment(std::min(j, Nu - 1) * m, m);
      Zb.block(j * p, c, p, 1) = model.C() * xx;
    }
  }
  const MatrixXd Qp = kron_eye(Np, Q), Ru = kron_eye(Nu, R);
  const MatrixXd H = Ru + Zb.transpose() * Qp * Zb;
  VectorXd x = 0.1 * random_matrix(n, 1), r = 0.5 * random_matrix(p, 1), uprev = VectorXd::Zero(m);
  for (int k = 0; k < 15; ++k) {
    const auto st = mpc.step(x, r);
    ASSERT_EQ(st, dmpc::QpStatus::optimal);
    const VectorXd U = mpc.sequence();
    const VectorXd f = Zb.transpose() * Qp * (Wb * x - r.replicate(Np, 1));
    const VectorXd Y = Wb * x + Zb * U;
    // Primal feasibility, written out: |u| ≤ 0.5, |Δu| ≤ 0.2, |y| ≤ 1.
    VectorXd u_last = uprev;
    for (int j = 0; j < Nu; ++j) {
      const VectorXd uj = U.segment(j * m, m);
      EXPECT_LE(uj.cwiseAbs().maxCoeff(), 0.5 + 1e-9);
      EXPECT_LE((uj - u_last).cwiseAbs().maxCoeff(), 0.2 + 1e-9);
      u_last = uj;
    }
    EXPECT_LE(Y.cwiseAbs().maxCoeff(), 1.0 + 1e-9);
    // Stationarity with the solver's multipliers on the controller's rows, and the controller's
    // rows equal to the independent ones in effect (b − A U ≥ 0, complementarity).
    const auto& cs = mpc.constraints();
    const auto kkt = dmpc::kkt_residuals(H, f, cs.A, mpc.b(), MatrixXd(0, Nu * m), VectorXd(0), U,
                                         mpc.solver().multipliers(), VectorXd(0));
    EXPECT_LT(kkt.max(), 1e-9) << "step " << k;
    EXPECT_LT(rel_diff(mpc.predicted_outputs(), Y), 1e-12);
    uprev = mpc.input();
    x = model.next_state(x, mpc.input());
  }
}

// The controller keeps per-step weights as given (q x q, m x m) and forms the condensed cost
// block by block (eq. (11), §1): the result must be that of the expanded I ⊗ Q, I ⊗ R with the
// brute-force W, Z — and a stacked (coupled, not block-diagonal) Q_p, R_u must still work.
TEST(Controller, PerStepAndStackedWeightsGiveTheCondensedCostOfEq11) {
  const int n = 4, m = 2, p = 2, Np = 9, Nu = 4;
  const auto model = random_model(n, m, p, 1.05);
  const auto rollout = rollout_prediction(model, Np, Nu);
  const MatrixXd &Wb = rollout.first, &Zb = rollout.second;
  const MatrixXd Q = dmpc_test::random_spd(p), R = dmpc_test::random_spd(m);
  const MatrixXd Qs = dmpc_test::random_spd(Np * p), Rs = dmpc_test::random_spd(Nu * m);
  const auto pred = dmpc::predict_outputs(model, Np, Nu);
  auto expect_cost = [&](const dmpc::CondensedCost<double>& c, const MatrixXd& Qp,
                         const MatrixXd& Ru, const char* what) {
    const MatrixXd H = Ru + Zb.transpose() * Qp * Zb;
    EXPECT_LT(rel_diff(c.H, H), 1e-12) << what;
    EXPECT_LT(rel_diff(c.F_r, -Zb.transpose() * Qp), 1e-12) << what;
    EXPECT_LT(rel_diff(c.F_x, Zb.transpose() * Qp * Wb), 1e-12) << what;
  };
  expect_cost(dmpc::condensed_cost(pred, Q, R, m), kron_eye(Np, Q), kron_eye(Nu, R), "per step");
  expect_cost(dmpc::condensed_cost(pred, Qs, Rs, m), Qs, Rs, "stacked");
  expect_cost(dmpc::condensed_cost(pred, Q, Rs, m), kron_eye(Np, Q), Rs, "Q per step, R stacked");

  dmpc::ConstraintBuilder<double> cb(model, Np, Nu);
  cb.input_limits(-0.5, 0.5).output_limits(-1.0, 1.0);
  dmpc::Controller<double> per_step(cb, Q, R), expanded(cb, kron_eye(Np, Q), kron_eye(Nu, R)),
      coupled(cb, Qs, Rs);
  expect_cost(per_step.cost(), kron_eye(Np, Q), kron_eye(Nu, R), "Controller, per step");
  expect_cost(coupled.cost(), Qs, Rs, "Controller, stacked");
  // The per-step form stores q² + m² weight entries instead of (Np q)² + (Nu m)².
  const std::size_t saved =
      sizeof(double) * std::size_t((Np * p) * (Np * p) + (Nu * m) * (Nu * m) - p * p - m * m);
  EXPECT_EQ(expanded.memory_bytes() - per_step.memory_bytes(), saved);
  const VectorXd x = 0.3 * random_matrix(n, 1), r = 0.5 * random_matrix(p, 1);
  ASSERT_EQ(per_step.step(x, r), dmpc::QpStatus::optimal);
  ASSERT_EQ(expanded.step(x, r), dmpc::QpStatus::optimal);
  EXPECT_LT((per_step.sequence() - expanded.sequence()).cwiseAbs().maxCoeff(), 1e-9);
  // update_weights keeps each weight in the form it was given (no allocation) and gives the
  // controller a fresh build would have, in both forms.
  const MatrixXd Q2 = dmpc_test::random_spd(p), R2 = dmpc_test::random_spd(m);
  ASSERT_TRUE(per_step.update_weights(Q2, R2));
  ASSERT_TRUE(coupled.update_weights(Q2, R2));
  expect_cost(per_step.cost(), kron_eye(Np, Q2), kron_eye(Nu, R2), "update_weights, per step");
  expect_cost(coupled.cost(), kron_eye(Np, Q2), kron_eye(Nu, R2), "update_weights, stacked");
}

TEST(Controller, TerminalEqualityMakesTheOptimalCostALyapunovFunction) {  // Theorem 1
  const int n = 3, m = 2, Np = 6;
  const dmpc::DiscreteModel<double> model(dmpc_test::random_dynamics(n, 1.2), random_matrix(n, m),
                                          MatrixXd::Identity(n, n));  // y = x: the cost of (25)
  dmpc::ConstraintBuilder<double> cb(model, Np, Np);
  cb.terminal_state();
  const MatrixXd Q = MatrixXd::Identity(n, n), R = 0.1 * MatrixXd::Identity(m, m);
  dmpc::Controller<double> mpc(cb, Q, R);
  const auto st = dmpc::predict_states(model, Np, Np);
  VectorXd x = random_matrix(n, 1);
  const double x0 = x.norm();
  double J_prev = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 60; ++k) {
    ASSERT_EQ(mpc.step(x, VectorXd::Zero(n)), dmpc::QpStatus::optimal);
    const VectorXd U = mpc.sequence();
    const VectorXd X = st.W * x + st.Z * U;
    EXPECT_LT(X.tail(n).cwiseAbs().maxCoeff(), 1e-9 * std::max(1.0, x.norm()));  // x(k+Np|k) = 0
    const double J = X.squaredNorm() + 0.1 * U.squaredNorm();                    // Σ x'Qx + u'Ru
    EXPECT_LE(J, J_prev * (1 + 1e-9) + 1e-14) << "J*[k] must not increase, k = " << k;
    J_prev = J;
    x = model.next_state(x, mpc.input());
  }
  EXPECT_LT(x.norm(), 1e-6 * x0);  // the trajectory converges to the origin
}

TEST(Controller, SoftOutputLimitsAreExactWhenFeasibleAndSolvableWhenNot) {
  const auto model = wang_model();
  const dmpc::Soft<double> soft{1e5, 1.0};
  dmpc::ConstraintBuilder<double, 2, 1, 1> hard_cb(model, 10, 10), soft_cb(model, 10, 10);
  hard_cb.input_limits(-1.0, 1.0).output_limits(-0.8, 0.8);
  soft_cb.input_limits(-1.0, 1.0).soft_output_limits(-0.8, 0.8, soft);
  const auto Q = Eigen::Matrix<double, 1, 1>::Identity();
  const auto R = Eigen::Matrix<double, 1, 1>::Constant(0.01);
  dmpc::Controller<double, 2, 1, 1> hard(hard_cb, Q, R), relaxed(soft_cb, Q, R);
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Ones();  // beyond the limit
  for (int k = 0; k < 40; ++k) {
    ASSERT_EQ(hard.step(x, r), dmpc::QpStatus::optimal);
    ASSERT_EQ(relaxed.step(x, r), dmpc::QpStatus::optimal);
    EXPECT_LT((hard.sequence() - relaxed.sequence()).cwiseAbs().maxCoeff(), 1e-7) << k;
    EXPECT_LT(relaxed.slacks().maxCoeff(), 1e-9);
    x = model.next_state(x, hard.input());
  }
  // Start outside the band: the hard problem is infeasible, the soft one is solved.
  Eigen::Vector2d far(0.0, 0.5);  // y = 10 x2 = 5 > 0.8, and one step cannot fix it
  EXPECT_EQ(hard.step(far, r), dmpc::QpStatus::infeasible);
  EXPECT_TRUE(hard.used_fallback());
  EXPECT_TRUE(hard.input().allFinite());
  EXPECT_EQ(relaxed.step(far, r), dmpc::QpStatus::optimal);
  EXPECT_GT(relaxed.slacks()(0), 0.0);
  EXPECT_LE(std::abs(relaxed.input()(0)), 1.0 + 1e-12);  // input limits stay hard
}

TEST(Controller, IncrementModeAppliesAccumulatedInputWithinLimits) {
  const auto base = wang_model();
  const auto aug = dmpc::augment_incremental(base);
  dmpc::ConstraintBuilder<double, 3, 1, 1> cb(aug, 10, 4, dmpc::DecisionVariable::increment);
  cb.input_limits(-0.3, 0.5).input_rate_limits(-0.05, 0.05);
  dmpc::Controller<double, 3, 1, 1> mpc(cb, Eigen::Matrix<double, 1, 1>::Identity(),
                                        Eigen::Matrix<double, 1, 1>::Constant(0.01));
  Eigen::Vector2d x = Eigen::Vector2d::Zero(), x_prev = x;
  double u_prev = 0;
  for (int k = 0; k < 300; ++k) {
    const Eigen::Vector3d xa = dmpc::augmented_state(base, x, x_prev);
    ASSERT_EQ(mpc.step(xa, Eigen::Matrix<double, 1, 1>::Ones()), dmpc::QpStatus::optimal);
    const double u = mpc.input()(0);
    EXPECT_NEAR(u - u_prev, mpc.increment()(0), 1e-14);
    EXPECT_LE(std::abs(u - u_prev), 0.05 + 1e-12);
    EXPECT_GE(u, -0.3 - 1e-12);
    EXPECT_LE(u, 0.5 + 1e-12);
    u_prev = u;
    x_prev = x;
    x = base.next_state(x, mpc.input());
  }
  EXPECT_NEAR(base.output(x)(0), 1.0, 1e-6);  // integral action: no steady-state error
}

TEST(Controller, NonFiniteStateGivesInvalidInputAndFiniteFallback) {
  const auto model = wang_model();
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, 3, 3);
  cb.input_limits(-0.3, 0.5);
  dmpc::Controller<double, 2, 1, 1> mpc(cb, Eigen::Matrix<double, 1, 1>::Identity(),
                                        Eigen::Matrix<double, 1, 1>::Constant(0.01));
  ASSERT_EQ(mpc.step(Eigen::Vector2d::Zero(), Eigen::Matrix<double, 1, 1>::Ones()),
            dmpc::QpStatus::optimal);
  const VectorXd plan = mpc.sequence();
  EXPECT_EQ(mpc.step(Eigen::Vector2d(std::nan(""), 0), Eigen::Matrix<double, 1, 1>::Ones()),
            dmpc::QpStatus::invalid_input);
  EXPECT_TRUE(mpc.used_fallback());
  EXPECT_EQ(mpc.input()(0), plan(1));  // the previous plan, shifted by one step
}

TEST(Controller, FallbackPoliciesApplyTheirInputClippedToFirstStepLimits) {
  const auto base = wang_model();
  const auto aug = dmpc::augment_incremental(base);
  dmpc::ConstraintBuilder<double, 3, 1, 1> cb(aug, 10, 4, dmpc::DecisionVariable::increment);
  cb.input_limits(0.1, 0.5).input_rate_limits(-0.05, 0.05, dmpc::Horizon::first);
  const auto Q = Eigen::Matrix<double, 1, 1>::Identity();
  const auto R = Eigen::Matrix<double, 1, 1>::Constant(0.01);
  const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Ones();
  const Eigen::Vector3d bad(std::nan(""), 0, 0);
  dmpc::Controller<double, 3, 1, 1> mpc(cb, Q, R);
  EXPECT_EQ(mpc.fallback_policy(), dmpc::FallbackPolicy::shifted_plan);
  EXPECT_EQ(mpc.fallback_input_min()(0), 0.1);
  EXPECT_EQ(mpc.fallback_input_max()(0), 0.5);
  EXPECT_EQ(mpc.fallback_rate_min()(0), -0.05);
  EXPECT_EQ(mpc.fallback_rate_max()(0), 0.05);

  // shifted_plan: u[k] = u[k−1] + (second Δu of the last plan), within the limits.
  mpc.set_previous_input(Eigen::Matrix<double, 1, 1>::Constant(0.3));
  ASSERT_EQ(mpc.step(Eigen::Vector3d(0, 0, 0.2), r), dmpc::QpStatus::optimal);
  const double u0 = mpc.input()(0), du1 = mpc.sequence()(1);
  EXPECT_EQ(mpc.step(bad, r), dmpc::QpStatus::invalid_input);
  EXPECT_TRUE(mpc.used_fallback());
  const double expect = std::min(std::max(u0 + std::min(std::max(du1, -0.05), 0.05), 0.1), 0.5);
  EXPECT_DOUBLE_EQ(mpc.input()(0), expect);
  EXPECT_DOUBLE_EQ(mpc.increment()(0), mpc.input()(0) - u0);

  // hold_input: u[k] = u[k−1].
  mpc.set_fallback_policy(dmpc::FallbackPolicy::hold_input);
  const double held = mpc.input()(0);
  EXPECT_EQ(mpc.step(bad, r), dmpc::QpStatus::invalid_input);
  EXPECT_EQ(mpc.input()(0), held);
  EXPECT_EQ(mpc.increment()(0), 0.0);

  // zero_input: 0 is below u_min = 0.1 and more than one rate step away: the rate limit
  // moves the input down by 0.05 per step until the magnitude limit 0.1 stops it.
  mpc.set_fallback_policy(dmpc::FallbackPolicy::zero_input);
  double u = mpc.input()(0);
  for (int k = 0; k < 20; ++k) {
    EXPECT_EQ(mpc.step(bad, r), dmpc::QpStatus::invalid_input);
    u = std::max(0.1, u - 0.05);
    EXPECT_NEAR(mpc.input()(0), u, 1e-15) << k;
  }
  EXPECT_EQ(mpc.input()(0), 0.1);
  EXPECT_STREQ(dmpc::to_string(dmpc::FallbackPolicy::zero_input), "zero_input");

  // A non-finite u[k−1] is refused where it is set.
  EXPECT_THROW(mpc.set_previous_input(Eigen::Matrix<double, 1, 1>::Constant(std::nan(""))),
               std::invalid_argument);
  EXPECT_EQ(mpc.step(bad, r), dmpc::QpStatus::invalid_input);
  EXPECT_TRUE(mpc.input().allFinite());
}

TEST(Controller, UpdateLimitsChangesTheDeclaredRowsOnlineAndRejectsBadValues) {
  const auto model = wang_model();
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, 10, 10), ref_cb(model, 10, 10);
  cb.input_limits(-1.0, 1.0).output_limits(-0.8, 0.8);      // groups 0 and 1
  ref_cb.input_limits(-0.5, 0.7).output_limits(-0.3, 0.6);  // what the update should produce
  const auto Q = Eigen::Matrix<double, 1, 1>::Identity();
  const auto R = Eigen::Matrix<double, 1, 1>::Constant(0.01);
  dmpc::Controller<double, 2, 1, 1> mpc(cb, Q, R), ref(ref_cb, Q, R);
  const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Ones();
  const Eigen::Vector2d x(0.01, 0.02);
  const auto one = [](double v) { return Eigen::Matrix<double, 1, 1>::Constant(v); };

  // Rejected: unknown group, wrong size, NaN, lo > hi — nothing changes.
  const VectorXd b0 = mpc.constraints().b0;
  EXPECT_FALSE(mpc.update_limits(2, one(0), one(1)));
  EXPECT_FALSE(mpc.update_limits(-1, one(0), one(1)));
  EXPECT_FALSE(mpc.update_limits(0, Eigen::Vector3d::Zero(), one(1)));
  EXPECT_FALSE(mpc.update_limits(0, one(std::nan("")), one(1)));
  EXPECT_FALSE(mpc.update_limits(1, one(0.5), one(0.4)));
  EXPECT_EQ(mpc.constraints().b0, b0);

  ASSERT_TRUE(mpc.update_limits(0, one(-0.5), one(0.7)));
  ASSERT_TRUE(mpc.update_limits(1, VectorXd::Constant(10, -0.3), VectorXd::Constant(10, 0.6)));
  EXPECT_EQ(mpc.constraints().b0, ref.constraints().b0);  // same rows as a fresh build
  EXPECT_EQ(mpc.fallback_input_min()(0), -0.5);
  EXPECT_EQ(mpc.fallback_input_max()(0), 0.7);
  ASSERT_EQ(mpc.step(x, r), dmpc::QpStatus::optimal);
  ASSERT_EQ(ref.step(x, r), dmpc::QpStatus::optimal);
  EXPECT_LT((mpc.sequence() - ref.sequence()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE(mpc.predicted_outputs().maxCoeff(), 0.6 + 1e-9);  // the new limit binds (r = 1)

  // +∞ disables the upper output rows: the result is the input-limited problem.
  const double inf = std::numeric_limits<double>::infinity();
  dmpc::ConstraintBuilder<double, 2, 1, 1> in_cb(model, 10, 10);
  in_cb.input_limits(-0.5, 0.7);
  dmpc::Controller<double, 2, 1, 1> inputs_only(in_cb, Q, R);
  ASSERT_TRUE(mpc.update_limits(1, one(-inf), one(inf)));
  ASSERT_EQ(mpc.step(x, r), dmpc::QpStatus::optimal);
  ASSERT_EQ(inputs_only.step(x, r), dmpc::QpStatus::optimal);
  EXPECT_LT((mpc.sequence() - inputs_only.sequence()).cwiseAbs().maxCoeff(), 1e-9);
}

// Controller::step skips the columns of F_x, B_x and B_u after which all are zero. That must
// give f and b exactly as the full products do, and must follow update_model: here the first
// model's x2 reaches no output (W's, hence F_x's and the output rows' B_x column 2 is zero);
// the second couples it, and the updated controller must act as one built on it.
TEST(Controller, StepSkipsOnlyZeroColumnsAndFollowsUpdateModel) {
  Eigen::Matrix2d Phi_a, Phi_b;
  Phi_a << 0.9, 0.0, 0.0, 0.8;
  Phi_b << 0.9, 0.3, 0.0, 0.8;
  const Eigen::Vector2d Gamma(1.0, 0.0);
  const Eigen::RowVector2d C(1.0, 0.0);
  const dmpc::DiscreteModel<double, 2, 1, 1> ma(Phi_a, Gamma, C), mb(Phi_b, Gamma, C);
  const auto build = [](const dmpc::DiscreteModel<double, 2, 1, 1>& m) {
    dmpc::ConstraintBuilder<double, 2, 1, 1> cb(m, 6, 4);
    cb.input_limits(-1.0, 1.0).input_rate_limits(-0.3, 0.3).output_limits(-2.0, 1.5);
    return cb;
  };
  const auto Q = Eigen::Matrix<double, 1, 1>::Identity();
  const auto R = Eigen::Matrix<double, 1, 1>::Constant(0.1);
  dmpc::Controller<double, 2, 1, 1> mpc(build(ma), Q, R), fresh(build(mb), Q, R);
  ASSERT_EQ(dmpc::detail::used_cols(mpc.cost().F_x), 1);  // the case this test is about
  ASSERT_EQ(dmpc::detail::used_cols(fresh.cost().F_x), 2);
  const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Ones();
  const auto check_data = [&](const dmpc::Controller<double, 2, 1, 1>& c, const Eigen::Vector2d& x,
                              const Eigen::Matrix<double, 1, 1>& u_prev) {
    const auto nU = c.constraints().decision_size;
    const VectorXd f = c.cost().F_x * x + c.cost().F_r * VectorXd::Ones(6);  // r_p = 1 on all steps
    const VectorXd b = c.constraints().b0 + c.constraints().B_x * x + c.constraints().B_u * u_prev;
    EXPECT_LT((c.f().head(nU) - f).cwiseAbs().maxCoeff(), 1e-12 * (1 + f.cwiseAbs().maxCoeff()));
    EXPECT_LT((c.b() - b).cwiseAbs().maxCoeff(), 1e-12 * (1 + b.cwiseAbs().maxCoeff()));
  };
  Eigen::Vector2d x(0.5, 2.0);
  Eigen::Matrix<double, 1, 1> u_prev = Eigen::Matrix<double, 1, 1>::Zero();
  mpc.step(x, r);
  check_data(mpc, x, u_prev);
  mpc.enable_model_updates();
  ASSERT_TRUE(mpc.update_model(Phi_b, Gamma, C));
  mpc.set_previous_input(u_prev);
  for (int k = 0; k < 15; ++k) {
    const dmpc::QpStatus s1 = mpc.step(x, r), s2 = fresh.step(x, r);
    EXPECT_EQ(s1, s2);
    check_data(mpc, x, u_prev);
    EXPECT_NEAR(mpc.input()(0), fresh.input()(0), 1e-9) << "step " << k;
    u_prev = mpc.input();
    x = Phi_b * x + Gamma * mpc.input();
  }
}
