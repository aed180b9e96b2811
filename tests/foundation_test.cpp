// Foundation: model checks, c2d, prediction W/Z (with control horizon and auxiliary outputs),
// the augmented incremental model, weights and the unconstrained MPC law.
#include <gtest/gtest.h>

#include <dmpc/dmpc.hpp>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <unsupported/Eigen/MatrixFunctions>

#include "test_helpers.hpp"

using dmpc_test::random_matrix;
using dmpc_test::rel_diff;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

/// Brute-force rollout of x[k+1] = Φx + Γu over Np steps with U = [u_0..u_{Nu-1}] and the input
/// held at u_{Nu-1} after Nu: returns [c x(k+1|k); ...; c x(k+Np|k)].
VectorXd rollout(const MatrixXd& Phi, const MatrixXd& Gamma, const MatrixXd& c, const VectorXd& x0,
                 const VectorXd& U, int Np, int Nu) {
  const Eigen::Index m = Gamma.cols(), q = c.rows();
  VectorXd Y(Np * q), x = x0;
  for (int i = 0; i < Np; ++i) {
    const int j = std::min(i, Nu - 1);
    x = Phi * x + Gamma * U.segment(j * m, m);
    Y.segment(i * q, q) = c * x;
  }
  return Y;
}

}  // namespace

TEST(Prediction, MatchesBruteForceRollout) {
  struct Case {
    int n, m, p, Np, Nu;
  };
  const Case cases[] = {{1, 1, 1, 1, 1}, {2, 1, 1, 3, 3},  {3, 2, 2, 5, 2}, {4, 2, 3, 10, 1},
                        {5, 3, 2, 7, 7}, {6, 2, 2, 25, 4}, {2, 2, 1, 4, 3}, {8, 4, 4, 12, 5}};
  for (const auto& cs : cases) {
    const MatrixXd Phi = dmpc_test::random_dynamics(cs.n, 0.95);
    const MatrixXd Gamma = random_matrix(cs.n, cs.m), C = random_matrix(cs.p, cs.n);
    const MatrixXd cz = random_matrix(2, cs.n);
    const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
    const auto out = dmpc::predict_outputs(model, cs.Np, cs.Nu);
    const auto st = dmpc::predict_states(model, cs.Np, cs.Nu);
    const auto aux = dmpc::predict_auxiliary(model, cz, cs.Np, cs.Nu);
    ASSERT_EQ(out.Z.rows(), cs.Np * cs.p);
    ASSERT_EQ(out.Z.cols(), cs.Nu * cs.m);
    for (int trial = 0; trial < 5; ++trial) {
      const VectorXd x = random_matrix(cs.n, 1), U = random_matrix(cs.Nu * cs.m, 1);
      const MatrixXd I = MatrixXd::Identity(cs.n, cs.n);
      EXPECT_LT(rel_diff(out.W * x + out.Z * U, rollout(Phi, Gamma, C, x, U, cs.Np, cs.Nu)), 1e-12);
      EXPECT_LT(rel_diff(st.W * x + st.Z * U, rollout(Phi, Gamma, I, x, U, cs.Np, cs.Nu)), 1e-12);
      EXPECT_LT(rel_diff(aux.W * x + aux.Z * U, rollout(Phi, Gamma, cz, x, U, cs.Np, cs.Nu)),
                1e-12);
    }
  }
}

TEST(Prediction, ControlHorizonLastColumnIsSum) {  // SPP10: last block column = Σ CΦ^jΓ
  const MatrixXd Phi = dmpc_test::random_dynamics(3, 0.9), Gamma = random_matrix(3, 1);
  const MatrixXd C = random_matrix(1, 3);
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  const int Np = 6, Nu = 2;
  const auto pr = dmpc::predict_outputs(model, Np, Nu);
  for (int i = 0; i < Np; ++i) {
    MatrixXd sum = MatrixXd::Zero(1, 1), P = MatrixXd::Identity(3, 3);
    for (int j = 0; j <= i - (Nu - 1); ++j, P = P * Phi) sum += C * P * Gamma;
    EXPECT_NEAR(pr.Z(i, Nu - 1), sum(0, 0), 1e-12) << "row " << i;
  }
}

TEST(Prediction, Spp3MatricesAsPrinted) {
  const dmpc_test::Pp3 pp3;
  const MatrixXd &Phi = pp3.Phi, &c = pp3.c, &cz = pp3.c_z;
  const dmpc::DiscreteModel<double> model(pp3.Phi, pp3.Gamma, pp3.c);
  const auto pr = dmpc::predict_outputs(model, 3);
  MatrixXd Z_seed(6, 3);  // SPP3 prints this Z (correct)
  Z_seed << 0, 0, 0, 1, 0, 0, 0, 0, 0, -4, 1, 0, 0, 0, 0, 11, -4, 1;
  EXPECT_EQ(pr.Z, Z_seed);
  // SPP3 prints W = [c; cΦ; cΦ²] and W_z = [c_z; c_zΦ; c_zΦ²]: one power short of eq. (9)
  // (see docs/errata.md). dmpc's W is [cΦ; cΦ²; cΦ³]; the seed's matrix is its rows shifted.
  MatrixXd W_seed(6, 3);
  W_seed << 1, 0, 0, 0, 0, 1, 0, 1, 0, -1, -2, -3, 0, 1, 0, 3, 4, 8;  // as printed (wrong)
  EXPECT_EQ(pr.W.topRows(4), (MatrixXd(4, 3) << c * Phi, c * Phi * Phi).finished());
  EXPECT_NE(pr.W, W_seed);
  const auto az = dmpc::predict_auxiliary(model, cz, 3, 3);
  MatrixXd Zz_seed(3, 3);  // the printed Z_z (its numbers are right)
  Zz_seed << 1, 0, 0, 1, 1, 0, -4, 1, 1;
  EXPECT_EQ(az.Z, Zz_seed);
  MatrixXd Wz_right(3, 3);
  Wz_right << cz * Phi, cz * Phi * Phi, cz * Phi * Phi * Phi;
  EXPECT_EQ(az.W, Wz_right);
}

TEST(C2d, ScalarClosedForm) {
  const double a = -0.7, b = 2.0, h = 0.3;
  const auto d = dmpc::c2d(Eigen::Matrix<double, 1, 1>::Constant(a),
                           Eigen::Matrix<double, 1, 1>::Constant(b), h);
  EXPECT_NEAR(d.Phi(0, 0), std::exp(a * h), 1e-15);
  EXPECT_NEAR(d.Gamma(0, 0), (std::exp(a * h) - 1.0) / a * b, 1e-15);
}

TEST(C2d, DoubleIntegratorClosedForm) {
  Eigen::Matrix2d A;
  A << 0, 1, 0, 0;
  const Eigen::Vector2d B(0, 1);
  const double h = 0.25;
  const auto d = dmpc::c2d(A, B, h);
  EXPECT_NEAR((d.Phi - (Eigen::Matrix2d() << 1, h, 0, 1).finished()).norm(), 0, 1e-15);
  EXPECT_NEAR((d.Gamma - Eigen::Vector2d(h * h / 2, h)).norm(), 0, 1e-15);
}

TEST(C2d, MatchesFineRk4Integration) {
  for (int trial = 0; trial < 5; ++trial) {
    const int n = 2 + trial, m = 1 + trial % 3;
    const MatrixXd A = random_matrix(n, n), B = random_matrix(n, m);
    const double h = 0.1;
    const auto d = dmpc::c2d(A, B, h);
    auto f = [&](const auto& x, const auto& u) -> VectorXd { return A * x + B * u; };
    for (int i = 0; i < n; ++i) {  // column i of Φ: x(0) = e_i, u = 0
      const VectorXd xi = dmpc::integrate(f, VectorXd::Unit(n, i), VectorXd::Zero(m), h,
                                          dmpc::Integration::rk4, 200);
      EXPECT_LT((xi - d.Phi.col(i)).cwiseAbs().maxCoeff(), 1e-12);
    }
    for (int j = 0; j < m; ++j) {  // column j of Γ: x(0) = 0, u = e_j held
      const VectorXd xj = dmpc::integrate(f, VectorXd::Zero(n), VectorXd::Unit(m, j), h,
                                          dmpc::Integration::rk4, 200);
      EXPECT_LT((xj - d.Gamma.col(j)).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(AugmentedModel, RolloutEqualsIncrementsAndOutputs) {
  const int n = 4, m = 2, p = 2;
  const MatrixXd Phi = dmpc_test::random_dynamics(n, 1.1), Gamma = random_matrix(n, m);
  const MatrixXd C = random_matrix(p, n);
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  const auto aug = dmpc::augment_incremental(model);
  ASSERT_EQ(aug.states(), n + p);
  // Simulate the original plant under u[k] = u[k-1] + du[k]; the augmented state must follow.
  VectorXd x_prev = random_matrix(n, 1), u = random_matrix(m, 1);
  VectorXd x = Phi * x_prev + Gamma * u;
  VectorXd xa = dmpc::augmented_state(model, x, x_prev);
  for (int k = 0; k < 10; ++k) {
    const VectorXd du = random_matrix(m, 1);
    u += du;
    const VectorXd x_next = Phi * x + Gamma * u;
    xa = aug.Phi() * xa + aug.Gamma() * du;
    const VectorXd expect = dmpc::augmented_state(model, x_next, x);
    EXPECT_LT(rel_diff(xa, expect), 1e-12);
    EXPECT_LT(rel_diff(aug.C() * xa, C * x_next), 1e-12);
    x = x_next;
  }
}

TEST(Unconstrained, SatisfiesFirstOrderConditionAndGains) {
  const int n = 4, m = 2, p = 2, Np = 8, Nu = 3;
  const MatrixXd Phi = dmpc_test::random_dynamics(n, 1.05), Gamma = random_matrix(n, m);
  const MatrixXd C = random_matrix(p, n);
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  const MatrixXd Q = dmpc_test::random_spd(p), R = dmpc_test::random_spd(m);
  dmpc::UnconstrainedMpc<double> mpc(model, Np, Nu, Q, R);
  const auto pr = dmpc::predict_outputs(model, Np, Nu);
  MatrixXd Qp = MatrixXd::Zero(Np * p, Np * p), Ru = MatrixXd::Zero(Nu * m, Nu * m);
  for (int i = 0; i < Np; ++i) Qp.block(i * p, i * p, p, p) = Q;
  for (int i = 0; i < Nu; ++i) Ru.block(i * m, i * m, m, m) = R;
  for (int trial = 0; trial < 5; ++trial) {
    const VectorXd x = random_matrix(n, 1), rp = random_matrix(Np * p, 1);
    VectorXd U(Nu * m);
    mpc.optimal_sequence(x, rp, U);
    const VectorXd lhs = (Ru + pr.Z.transpose() * Qp * pr.Z) * U;
    const VectorXd rhs = pr.Z.transpose() * Qp * (rp - pr.W * x);
    EXPECT_LT(rel_diff(lhs, rhs), 1e-12);   // FONC of eq. (11)
    const VectorXd u = mpc.control(x, rp);  // eq. (12)
    EXPECT_LT(rel_diff(u, U.head(m)), 1e-12);
    EXPECT_LT(rel_diff(mpc.K_x(), mpc.K_r() * pr.W), 1e-14);
    // A constant target r is the preview r_p = 1 ⊗ r.
    const VectorXd r = random_matrix(p, 1);
    EXPECT_LT(rel_diff(mpc.control(x, r), mpc.control(x, r.replicate(Np, 1))), 1e-12);
  }
}

TEST(Unconstrained, Pp1GivesMinusSixMinusTwo) {
  const auto one = Eigen::Matrix<double, 1, 1>::Ones();
  dmpc::UnconstrainedMpc<double, 1, 1, 1> mpc(dmpc::DiscreteModel<double, 1, 1, 1>(one, one, one),
                                              2, one, one);
  Eigen::Vector2d U;
  mpc.optimal_sequence(Eigen::Matrix<double, 1, 1>::Constant(10),
                       Eigen::Matrix<double, 1, 1>::Zero(), U);
  // SPP1: 3u0 + u1 + 2x0 = 0, u0 + 2u1 + x0 = 0 at x0 = 10.
  EXPECT_NEAR(3 * U(0) + U(1) + 20, 0, 1e-12);
  EXPECT_NEAR(U(0) + 2 * U(1) + 10, 0, 1e-12);
  EXPECT_NEAR(U(0), -6, 1e-12);
  EXPECT_NEAR(U(1), -2, 1e-12);
}

TEST(Unconstrained, StabilityReportDescribesTheClosedLoop) {
  const int n = 3, m = 1;
  const MatrixXd Phi = dmpc_test::random_dynamics(n, 1.2), Gamma = random_matrix(n, m);
  const MatrixXd C = random_matrix(1, n);
  dmpc::UnconstrainedMpc<double> mpc(dmpc::DiscreteModel<double>(Phi, Gamma, C), 10,
                                     MatrixXd::Identity(1, 1), 0.1 * MatrixXd::Identity(1, 1));
  const auto rep = mpc.stability();
  VectorXd x = random_matrix(n, 1);
  const VectorXd r = VectorXd::Zero(1);
  for (int k = 0; k < 3; ++k) {  // the loop x+ = Φx + Γ u(x) is x+ = A_cl x for r = 0
    const VectorXd x_next = Phi * x + Gamma * mpc.control(x, r);
    EXPECT_LT(rel_diff(x_next, rep.closed_loop * x), 1e-12);
    x = x_next;
  }
  // The spectral radius is the growth rate of ||A_cl^k||^(1/k) (Gelfand), computed independently.
  MatrixXd P = MatrixXd::Identity(n, n);
  for (int k = 0; k < 400; ++k) P = (P * rep.closed_loop).eval() / rep.spectral_radius;
  const double growth = std::pow(P.norm(), 1.0 / 400);
  EXPECT_NEAR(growth, 1.0, 0.05);
}

TEST(Unconstrained, FixedAndDynamicSizesAgreeAndFloatCompiles) {
  Eigen::Matrix3d Phi = dmpc_test::random_dynamics(3, 0.9);
  Eigen::Matrix<double, 3, 2> Gamma = random_matrix(3, 2);
  Eigen::Matrix<double, 2, 3> C = random_matrix(2, 3);
  const dmpc::DiscreteModel<double, 3, 2, 2> fixed_model(Phi, Gamma, C);
  const dmpc::DiscreteModel<double> dyn_model(Phi, Gamma, C);
  const Eigen::Matrix2d Q = Eigen::Matrix2d::Identity(), R = 0.1 * Eigen::Matrix2d::Identity();
  dmpc::UnconstrainedMpc<double, 3, 2, 2> fixed(fixed_model, 6, 4, Q, R);
  dmpc::UnconstrainedMpc<double> dyn(dyn_model, 6, 4, Q, R);
  const Eigen::Vector3d x(1, -2, 0.5);
  const Eigen::Vector2d r(0.3, -0.1);
  EXPECT_EQ(fixed.K_x(), dyn.K_x());
  EXPECT_EQ(fixed.K_r(), dyn.K_r());
  EXPECT_EQ(Eigen::Vector2d(fixed.control(x, r)), Eigen::Vector2d(dyn.control(x, r)));

  const dmpc::DiscreteModel<float, 3, 2, 2> fmodel(Phi.cast<float>(), Gamma.cast<float>(),
                                                   C.cast<float>());
  dmpc::UnconstrainedMpc<float, 3, 2, 2> fmpc(fmodel, 6, 4, Q.cast<float>(), R.cast<float>());
  const Eigen::Vector2f uf = fmpc.control(x.cast<float>(), r.cast<float>());
  EXPECT_LT((uf.cast<double>() - fixed.control(x, r)).cwiseAbs().maxCoeff(), 1e-4);
  const auto fd = dmpc::c2d(Eigen::Matrix2f::Identity(), Eigen::Vector2f(1, 0), 0.1f);
  EXPECT_NEAR(fd.Phi(0, 0), std::exp(0.1f), 1e-6f);
}

TEST(InvalidInput, ThrowsWithPreciseMessages) {
  const MatrixXd Phi = MatrixXd::Identity(2, 2), Gamma = MatrixXd::Ones(2, 1);
  const MatrixXd C = MatrixXd::Ones(1, 2), Q = MatrixXd::Identity(1, 1), R = Q;
  using Model = dmpc::DiscreteModel<double>;
  auto has = [](const std::string& msg, const std::string& part) {
    return msg.find(part) != std::string::npos;
  };
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { Model(MatrixXd::Ones(2, 3), Gamma, C); }),
                  "Phi: must be square"));
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { Model(Phi, MatrixXd::Ones(3, 1), C); }),
                  "Gamma: wrong number of rows"));
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { Model(Phi, Gamma, MatrixXd::Ones(1, 3)); }),
                  "C: wrong number of columns"));
  MatrixXd Phi_nan = Phi;
  Phi_nan(1, 0) = std::nan("");
  EXPECT_TRUE(
      has(dmpc_test::thrown_message([&] { Model(Phi_nan, Gamma, C); }), "Phi: non-finite entry"));
  EXPECT_TRUE(
      has(dmpc_test::thrown_message([&] { dmpc::DiscreteModel<double, 3, 1, 1>(Phi, Gamma, C); }),
          "3 states at compile time, got 2"));
  const Model model(Phi, Gamma, C);
  using Mpc = dmpc::UnconstrainedMpc<double>;
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { Mpc(model, 3, 4, Q, R); }),
                  "Nu: control horizon must not exceed"));
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { Mpc(model, 0, Q, R); }),
                  "Np: prediction horizon must be >= 1"));
  MatrixXd Qns = MatrixXd::Identity(3, 3);
  Qns(0, 1) = 0.5;
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { Mpc(model, 3, Qns, R); }), "Q: not symmetric"));
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { Mpc(model, 3, MatrixXd::Identity(2, 2), R); }),
                  "Q: wrong size"));
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { Mpc(model, 3, -Q, R); }),
                  "Q: not positive semidefinite"));
  EXPECT_TRUE(
      has(dmpc_test::thrown_message([&] { Mpc(model, 3, Q, -R); }), "R: not positive definite"));
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { Mpc(model, 3, Q, MatrixXd::Zero(1, 1)); }),
                  "R: not positive definite"));
  EXPECT_TRUE(has(dmpc_test::thrown_message([&] { dmpc::c2d(Phi, Gamma, -0.1); }),
                  "h: sampling time must be finite and > 0"));
  EXPECT_TRUE(has(dmpc_test::thrown_message(
                      [&] { dmpc::predict_auxiliary(model, MatrixXd::Ones(1, 3), 2, 2); }),
                  "output map: wrong number of columns"));
  // Q ⪰ 0 may be singular; R = I makes H positive definite anyway.
  EXPECT_NO_THROW(Mpc(model, 3, MatrixXd::Zero(1, 1), R));
}

// detail/linalg.hpp: the compile-cheap routines behind c2d, the weight checks, stability() and
// the equality-rank check, each against Eigen's own decompositions (independent code).
TEST(Linalg, ExpmMatchesEigenMatrixFunctionsAndClosedForms) {
  double worst = 0;
  for (int t = 0; t < 300; ++t) {
    const Eigen::Index n = 1 + t % 9;
    const double scale = std::pow(10.0, double(t % 5) - 2.0);  // ||A|| from ~1e-2 to ~1e2
    const MatrixXd A = scale * random_matrix(n, n);
    const MatrixXd E = A.exp();
    worst = std::max(worst, rel_diff(dmpc::detail::expm<double>(A), E));
  }
  EXPECT_LT(worst, 1e-11);
  // exp of a nilpotent, a rotation generator and a diagonal matrix, in closed form.
  MatrixXd N = MatrixXd::Zero(2, 2);
  N(0, 1) = 3.0;
  EXPECT_LE((dmpc::detail::expm<double>(N) - (MatrixXd(2, 2) << 1, 3, 0, 1).finished()).norm(),
            1e-15);
  const double w = 2.5;
  MatrixXd S(2, 2);
  S << 0, -w, w, 0;
  MatrixXd Rot(2, 2);
  Rot << std::cos(w), -std::sin(w), std::sin(w), std::cos(w);
  EXPECT_LE((dmpc::detail::expm<double>(S) - Rot).norm(), 1e-14);
  const MatrixXd D = Eigen::Vector3d(-20.0, 0.5, 7.0).asDiagonal();
  const MatrixXd eD = Eigen::Vector3d(std::exp(-20.0), std::exp(0.5), std::exp(7.0)).asDiagonal();
  EXPECT_LE(rel_diff(dmpc::detail::expm<double>(D), eD), 1e-14);
  EXPECT_EQ(dmpc::detail::expm<double>(MatrixXd::Zero(3, 3)), MatrixXd::Identity(3, 3));
}

TEST(Linalg, SymmetricEigenvaluesMatchSelfAdjointEigenSolver) {
  double worst = 0;
  for (int t = 0; t < 200; ++t) {
    const Eigen::Index n = 1 + t % 15;
    const MatrixXd G = random_matrix(n, n);
    MatrixXd S = G + G.transpose();
    if (t % 3 == 0) S = G * G.transpose();  // semidefinite-ish, clustered small eigenvalues
    const VectorXd ref = Eigen::SelfAdjointEigenSolver<MatrixXd>(S).eigenvalues();
    const VectorXd got = dmpc::detail::symmetric_eigenvalues<double>(S);
    worst = std::max(worst, (ref - got).cwiseAbs().maxCoeff() / std::max(1.0, S.norm()));
  }
  EXPECT_LT(worst, 1e-13);
  EXPECT_DOUBLE_EQ(dmpc::smallest_eigenvalue((MatrixXd(2, 2) << 1, 2, 2, 1).finished()), -1.0);
}

TEST(Linalg, GeneralEigenvaluesMatchEigenSolverIncludingComplexPairs) {
  double worst = 0;
  for (int t = 0; t < 200; ++t) {
    const Eigen::Index n = 1 + t % 12;
    const MatrixXd A = random_matrix(n, n);
    const Eigen::VectorXcd ref = Eigen::EigenSolver<MatrixXd>(A, false).eigenvalues();
    const Eigen::VectorXcd got = dmpc::detail::general_eigenvalues<double>(A);
    ASSERT_EQ(got.size(), n);
    // Same multiset: every eigenvalue of one has a partner in the other, and the sums agree.
    for (Eigen::Index i = 0; i < n; ++i) {
      double best = 1e300;
      for (Eigen::Index j = 0; j < n; ++j) best = std::min(best, std::abs(ref(i) - got(j)));
      worst = std::max(worst, best / A.norm());
    }
    EXPECT_LE(std::abs(got.sum() - ref.sum()), 1e-12 * A.norm() * double(n));
  }
  EXPECT_LT(worst, 1e-12);
  // A rotation (pure imaginary pair) and a Jordan block (a defective eigenvalue).
  const Eigen::VectorXcd rot =
      dmpc::detail::general_eigenvalues<double>((MatrixXd(2, 2) << 0, -1, 1, 0).finished());
  EXPECT_NEAR(std::abs(rot(0) - std::complex<double>(0, 1)) *
                  std::abs(rot(0) - std::complex<double>(0, -1)),
              0.0, 1e-15);
  EXPECT_NEAR(rot(0).imag(), -rot(1).imag(), 1e-15);
  MatrixXd J = MatrixXd::Identity(4, 4);
  J(0, 1) = J(1, 2) = J(2, 3) = 1.0;
  const Eigen::VectorXcd ej = dmpc::detail::general_eigenvalues<double>(J);
  for (Eigen::Index i = 0; i < 4; ++i) EXPECT_NEAR(std::abs(ej(i) - 1.0), 0.0, 1e-3);
}

TEST(Linalg, RowRankMatchesColumnPivotingQr) {
  for (int t = 0; t < 200; ++t) {
    const Eigen::Index rows = 1 + t % 7, cols = 2 + t % 9, r = 1 + t % std::min(rows, cols);
    const MatrixXd A = random_matrix(rows, r) * random_matrix(r, cols);
    Eigen::ColPivHouseholderQR<MatrixXd> qr(A.transpose());
    qr.setThreshold(1e4 * Eigen::NumTraits<double>::epsilon());
    EXPECT_EQ(dmpc::detail::row_rank<double>(A, 1e4 * Eigen::NumTraits<double>::epsilon()),
              qr.rank());
  }
  EXPECT_EQ(dmpc::detail::row_rank<double>(MatrixXd::Zero(3, 4), 1e-12), 0);
}

TEST(Linalg, CholeskySolvesAndProductMatchEigen) {
  const MatrixXd H = dmpc_test::random_spd(40, 0.01, 100.0);
  MatrixXd L = H;
  ASSERT_TRUE(dmpc::detail::cholesky_in_place(L));
  L.triangularView<Eigen::StrictlyUpper>().setZero();
  const MatrixXd Lref = H.llt().matrixL();
  EXPECT_LT(rel_diff(L, Lref), 1e-13);
  const MatrixXd B = random_matrix(40, 5);
  MatrixXd X = B;
  dmpc::detail::solve_lower_in_place(L, X);
  dmpc::detail::solve_lower_transpose_in_place(L, X);
  EXPECT_LT(rel_diff(X, H.llt().solve(B)), 1e-11);
  MatrixXd notpd = H;
  notpd(7, 7) = -1.0;
  EXPECT_FALSE(dmpc::detail::cholesky_in_place(notpd));
  const MatrixXd P = random_matrix(230, 300), Q = random_matrix(300, 170);
  EXPECT_LT(rel_diff(dmpc::detail::multiply<double>(P, Q), MatrixXd(P * Q)), 1e-14);
  VectorXd y = VectorXd::Ones(230);
  dmpc::detail::gemv(230, 300, P.data(), 230, Q.col(0).data(), y.data(), 2.0, true);
  EXPECT_LT(rel_diff(y, VectorXd(VectorXd::Ones(230) + 2.0 * P * Q.col(0))), 1e-14);
  VectorXd z(300);
  dmpc::detail::gemv_t(230, 300, P.data(), 230, y.data(), z.data(), 1.0, false);
  EXPECT_LT(rel_diff(z, VectorXd(P.transpose() * y)), 1e-14);
  // Every branch of the kernels: Eigen's GEMV for alpha = ±1 above 64 entries, plain loops for
  // small products and for any other alpha; with and without accumulation.
  for (const Eigen::Index rows : {3, 230})
    for (const double alpha : {1.0, -1.0, 0.37})
      for (const bool add : {false, true}) {
        const MatrixXd A = P.topLeftCorner(rows, rows == 3 ? 4 : 300);
        const VectorXd x = Q.col(1).head(A.cols()), w = Q.col(2).head(A.rows());
        VectorXd y0 = VectorXd::Constant(A.rows(), 0.5), z0 = VectorXd::Constant(A.cols(), -2.0);
        const VectorXd yref = (add ? y0 : VectorXd::Zero(A.rows())) + alpha * A * x;
        const VectorXd zref = (add ? z0 : VectorXd::Zero(A.cols())) + alpha * A.transpose() * w;
        dmpc::detail::gemv(A.rows(), A.cols(), A.data(), A.rows(), x.data(), y0.data(), alpha, add);
        dmpc::detail::gemv_t(A.rows(), A.cols(), A.data(), A.rows(), w.data(), z0.data(), alpha,
                             add);
        EXPECT_LT(rel_diff(y0, yref), 1e-14) << rows << " " << alpha << " " << add;
        EXPECT_LT(rel_diff(z0, zref), 1e-14) << rows << " " << alpha << " " << add;
      }
}

// gemv8 (TrackingMpc's products): y = A x against Eigen's product on every row count 1–20 (the
// eight-row blocks, the remainders through gemv, and beyond 64 entries Eigen's GEMV), with a
// leading dimension larger than the rows (a block of a bigger matrix), and against gemv row by
// row (the same operations in the same order: equal up to where a build fuses multiply-adds).
TEST(Linalg, Gemv8MatchesEigenAndGemv) {
  const MatrixXd P = random_matrix(25, 12);
  for (Eigen::Index rows = 1; rows <= 20; ++rows)
    for (Eigen::Index cols = 1; cols <= 12; cols += 1 + cols / 4) {
      const auto A = P.block(2, 1, rows, cols);  // lda = 25
      const VectorXd x = random_matrix(cols, 1);
      const VectorXd yref = MatrixXd(A) * x;
      VectorXd y = VectorXd::Constant(rows, std::nan("")), yg(rows);
      dmpc::detail::gemv8(rows, cols, A.data(), P.rows(), x.data(), y.data());
      dmpc::detail::gemv(rows, cols, A.data(), P.rows(), x.data(), yg.data(), 1.0, false);
      EXPECT_LT(rel_diff(y, yref), 1e-14) << rows << " × " << cols;
      const double scale = (A.cwiseAbs() * x.cwiseAbs()).maxCoeff();
      EXPECT_LE((y - yg).cwiseAbs().maxCoeff(), 8 * cols * 2.3e-16 * scale)
          << rows << " × " << cols;
    }
  Eigen::MatrixXf Af = P.cast<float>();
  const Eigen::VectorXf xf = Af.col(0).head(12);
  Eigen::VectorXf yf(9);
  dmpc::detail::gemv8(9, 5, Af.data(), 25, xf.data(), yf.data());
  EXPECT_LT((yf - Af.topLeftCorner(9, 5) * xf.head(5)).cwiseAbs().maxCoeff(), 1e-5f);
}

// The loops that replace Eigen's allFinite(), cwiseAbs().maxCoeff() and row().norm() in the
// headers (for their compile cost) agree with Eigen on fixed, dynamic and block arguments.
TEST(Linalg, FiniteMaxAbsAndRowNormHelpersMatchEigen) {
  const MatrixXd M = random_matrix(7, 5);
  EXPECT_TRUE(dmpc::detail::all_finite(M));
  EXPECT_EQ(dmpc::detail::max_abs(M), M.cwiseAbs().maxCoeff());
  EXPECT_EQ(dmpc::detail::max_abs(M.block(1, 2, 3, 2)), M.block(1, 2, 3, 2).cwiseAbs().maxCoeff());
  EXPECT_EQ(dmpc::detail::max_abs(MatrixXd(0, 3)), 0.0);
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    EXPECT_NEAR(dmpc::detail::row_norm(M, i), M.row(i).norm(), 1e-15 * M.row(i).norm());
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(),
                        std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  for (const double v : bad)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      for (Eigen::Index j = 0; j < M.cols(); ++j) {
        MatrixXd B = M;
        B(i, j) = v;
        EXPECT_FALSE(dmpc::detail::all_finite(B));
        EXPECT_EQ(dmpc::detail::all_finite(B.col(j)), B.col(j).allFinite());
        EXPECT_EQ(dmpc::detail::all_finite(B.row(i).head(2)), B.row(i).head(2).allFinite());
      }
  Eigen::Vector2d f(1.0, -3.0);
  EXPECT_TRUE(dmpc::detail::all_finite(f));
  EXPECT_EQ(dmpc::detail::max_abs(f), 3.0);
  f(1) = bad[0];
  EXPECT_FALSE(dmpc::detail::all_finite(f));
  EXPECT_TRUE(dmpc::detail::all_finite(Eigen::Matrix<double, 1, 1>::Zero()));
  EXPECT_FALSE(dmpc::detail::all_finite(Eigen::Matrix<double, 1, 1>::Constant(bad[1])));
}

// max_asymmetry against |M - M'|max formed by Eigen; a NaN anywhere off the diagonal makes it
// NaN (so is_symmetric() is false: no tolerance accepts it), and is_symmetric() and
// check_symmetric() apply the same relative tolerance.
TEST(Linalg, MaxAsymmetryMatchesEigenAndPropagatesNaN) {
  const MatrixXd A = random_matrix(6, 6);
  EXPECT_EQ(dmpc::detail::max_asymmetry(A), (A - A.transpose()).cwiseAbs().maxCoeff());
  const MatrixXd S = A + A.transpose();
  EXPECT_EQ(dmpc::detail::max_asymmetry(S), 0.0);
  EXPECT_TRUE(dmpc::detail::is_symmetric(S));
  EXPECT_NO_THROW(dmpc::detail::check_symmetric(S, "S"));
  EXPECT_EQ(dmpc::detail::max_asymmetry(Eigen::Matrix<double, 1, 1>::Constant(2.0)), 0.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (Eigen::Index i = 0; i < S.rows(); ++i)
    for (Eigen::Index j = 0; j < S.cols(); ++j) {
      if (i == j) continue;
      MatrixXd B = S;
      B(i, j) = nan;
      EXPECT_TRUE(std::isnan(dmpc::detail::max_asymmetry(B))) << i << ", " << j;
      EXPECT_FALSE(dmpc::detail::is_symmetric(B)) << i << ", " << j;
    }
  // Just inside and just outside the tolerance 100 eps max(1, |M|max), in both checks.
  const double tol =
      dmpc::detail::symmetry_tolerance<double>() * std::max(1.0, S.cwiseAbs().maxCoeff());
  MatrixXd T = S;
  T(4, 1) += 0.5 * tol;
  EXPECT_TRUE(dmpc::detail::is_symmetric(T));
  EXPECT_NO_THROW(dmpc::detail::check_symmetric(T, "T"));
  T(4, 1) = S(4, 1) + 4.0 * tol;
  EXPECT_FALSE(dmpc::detail::is_symmetric(T));
  EXPECT_THROW(dmpc::detail::check_symmetric(T, "T"), std::invalid_argument);
}
