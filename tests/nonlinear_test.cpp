// Nonlinear plants: integration (Euler/RK4) and multi-sample simulation, exact linearisation by
// AutoDiff and the equilibrium input, the θ-r robot of Example 4 against the seed's printed
// numbers, and the NLP solvers (first-order Lagrangian of SPP 6, SQP) on PP 4, PP 5 and an
// infeasible problem.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <cmath>
#include <dmpc/linearisation.hpp>
#include <dmpc/nlp.hpp>
#include <dmpc/simulation.hpp>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

#include "test_helpers.hpp"
#include "theta_r_robot.hpp"

using dmpc::Integration;
using dmpc_test::random_matrix;
using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {

/// x' = A x + B u as a generic callable (any scalar type).
struct LinearRhs {
  MatrixXd A, B;
  template <typename X, typename U>
  auto operator()(const X& x, const U& u) const {
    using T = typename X::Scalar;
    Eigen::Matrix<T, Eigen::Dynamic, 1> xdot = A.cast<T>() * x + B.cast<T>() * u;
    return xdot;
  }
};

/// e^{M t} for the augmented [[A, B], [0, 0]]: returns (Φ, Γ) of the exact ZOH discretisation.
std::pair<MatrixXd, MatrixXd> zoh_exact(const MatrixXd& A, const MatrixXd& B, double h) {
  const Eigen::Index n = A.rows(), m = B.cols();
  MatrixXd M = MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = A;
  M.topRightCorner(n, m) = B;
  const MatrixXd E = (M * h).exp();
  return {E.topLeftCorner(n, n), E.topRightCorner(n, m)};
}

/// The RK4 one-step transition of x' = Mx: sum_{k<=4} (Mh)^k / k!.
MatrixXd rk4_transition(const MatrixXd& M, double h) {
  MatrixXd T = MatrixXd::Identity(M.rows(), M.cols()), term = T;
  for (int k = 1; k <= 4; ++k) {
    term = term * (M * h) / double(k);
    T += term;
  }
  return T;
}

// ------------------------------------------------------------------------------------------------
// The θ-r robot of Example 4, exactly as the seed's MATLAB loop writes it (the examples' model).
using Robot = example::ThetaRRobot;

const double kPi = 3.14159265358979323846;

Eigen::Vector4d robot_z_e() {
  return Eigen::Vector4d(kPi / 4, 0, 2, 0);
}

}  // namespace

// ================================================================================================
// Integration
// ================================================================================================

TEST(Integrate, EulerMatchesItsClosedFormRecursionAndConvergesWithOrderOne) {
  // x' = a x + b u: s Euler sub-steps give x_s = q^s x0 + (q^s - 1)/a * b u, q = 1 + a h/s.
  const double a = -1.3, b = 0.7, h = 0.4, x0 = 2.0, u = 1.5;
  auto f = [&](const auto& x, const auto& uu) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 1, 1> d;
    d << a * x(0) + b * uu(0);
    return d;
  };
  const Eigen::Matrix<double, 1, 1> xv(x0), uv(u);
  double prev_err = 0;
  for (int s : {1, 2, 4, 8, 16, 32}) {
    const double q = 1 + a * h / s;
    const double expected = std::pow(q, s) * x0 + (std::pow(q, s) - 1) / a * b * u;
    const double got = dmpc::integrate(f, xv, uv, h, Integration::euler, s)(0);
    EXPECT_NEAR(got, expected, 1e-14) << "s = " << s;
    const double exact = std::exp(a * h) * x0 + (std::exp(a * h) - 1) / a * b * u;
    const double err = std::abs(got - exact);
    if (s > 4) {
      EXPECT_NEAR(prev_err / err, 2.0, 0.15) << "s = " << s;  // first order
    }
    prev_err = err;
  }
}

TEST(Integrate, Rk4HarmonicOscillatorMatchesCosSinWithOrderFour) {
  // x'' = -w^2 x, x(0) = 1, x'(0) = 0  ->  x = cos wt, x' = -w sin wt.
  const double w = 2.0, T = 3.0;
  auto f = [&](const auto& x, const auto&) {
    using T_ = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T_, 2, 1> d;
    d << x(1), -w * w * x(0);
    return d;
  };
  const Eigen::Vector2d exact(std::cos(w * T), -w * std::sin(w * T));
  const Eigen::Matrix<double, 0, 1> no_input;
  double prev_err = 0;
  for (int N : {20, 40, 80, 160}) {
    Eigen::Vector2d x(1, 0);
    for (int k = 0; k < N; ++k) x = dmpc::integrate(f, x, no_input, T / N, Integration::rk4);
    const double err = (x - exact).norm();
    if (N == 160) {
      EXPECT_LT(err, 1e-6);
    }
    if (prev_err > 0) {
      const double ratio = prev_err / err;  // 2^4 = 16 for a fourth-order method
      EXPECT_GT(ratio, 14.0) << "N = " << N;
      EXPECT_LT(ratio, 18.0) << "N = " << N;
    }
    prev_err = err;
  }
}

TEST(Integrate, Rk4StepOfLinearSystemIsFourthOrderTaylorPolynomial) {
  const MatrixXd A = random_matrix(4, 4), B = random_matrix(4, 2);
  const VectorXd x0 = random_matrix(4, 1), u = random_matrix(2, 1);
  const double h = 0.3;
  // Autonomous part: x' = A x  ->  x1 = T4(Ah) x0 exactly.
  const LinearRhs f{A, MatrixXd::Zero(4, 2)};
  const VectorXd x1 = dmpc::integrate(f, x0, u, h, Integration::rk4);
  EXPECT_LT((x1 - rk4_transition(A, h) * x0).norm(), 1e-13);
  // With input: the augmented state [x; u] with u' = 0 is linear too.
  MatrixXd M = MatrixXd::Zero(6, 6);
  M.topLeftCorner(4, 4) = A;
  M.topRightCorner(4, 2) = B;
  VectorXd xu(6);
  xu << x0, u;
  const VectorXd x1u = dmpc::integrate(LinearRhs{A, B}, x0, u, h, Integration::rk4);
  EXPECT_LT((x1u - (rk4_transition(M, h) * xu).head(4)).norm(), 1e-13);
}

TEST(Integrate, Rk4LinearSystemMatchesMatrixExponential) {
  const MatrixXd A = dmpc_test::random_dynamics(3, 1.0), B = random_matrix(3, 2);
  const VectorXd x0 = random_matrix(3, 1), u = random_matrix(2, 1);
  const double h = 0.5;
  const auto [Phi, Gamma] = zoh_exact(A, B, h);
  const VectorXd x1 = dmpc::integrate(LinearRhs{A, B}, x0, u, h, Integration::rk4, 50);
  EXPECT_LT((x1 - (Phi * x0 + Gamma * u)).norm(), 1e-10);
}

TEST(Integrate, SubstepsEqualSmallerSteps) {
  const Robot robot;
  const Eigen::Vector4d x0(-kPi / 4, 0.3, 0.2, -0.1);
  const Eigen::Vector2d u(50, 10);
  for (Integration method : {Integration::euler, Integration::rk4}) {
    const Eigen::Vector4d one = dmpc::integrate(robot, x0, u, 0.05, method, 5);
    Eigen::Vector4d many = x0;
    for (int k = 0; k < 5; ++k) many = dmpc::integrate(robot, many, u, 0.05 / 5, method);
    EXPECT_LT((one - many).norm(), 1e-14);
  }
}

TEST(ContinuousPlant, StepsAreZohSamplesAndStepIsAllocationFreeForFixedSizes) {
  const Robot robot;
  const Eigen::Vector4d x0(-kPi / 4, 0, 0.2, 0);
  dmpc::ContinuousPlant<double, 4, 2> plant(robot, x0, 2, 0.05, Integration::rk4, 2);
  EXPECT_EQ(plant.state_size(), 4);
  EXPECT_EQ(plant.input_size(), 2);
  Eigen::Vector4d x = x0;
  const Eigen::Vector2d u(40, 12);
  for (int k = 0; k < 10; ++k) {
    Eigen::internal::set_is_malloc_allowed(false);
    plant.step(u);
    Eigen::internal::set_is_malloc_allowed(true);
    x = dmpc::integrate(robot, x, u, 0.05, Integration::rk4, 2);
  }
  EXPECT_LT((plant.state() - x).norm(), 1e-13);
  EXPECT_NEAR(plant.time(), 0.5, 1e-14);
  EXPECT_EQ(plant.input(), u);
  EXPECT_LT((plant.derivative(u) - robot(plant.state(), u)).norm(), 1e-14);
  plant.reset(x0);
  EXPECT_EQ(plant.state(), x0);
  EXPECT_EQ(plant.time(), 0.0);
}

TEST(ContinuousPlant, DynamicSizesMatchFixedSizes) {
  const Robot robot;
  const VectorXd x0 = Eigen::Vector4d(0.1, 0.2, 1.5, 0);
  dmpc::ContinuousPlant<double> plant(robot, x0, 2, 0.02, Integration::euler);
  dmpc::ContinuousPlant<double, 4, 2> fixed(robot, Eigen::Vector4d(x0), 2, 0.02,
                                            Integration::euler);
  for (int k = 0; k < 7; ++k) {
    plant.step(Eigen::Vector2d(k, -k));
    fixed.step(Eigen::Vector2d(k, -k));
  }
  EXPECT_LT((plant.state() - fixed.state()).norm(), 1e-15);
}

TEST(ContinuousPlant, RejectsBadArgumentsWithNamedMessages) {
  const Robot robot;
  const Eigen::Vector4d x0 = Eigen::Vector4d::Zero();
  EXPECT_NE(dmpc_test::thrown_message([&] {
              dmpc::ContinuousPlant<double, 4, 2> p(robot, x0, 2, 0.0);
            }).find("ContinuousPlant: h: sample time must be finite and > 0, got 0"),
            std::string::npos);
  EXPECT_NE(dmpc_test::thrown_message([&] {
              dmpc::ContinuousPlant<double, 4, 2> p(robot, x0, 3, 0.1);
            }).find("ContinuousPlant: nu"),
            std::string::npos);
  EXPECT_NE(dmpc_test::thrown_message([&] {
              dmpc::ContinuousPlant<double, 4, 2> p(robot, Eigen::Vector4d(0, NAN, 0, 0), 2, 0.1);
            }).find("ContinuousPlant: x0: non-finite entry at 1"),
            std::string::npos);
  EXPECT_NE(dmpc_test::thrown_message([&] {
              dmpc::ContinuousPlant<double, 4, 2> p(nullptr, x0, 2, 0.1);
            }).find("ContinuousPlant: f: empty callable"),
            std::string::npos);
  EXPECT_NE(dmpc_test::thrown_message([&] {
              dmpc::simulate(robot, x0, MatrixXd::Zero(2, 3), -1.0);
            }).find("simulate: h"),
            std::string::npos);
}

TEST(Simulate, OpenLoopMatchesRepeatedIntegrationAndClosedLoopMatchesExactZoh) {
  const MatrixXd A = dmpc_test::random_dynamics(3, 1.5), B = random_matrix(3, 1);
  const VectorXd x0 = random_matrix(3, 1);
  const MatrixXd U = random_matrix(1, 6);
  const double h = 0.1;
  const MatrixXd X = dmpc::simulate(LinearRhs{A, B}, x0, U, h, Integration::rk4, 20);
  ASSERT_EQ(X.rows(), 3);
  ASSERT_EQ(X.cols(), 7);
  const auto [Phi, Gamma] = zoh_exact(A, B, h);
  // RK4 global error bound over k samples of 20 sub-steps: k * 20 * (|M| h/20)^5 / 5! * e^{|M| k h}
  // times the size of [x; u] (M = [[A, B], [0, 0]]).
  const double nM = std::max(A.lpNorm<Eigen::Infinity>(), 1.0) + B.lpNorm<Eigen::Infinity>();
  VectorXd x = x0;
  for (int k = 0; k < 6; ++k) {
    const double scale = std::max(x.lpNorm<Eigen::Infinity>(), U.lpNorm<Eigen::Infinity>());
    x = Phi * x + Gamma * U.col(k);
    const double bound =
        (k + 1) * 20 * std::pow(nM * h / 20, 5) / 120 * std::exp(nM * (k + 1) * h) * scale;
    EXPECT_LT((X.col(k + 1) - x).lpNorm<Eigen::Infinity>(), bound) << "k = " << k;
    EXPECT_LT((X.col(k + 1) - x).lpNorm<Eigen::Infinity>(), 1e-9) << "k = " << k;
  }
  // Closed loop u = -K x: x[k+1] = (Φ - Γ K) x[k] exactly under ZOH.
  const MatrixXd K = random_matrix(1, 3) * 0.3;
  int calls = 0;
  const auto traj = dmpc::simulate_closed_loop(
      LinearRhs{A, B},
      [&](const VectorXd& xk, Eigen::Index k) {
        EXPECT_EQ(k, calls++);
        return VectorXd(-K * xk);
      },
      x0, 8, h, Integration::rk4, 20);
  ASSERT_EQ(traj.X.cols(), 9);
  ASSERT_EQ(traj.U.cols(), 8);
  x = x0;
  for (int k = 0; k < 8; ++k) {
    EXPECT_LT((traj.U.col(k) + K * x).norm(), 1e-10);
    x = (Phi - Gamma * K) * x;
    EXPECT_LT((traj.X.col(k + 1) - x).norm(), 1e-10) << "k = " << k;
  }
}

TEST(Simulate, FloatAndFixedSizesCompileAndAgreeWithDouble) {
  auto f = [](const auto& x, const auto& u) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    using std::sin;
    Eigen::Matrix<T, 2, 1> d;
    d << x(1), -sin(x(0)) + u(0);
    return d;
  };
  dmpc::ContinuousPlant<float, 2, 1> pf(f, Eigen::Vector2f(1, 0), 1, 0.1f);
  dmpc::ContinuousPlant<double, 2, 1> pd(f, Eigen::Vector2d(1, 0), 1, 0.1);
  for (int k = 0; k < 10; ++k) {
    pf.step(Eigen::Matrix<float, 1, 1>(0.2f));
    pd.step(Eigen::Matrix<double, 1, 1>(0.2));
  }
  EXPECT_LT((pf.state().cast<double>() - pd.state()).norm(), 1e-5);
  // Linearisation and the equilibrium input in float: the pendulum at θ = 0.3 needs u = sin θ.
  const Eigen::Vector2f z(0.3f, 0.0f);
  const Eigen::Matrix<float, 1, 1> ue =
      dmpc::equilibrium_input(f, z, Eigen::Matrix<float, 1, 1>(0));
  EXPECT_NEAR(ue(0), std::sin(0.3f), 1e-6f);
  const auto L = dmpc::linearise(f, z, ue);
  EXPECT_NEAR(L.A(1, 0), -std::cos(0.3f), 1e-6f);
  EXPECT_EQ(L.A(0, 1), 1.0f);
  EXPECT_EQ(L.B(1, 0), 1.0f);
}

// ================================================================================================
// Linearisation
// ================================================================================================

namespace {

/// A smooth test function R^3 x R^2 -> R^3 with every kind of term.
struct Smooth {
  template <typename X, typename U>
  Eigen::Matrix<typename X::Scalar, 3, 1> operator()(const X& x, const U& u) const {
    using T = typename X::Scalar;
    using std::exp;
    using std::sin;
    using std::sqrt;
    Eigen::Matrix<T, 3, 1> y;
    y << sin(x(0)) * x(1) + u(0) * u(0), exp(x(2) * u(1)) / (2.0 + x(0) * x(0)),
        sqrt(1.0 + x(1) * x(1)) - 3.0 * x(2) * u(0) * u(1);
    return y;
  }
};

/// Central-difference Jacobians of f at (x, u).
template <typename F>
std::pair<MatrixXd, MatrixXd> central_differences(const F& f, const VectorXd& x,
                                                  const VectorXd& u) {
  const double d = 1e-6;
  const VectorXd y0 = f(x, u);
  MatrixXd Jx(y0.size(), x.size()), Ju(y0.size(), u.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    VectorXd xp = x, xm = x;
    xp(j) += d;
    xm(j) -= d;
    Jx.col(j) = (VectorXd(f(xp, u)) - VectorXd(f(xm, u))) / (2 * d);
  }
  for (Eigen::Index j = 0; j < u.size(); ++j) {
    VectorXd up = u, um = u;
    up(j) += d;
    um(j) -= d;
    Ju.col(j) = (VectorXd(f(x, up)) - VectorXd(f(x, um))) / (2 * d);
  }
  return {Jx, Ju};
}

}  // namespace

TEST(Linearise, JacobiansMatchCentralDifferencesForFixedAndDynamicSizes) {
  const Smooth f;
  const Eigen::Vector3d x(0.3, -1.2, 0.8);
  const Eigen::Vector2d u(0.5, -0.4);
  const auto [Jx, Ju] = central_differences(f, x, u);
  const auto J = dmpc::jacobians(f, x, u);  // fixed sizes: 5 fixed derivatives
  static_assert(decltype(J.Jx)::RowsAtCompileTime == 3 && decltype(J.Jx)::ColsAtCompileTime == 3,
                "fixed-size Jacobian expected");
  EXPECT_LT((J.Jx - Jx).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((J.Ju - Ju).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((J.value - f(x, u)).norm(), 1e-15);
  const auto Jd = dmpc::jacobians(f, VectorXd(x), VectorXd(u));  // dynamic derivatives
  EXPECT_LT((Jd.Jx - J.Jx).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((Jd.Ju - J.Ju).cwiseAbs().maxCoeff(), 1e-15);
  const auto L = dmpc::linearise(f, x, Eigen::Vector2d(u));
  EXPECT_LT((L.A - Jx).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((L.B - Ju).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(Linearise, OneArgumentJacobianMatchesHandDerivative) {
  auto f = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    using std::cos;
    Eigen::Matrix<T, 2, 1> y;
    y << x(0) * x(1), cos(x(0));
    return y;
  };
  const Eigen::Vector2d x(0.7, -2.0);
  const auto J = dmpc::jacobian(f, x);
  Eigen::Matrix2d expected;
  expected << x(1), x(0), -std::sin(x(0)), 0;
  EXPECT_LT((J.J - expected).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Linearise, LinearModelGivesBackItsMatrices) {
  const MatrixXd A = random_matrix(5, 5), B = random_matrix(5, 3);
  const VectorXd c = random_matrix(5, 1);
  auto f = [&](const auto& x, const auto& u) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, Eigen::Dynamic, 1> y = A.cast<T>() * x + B.cast<T>() * u + c.cast<T>();
    return y;
  };
  const VectorXd x = random_matrix(5, 1), u = random_matrix(3, 1);
  const auto L = dmpc::linearise(f, x, u);
  EXPECT_LT((L.A - A).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((L.B - B).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((L.f0 - (A * x + B * u + c)).norm(), 1e-13);
  // A constant row (no dependence at all) is a zero row, not garbage.
  auto g = [](const auto& x, const auto&) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 2, 1> y;
    y << T(4.0), x(0);
    return y;
  };
  const auto Lg = dmpc::linearise(g, VectorXd(Eigen::Vector2d(1, 2)), VectorXd::Zero(1));
  EXPECT_EQ(Lg.A.row(0).norm(), 0.0);
  EXPECT_EQ(Lg.B.norm(), 0.0);
  EXPECT_EQ(Lg.A(1, 0), 1.0);
}

TEST(Linearise, RejectsModelWithWrongOutputSize) {
  const Smooth f;  // 3 outputs
  EXPECT_NE(dmpc_test::thrown_message([&] {
              dmpc::linearise(f, VectorXd::Zero(4), VectorXd::Zero(2));
            }).find("linearise: f: must return 4 entries (one per state), got 3"),
            std::string::npos);
  EXPECT_NE(dmpc_test::thrown_message([&] {
              dmpc::linearise(f, Eigen::Vector3d(0, NAN, 0), Eigen::Vector2d(0, 0));
            }).find("linearise: x_e: non-finite"),
            std::string::npos);
}

TEST(Linearise, SampledLinearisationIsTheIntegratorsTransitionAndApproachesExpm) {
  const MatrixXd A = random_matrix(3, 3), B = random_matrix(3, 2);
  const VectorXd x = random_matrix(3, 1), u = random_matrix(2, 1);
  const double h = 0.2;
  MatrixXd M = MatrixXd::Zero(5, 5);
  M.topLeftCorner(3, 3) = A;
  M.topRightCorner(3, 2) = B;
  // RK4 with s sub-steps: the transition of [x; u] is T4(M h/s)^s.
  const auto S = dmpc::linearise_sampled(LinearRhs{A, B}, x, u, h, Integration::rk4, 3);
  MatrixXd T = MatrixXd::Identity(5, 5);
  for (int k = 0; k < 3; ++k) T = rk4_transition(M, h / 3) * T;
  EXPECT_LT((S.Phi - T.topLeftCorner(3, 3)).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((S.Gamma - T.topRightCorner(3, 2)).cwiseAbs().maxCoeff(), 1e-14);
  // Euler, one step: Φ = I + hA, Γ = hB.
  const auto E = dmpc::linearise_sampled(LinearRhs{A, B}, x, u, h, Integration::euler);
  EXPECT_LT((E.Phi - (MatrixXd::Identity(3, 3) + h * A)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((E.Gamma - h * B).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Linearise, EquilibriumInputOfConsistentOverdeterminedLinearSystem) {
  // f(z, u) = A z + B u with 4 equations, 2 unknowns, and A z in range(B).
  const MatrixXd B = random_matrix(4, 2);
  const VectorXd z = random_matrix(4, 1), u_star = random_matrix(2, 1);
  const VectorXd c = -B * u_star;
  auto f = [&](const auto& x, const auto& u) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, Eigen::Dynamic, 1> y =
        (x - z.cast<T>()) + B.cast<T>() * u + c.cast<T>();  // zero iff x = z and u = u_star
    return y;
  };
  const VectorXd u = dmpc::equilibrium_input(f, z, VectorXd::Zero(2));
  EXPECT_LT((u - u_star).norm(), 1e-12);
  // Inconsistent: no u reaches zero; the message reports the least-squares residual, which is
  // the distance of the target to range(B) (computed independently by QR).
  const VectorXd c2 = c + random_matrix(4, 1);
  auto f2 = [&](const auto& x, const auto& u) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, Eigen::Dynamic, 1> y = (x - z.cast<T>()) + B.cast<T>() * u + c2.cast<T>();
    return y;
  };
  const std::string msg =
      dmpc_test::thrown_message([&] { dmpc::equilibrium_input(f2, z, VectorXd::Zero(2)); });
  EXPECT_NE(msg.find("dmpc: equilibrium_input: z_e: no input makes f(z_e, u) = 0"),
            std::string::npos)
      << msg;
  const VectorXd u_ls = B.colPivHouseholderQr().solve(-c2);
  const double worst = (B * u_ls + c2).cwiseAbs().maxCoeff();
  const auto pos = msg.find("||f(z_e, u)||_inf = ");
  ASSERT_NE(pos, std::string::npos) << msg;
  EXPECT_NEAR(std::stod(msg.substr(pos + 20)), worst, 1e-4 * worst) << msg;
}

// ================================================================================================
// Example 4: the θ-r robot (parameters derived in /work/notes/robot_parameters.md)
// ================================================================================================

namespace {

/// |value - printed| within half a unit of the last printed (4th) decimal.
void expect_prints_as(double value, double printed, const std::string& what) {
  EXPECT_LE(std::abs(value - printed), 0.5e-4 + 1e-12)
      << what << ": model " << value << ", seed prints " << printed;
}

}  // namespace

TEST(RobotExample4, EquilibriumInputAndBReproduceTheSeedWithG10) {
  const Robot robot;  // m1 = 10, r1 = 1, m2 = 3, g = 10
  const Eigen::Vector4d z_e = robot_z_e();
  const Eigen::Vector2d u_e = dmpc::equilibrium_input(robot, z_e, Eigen::Vector2d::Zero());
  EXPECT_LT(robot(z_e, u_e).cwiseAbs().maxCoeff(), 1e-12);
  // Closed forms (E1), (E2): u_e = [g cos θ (m1 r1 + m2 r); m2 g sin θ] = [80√2; 15√2].
  EXPECT_NEAR(u_e(0), 80 * std::sqrt(2.0), 1e-11);
  EXPECT_NEAR(u_e(1), 15 * std::sqrt(2.0), 1e-12);
  expect_prints_as(u_e(0), 113.1371, "u_e(1)");
  expect_prints_as(u_e(1), 21.2132, "u_e(2)");

  const auto L = dmpc::linearise(robot, z_e, u_e);
  const double printed_B[4][2] = {{0, 0}, {0.0455, 0}, {0, 0}, {0, 0.3333}};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 2; ++j)
      expect_prints_as(L.B(i, j), printed_B[i][j],
                       "B(" + std::to_string(i + 1) + "," + std::to_string(j + 1) + ")");
  EXPECT_NEAR(L.B(1, 0), 1.0 / 22.0, 1e-15);  // 1/(m1 r1² + m2 r²)
  EXPECT_NEAR(L.B(3, 1), 1.0 / 3.0, 1e-15);   // 1/m2
}

TEST(RobotExample4, LinearisedAWithG10AgreesWithSeedExceptTheThreeDocumentedEntries) {
  const Robot robot;
  const Eigen::Vector4d z_e = robot_z_e();
  const Eigen::Vector2d u_e = dmpc::equilibrium_input(robot, z_e, Eigen::Vector2d::Zero());
  const auto L = dmpc::linearise(robot, z_e, u_e);
  const double printed_A[4][4] = {
      {0, 1.0000, 0, 0}, {5.0449, 0, -0.9992, 0}, {0, 0, 0, 1.0000}, {-6.9367, 0, 0, 0}};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      const bool documented = (i == 1 && j == 0) || (i == 1 && j == 2) || (i == 3 && j == 0);
      if (!documented)
        expect_prints_as(L.A(i, j), printed_A[i][j],
                         "A(" + std::to_string(i + 1) + "," + std::to_string(j + 1) + ")");
    }
  // Inconsistent entries (see robot_parameters.md): the seed's numbers come from g = 9.81 while
  // its u_e comes from g = 10. The model with g = 10 gives the closed forms
  //   A(2,1) = g sin θ (m1 r1 + m2 r)/D = 40√2/11,  A(2,3) = -g cos θ m2/D = -15√2/22,
  //   A(4,1) = -g cos θ = -5√2   (D = m1 r1² + m2 r² = 22).
  EXPECT_NEAR(L.A(1, 0), 40 * std::sqrt(2.0) / 11, 1e-13);
  EXPECT_NEAR(L.A(1, 2), -15 * std::sqrt(2.0) / 22, 1e-13);
  EXPECT_NEAR(L.A(3, 0), -5 * std::sqrt(2.0), 1e-13);
  // ... and they really differ from the printed ones beyond rounding.
  EXPECT_GT(std::abs(L.A(1, 0) - 5.0449), 0.09);
  EXPECT_GT(std::abs(L.A(1, 2) + 0.9992), 0.03);
  EXPECT_GT(std::abs(L.A(3, 0) + 6.9367), 0.13);
}

TEST(RobotExample4, SeedsPrintedAIsTheG981ModelAtTheG10EquilibriumInput) {
  Robot robot;
  robot.g = 9.81;
  const Eigen::Vector4d z_e = robot_z_e();
  const Eigen::Vector2d u_printed(113.1371, 21.2132);
  const auto L = dmpc::linearise(robot, z_e, u_printed);
  const double printed_A[4][4] = {
      {0, 1.0000, 0, 0}, {5.0449, 0, -0.9992, 0}, {0, 0, 0, 1.0000}, {-6.9367, 0, 0, 0}};
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      expect_prints_as(L.A(i, j), printed_A[i][j],
                       "A(" + std::to_string(i + 1) + "," + std::to_string(j + 1) + ")");
  // But there (z_e, u_printed) is not an equilibrium: θ'' = N/D with N = 113.1371 - 9.81 (√2/2) 16,
  // r'' = -9.81 (√2/2) + 21.2132/3.
  const double s = std::sqrt(2.0) / 2;
  EXPECT_NEAR(L.f0(1), (113.1371 - 9.81 * s * 16) / 22, 1e-12);
  EXPECT_NEAR(L.f0(3), -9.81 * s + 21.2132 / 3, 1e-12);
  EXPECT_GT(L.f0.cwiseAbs().maxCoeff(), 0.09);
  // The g = 9.81 model's own equilibrium input differs from the printed u_e.
  const Eigen::Vector2d u_981 = dmpc::equilibrium_input(robot, z_e, Eigen::Vector2d::Zero());
  EXPECT_NEAR(u_981(0), 9.81 * s * 16, 1e-10);
  EXPECT_NEAR(u_981(1), 3 * 9.81 * s, 1e-10);
  EXPECT_GT(std::abs(u_981(0) - 113.1371), 2.0);
}

TEST(RobotExample4, SampledLinearisationAtEquilibriumMatchesC2dOfLinearisedModel) {
  // At an equilibrium the flow map's Jacobian is exactly e^{Ah} (and Γ = ∫e^{As}ds B): RK4 with
  // 10 sub-steps of h = 0.05 reproduces `c2d(A, B, h)` to the integration error.
  const Robot robot;
  const Eigen::Vector4d z_e = robot_z_e();
  const Eigen::Vector2d u_e = dmpc::equilibrium_input(robot, z_e, Eigen::Vector2d::Zero());
  const auto L = dmpc::linearise(robot, z_e, u_e);
  const auto [Phi, Gamma] = zoh_exact(L.A, L.B, 0.05);
  const auto S = dmpc::linearise_sampled(robot, z_e, u_e, 0.05, Integration::rk4, 10);
  // RK4 error bound of the variational equation: 10 (|A| h/10)^5 / 5! e^{|A| h} (|A|inf ≈ 7.1).
  const double nA = L.A.lpNorm<Eigen::Infinity>() + L.B.lpNorm<Eigen::Infinity>();
  const double bound = 10 * std::pow(nA * 0.05 / 10, 5) / 120 * std::exp(nA * 0.05);
  EXPECT_LT((S.Phi - Phi).cwiseAbs().maxCoeff(), bound);
  EXPECT_LT((S.Gamma - Gamma).cwiseAbs().maxCoeff(), bound);
  EXPECT_LT(bound, 1e-8);
  EXPECT_LT((S.next - z_e).norm(), 1e-13);
}

TEST(RobotExample4, EquilibriumInputRejectsAStateThatCannotBeAnEquilibrium) {
  // A moving state (θ' = 1) cannot be an equilibrium: row 1 of f is θ' whatever u is.
  const Robot robot;
  const Eigen::Vector4d z(kPi / 4, 1.0, 2, 0);
  const std::string msg = dmpc_test::thrown_message(
      [&] { dmpc::equilibrium_input(robot, z, Eigen::Vector2d::Zero()); });
  EXPECT_NE(msg.find("no input makes f(z_e, u) = 0"), std::string::npos) << msg;
  EXPECT_NE(msg.find("||f(z_e, u)||_inf = 1 "), std::string::npos) << msg;
}

// ================================================================================================
// NLP: first-order Lagrangian (SPP 6) and SQP (PP 4 / SPP 8, PP 5, infeasible problems)
// ================================================================================================

namespace {

/// Scalar type of a (possibly const-reference) Eigen vector type; generic objectives for
/// make_autodiff_nlp must return it (an AutoDiff expression returned by value would dangle).
template <typename X>
using scalar_of = typename std::decay_t<X>::Scalar;

/// PP 4: min −x1 x2 s.t. x1² + x2² − 1 <= 0, −x1 <= 0, −x2 <= 0 (hand-written derivatives).
dmpc::Nlp<double> pp4(bool with_hessian) {
  dmpc::Nlp<double> nlp;
  nlp.n = 2;
  nlp.p = 3;
  nlp.f = [](const VectorXd& x) { return -x(0) * x(1); };
  nlp.grad_f = [](const VectorXd& x) { return VectorXd(Eigen::Vector2d(-x(1), -x(0))); };
  nlp.g = [](const VectorXd& x) {
    return VectorXd(Eigen::Vector3d(x.squaredNorm() - 1, -x(0), -x(1)));
  };
  nlp.Dg = [](const VectorXd& x) {
    MatrixXd D(3, 2);
    D << 2 * x(0), 2 * x(1), -1, 0, 0, -1;
    return D;
  };
  if (with_hessian)
    nlp.hessian = [](const VectorXd&, const VectorXd& mu, const VectorXd&) {
      MatrixXd H(2, 2);
      H << 2 * mu(0), -1, -1, 2 * mu(0);
      return H;
    };
  return nlp;
}

/// PP 5: min (x1−2)² + (x2−3)² + (x3−4)² s.t. |x|² − 1 <= 0, 4x1 + x2 + 2x3 − 2 = 0 (AutoDiff).
dmpc::Nlp<double> pp5() {
  return dmpc::make_autodiff_nlp<double>(
      3,
      [](const auto& x) -> scalar_of<decltype(x)> {
        return (x(0) - 2.0) * (x(0) - 2.0) + (x(1) - 3.0) * (x(1) - 3.0) +
               (x(2) - 4.0) * (x(2) - 4.0);
      },
      1,
      [](const auto& x) {
        using T = typename std::decay_t<decltype(x)>::Scalar;
        Eigen::Matrix<T, 1, 1> g;
        g(0) = x(0) * x(0) + x(1) * x(1) + x(2) * x(2) - 1.0;
        return g;
      },
      1,
      [](const auto& x) {
        using T = typename std::decay_t<decltype(x)>::Scalar;
        Eigen::Matrix<T, 1, 1> h;
        h(0) = 4.0 * x(0) + x(1) + 2.0 * x(2) - 2.0;
        return h;
      });
}

}  // namespace

TEST(FirstOrderLagrangian, Spp6MatchesIndependentReimplementationStepForStep) {
  // SPP 6's MATLAB loop, line by line (with the correct 2 μ1 x2 in the gradient's second row).
  std::vector<Eigen::Vector2d> xs;
  std::vector<Eigen::Vector3d> mus;
  {
    Eigen::Vector2d x(1.0, 1.0);
    Eigen::Vector3d mu(0, 0, 0);
    const double alpha = 0.01, beta = 0.01;
    for (int i = 1; i <= 200; ++i) {
      const Eigen::Vector2d nablaf(-x(1), -x(0));
      Eigen::Matrix<double, 2, 3> nablag;
      nablag << 2 * x(0), -1, 0, 2 * x(1), 0, -1;
      const Eigen::Vector2d next_x = x - alpha * (nablaf + nablag * mu);
      const Eigen::Vector3d g(x.dot(x) - 1, -x(0), -x(1));
      mu = (mu + beta * g).cwiseMax(0.0);
      const bool stop = ((next_x - x).cwiseAbs().array() < 1.0e-5).all();
      x = next_x;
      xs.push_back(x);
      mus.push_back(mu);
      if (stop) break;
    }
  }
  ASSERT_EQ(xs.size(), 200u);  // the step test never fires within 200 iterations here
  dmpc::FirstOrderLagrangianSettings<double> settings;  // α = β = 0.01, 200 iterations
  int calls = 0;
  double worst = 0;
  settings.observer = [&](int i, const VectorXd& x, const VectorXd& mu, const VectorXd& lambda) {
    ASSERT_EQ(i, calls + 1);
    ASSERT_EQ(lambda.size(), 0);
    worst = std::max(worst, (x - xs[calls]).cwiseAbs().maxCoeff());
    worst = std::max(worst, (mu - mus[calls]).cwiseAbs().maxCoeff());
    ++calls;
  };
  const auto res = dmpc::first_order_lagrangian(pp4(false), Eigen::Vector2d(1, 1), settings);
  EXPECT_EQ(calls, 200);
  EXPECT_EQ(res.iterations, 200);
  EXPECT_EQ(res.status, dmpc::LagrangianStatus::max_iterations);
  EXPECT_LT(worst, 1e-15);
  EXPECT_LT((res.x - xs.back()).norm(), 1e-15);
  // KKT residuals reported for the final iterate, recomputed here from (30).
  const VectorXd& x = res.x;
  const VectorXd& mu = res.mu;
  const Eigen::Vector2d grad_l(-x(1) + 2 * mu(0) * x(0) - mu(1), -x(0) + 2 * mu(0) * x(1) - mu(2));
  EXPECT_NEAR(res.kkt.stationarity, grad_l.cwiseAbs().maxCoeff(), 1e-15);
  const Eigen::Vector3d g(x.squaredNorm() - 1, -x(0), -x(1));
  EXPECT_NEAR(res.kkt.primal_infeasibility, std::max(0.0, g.maxCoeff()), 1e-15);
  EXPECT_NEAR(res.kkt.complementarity, mu.cwiseProduct(g).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(FirstOrderLagrangian, Spp6StepTestFiresWhereTheMatlabLoopBreaks) {
  // The seed's loop with a larger budget: its `abs(next_x - x) < 1e-5` break fires at some
  // iteration i_stop; ours must stop at the same iteration with the same iterate.
  int i_stop = -1;
  Eigen::Vector2d x_stop = Eigen::Vector2d::Zero(), x(1.0, 1.0);
  Eigen::Vector3d mu_stop = Eigen::Vector3d::Zero(), mu(0, 0, 0);
  for (int i = 1; i <= 5000; ++i) {
    Eigen::Matrix<double, 2, 3> nablag;
    nablag << 2 * x(0), -1, 0, 2 * x(1), 0, -1;
    const Eigen::Vector2d next_x = x - 0.01 * (Eigen::Vector2d(-x(1), -x(0)) + nablag * mu);
    mu = (mu + 0.01 * Eigen::Vector3d(x.dot(x) - 1, -x(0), -x(1))).cwiseMax(0.0);
    if (((next_x - x).cwiseAbs().array() < 1.0e-5).all()) {
      i_stop = i;
      x_stop = next_x;  // we return the newest iterate (MATLAB keeps the previous one)
      mu_stop = mu;
      break;
    }
    x = next_x;
  }
  ASSERT_GT(i_stop, 0);
  dmpc::FirstOrderLagrangianSettings<double> settings;
  settings.max_iterations = 5000;
  const auto res = dmpc::first_order_lagrangian(pp4(false), Eigen::Vector2d(1, 1), settings);
  EXPECT_EQ(res.status, dmpc::LagrangianStatus::step_tolerance);
  EXPECT_EQ(res.iterations, i_stop);
  EXPECT_LT((res.x - x_stop).norm(), 1e-14);
  EXPECT_LT((res.mu - mu_stop).norm(), 1e-14);
  // PP 4's Lagrangian is not convex in x: the small step only marks a turning point of the
  // primal-dual oscillation, far from the KKT point (1/√2, 1/√2) — the residuals show it.
  EXPECT_GT(res.kkt.max(), 1e-2);
}

TEST(FirstOrderLagrangian, ConvergesOnStronglyConvexProblemsWithInequalityAndEquality) {
  // min (x1−2)² + (x2−1)² s.t. x1 + x2 − 1 <= 0: x = (1, 0), μ = 2 (by hand: 2(x−c) + μ 1 = 0).
  dmpc::Nlp<double> ineq;
  ineq.n = 2;
  ineq.p = 1;
  ineq.grad_f = [](const VectorXd& x) { return VectorXd(2 * (x - Eigen::Vector2d(2, 1))); };
  ineq.g = [](const VectorXd& x) { return VectorXd::Constant(1, x(0) + x(1) - 1); };
  ineq.Dg = [](const VectorXd&) { return MatrixXd::Ones(1, 2); };
  dmpc::FirstOrderLagrangianSettings<double> settings;
  settings.alpha = settings.beta = 0.1;
  settings.stop_on_small_step = false;
  settings.max_iterations = 3000;
  const auto r1 = dmpc::first_order_lagrangian(ineq, Eigen::Vector2d(0, 0), settings);
  EXPECT_EQ(r1.status, dmpc::LagrangianStatus::max_iterations);
  EXPECT_LT((r1.x - Eigen::Vector2d(1, 0)).norm(), 1e-9);
  EXPECT_NEAR(r1.mu(0), 2.0, 1e-9);
  EXPECT_LT(r1.kkt.max(), 1e-9);
  // min x1² + x2² s.t. x1 + x2 − 1 = 0: x = (½, ½), λ = −1; update λ ← λ + β h(x).
  dmpc::Nlp<double> eq;
  eq.n = 2;
  eq.q = 1;
  eq.grad_f = [](const VectorXd& x) { return VectorXd(2 * x); };
  eq.h = [](const VectorXd& x) { return VectorXd::Constant(1, x(0) + x(1) - 1); };
  eq.Dh = [](const VectorXd&) { return MatrixXd::Ones(1, 2); };
  const auto r2 = dmpc::first_order_lagrangian(eq, Eigen::Vector2d(1, -2), settings);
  EXPECT_LT((r2.x - Eigen::Vector2d(0.5, 0.5)).norm(), 1e-9);
  EXPECT_NEAR(r2.lambda(0), -1.0, 1e-9);
  // Too-large steps diverge and are reported, not thrown.
  settings.alpha = settings.beta = 50;
  EXPECT_EQ(dmpc::first_order_lagrangian(pp4(false), Eigen::Vector2d(1, 1), settings).status,
            dmpc::LagrangianStatus::non_finite);
  EXPECT_NE(dmpc_test::thrown_message([&] {
              dmpc::first_order_lagrangian(pp4(false), Eigen::Vector3d(1, 1, 1));
            }).find("first_order_lagrangian: x0: wrong size"),
            std::string::npos);
}

TEST(Sqp, Pp4FromSpp8StartAndFromOnesWithBfgsAndExactHessian) {
  const double r = 1 / std::sqrt(2.0);
  for (bool exact : {false, true}) {
    for (const Eigen::Vector2d& x0 : {Eigen::Vector2d(0.1, 0.2), Eigen::Vector2d(1, 1)}) {
      dmpc::SqpSolver<double> sqp(pp4(exact));
      ASSERT_EQ(sqp.solve(x0), dmpc::NlpStatus::optimal)
          << "exact " << exact << " x0 " << x0.transpose() << ": " << dmpc::to_string(sqp.status());
      const VectorXd& x = sqp.solution();
      const VectorXd& mu = sqp.multipliers();
      EXPECT_NEAR(x(0), r, 1e-6);
      EXPECT_NEAR(x(1), r, 1e-6);
      EXPECT_NEAR(mu(0), 0.5, 1e-6);
      EXPECT_NEAR(mu(1), 0.0, 1e-6);
      EXPECT_NEAR(mu(2), 0.0, 1e-6);
      EXPECT_NEAR(sqp.objective(), -0.5, 1e-6);
      EXPECT_NEAR(-x(0) * x(1), -0.5, 1e-6);
      EXPECT_LE(sqp.kkt().max(), 1e-9);
      EXPECT_LT(sqp.iterations(), 60);
    }
  }
}

TEST(Sqp, Pp5SatisfiesKktConditions33AndMatchesClosedForm) {
  dmpc::SqpSolver<double> sqp(pp5());
  ASSERT_EQ(sqp.solve(Eigen::Vector3d(0, 0, 0)), dmpc::NlpStatus::optimal)
      << dmpc::to_string(sqp.status());
  const VectorXd& x = sqp.solution();
  const double mu = sqp.multipliers()(0), lambda = sqp.eq_multipliers()(0);
  // (33), written out by hand.
  const Eigen::Vector3d stat = Eigen::Vector3d(2 * x(0) - 4, 2 * x(1) - 6, 2 * x(2) - 8) +
                               mu * Eigen::Vector3d(2 * x(0), 2 * x(1), 2 * x(2)) +
                               lambda * Eigen::Vector3d(4, 1, 2);
  EXPECT_LT(stat.cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT(std::abs(mu * (x.squaredNorm() - 1)), 1e-8);
  EXPECT_GE(mu, -1e-8);
  EXPECT_LE(x.squaredNorm(), 1 + 1e-8);
  EXPECT_LT(std::abs(4 * x(0) + x(1) + 2 * x(2) - 2), 1e-8);
  // Closed form: the plane cuts the unit ball in a disk with centre o = (2/21)(4,1,2) and radius
  // sqrt(1 − 4/21); the answer is the point of that disk nearest to (2,3,4).
  const Eigen::Vector3d a(4, 1, 2), c(2, 3, 4);
  const Eigen::Vector3d o = (2.0 / 21) * a;
  const Eigen::Vector3d proj = c - ((a.dot(c) - 2) / 21) * a;
  const double rho = std::sqrt(1 - o.squaredNorm());
  ASSERT_GT((proj - o).norm(), rho);  // the ball constraint is active
  const Eigen::Vector3d x_star = o + rho * (proj - o).normalized();
  EXPECT_LT((x - x_star).norm(), 1e-8);
  EXPECT_GT(mu, 0.1);  // active and strictly complementary
}

TEST(Sqp, InfeasibleProblemsAreReportedInfeasible) {
  // x² + 1 <= 0 has no solution.
  auto f1 = [](const auto& x) -> scalar_of<decltype(x)> { return x(0) * x(0); };
  auto g1 = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 1, 1> g;
    g(0) = x(0) * x(0) + 1.0;
    return g;
  };
  dmpc::SqpSolver<double> s1(dmpc::make_autodiff_nlp<double>(1, f1, 1, g1));
  EXPECT_EQ(s1.solve(Eigen::Matrix<double, 1, 1>(2.0)), dmpc::NlpStatus::infeasible)
      << dmpc::to_string(s1.status());
  EXPECT_GE(s1.constraint_violation(), 1.0 - 1e-9);  // min of x² + 1 is 1, at x = 0
  EXPECT_NEAR(s1.solution()(0), 0.0, 1e-4);
  // x1 + x2 = 3 and x1² + x2² <= 1 are incompatible (the line is 3/√2 > 1 from the origin).
  auto f2 = [](const auto& x) -> scalar_of<decltype(x)> { return -x(0) * x(1); };
  auto g2 = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 1, 1> g;
    g(0) = x(0) * x(0) + x(1) * x(1) - 1.0;
    return g;
  };
  auto h2 = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 1, 1> h;
    h(0) = x(0) + x(1) - 3.0;
    return h;
  };
  for (const Eigen::Vector2d& x0 : {Eigen::Vector2d(0, 0), Eigen::Vector2d(2, -1)}) {
    dmpc::SqpSolver<double> s2(dmpc::make_autodiff_nlp<double>(2, f2, 1, g2, 1, h2));
    EXPECT_EQ(s2.solve(x0), dmpc::NlpStatus::infeasible)
        << x0.transpose() << ": " << dmpc::to_string(s2.status());
    // The ℓ1 violation |x1 + x2 − 3| + max(0, |x|² − 1) is least, 3 − √2, at x1 = x2 = 1/√2.
    EXPECT_NEAR(s2.constraint_violation(), 3 - std::sqrt(2.0), 1e-4) << x0.transpose();
  }
}

TEST(Sqp, UnconstrainedRosenbrockAndAutoDiffDerivativesAgreeWithHandDerivatives) {
  auto rosen = [](const auto& x) -> scalar_of<decltype(x)> {
    return 100.0 * (x(1) - x(0) * x(0)) * (x(1) - x(0) * x(0)) + (1.0 - x(0)) * (1.0 - x(0));
  };
  dmpc::SqpSolver<double> sqp(dmpc::make_autodiff_nlp<double>(2, rosen));
  ASSERT_EQ(sqp.solve(Eigen::Vector2d(-1.2, 1.0)), dmpc::NlpStatus::optimal)
      << dmpc::to_string(sqp.status());
  EXPECT_LT((sqp.solution() - Eigen::Vector2d(1, 1)).norm(), 1e-6);
  // make_autodiff_nlp vs the hand-written PP 4 derivatives.
  auto f = [](const auto& x) -> scalar_of<decltype(x)> { return -x(0) * x(1); };
  auto g = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 3, 1> v;
    v << x(0) * x(0) + x(1) * x(1) - 1.0, -x(0), -x(1);
    return v;
  };
  const auto ad = dmpc::make_autodiff_nlp<double>(2, f, 3, g);
  const auto hand = pp4(false);
  const VectorXd x = Eigen::Vector2d(0.3, -0.8);
  EXPECT_EQ(ad.f(x), hand.f(x));
  EXPECT_LT((ad.grad_f(x) - hand.grad_f(x)).norm(), 1e-15);
  EXPECT_LT((ad.g(x) - hand.g(x)).norm(), 1e-15);
  EXPECT_LT((ad.Dg(x) - hand.Dg(x)).norm(), 1e-15);
}

TEST(Sqp, RejectsMalformedProblemsAndReportsBadStartWithoutThrowing) {
  dmpc::Nlp<double> bad = pp4(false);
  bad.Dg = nullptr;
  EXPECT_NE(dmpc_test::thrown_message([&] {
              dmpc::SqpSolver<double> s(bad);
            }).find("dmpc: SqpSolver: nlp.g / nlp.Dg: empty callable but nlp.p = 3"),
            std::string::npos);
  dmpc::SqpSolver<double> sqp(pp4(false));
  EXPECT_EQ(sqp.status(), dmpc::NlpStatus::not_run);
  EXPECT_EQ(sqp.solve(Eigen::Vector3d(1, 1, 1)), dmpc::NlpStatus::invalid_input);
  EXPECT_EQ(sqp.solve(Eigen::Vector2d(NAN, 1)), dmpc::NlpStatus::invalid_input);
  dmpc::Nlp<double> wrong = pp4(false);
  wrong.g = [](const VectorXd& x) { return VectorXd(x); };  // 2 entries instead of 3
  dmpc::SqpSolver<double> sw(wrong);
  EXPECT_EQ(sw.solve(Eigen::Vector2d(0.5, 0.5)), dmpc::NlpStatus::invalid_input);
}

TEST(Sqp, FloatInstantiates) {
  auto f = [](const auto& x) -> scalar_of<decltype(x)> {
    return (x(0) - 1.0f) * (x(0) - 1.0f) + x(1) * x(1);
  };
  auto g = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 1, 1> v;
    v(0) = x(0) + x(1) - 0.5f;
    return v;
  };
  dmpc::SqpSolver<float> sqp(dmpc::make_autodiff_nlp<float>(2, f, 1, g));
  ASSERT_EQ(sqp.solve(Eigen::Vector2f(0, 0)), dmpc::NlpStatus::optimal)
      << dmpc::to_string(sqp.status());
  // min (x1−1)² + x2² s.t. x1 + x2 <= ½: x = (¾, −¼), μ = ½.
  EXPECT_NEAR(sqp.solution()(0), 0.75f, 1e-3f);
  EXPECT_NEAR(sqp.solution()(1), -0.25f, 1e-3f);
  EXPECT_NEAR(sqp.multipliers()(0), 0.5f, 1e-3f);
}
