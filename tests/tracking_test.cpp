// TrackingMpc: offset-free tracking with model mismatch and disturbances, operating points,
// the target calculation, measured disturbances, soft limits, terminal cost, bad input.
// Dynamic sizes only (the class is dynamic-size): one instantiation keeps this TU cheap.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include <Eigen/QR>
#include <Eigen/SVD>
#include <dmpc/tracking_mpc.hpp>

#include "test_helpers.hpp"

namespace {

using dmpc_test::what_of;

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using Tracking = dmpc::TrackingMpc<double>;
using Design = dmpc::TrackingDesign<double>;

double spectral_radius(const MatrixXd& A) {
  return Eigen::EigenSolver<MatrixXd>(A).eigenvalues().cwiseAbs().maxCoeff();
}

// x⁺ = Φx + Γ(u + d_in), y = Cx + d_out: the "true" plant of a closed-loop test.
struct Plant {
  MatrixXd Phi, Gamma, C;
  VectorXd x, d_in, d_out;
  VectorXd y() const { return C * x + d_out; }
  void step(const VectorXd& u) { x = Phi * x + Gamma * (u + d_in); }
  MatrixXd dc_gain() const {
    const Index n = Phi.rows();
    return C * (MatrixXd::Identity(n, n) - Phi).lu().solve(Gamma);
  }
};

// Point 4 of the design: random stable plants (n ≤ 6, m ≤ 3, p ≤ m), every plant matrix
// perturbed by up to ±20 %, constant unmeasured input and output disturbances. With the default
// disturbance model and Kalman filter the loop reaches y = r to 1e-8 when the target is
// reachable within the input limits, and the applied input never leaves the hard limits.
TEST(TrackingMpc, OffsetFreeOnRandomMismatchedPlantsWithDisturbances) {
  std::mt19937 gen(20261216);
  std::uniform_int_distribution<int> dn(1, 6), dm(1, 3);
  std::uniform_real_distribution<double> pert(-0.2, 0.2), unit(-1.0, 1.0);
  int converged = 0, trials = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const Index n = dn(gen), m = dm(gen);
    const Index p = std::uniform_int_distribution<int>(1, int(m))(gen);
    const MatrixXd Phi = dmpc_test::random_dynamics(n, 0.85);
    const MatrixXd Gamma = dmpc_test::random_matrix(n, m);
    const MatrixXd C = dmpc_test::random_matrix(p, n);
    Plant plant;
    auto perturb = [&](const MatrixXd& A) {
      MatrixXd B = A;
      for (Index i = 0; i < B.size(); ++i) B(i) *= 1.0 + pert(gen);
      return B;
    };
    plant.Phi = perturb(Phi);
    if (spectral_radius(plant.Phi) > 0.95) continue;  // keep the true plant stable
    plant.Gamma = perturb(Gamma);
    plant.C = perturb(C);
    const MatrixXd G = plant.dc_gain();
    if (Eigen::JacobiSVD<MatrixXd>(G).singularValues().minCoeff() < 0.2) continue;  // near-singular
    // Integral action needs the model's steady-state gain to point the right way: every
    // eigenvalue of G_plant G_model^+ in the right half-plane (with margin). A ±20 % perturbation
    // of each entry of a random 6-state model can flip a small dc gain; no controller that trusts
    // the model's sign is offset-free then, so such draws are not the property under test.
    const Plant model_as_plant{Phi, Gamma, C, {}, {}, {}};
    const MatrixXd Gm = model_as_plant.dc_gain();
    const MatrixXd ratio = G * Gm.completeOrthogonalDecomposition().pseudoInverse();
    if (Eigen::EigenSolver<MatrixXd>(ratio).eigenvalues().real().minCoeff() < 0.3) continue;
    ++trials;
    plant.x = VectorXd::Zero(n);
    plant.d_in = 0.1 * VectorXd::NullaryExpr(m, [&] { return unit(gen); });
    plant.d_out = 0.2 * VectorXd::NullaryExpr(p, [&] { return unit(gen); });
    // A target input well inside the limits ±2, and the reference it reaches on the true plant.
    const VectorXd u_star = 0.5 * VectorXd::NullaryExpr(m, [&] { return unit(gen); });
    const VectorXd r = G * (u_star + plant.d_in) + plant.d_out;

    Design d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 20, 4);
    d.weights(MatrixXd::Identity(p, p), MatrixXd::Zero(m, m), MatrixXd::Identity(m, m));
    d.input_limits(-2.0, 2.0);
    Tracking mpc(d);
    double worst = 0;
    for (int k = 0; k < 1500; ++k) {
      const VectorXd y = plant.y();
      mpc.step(y, r);
      const VectorXd& u = mpc.input();
      worst = std::max(worst, u.cwiseAbs().maxCoeff());
      ASSERT_LE(u.cwiseAbs().maxCoeff(), 2.0) << "trial " << trial << " step " << k;
      plant.step(u);
    }
    const double err = (plant.y() - r).cwiseAbs().maxCoeff();
    EXPECT_LT(err, 1e-8) << "trial " << trial << " n=" << n << " m=" << m << " p=" << p
                         << " status " << dmpc::to_string(mpc.status()) << " target "
                         << dmpc::to_string(mpc.target_status());
    if (err < 1e-8) ++converged;
  }
  EXPECT_GE(trials, 12);
  EXPECT_EQ(converged, trials);
}

// The textbook input-form Controller settles short of the target on x⁺ = 0.9x + 0.1u (the
// issue's 14 % offset); TrackingMpc on the same model reaches it.
TEST(TrackingMpc, NoOffsetWhereTheInputFormControllerHasOne) {
  const MatrixXd Phi = MatrixXd::Constant(1, 1, 0.9), Gamma = MatrixXd::Constant(1, 1, 0.1),
                 C = MatrixXd::Identity(1, 1);
  Design d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 10, 3);
  Tracking mpc(d);
  double x = 0;
  const VectorXd r = VectorXd::Constant(1, 1.0);
  for (int k = 0; k < 300; ++k) {
    mpc.step(VectorXd::Constant(1, x), r);
    x = 0.9 * x + 0.1 * mpc.input()(0);
  }
  EXPECT_NEAR(x, 1.0, 1e-9);
  EXPECT_NEAR(mpc.target_input()(0), 1.0, 1e-9);  // u_s = (1 − 0.9)/0.1 · r
}

// A model linearised about (x_op, u_op, y_op): the controller on physical values applies
// exactly u_op + the deviation controller's input (an independent run in deviation variables).
TEST(TrackingMpc, OperatingPointIsAChangeOfVariables) {
  const MatrixXd Phi = (MatrixXd(2, 2) << 0.9, 0.2, 0.0, 0.7).finished();
  const MatrixXd Gamma = (MatrixXd(2, 1) << 0.0, 0.5).finished();
  const MatrixXd C = (MatrixXd(1, 2) << 1.0, 0.0).finished();
  const VectorXd x_op = (VectorXd(2) << 3.0, -1.0).finished();
  const VectorXd u_op = VectorXd::Constant(1, 2.0), y_op = VectorXd::Constant(1, 5.0);
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  Design dev(model, 15, 3), phys(model, 15, 3);
  dev.input_limits(-0.4, 0.6);    // physical limits 1.6 ≤ u ≤ 2.6 in deviations
  dev.output_limits(-10.0, 0.3);  // y ≤ 5.3 in deviations
  phys.operating_point(x_op, u_op, y_op);
  phys.input_limits(1.6, 2.6);
  phys.output_limits(-5.0, 5.3);
  Tracking a(dev), b(phys);
  VectorXd x = VectorXd::Zero(2);  // deviation state of the true plant (= the model)
  for (int k = 0; k < 120; ++k) {
    const VectorXd y = C * x;
    const VectorXd r = VectorXd::Constant(1, k < 60 ? 0.5 : -0.2);
    a.step(y, r);
    b.step(y + y_op, r + y_op);
    ASSERT_EQ(a.status(), dmpc::QpStatus::optimal);
    ASSERT_EQ(b.status(), dmpc::QpStatus::optimal);
    EXPECT_NEAR(b.input()(0), a.input()(0) + u_op(0), 1e-7) << "step " << k;
    x = Phi * x + Gamma * a.input();
  }
  EXPECT_NEAR((C * x)(0), -0.2, 1e-6);
}

// Unreachable reference: the target is the closest steady state within the input limits.
TEST(TrackingMpc, UnreachableReferenceTracksTheClosestSteadyState) {
  const MatrixXd Phi = MatrixXd::Constant(1, 1, 0.8), Gamma = MatrixXd::Constant(1, 1, 0.4),
                 C = MatrixXd::Identity(1, 1);  // dc gain 2
  Design d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 12, 3);
  d.input_limits(-1.0, 0.5);
  Tracking mpc(d);
  double x = 0;
  for (int k = 0; k < 200; ++k) {
    mpc.step(VectorXd::Constant(1, x), VectorXd::Constant(1, 3.0));  // needs u = 1.5
    x = 0.8 * x + 0.4 * mpc.input()(0);
  }
  EXPECT_EQ(mpc.target_status(), dmpc::TargetStatus::unreachable);
  EXPECT_NEAR(mpc.target_input()(0), 0.5, 1e-7);
  EXPECT_NEAR(mpc.target_output()(0), 1.0, 1e-6);  // 2 · 0.5
  EXPECT_NEAR(x, 1.0, 1e-6);
  EXPECT_LE(mpc.input()(0), 0.5);
}

// Two inputs, one output: the steady input is not unique; the target picks the one closest to
// u_op in R_u and stays within the limits when the least-norm one would not.
TEST(TrackingMpc, NonSquareTargetRespectsInputLimits) {
  const MatrixXd Phi = MatrixXd::Constant(1, 1, 0.5);
  const MatrixXd Gamma = (MatrixXd(1, 2) << 0.5, 0.25).finished();  // dc gains 1 and 0.5
  const MatrixXd C = MatrixXd::Identity(1, 1);
  Design d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 10, 2);
  d.weights(MatrixXd::Identity(1, 1), MatrixXd::Identity(2, 2), 0.1 * MatrixXd::Identity(2, 2));
  d.input_limits((VectorXd(2) << -1, -1).finished(), (VectorXd(2) << 0.2, 5).finished());
  Tracking mpc(d);
  double x = 0;
  for (int k = 0; k < 200; ++k) {
    mpc.step(VectorXd::Constant(1, x), VectorXd::Constant(1, 1.0));
    x = 0.5 * x + (Gamma * mpc.input())(0);
  }
  EXPECT_EQ(mpc.target_status(), dmpc::TargetStatus::reachable);
  // Least norm would be u = (0.8, 0.4); u1 ≤ 0.2 forces u = (0.2, 1.6).
  EXPECT_NEAR(mpc.target_input()(0), 0.2, 1e-6);
  EXPECT_NEAR(mpc.target_input()(1), 1.6, 1e-6);
  EXPECT_NEAR(x, 1.0, 1e-8);
}

// A stable two-state plant with a measured disturbance entering through B_v (x⁺ = Φx + Γu + B_v v).
struct DisturbedPlant {
  MatrixXd Phi = (MatrixXd(2, 2) << 0.8, 0.1, 0.0, 0.9).finished();
  MatrixXd Gamma = (MatrixXd(2, 1) << 0.0, 0.3).finished();
  MatrixXd C = (MatrixXd(1, 2) << 1.0, 0.0).finished();
  MatrixXd Bv = (MatrixXd(2, 1) << 0.3, 0.0).finished();
  // The design of the fused-step tests: Np = 8, Nu = 3, −0.3 ≤ u ≤ 0.5.
  Design design() const {
    Design d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 8, 3);
    d.weights(MatrixXd::Identity(1, 1), 0.1 * MatrixXd::Identity(1, 1),
              0.05 * MatrixXd::Identity(1, 1));
    d.input_limits(-0.3, 0.5);
    return d;
  }
  // The steady-state gain C (I − Φ)⁻¹ Γ.
  VectorXd dc_gain() const { return C * (MatrixXd::Identity(2, 2) - Phi).lu().solve(Gamma); }
};

// A measured disturbance is rejected by feedforward (smaller peak than with feedback only),
// and with preview the controller acts before the disturbance arrives.
TEST(TrackingMpc, MeasuredDisturbanceFeedforwardAndPreview) {
  const DisturbedPlant pl;
  const MatrixXd &Phi = pl.Phi, &Gamma = pl.Gamma, &C = pl.C, &Bv = pl.Bv;
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  const Index Np = 12;
  auto run = [&](int mode) {  // 0: unmeasured, 1: measured, 2: measured with preview
    Design d(model, Np, 4);
    d.weights(MatrixXd::Identity(1, 1), MatrixXd::Zero(1, 1), 0.05 * MatrixXd::Identity(1, 1));
    if (mode >= 1) d.measured_disturbances(Bv, mode == 2);
    Tracking mpc(d);
    VectorXd x = VectorXd::Zero(2);
    double peak = 0, first_move = -1;
    const VectorXd r = VectorXd::Zero(1);
    auto v_at = [](int k) { return k >= 30 ? 1.0 : 0.0; };
    for (int k = 0; k < 300; ++k) {
      const VectorXd y = C * x;
      if (mode == 0) {
        mpc.step(y, r);
      } else if (mode == 1) {
        mpc.step(y, r, VectorXd::Constant(1, v_at(k)));
      } else {
        VectorXd prev(Np);
        for (Index j = 0; j < Np; ++j) prev(j) = v_at(int(k + j));
        mpc.step(y, r, prev);
      }
      if (first_move < 0 && std::abs(mpc.input()(0)) > 1e-9) first_move = k;
      peak = std::max(peak, std::abs(y(0)));
      x = Phi * x + Gamma * mpc.input() + Bv * v_at(k);
    }
    EXPECT_NEAR((C * x)(0), 0.0, 1e-7) << "mode " << mode;
    return std::make_pair(peak, first_move);
  };
  const auto fb = run(0), ff = run(1), pv = run(2);
  EXPECT_LT(ff.first, 0.8 * fb.first);
  EXPECT_LE(pv.first, ff.first);
  EXPECT_GE(ff.second, 30);  // acts once v is measured
  EXPECT_LT(pv.second, 30);  // acts before it arrives
}

// The inner QP is inspectable: a copy of the inner Controller, stepped with
// (prediction_state(), cost_reference()), poses and solves the same QP at every step — with
// measured disturbances and a reference preview, input limits active — and z's blocks are the
// estimates, the previous input and the constant 1, the reference blocks [r_j; u_s; 0].
TEST(TrackingMpc, InnerQpIsReproducibleFromPredictionStateAndCostReference) {
  const DisturbedPlant pl;
  const MatrixXd &Phi = pl.Phi, &Gamma = pl.Gamma, &C = pl.C, &Bv = pl.Bv;
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  const Index Np = 8, n = 2, m = 1, p = 1;
  for (const bool preview : {false, true}) {
    Design d(model, Np, 3);
    d.weights(MatrixXd::Identity(1, 1), 0.1 * MatrixXd::Identity(1, 1),
              0.05 * MatrixXd::Identity(1, 1));
    d.measured_disturbances(Bv, false);
    d.input_limits(-0.4, 0.4);
    Tracking mpc(d);
    auto inner = mpc.controller();  // before the first step
    const Index nd = mpc.disturbance_states(), q = p + 2 * m;
    VectorXd x = VectorXd::Zero(n);
    int limited = 0;
    for (int k = 0; k < 60; ++k) {
      const VectorXd y = C * x + VectorXd::Constant(1, 0.2);  // an unmodelled output offset
      const double v = k >= 20 ? 0.5 : 0.0;
      VectorXd r(preview ? Np * p : p);
      for (Index j = 0; j < r.size(); ++j) r(j) = (k + j) >= 10 ? 1.0 : 0.0;
      const VectorXd u_prev = mpc.controller().previous_input();
      ASSERT_EQ(mpc.step(y, r, VectorXd::Constant(1, v)), dmpc::QpStatus::optimal) << k;
      const VectorXd& z = mpc.prediction_state();
      const VectorXd ref = mpc.cost_reference();
      ASSERT_EQ(z.size(), mpc.prediction_model().states());
      ASSERT_EQ(ref.size(), preview ? Np * q : q);
      EXPECT_EQ(z.head(n), mpc.state_estimate()) << k;
      EXPECT_EQ(z.segment(n, nd), mpc.disturbance_estimate()) << k;
      EXPECT_EQ(z(n + nd), v) << k;  // w = v[k], held over the horizon
      EXPECT_EQ(z.segment(n + nd + 1, m), u_prev) << k;
      EXPECT_EQ(z(z.size() - 1), 1.0);
      for (Index j = 0; j < ref.size() / q; ++j) {
        EXPECT_EQ(ref(j * q), r(preview ? j : 0)) << k << " " << j;
        EXPECT_EQ(ref.segment(j * q + p, m), mpc.target_input()) << k;
        EXPECT_EQ(ref(j * q + p + m), 0.0);
      }
      ASSERT_EQ(inner.step(z, ref), dmpc::QpStatus::optimal) << k;
      // Bitwise with a preview (the same products); to rounding for a constant r, whose steps
      // at an exact target form f by the fused product (TrackingMpc::fused_maps).
      const double tol = preview ? 0.0 : 1e-12;
      EXPECT_LE((inner.sequence() - mpc.controller().sequence()).cwiseAbs().maxCoeff(),
                tol * (1 + mpc.controller().sequence().cwiseAbs().maxCoeff()))
          << "preview " << preview << ", k " << k;
      EXPECT_LE((inner.input() - mpc.input()).cwiseAbs().maxCoeff(), tol) << k;
      limited += std::abs(std::abs(mpc.input()(0)) - 0.4) < 1e-12;
      x = Phi * x + Gamma * mpc.input() + Bv * v;
    }
    EXPECT_GT(limited, 0) << "the input limit was never active";
  }
}

// The fused step (a constant r whose exact target lies within the input limits: f = G_z z + G_r r
// from precomputed maps, the target formed when read) poses the inner QP of its own target. At
// every step a copy of the inner Controller taken before it, stepped with (prediction_state(),
// cost_reference()) — the unfused F_x z + F_r (r; u_s; 0; x_s) — gives the same input and plan
// to rounding, and y_s = r while the target is reachable. The designs cover the default output
// disturbance, an input disturbance, measured disturbances with a preview, a terminal cost (x_s
// in the reference), an operating point and update_weights(); r alternates between reachable and
// unreachable values (−0.3 ≤ u ≤ 0.5 binds), so fused and unfused steps follow each other.
TEST(TrackingMpc, FusedStepPosesTheInnerQpOfItsTarget) {
  const DisturbedPlant pl;
  const MatrixXd &Phi = pl.Phi, &Gamma = pl.Gamma, &C = pl.C, &Bv = pl.Bv;
  const VectorXd dc = pl.dc_gain();
  for (int variant = 0; variant < 6; ++variant) {
    Design d = pl.design();
    if (variant == 1) d.disturbance_model(dmpc::DisturbanceModel::input);
    if (variant == 2) d.measured_disturbances(Bv, true);
    if (variant == 3) {
      d.state_measured().disturbance_model(dmpc::DisturbanceModel::none);
      d.terminal_cost(true);
    }
    if (variant == 4)
      d.operating_point((VectorXd(2) << 0.2, -0.1).finished(), VectorXd::Constant(1, 0.1),
                        VectorXd::Constant(1, 0.3));
    Tracking mpc(d);
    if (variant == 5) {
      ASSERT_TRUE(mpc.update_weights(2.0 * MatrixXd::Identity(1, 1),
                                     0.05 * MatrixXd::Identity(1, 1),
                                     0.2 * MatrixXd::Identity(1, 1)));
    }
    VectorXd x = VectorXd::Zero(2);
    int reachable = 0, unreachable = 0;
    for (int k = 0; k < 90; ++k) {
      // Levels of the steady-state input u = r / dc: 0.3 and −0.2 lie within −0.3 ≤ u ≤ 0.5
      // (up to the disturbances' share), 1.5 does not.
      const double level = (k / 15) % 3 == 0 ? 0.3 : (k / 15) % 3 == 1 ? 1.5 : -0.2;
      const VectorXd r = VectorXd::Constant(1, level * dc(0) + (variant == 4 ? 0.3 : 0.0));
      const VectorXd v = VectorXd::Constant(1, k >= 40 ? 0.3 : 0.0);
      auto inner = mpc.controller();
      const VectorXd y = C * x + VectorXd::Constant(1, 0.05);  // an unmodelled output offset
      const dmpc::QpStatus st = variant == 3   ? mpc.step_state(x, r)
                                : variant == 2 ? mpc.step(y, r, v)
                                               : mpc.step(y, r);
      ASSERT_EQ(st, dmpc::QpStatus::optimal) << variant << " " << k;
      ASSERT_EQ(inner.step(mpc.prediction_state(), mpc.cost_reference()), st);
      const double scale = 1 + mpc.controller().sequence().cwiseAbs().maxCoeff();
      EXPECT_LE((inner.sequence() - mpc.controller().sequence()).cwiseAbs().maxCoeff(),
                1e-12 * scale)
          << variant << " " << k;
      EXPECT_LE((inner.input() - mpc.input()).cwiseAbs().maxCoeff(), 1e-12) << variant << " " << k;
      EXPECT_GE(mpc.input()(0), -0.3 - 1e-15);
      EXPECT_LE(mpc.input()(0), 0.5 + 1e-15);
      if (mpc.target_status() == dmpc::TargetStatus::reachable) {
        ++reachable;
        EXPECT_NEAR(mpc.target_output()(0), r(0), 1e-9) << variant << " " << k;
        EXPECT_LE(mpc.target_input()(0), 0.5 + 1e-12);
        EXPECT_GE(mpc.target_input()(0), -0.3 - 1e-12);
      } else {
        ++unreachable;
      }
      x = Phi * x + Gamma * mpc.input() + (variant == 2 ? (Bv * v).eval() : VectorXd::Zero(2));
    }
    EXPECT_GT(reachable, 30) << variant;
    EXPECT_GT(unreachable, 5) << variant;
  }
}

// The step runs its estimator's equations: a clone of estimator() taken at construction and
// driven by correct(y), predict([u; v]) with the same measurements and applied inputs holds the
// same x̂[k|k] (state_estimate(), disturbance_estimate()), innovation and x̂[k+1|k] (to rounding:
// a steady Kalman filter's or Luenberger estimator's correction is composed with the target
// and f, see TrackingMpc::gain_maps), on every path of a step: the exact target, a target at
// the limits, a previewed reference, a bad reference (the estimate is corrected, the fallback
// applied) and a bad measurement (open-loop prediction).
TEST(TrackingMpc, StepRunsItsEstimatorsEquations) {
  const DisturbedPlant pl;
  const MatrixXd &Phi = pl.Phi, &Gamma = pl.Gamma, &C = pl.C, &Bv = pl.Bv;
  const VectorXd dc = pl.dc_gain();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int variant = 0; variant < 8; ++variant) {
    Design d = pl.design();
    if (variant == 1) d.disturbance_model(dmpc::DisturbanceModel::input);
    if (variant == 2) d.measured_disturbances(Bv, true);
    if (variant == 3) d.state_measured();  // a steady Kalman filter on [x; d], x measured
    if (variant == 4)
      d.operating_point((VectorXd(2) << 0.2, -0.1).finished(), VectorXd::Constant(1, 0.1),
                        VectorXd::Constant(1, 0.3));
    if (variant == 5) d.luenberger(Eigen::Vector3d(0.5, 0.6, 0.7));
    if (variant == 6)  // with a cross covariance: D = L − Φ M ≠ 0 in the prediction
      d.kalman(0.01 * MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1),
               Eigen::Vector3d(0.002, -0.001, 0.003));
    if (variant == 7)  // not a gain estimator: the estimator's own calls
      d.time_varying_kalman(0.01 * MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1),
                            MatrixXd::Identity(3, 3));
    Tracking mpc(d);
    // A second controller whose estimate is read only every ninth step: between reads its
    // steps compose the deferred prediction with the next correction (gain_maps' G_q), which
    // must give the same estimates and inputs as the steps whose estimate is read.
    Tracking quiet(d);
    const auto est = mpc.estimator().clone();
    const Index ne = est->states();
    VectorXd x = VectorXd::Zero(2);
    for (int k = 0; k < 80; ++k) {
      const double level = (k / 10) % 3 == 0 ? 0.3 : (k / 10) % 3 == 1 ? 1.5 : -0.2;
      VectorXd r = VectorXd::Constant(1, level * dc(0) + (variant == 4 ? 0.3 : 0.0));
      if (k >= 60 && k < 64) r = VectorXd::LinSpaced(8, r(0), 2 * r(0));  // a preview
      if (k == 65) r(0) = nan;
      const VectorXd v = VectorXd::Constant(1, k >= 40 ? 0.3 : 0.0);
      VectorXd y = variant == 3 ? x : VectorXd(C * x + VectorXd::Constant(1, 0.05));
      if (k == 70) y(0) = nan;
      for (Tracking* t : {&mpc, &quiet}) {
        if (variant == 3)
          t->step_state(y, r);
        else if (variant == 2)
          t->step(y, r, v);
        else
          t->step(y, r);
      }
      const double su = 1 + mpc.input().cwiseAbs().maxCoeff();
      EXPECT_LE((quiet.input() - mpc.input()).cwiseAbs().maxCoeff(), 1e-12 * su)
          << variant << " " << k;
      EXPECT_LE((quiet.state_estimate() - mpc.state_estimate()).cwiseAbs().maxCoeff(),
                1e-12 * (1 + mpc.state_estimate().cwiseAbs().maxCoeff()))
          << variant << " " << k;
      // The clone: correct(y), then predict([u; v]) with the input the step applied.
      const bool corrected = est->correct(y) == dmpc::ObserverStatus::ok;
      EXPECT_EQ(corrected, k != 70) << variant << " " << k;
      const double sx = 1 + est->estimate().cwiseAbs().maxCoeff();
      if (corrected && k != 65) {  // (a rejected step used no estimate: state_estimate() is
                                   // the last step's, the estimator is corrected all the same)
        VectorXd xk(ne);
        xk << mpc.state_estimate(), mpc.disturbance_estimate();
        EXPECT_LE((xk - est->estimate()).cwiseAbs().maxCoeff(), 1e-12 * sx) << variant << " " << k;
      }
      if (corrected) {
        EXPECT_LE((mpc.estimator().innovation() - est->innovation()).cwiseAbs().maxCoeff(),
                  1e-12 * sx)
            << variant << " " << k;
      }
      VectorXd ue(est->inputs());
      ue.head(1) = mpc.input();
      if (variant == 2) ue.tail(1) = v;
      ASSERT_EQ(est->predict(ue), dmpc::ObserverStatus::ok);
      EXPECT_LE((mpc.estimator().estimate() - est->estimate()).cwiseAbs().maxCoeff(), 1e-12 * sx)
          << variant << " " << k;
      if (k % 9 == 8) {  // x̂[k+1|k], the deferred prediction made when read
        EXPECT_LE((quiet.estimator().estimate() - est->estimate()).cwiseAbs().maxCoeff(),
                  1e-12 * sx)
            << variant << " " << k;
      }
      if (k % 9 == 4) {  // a copy makes it too (and has it, not a deferred one)
        const auto copy = quiet.estimator().clone();
        EXPECT_LE((copy->estimate() - est->estimate()).cwiseAbs().maxCoeff(), 1e-12 * sx)
            << variant << " " << k;
      }
      EXPECT_GE(mpc.input()(0), -0.3 - 1e-15);
      EXPECT_LE(mpc.input()(0), 0.5 + 1e-15);
      x = Phi * x + Gamma * mpc.input() + (variant == 2 ? (Bv * v).eval() : VectorXd::Zero(2));
    }
  }
}

// Soft output limits are relaxed when the hard version would be infeasible; hard input limits
// hold at every step.
TEST(TrackingMpc, SoftOutputLimitsRelaxHardInputLimitsHold) {
  const MatrixXd Phi = MatrixXd::Constant(1, 1, 0.9), Gamma = MatrixXd::Constant(1, 1, 0.1),
                 C = MatrixXd::Identity(1, 1);
  Design d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 10, 3);
  d.input_limits(-1.0, 1.0);
  const dmpc::Soft<double> soft{100.0, 10.0};
  d.output_limits(-0.2, 0.2, dmpc::Horizon::all, &soft);
  Tracking mpc(d);
  double x = 0.8;  // starts outside the output band
  mpc.reset_estimate(VectorXd::Constant(1, x));
  for (int k = 0; k < 100; ++k) {
    EXPECT_EQ(mpc.step(VectorXd::Constant(1, x), VectorXd::Constant(1, 0.0)),
              dmpc::QpStatus::optimal);
    EXPECT_LE(std::abs(mpc.input()(0)), 1.0);
    if (k == 0) {
      EXPECT_GT(mpc.controller().slacks()(0), 0.0);
    }
    x = 0.9 * x + 0.1 * mpc.input()(0);
  }
  EXPECT_LE(std::abs(x), 0.2);
}

// The terminal cost from dare enlarges the set of (Np, R_du) pairs that stabilise an
// open-loop-unstable plant.
TEST(TrackingMpc, TerminalCostEnlargesTheStableSet) {
  const MatrixXd Phi = (MatrixXd(2, 2) << 1.2, 1.0, 0.0, 1.1).finished();
  const MatrixXd Gamma = (MatrixXd(2, 1) << 0.0, 1.0).finished();
  const MatrixXd C = (MatrixXd(1, 2) << 1.0, 0.0).finished();
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  int stable_plain = 0, stable_terminal = 0, plain_not_terminal = 0;
  for (Index Np : {1, 2, 3, 4, 6}) {
    for (double rdu : {0.01, 1.0, 100.0}) {
      bool stable[2];
      for (int t = 0; t < 2; ++t) {
        Design d(model, Np, Np);
        d.weights(MatrixXd::Identity(1, 1), MatrixXd::Zero(1, 1), rdu * MatrixXd::Identity(1, 1));
        d.state_measured().disturbance_model(dmpc::DisturbanceModel::none);
        d.terminal_cost(t == 1);
        Tracking mpc(d);
        VectorXd x = (VectorXd(2) << 0.1, 0.0).finished();
        for (int k = 0; k < 400 && x.norm() < 1e6; ++k) {
          mpc.step_state(x, VectorXd::Zero(1));
          x = Phi * x + Gamma * mpc.input();
        }
        stable[t] = x.norm() < 1e-6;
      }
      stable_plain += stable[0];
      stable_terminal += stable[1];
      plain_not_terminal += stable[0] && !stable[1];
    }
  }
  EXPECT_EQ(stable_terminal, 15);  // every pair
  EXPECT_LT(stable_plain, stable_terminal);
  EXPECT_EQ(plain_not_terminal, 0);
}

// R_u = 0 with a rate weight is accepted; all-zero weights name the weight to raise.
TEST(TrackingMpc, ConvexityAndDetectabilityAreCheckedWithClearMessages) {
  const MatrixXd Phi = MatrixXd::Constant(1, 1, 0.9), Gamma = MatrixXd::Constant(1, 1, 0.1),
                 C = MatrixXd::Identity(1, 1);
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  {
    Design d(model, 5, 5);
    d.weights(MatrixXd::Zero(1, 1), MatrixXd::Zero(1, 1), MatrixXd::Zero(1, 1));
    const std::string w = what_of([&] { Tracking t(d); });
    EXPECT_NE(w.find("R_du"), std::string::npos) << w;
  }
  {
    Design d(model, 5, 5);
    d.weights(MatrixXd::Identity(1, 1), MatrixXd::Zero(1, 1), MatrixXd::Zero(1, 1));
    EXPECT_EQ(what_of([&] { Tracking t(d); }), "no exception");  // Q_y alone: H = Z'QZ ≻ 0
  }
  {
    Design d(model, 5, 2);  // two disturbance states, one output
    d.disturbance_model(MatrixXd::Constant(1, 2, 1.0), MatrixXd::Constant(1, 2, 1.0));
    const std::string w = what_of([&] { Tracking t(d); });
    EXPECT_NE(w.find("not detectable"), std::string::npos) << w;
    EXPECT_NE(w.find("more disturbance states"), std::string::npos) << w;
  }
  {
    Design d(model, 5, 2);  // output disturbance with the state measured: not observable
    d.state_measured().disturbance_model(dmpc::DisturbanceModel::output);
    const std::string w = what_of([&] { Tracking t(d); });
    EXPECT_NE(w.find("not detectable"), std::string::npos) << w;
  }
  {
    Design d(model, 5, 2);
    d.kalman(MatrixXd::Identity(2, 2), MatrixXd::Zero(1, 1));  // V not positive definite
    const std::string w = what_of([&] { Tracking t(d); });
    EXPECT_NE(w.find("TrackingMpc: estimator"), std::string::npos) << w;
  }
  EXPECT_NE(what_of([&] {
              Design d(model, 5, 2);
              d.operating_point(VectorXd::Zero(2), VectorXd::Zero(1), VectorXd::Zero(1));
            }).find("x_op"),
            std::string::npos);
  EXPECT_NE(what_of([&] {
              Design d(model, 5, 2);
              d.operating_point(VectorXd::Constant(1, NAN), VectorXd::Zero(1), VectorXd::Zero(1));
            }).find("x_op"),
            std::string::npos);
}

// NaN/Inf or a wrong size at step time: a status, the estimate kept, the fallback applied
// within the hard limits; the next good step recovers.
TEST(TrackingMpc, BadMeasurementsGiveAStatusNotGarbage) {
  const MatrixXd Phi = MatrixXd::Constant(1, 1, 0.9), Gamma = MatrixXd::Constant(1, 1, 0.1),
                 C = MatrixXd::Identity(1, 1);
  Design d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 8, 2);
  d.input_limits(-0.5, 0.5);
  d.rate_limits(-0.1, 0.1);
  Tracking mpc(d);
  const VectorXd r = VectorXd::Constant(1, 1.0);
  double x = 0;
  for (int k = 0; k < 5; ++k) {
    mpc.step(VectorXd::Constant(1, x), r);
    x = 0.9 * x + 0.1 * mpc.input()(0);
  }
  const VectorXd est = mpc.estimator().estimate();
  const double u_before = mpc.input()(0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(mpc.step(VectorXd::Constant(1, nan), r), dmpc::QpStatus::invalid_input);
  EXPECT_EQ(mpc.estimator_status(), dmpc::ObserverStatus::non_finite_input);
  EXPECT_TRUE(mpc.input().allFinite());
  EXPECT_LE(std::abs(mpc.input()(0) - u_before), 0.1 + 1e-15);
  EXPECT_LE(std::abs(mpc.input()(0)), 0.5);
  EXPECT_TRUE(mpc.estimator().estimate().allFinite());
  EXPECT_EQ(mpc.step(VectorXd::Zero(3), r), dmpc::QpStatus::invalid_input);  // wrong size
  EXPECT_EQ(mpc.step(VectorXd::Constant(1, x), VectorXd::Constant(1, INFINITY)),
            dmpc::QpStatus::invalid_input);
  (void)est;
  for (int k = 0; k < 300; ++k) {
    EXPECT_NE(mpc.step(VectorXd::Constant(1, x), r), dmpc::QpStatus::invalid_input);
    x = 0.9 * x + 0.1 * mpc.input()(0);
  }
  EXPECT_NEAR(x, 0.5, 1e-6);  // u saturates at 0.5: y → 0.5 (unreachable target)
}

// Online limit change through the handle the declaration returned.
TEST(TrackingMpc, UpdateLimitsByHandle) {
  const MatrixXd Phi = MatrixXd::Constant(1, 1, 0.9), Gamma = MatrixXd::Constant(1, 1, 0.1),
                 C = MatrixXd::Identity(1, 1);
  Design d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 8, 2);
  d.rate_limits(-1.0, 1.0);
  const dmpc::LimitHandle hu = d.input_limits(-2.0, 2.0);
  Tracking mpc(d);
  double x = 0;
  for (int k = 0; k < 400; ++k) {
    if (k == 100) {
      ASSERT_TRUE(mpc.update_limits(hu, VectorXd::Constant(1, -0.3), VectorXd::Constant(1, 0.3)));
    }
    mpc.step(VectorXd::Constant(1, x), VectorXd::Constant(1, 1.0));
    if (k >= 100) {
      EXPECT_LE(std::abs(mpc.input()(0)), 0.3);
    }
    x = 0.9 * x + 0.1 * mpc.input()(0);
  }
  EXPECT_NEAR(x, 0.3, 1e-6);
  EXPECT_FALSE(mpc.update_limits(hu, VectorXd::Constant(1, 1.0), VectorXd::Constant(1, 0.0)));
}

}  // namespace

namespace {

// Adaptive MPC: after update_model (a new plant model and operating point) the TrackingMpc is
// the one built from scratch on them — its Controller (W, Z, the stacked rows, H, F_x, F_r), its
// estimator's model and offsets and, from the same estimate, its closed loop on the new plant
// (an independent construction).
TEST(TrackingMpc, UpdateModelEqualsAFreshBuild) {
  const Index n = 3, m = 2, p = 2, ne = n + p;
  const MatrixXd Phi1 = dmpc_test::random_dynamics(n, 0.9),
                 Phi2 = dmpc_test::random_dynamics(n, 0.8);
  const MatrixXd G1 = dmpc_test::random_matrix(n, m), G2 = dmpc_test::random_matrix(n, m);
  const MatrixXd C1 = dmpc_test::random_matrix(p, n), C2 = dmpc_test::random_matrix(p, n);
  const VectorXd z3 = VectorXd::Zero(n), z2 = VectorXd::Zero(m);
  const VectorXd xop2 = dmpc_test::random_matrix(n, 1), uop2 = 0.2 * dmpc_test::random_matrix(m, 1),
                 yop2 = dmpc_test::random_matrix(p, 1),
                 fop2 = 0.05 * dmpc_test::random_matrix(n, 1);
  auto design = [&](const MatrixXd& Phi, const MatrixXd& G, const MatrixXd& C, const VectorXd& xop,
                    const VectorXd& uop, const VectorXd& yop, const VectorXd& fop) {
    Design d(dmpc::DiscreteModel<double>(Phi, G, C), 12, 4);
    d.operating_point(xop, uop, yop, fop);
    d.weights(MatrixXd::Identity(p, p), 0.01 * MatrixXd::Identity(m, m),
              0.1 * MatrixXd::Identity(m, m));
    d.input_limits(-1.0, 1.0);
    d.rate_limits(-0.5, 0.5);
    d.output_limits(-4.0, 4.0);
    d.state_limits(-6.0, 6.0);
    d.time_varying_kalman(0.01 * MatrixXd::Identity(ne, ne), 0.1 * MatrixXd::Identity(p, p),
                          MatrixXd::Identity(ne, ne));
    return d;
  };
  Tracking a(design(Phi1, G1, C1, z3, z2, VectorXd::Zero(p), z3));
  const Tracking b(design(Phi2, G2, C2, xop2, uop2, yop2, fop2));
  EXPECT_FALSE(a.update_model(Phi2, G2, C2, xop2, uop2, yop2, fop2));  // not enabled yet
  a.enable_model_updates();
  ASSERT_TRUE(a.update_model(Phi2, G2, C2, xop2, uop2, yop2, fop2));
  auto close = [](const MatrixXd& x, const MatrixXd& y) {
    return x.rows() == y.rows() && x.cols() == y.cols() &&
           (x - y).cwiseAbs().maxCoeff() <= 1e-10 * std::max(1.0, y.cwiseAbs().maxCoeff());
  };
  const auto &ca = a.controller(), &cb = b.controller();
  EXPECT_TRUE(close(ca.model().Phi(), cb.model().Phi()));
  EXPECT_TRUE(close(ca.model().Gamma(), cb.model().Gamma()));
  EXPECT_TRUE(close(ca.model().C(), cb.model().C()));
  EXPECT_TRUE(close(ca.prediction().W, cb.prediction().W));
  EXPECT_TRUE(close(ca.prediction().Z, cb.prediction().Z));
  EXPECT_TRUE(close(ca.constraints().A, cb.constraints().A));
  EXPECT_TRUE(close(ca.constraints().b0, cb.constraints().b0));
  EXPECT_TRUE(close(ca.constraints().B_x, cb.constraints().B_x));
  EXPECT_TRUE(close(ca.cost().H, cb.cost().H));
  EXPECT_TRUE(close(ca.cost().F_x, cb.cost().F_x));
  EXPECT_TRUE(close(ca.cost().F_r, cb.cost().F_r));
  EXPECT_TRUE(close(a.estimator_model().Phi(), b.estimator_model().Phi()));
  EXPECT_TRUE(close(a.estimator_model().Gamma(), b.estimator_model().Gamma()));
  EXPECT_TRUE(close(a.estimator_model().C(), b.estimator_model().C()));
  EXPECT_TRUE(close(a.plant_Phi(), Phi2));
  const auto* ka = dynamic_cast<const dmpc::KalmanFilter<double>*>(&a.estimator());
  const auto* kb = dynamic_cast<const dmpc::KalmanFilter<double>*>(&b.estimator());
  ASSERT_TRUE(ka != nullptr && kb != nullptr);
  EXPECT_TRUE(close(ka->Phi(), kb->Phi()));
  EXPECT_TRUE(close(ka->C(), kb->C()));
  EXPECT_TRUE(close(ka->drive(), kb->drive()));
  EXPECT_TRUE(close(ka->output_operating_point(), kb->output_operating_point()));
  // The same closed loop from the same estimate: the plant x⁺ = x_op + f_op + Φ(x − x_op) +
  // Γ(u − u_op), y = y_op + C(x − x_op), started at x_op, with a reference off the nominal output.
  Tracking bb(design(Phi2, G2, C2, xop2, uop2, yop2, fop2));
  a.reset_estimate(xop2);
  bb.reset_estimate(xop2);
  a.set_previous_input(uop2);
  bb.set_previous_input(uop2);
  VectorXd x = xop2;
  const VectorXd r = yop2 + (VectorXd(p) << 0.3, -0.2).finished();
  for (int k = 0; k < 40; ++k) {
    const VectorXd y = yop2 + C2 * (x - xop2);
    const auto sa = a.step(y, r), sb = bb.step(y, r);
    ASSERT_EQ(sa, sb) << "step " << k;
    EXPECT_LT((a.input() - bb.input()).cwiseAbs().maxCoeff(), 1e-8) << "step " << k;
    EXPECT_LT((a.target_input() - bb.target_input()).cwiseAbs().maxCoeff(), 1e-8) << k;
    EXPECT_LE(a.input().cwiseAbs().maxCoeff(), 1.0);
    x = xop2 + fop2 + Phi2 * (x - xop2) + G2 * (bb.input() - uop2);
  }
  // Rejected, nothing changed: wrong size, non-finite entry.
  const MatrixXd H_before = a.controller().cost().H;
  EXPECT_FALSE(a.update_model(MatrixXd::Identity(n + 1, n + 1), G1, C1));
  MatrixXd bad = Phi1;
  bad(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(a.update_model(bad, G1, C1));
  EXPECT_FALSE(a.update_model(Phi1, G1, C1, xop2, uop2, yop2, VectorXd::Zero(n + 1)));
  EXPECT_EQ(a.controller().cost().H, H_before);
  EXPECT_TRUE(close(a.plant_Phi(), Phi2));
  // The three-argument form keeps the operating point: the fresh build on model 1 at op 2.
  ASSERT_TRUE(a.update_model(Phi1, G1, C1));
  const Tracking c(design(Phi1, G1, C1, xop2, uop2, yop2, fop2));
  EXPECT_TRUE(close(a.controller().cost().H, c.controller().cost().H));
  EXPECT_TRUE(close(a.controller().constraints().B_x, c.controller().constraints().B_x));
  EXPECT_TRUE(close(a.controller().model().Phi(), c.controller().model().Phi()));
  // An input disturbance model: B_d = Γ follows the new Γ (prediction and estimator models).
  auto input_design = [&](const MatrixXd& Phi, const MatrixXd& G, const MatrixXd& C) {
    Design d = design(Phi, G, C, xop2, uop2, yop2, fop2);
    d.disturbance_model(dmpc::DisturbanceModel::input);
    d.time_varying_kalman(0.01 * MatrixXd::Identity(n + m, n + m), 0.1 * MatrixXd::Identity(p, p),
                          MatrixXd::Identity(n + m, n + m));
    return d;
  };
  Tracking ai(input_design(Phi1, G1, C1));
  const Tracking bi(input_design(Phi2, G2, C2));
  ai.enable_model_updates();
  ASSERT_TRUE(ai.update_model(Phi2, G2, C2));
  EXPECT_TRUE(close(ai.B_d(), G2));
  EXPECT_TRUE(close(ai.controller().model().Phi(), bi.controller().model().Phi()));
  EXPECT_TRUE(close(ai.estimator_model().Phi(), bi.estimator_model().Phi()));
  EXPECT_TRUE(close(ai.controller().cost().H, bi.controller().cost().H));
  // A steady-state Kalman gain is designed for one model: refused.
  Design ds(dmpc::DiscreteModel<double>(Phi1, G1, C1), 12, 4);
  ds.input_limits(-1.0, 1.0);
  Tracking s(ds);
  s.enable_model_updates();
  EXPECT_FALSE(s.update_model(Phi2, G2, C2));
}

// Online weights: after update_weights the controller's H, F_x, F_r and its closed loop are
// those of a controller built with the new weights (an independent construction).
TEST(TrackingMpc, UpdateWeightsEqualsAFreshBuild) {
  const MatrixXd Phi = dmpc_test::random_dynamics(3, 0.9);
  const MatrixXd Gamma = dmpc_test::random_matrix(3, 2), C = dmpc_test::random_matrix(2, 3);
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  const MatrixXd Q1 = MatrixXd::Identity(2, 2), R1 = 0.1 * MatrixXd::Identity(2, 2);
  const MatrixXd Q2 = dmpc_test::random_spd(2), Ru2 = dmpc_test::random_spd(2, 0.01, 0.1),
                 Rdu2 = dmpc_test::random_spd(2, 0.1, 1.0);
  auto design = [&](const MatrixXd& Q, const MatrixXd& Ru, const MatrixXd& Rdu) {
    Design d(model, 12, 4);
    d.weights(Q, Ru, Rdu);
    d.input_limits(-1.0, 1.0);
    d.output_limits(-2.0, 2.0);
    return d;
  };
  Tracking a(design(Q1, MatrixXd::Zero(2, 2), R1)), b(design(Q2, Ru2, Rdu2));
  ASSERT_TRUE(a.update_weights(Q2, Ru2, Rdu2));
  const double scale = b.controller().cost().H.cwiseAbs().maxCoeff();
  EXPECT_LT((a.controller().cost().H - b.controller().cost().H).cwiseAbs().maxCoeff(),
            1e-12 * scale);
  EXPECT_LT((a.controller().cost().F_x - b.controller().cost().F_x).cwiseAbs().maxCoeff(),
            1e-12 * scale);
  EXPECT_LT((a.controller().cost().F_r - b.controller().cost().F_r).cwiseAbs().maxCoeff(),
            1e-12 * scale);
  VectorXd xa = VectorXd::Zero(3), xb = xa;
  const VectorXd r = (VectorXd(2) << 0.7, -0.4).finished();
  for (int k = 0; k < 80; ++k) {
    a.step(C * xa, r);
    b.step(C * xb, r);
    ASSERT_EQ(a.status(), dmpc::QpStatus::optimal);
    EXPECT_LT((a.input() - b.input()).cwiseAbs().maxCoeff(), 1e-9) << "step " << k;
    EXPECT_LT((a.target_input() - b.target_input()).cwiseAbs().maxCoeff(), 1e-9);
    xa = Phi * xa + Gamma * a.input();
    xb = Phi * xb + Gamma * b.input();
  }
  // Rejected, nothing changed: indefinite Q, wrong size, all-zero weights (H singular).
  const MatrixXd H_before = a.controller().cost().H;
  EXPECT_FALSE(a.update_weights((MatrixXd(2, 2) << 1, 0, 0, -1).finished(), Ru2, Rdu2));
  EXPECT_FALSE(a.update_weights(MatrixXd::Identity(3, 3), Ru2, Rdu2));
  EXPECT_FALSE(a.update_weights(MatrixXd::Zero(2, 2), MatrixXd::Zero(2, 2), MatrixXd::Zero(2, 2)));
  EXPECT_EQ(a.controller().cost().H, H_before);
  a.step(C * xa, r);
  EXPECT_EQ(a.status(), dmpc::QpStatus::optimal);
}

// The textbook Controller's update_weights against a fresh Controller (its own H and solution).
TEST(Controller, UpdateWeightsEqualsAFreshBuild) {
  const MatrixXd Phi = dmpc_test::random_dynamics(4, 1.05);
  const MatrixXd Gamma = dmpc_test::random_matrix(4, 2), C = dmpc_test::random_matrix(2, 4);
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  dmpc::ConstraintBuilder<double> cb(model, 10, 5);
  cb.input_limits(-1.0, 1.0).soft_output_limits(-1.0, 1.0, {10.0, 1.0});
  const MatrixXd Q2 = dmpc_test::random_spd(2), R2 = dmpc_test::random_spd(2, 0.05, 0.5);
  dmpc::Controller<double> a(cb, MatrixXd::Identity(2, 2), MatrixXd::Identity(2, 2)), b(cb, Q2, R2);
  ASSERT_TRUE(a.update_weights(Q2, R2));
  EXPECT_LT((a.cost().H - b.cost().H).cwiseAbs().maxCoeff(), 1e-12 * b.cost().H.norm());
  const VectorXd x = VectorXd::Ones(4), r = VectorXd::Constant(2, 0.5);
  ASSERT_EQ(a.step(x, r), dmpc::QpStatus::optimal);
  ASSERT_EQ(b.step(x, r), dmpc::QpStatus::optimal);
  EXPECT_LT((a.sequence() - b.sequence()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_FALSE(a.update_weights(Q2, MatrixXd::Zero(2, 2)));  // R must be ≻ 0 here
}

}  // namespace

namespace {

// LTV / adaptive MPC: after update_model the Controller's W, Z, stacked rows, H and solution
// are those of a Controller built from scratch on the new model (an independent construction).
TEST(Controller, UpdateModelEqualsAFreshBuild) {
  const Index n = 4, m = 2, p = 2, Np = 12, Nu = 4;
  const MatrixXd Phi1 = dmpc_test::random_dynamics(n, 0.95),
                 Phi2 = dmpc_test::random_dynamics(n, 1.05);
  const MatrixXd G1 = dmpc_test::random_matrix(n, m), G2 = dmpc_test::random_matrix(n, m);
  const MatrixXd C1 = dmpc_test::random_matrix(p, n), C2 = dmpc_test::random_matrix(p, n);
  auto builder = [&](const MatrixXd& Phi, const MatrixXd& G, const MatrixXd& C) {
    dmpc::ConstraintBuilder<double> cb(dmpc::DiscreteModel<double>(Phi, G, C), Np, Nu);
    cb.input_limits(-1.0, 1.0)
        .input_rate_limits(-0.5, 0.5)
        .output_limits(-2.0, 2.0)
        .soft_auxiliary_limits(MatrixXd::Identity(n, n).topRows(2), -3.0, 3.0, {10.0, 1.0})
        .state_equality(MatrixXd::Identity(n, n).topRows(1), 0.0, Np);
    return cb;
  };
  const MatrixXd Q = dmpc_test::random_spd(p), R = dmpc_test::random_spd(m, 0.1, 1.0);
  dmpc::Controller<double> a(builder(Phi1, G1, C1), Q, R), b(builder(Phi2, G2, C2), Q, R);
  EXPECT_FALSE(a.update_model(Phi2, G2, C2));  // workspaces not enabled yet
  a.enable_model_updates();
  ASSERT_TRUE(a.update_model(Phi2, G2, C2));
  auto close = [](const MatrixXd& x, const MatrixXd& y) {
    return (x - y).cwiseAbs().maxCoeff() <= 1e-11 * std::max(1.0, y.cwiseAbs().maxCoeff());
  };
  EXPECT_TRUE(close(a.prediction().W, b.prediction().W));
  EXPECT_TRUE(close(a.prediction().Z, b.prediction().Z));
  EXPECT_TRUE(close(a.constraints().A, b.constraints().A));
  EXPECT_TRUE(close(a.constraints().B_x, b.constraints().B_x));
  EXPECT_TRUE(close(a.constraints().A_eq, b.constraints().A_eq));
  EXPECT_TRUE(close(a.constraints().B_eq_x, b.constraints().B_eq_x));
  EXPECT_TRUE(close(a.cost().H, b.cost().H));
  EXPECT_TRUE(close(a.cost().F_x, b.cost().F_x));
  EXPECT_TRUE(close(a.cost().F_r, b.cost().F_r));
  EXPECT_TRUE(close(a.model().Phi(), Phi2));
  const VectorXd x = 0.3 * VectorXd::Ones(n), r = VectorXd::Constant(p, 0.4);
  const auto sa = a.step(x, r), sb = b.step(x, r);
  ASSERT_EQ(sa, sb);
  if (sa == dmpc::QpStatus::optimal) {
    EXPECT_LT((a.sequence() - b.sequence()).cwiseAbs().maxCoeff(), 1e-8);
  }
  // A wrong size or a non-finite entry changes nothing.
  EXPECT_FALSE(a.update_model(MatrixXd::Identity(n + 1, n + 1), G2, C2));
  MatrixXd bad = Phi1;
  bad(0, 0) = NAN;
  EXPECT_FALSE(a.update_model(bad, G2, C2));
  EXPECT_TRUE(close(a.model().Phi(), Phi2));
  // Back to the first model: again equal to a fresh build.
  ASSERT_TRUE(a.update_model(Phi1, G1, C1));
  dmpc::Controller<double> c(builder(Phi1, G1, C1), Q, R);
  EXPECT_TRUE(close(a.constraints().A, c.constraints().A));
  EXPECT_TRUE(close(a.cost().H, c.cost().H));
}

// Issue 32 item 5: delay lines carry no process noise by default.
namespace {
// A first-order lag y⁺ = a y + b u[k−delay] as [lag; s_1 … s_delay]: s_1⁺ = u, s_{i+1}⁺ = s_i,
// lag⁺ = a lag + b s_delay (the form c2d with an input delay produces).
dmpc::DiscreteModel<double> lag_with_input_delay(double a, double b, Index delay) {
  const Index n = delay + 1;
  MatrixXd Phi = MatrixXd::Zero(n, n), Gamma = MatrixXd::Zero(n, 1), C = MatrixXd::Zero(1, n);
  Phi(0, 0) = a;
  Phi(0, n - 1) = b;
  Gamma(1, 0) = 1;
  for (Index i = 2; i < n; ++i) Phi(i, i - 1) = 1;
  C(0, 0) = 1;
  return dmpc::DiscreteModel<double>(Phi, Gamma, C);
}
const MatrixXd& filter_gain(const Tracking& mpc) {
  return static_cast<const dmpc::SteadyKalmanFilter<double>&>(mpc.estimator()).filter_gain();
}
}  // namespace

TEST(DelayStates, ShiftRegistersOfAnInputDelayLine) {
  const auto model = lag_with_input_delay(0.8, 0.4, 3);  // [lag, s1, s2, s3]
  EXPECT_EQ(dmpc::shift_register_states(model.Phi(), model.Gamma()), (std::vector<Index>{1, 2, 3}));
  // Not copies: a held state x⁺ = x, a ring x1⁺ = x2, x2⁺ = x1, a factor that is not exactly 1,
  // two nonzeros.
  MatrixXd Phi = MatrixXd::Zero(5, 5), Gamma = MatrixXd::Zero(5, 1);
  Phi(0, 0) = 1;
  Phi(1, 2) = 1;
  Phi(2, 1) = 1;
  Phi(3, 0) = 1 - 2e-16;
  Phi(4, 0) = 1;
  Gamma(4, 0) = 0.5;
  EXPECT_TRUE(dmpc::shift_register_states(Phi, Gamma).empty());
  // A chain that reads a ring is not a delay line either; one that reads a held state is.
  MatrixXd Phi2 = MatrixXd::Zero(4, 4), Gamma2 = MatrixXd::Zero(4, 1);
  Phi2(0, 1) = 1;
  Phi2(1, 0) = 1;
  Phi2(2, 0) = 1;
  Phi2(3, 3) = 0.5;
  Phi2(3, 2) = 0;
  Gamma2(3, 0) = 1;
  EXPECT_TRUE(dmpc::shift_register_states(Phi2, Gamma2).empty());
  Phi2(0, 1) = 0;
  Phi2(0, 0) = 0.9;  // x0 is a lag now: x1, x2 copy it
  EXPECT_EQ(dmpc::shift_register_states(Phi2, Gamma2), (std::vector<Index>{1, 2}));
  EXPECT_NE(what_of([&] {
              dmpc::shift_register_states(Phi2, MatrixXd::Zero(3, 1));
            }).find("shift_register_states: Gamma"),
            std::string::npos);
}

// The default W is 0 on the shift registers, 1 on the lag and the disturbance state, read back
// through process_noise(); the Kalman filter builds and the loop tracks. The state-measured
// design's filter (input disturbance) uses the same default.
TEST(DelayStates, DefaultProcessNoiseIsZeroOnDelayStates) {
  const auto model = lag_with_input_delay(0.8, 0.4, 3);
  Design d(model, 20, 3);
  Tracking mpc(d);
  const VectorXd expected = (VectorXd(5) << 1, 0, 0, 0, 1).finished();
  EXPECT_EQ(mpc.process_noise(), MatrixXd(expected.asDiagonal()));
  EXPECT_TRUE(filter_gain(mpc).allFinite());
  Design given(model, 20, 3);  // an explicit W is used as given
  given.kalman(MatrixXd::Identity(5, 5), MatrixXd::Identity(1, 1));
  EXPECT_EQ(Tracking(given).process_noise(), MatrixXd::Identity(5, 5));
  Design measured(model, 20, 3);
  measured.state_measured();
  Tracking ms(measured);
  EXPECT_EQ(ms.process_noise(), MatrixXd(expected.asDiagonal()));
  // Closed loop on the model: y reaches r.
  VectorXd x = VectorXd::Zero(4);
  const VectorXd r = VectorXd::Constant(1, 1.0);
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(mpc.step(model.output(x), r), dmpc::QpStatus::optimal);
    x = model.next_state(x, mpc.input());
  }
  EXPECT_NEAR(x(0), 1.0, 1e-9);
}

// A plant without unit rows: W = I, and the gain is bitwise that of kalman(I, I).
TEST(DelayStates, WithoutDelayStatesTheDefaultIsUnchanged) {
  const MatrixXd Phi = (MatrixXd(2, 2) << 0.9, 0.2, 0.0, 0.7).finished();
  const MatrixXd Gamma = (MatrixXd(2, 1) << 0.0, 0.5).finished();
  const MatrixXd C = (MatrixXd(1, 2) << 1.0, 0.0).finished();
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  EXPECT_TRUE(dmpc::shift_register_states(Phi, Gamma).empty());
  Design d(model, 15, 3), given(model, 15, 3);
  given.kalman(MatrixXd::Identity(3, 3), MatrixXd::Identity(1, 1));
  Tracking a(d), b(given);
  EXPECT_EQ(a.process_noise(), MatrixXd::Identity(3, 3));
  EXPECT_EQ(filter_gain(a), filter_gain(b));  // bitwise
}

// The benefit: on a first-order-plus-dead-time plant (gain 2, τ = 10 samples, 5 samples dead
// time, ZOH), an unmeasured step disturbance at the plant input is rejected faster with the
// default W (no noise on the delay line) than with W = I on every state.
TEST(DelayStates, DelayLineWithoutNoiseRejectsAnInputDisturbanceFaster) {
  const double a = std::exp(-0.1), b = 2 * (1 - a);
  const auto model = lag_with_input_delay(a, b, 5);
  auto run = [&](bool unit_w) {
    Design d(model, 40, 5);
    d.weights(MatrixXd::Identity(1, 1), MatrixXd::Zero(1, 1), 0.1 * MatrixXd::Identity(1, 1));
    if (unit_w) d.kalman(MatrixXd::Identity(7, 7), MatrixXd::Identity(1, 1));
    Tracking mpc(d);
    VectorXd x = VectorXd::Zero(6);
    const VectorXd r = VectorXd::Constant(1, 1.0);
    std::vector<double> err;
    for (int k = 0; k < 200; ++k) {
      EXPECT_EQ(mpc.step(model.output(x), r), dmpc::QpStatus::optimal);
      const double d_in = k >= 100 ? 0.3 : 0.0;  // the unmeasured step at the plant input
      x = model.next_state(x, mpc.input() + VectorXd::Constant(1, d_in));
      err.push_back(std::abs(model.output(x)(0) - r(0)));
    }
    return err;
  };
  const auto shift = run(false), unit = run(true);
  EXPECT_LT(shift[99], 1e-6);  // settled before the disturbance
  EXPECT_LT(unit[99], 1e-6);
  double iae_shift = 0, iae_unit = 0;
  for (int k = 100; k < 200; ++k) {
    iae_shift += shift[std::size_t(k)];
    iae_unit += unit[std::size_t(k)];
  }
  // Measured: 40 samples after the step |y − r| = 0.0432 (default) against 0.0469 (W = I);
  // summed over the 100 samples after it 5.77 against 5.96.
  EXPECT_LT(shift[140], 0.95 * unit[140]);
  EXPECT_LT(shift[140], 0.045);
  EXPECT_LT(iae_shift, 0.98 * iae_unit);
}

// Issue 32 item 3: scale factors (MATLAB's ScaleFactor) pose the inner QP in ũ = u / s_u.
namespace {
double condition_number(const MatrixXd& H) {
  const VectorXd sv = Eigen::JacobiSVD<MatrixXd>(H).singularValues();
  return sv(0) / sv(sv.size() - 1);
}
// A 2-input, 2-output plant that is well scaled in ũ = u / s_u, ỹ = y / s_y, given in
// engineering units (Γ = Γ̃ diag(s_u)⁻¹ by columns, C = diag(s_y) C̃) with weights and limits
// that mean the same in each channel: inputs differ in units by 1e3, outputs by 1e2.
struct BadlyScaled {
  VectorXd su = (VectorXd(2) << 1.0, 1e3).finished(), sy = (VectorXd(2) << 1.0, 1e2).finished();
  MatrixXd Phi = (MatrixXd(3, 3) << 0.9, 0.1, 0.0, 0.0, 0.8, 0.1, 0.0, 0.0, 0.7).finished();
  MatrixXd Gamma, C;
  BadlyScaled() {
    const MatrixXd Gt = (MatrixXd(3, 2) << 0.1, 0.0, 0.05, 0.2, 0.0, 0.3).finished();
    const MatrixXd Ct = (MatrixXd(2, 3) << 1.0, 0.0, 0.5, 0.0, 1.0, 1.0).finished();
    Gamma = Gt;
    C = Ct;
    for (Index j = 0; j < 2; ++j) Gamma.col(j) /= su(j);
    for (Index i = 0; i < 2; ++i) C.row(i) *= sy(i);
  }
  // variant 0: the default steady Kalman filter (the gain maps), 1: the time-varying filter (the
  // fused and the general step without them), 3: soft output limits (one slack for both
  // channels, whose rows the scaling divides by different s_y).
  Design design(bool scaled, int variant = 0) const {
    Design d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 20, 4);
    const VectorXd qy = sy.cwiseInverse().cwiseAbs2(), rdu = 0.1 * su.cwiseInverse().cwiseAbs2();
    d.weights(MatrixXd(qy.asDiagonal()), MatrixXd::Zero(2, 2), MatrixXd(rdu.asDiagonal()));
    d.input_limits(VectorXd(-0.8 * su), VectorXd(0.8 * su));
    d.rate_limits(VectorXd(-0.3 * su), VectorXd(0.3 * su));
    const dmpc::Soft<double> soft{10.0, 1.0};
    d.output_limits(VectorXd(-2.0 * sy), VectorXd(1.05 * sy), dmpc::Horizon::all,
                    variant == 3 ? &soft : nullptr);
    if (scaled) d.scale_factors(su, sy);
    if (variant == 1)
      d.time_varying_kalman(MatrixXd::Identity(5, 5), MatrixXd::Identity(2, 2),
                            MatrixXd::Identity(5, 5));
    return d;
  }
};
}  // namespace

// The scaled design applies the same inputs as the unscaled one over a closed loop with input,
// rate and output limits active, within the hard input limits in engineering units, while the
// Hessian the solver factors is far better conditioned.
TEST(ScaleFactors, SameInputsBetterConditionedQp) {
  for (int variant = 0; variant < 4; ++variant) {
    SCOPED_TRACE(variant);
    const BadlyScaled plant;
    const int kind = variant == 2 ? 0 : variant;  // 2: the default design with a preview
    Tracking raw(plant.design(false, kind)), scaled(plant.design(true, kind));
    const double c_raw = condition_number(raw.controller().posed_hessian());
    const double c_scaled = condition_number(scaled.controller().posed_hessian());
    std::printf("cond(H): unscaled %.3g, scaled %.3g (ratio %.3g)\n", c_raw, c_scaled,
                c_raw / c_scaled);
    EXPECT_EQ(raw.controller().qp_hessian(), raw.controller().posed_hessian());
    EXPECT_GE(c_raw / c_scaled, 1e4);
    VectorXd x = VectorXd::Zero(3);
    const VectorXd d_in = (VectorXd(2) << 0.05, -20.0).finished();  // unmeasured, engineering units
    int active_u = 0, active_y = 0;
    double worst = 0;
    for (int k = 0; k < 120; ++k) {
      const VectorXd y = plant.C * x;
      VectorXd r = k < 60 ? VectorXd(1.0 * plant.sy) : VectorXd(-0.6 * plant.sy);
      if (variant == 2) r = r.replicate(20, 1).eval();  // a preview: the general step
      ASSERT_EQ(raw.step(y, r), dmpc::QpStatus::optimal) << k;
      ASSERT_EQ(scaled.step(y, r), dmpc::QpStatus::optimal) << k;
      const VectorXd &u = scaled.input(), &u0 = raw.input();
      for (Index j = 0; j < 2; ++j) {
        const double rel = std::abs(u(j) - u0(j)) / plant.su(j);
        worst = std::max(worst, rel);
        ASSERT_LE(std::abs(u(j)), 0.8 * plant.su(j)) << "step " << k;  // hard limits, eng. units
        if (std::abs(u(j)) > 0.8 * plant.su(j) - 1e-9 * plant.su(j)) ++active_u;
      }
      const VectorXd Y = scaled.controller().predicted_outputs();
      const VectorXd Y0 = raw.controller().predicted_outputs();
      const VectorXd out_scale =
          (VectorXd(6) << plant.sy, plant.su, plant.su).finished();  // y, u, Δu
      EXPECT_LT(((Y - Y0).array() / out_scale.replicate(20, 1).array()).abs().maxCoeff(), 1e-7);
      const auto& rows = scaled.controller().constraints().rows;
      for (std::size_t i = 0; i < rows.size(); ++i)
        if (rows[i].kind == dmpc::ConstraintKind::auxiliary &&
            scaled.controller().active_constraints()(Index(i)))
          ++active_y;
      EXPECT_LT((scaled.target_input() - raw.target_input()).cwiseQuotient(plant.su).norm(), 1e-9);
      x = plant.Phi * x + plant.Gamma * (u + (k >= 30 ? d_in : VectorXd::Zero(2)));
    }
    std::printf(
        "largest |u - u_unscaled| / s_u = %.3g; at the input limit %d, active output rows %d\n",
        worst, active_u, active_y);
    EXPECT_LT(worst, 1e-8);
    EXPECT_GT(active_u, 0);  // the input and output limits were active
    EXPECT_GT(active_y, 0);
  }
}

TEST(ScaleFactors, BadScaleFactorsAreRejectedByName) {
  const BadlyScaled plant;
  Design d = plant.design(false);
  const VectorXd good = VectorXd::Ones(2);
  auto message = [&](const VectorXd& su, const VectorXd& sy) {
    return what_of([&] { d.scale_factors(su, sy); });
  };
  const std::string wrong = message(VectorXd::Ones(3), good);
  EXPECT_NE(wrong.find("scale_factors: su: expected 2 entries"), std::string::npos) << wrong;
  EXPECT_NE(message(good, VectorXd::Ones(1)).find("scale_factors: sy: expected 2 entries"),
            std::string::npos);
  for (const double bad : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    const VectorXd b = (VectorXd(2) << 1.0, bad).finished();
    const std::string mu = message(b, good), my = message(good, b);
    EXPECT_NE(mu.find("scale_factors: su(1) ="), std::string::npos) << mu;
    EXPECT_NE(mu.find("expected 2 finite entries > 0"), std::string::npos) << mu;
    EXPECT_NE(my.find("scale_factors: sy(1) ="), std::string::npos) << my;
  }
  EXPECT_EQ(message(good, good), "no exception");
}

// Online changes keep the scaling: after update_weights() and update_model() (weights and model
// in engineering units) the scaled design still applies the unscaled one's inputs.
TEST(ScaleFactors, UpdateWeightsAndModelKeepTheScaling) {
  const BadlyScaled plant;
  Tracking raw(plant.design(false, 1)), scaled(plant.design(true, 1));
  raw.enable_model_updates();
  scaled.enable_model_updates();
  VectorXd x = VectorXd::Zero(3);
  double worst = 0;
  for (int k = 0; k < 90; ++k) {
    if (k == 30) {
      const VectorXd qy = 2.0 * plant.sy.cwiseInverse().cwiseAbs2();
      const VectorXd rdu = 0.05 * plant.su.cwiseInverse().cwiseAbs2();
      const MatrixXd Q = qy.asDiagonal(), Ru = MatrixXd::Zero(2, 2), Rdu = rdu.asDiagonal();
      ASSERT_TRUE(raw.update_weights(Q, Ru, Rdu));
      ASSERT_TRUE(scaled.update_weights(Q, Ru, Rdu));
    }
    if (k == 60) {
      const MatrixXd Phi2 = 1.02 * plant.Phi;
      ASSERT_TRUE(raw.update_model(Phi2, plant.Gamma, plant.C));
      ASSERT_TRUE(scaled.update_model(Phi2, plant.Gamma, plant.C));
    }
    const VectorXd r = (k / 15) % 2 == 0 ? VectorXd(1.0 * plant.sy) : VectorXd(-0.6 * plant.sy);
    ASSERT_EQ(raw.step(plant.C * x, r), dmpc::QpStatus::optimal) << k;
    ASSERT_EQ(scaled.step(plant.C * x, r), dmpc::QpStatus::optimal) << k;
    worst = std::max(worst, (scaled.input() - raw.input()).cwiseQuotient(plant.su).norm());
    x = plant.Phi * x + plant.Gamma * scaled.input();
  }
  EXPECT_LT(worst, 1e-8);
  EXPECT_GE(condition_number(raw.controller().posed_hessian()) /
                condition_number(scaled.controller().posed_hessian()),
            1e4);
}

}  // namespace
