// The closed-loop simulator (closed_loop.hpp) and its CSV writer (closed_loop_csv.hpp): each run
// is checked against a hand-written loop bit for bit (EXPECT_EQ on doubles, == on matrices).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <dmpc/closed_loop.hpp>
#include <dmpc/closed_loop_csv.hpp>
#include <dmpc/controller.hpp>
#include <dmpc/tracking_mpc.hpp>

#include "example_support.hpp"
#include "test_helpers.hpp"
#include "wang_plant.hpp"

namespace {

using dmpc_test::what_of;

using Eigen::Index;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using testing::HasSubstr;
using Vec1 = Eigen::Matrix<double, 1, 1>;
using Model = dmpc::DiscreteModel<double, 2, 1, 1>;
using Ctrl = dmpc::Controller<double, 2, 1, 1>;

const double h = 0.1;

Model wang_model() {
  const example::WangPlant w;
  return dmpc::c2d(w.A, w.B, w.C, h);
}

// Example 2's constrained controller: Np = 10, Nu = 3, -0.3 <= u <= 0.5 on every step.
Ctrl wang_controller(const Model& model, bool output_limits = false) {
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, 10, 3);
  cb.input_limits(-0.3, 0.5);
  if (output_limits) cb.output_limits(-0.1, 1.005);
  return Ctrl(cb, Vec1(1.0), Vec1(0.01));
}

dmpc::TrackingMpc<double> wang_tracking(const Model& model) {
  dmpc::TrackingDesign<double> design(model, 10, 3);
  design.weights(Vec1(1.0), Vec1(0.01), Vec1(0.1));
  design.input_limits(-0.3, 0.5);
  design.kalman(Eigen::Vector3d(1e-4, 1e-4, 1e-2).asDiagonal().toDenseMatrix(), Vec1(1e-2));
  return dmpc::TrackingMpc<double>(design);
}

// -0.1 on the input from k = 40 on.
VectorXd input_step(Index k) {
  return Vec1(k >= 40 ? -0.1 : 0.0);
}

// The hand-written loop's record, in the log's layout.
struct HandLog {
  MatrixXd U, Y, X;
  std::vector<dmpc::QpStatus> status;
  std::vector<bool> fallback;
  HandLog(Index n, Index m, Index p, Index N) : U(m, N), Y(p, N), X(n, N) {}
};

void expect_same(const dmpc::ClosedLoopLog<double>& log, const HandLog& hand) {
  EXPECT_TRUE(log.U == hand.U);
  EXPECT_TRUE(log.Y == hand.Y);
  EXPECT_TRUE(log.X == hand.X);
  EXPECT_EQ(log.status, hand.status);
  EXPECT_EQ(log.fallback, hand.fallback);
  for (Index k = 0; k < log.steps(); ++k) {
    ASSERT_EQ(log.U(0, k), hand.U(0, k)) << "first difference at k = " << k;
    EXPECT_EQ(log.T(k), double(k) * h);
  }
}

TEST(ClosedLoop, ControllerOnWangWithInputLimitsAndDisturbanceIsTheHandLoopBitForBit) {
  const Model model = wang_model();
  const Index N = 120;
  Ctrl sim_ctrl = wang_controller(model), hand_ctrl = wang_controller(model);
  dmpc::LinearPlant<double> plant(model, Eigen::Vector2d::Zero());
  dmpc::Scenario<double> sc;
  sc.reference(Vec1(1.0)).input_disturbance(input_step).measure_state();
  const auto log = dmpc::simulate_loop(sim_ctrl, plant, N, sc);

  HandLog hand(2, 1, 1, N);
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  for (Index k = 0; k < N; ++k) {
    hand.X.col(k) = x;
    hand.Y.col(k) = model.output(x);
    hand.status.push_back(hand_ctrl.step(x, Vec1(1.0)));
    hand.fallback.push_back(hand_ctrl.used_fallback());
    const Vec1 u = hand_ctrl.input();
    hand.U.col(k) = u;
    x = model.next_state(x, u + input_step(k));
  }
  expect_same(log, hand);
  EXPECT_TRUE(plant.state() == VectorXd(x));  // the plant holds x[N]
  EXPECT_EQ(log.U.maxCoeff(), 0.5);           // the input limit is active
  EXPECT_TRUE(log.R == MatrixXd::Ones(1, N));
  // The disturbance reached the plant: without it the inputs differ from k = 41 on.
  Ctrl quiet = wang_controller(model);
  dmpc::LinearPlant<double> plant2(model, Eigen::Vector2d::Zero());
  const auto undisturbed = dmpc::simulate_loop(
      quiet, plant2, N, dmpc::Scenario<double>().reference(Vec1(1.0)).measure_state());
  EXPECT_TRUE(undisturbed.U.leftCols(41) == log.U.leftCols(41));
  EXPECT_GT((undisturbed.U.rightCols(N - 41) - log.U.rightCols(N - 41)).cwiseAbs().maxCoeff(),
            0.05);
}

TEST(ClosedLoop, TrackingMpcWithNoiseAndOutputDisturbanceIsTheHandLoopBitForBit) {
  const Model model = wang_model();
  const Index N = 150;
  const std::uint64_t seed = 20261224;
  const double sigma = 0.01;
  auto sim_mpc = wang_tracking(model), hand_mpc = wang_tracking(model);
  const auto dy = [](Index k) { return VectorXd(Vec1(k >= 60 ? 0.2 : 0.0)); };
  dmpc::LinearPlant<double> plant(model, Eigen::Vector2d::Zero());
  dmpc::Scenario<double> sc;
  sc.reference(Vec1(1.0)).output_disturbance(dy).gaussian_noise(Vec1(sigma), seed);
  const auto log = dmpc::simulate_loop(sim_mpc, plant, N, sc);

  HandLog hand(2, 1, 1, N);
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  for (Index k = 0; k < N; ++k) {
    hand.X.col(k) = x;
    const Vec1 y = model.output(x) + dy(k) + Vec1(sigma * z(gen));
    hand.Y.col(k) = y;
    hand.status.push_back(hand_mpc.step(y, Vec1(1.0)));
    hand.fallback.push_back(hand_mpc.used_fallback());
    const Vec1 u = hand_mpc.input();
    hand.U.col(k) = u;
    x = model.next_state(x, u);
  }
  expect_same(log, hand);
  // The noise is there (the measured y differs from C x) and of the size asked for.
  const MatrixXd e = log.Y - model.C() * log.X;
  EXPECT_GT(e.leftCols(60).cwiseAbs().maxCoeff(), 0.5 * sigma);
  EXPECT_LT(e.leftCols(60).cwiseAbs().maxCoeff(), 5 * sigma);
  EXPECT_NEAR(e.rightCols(N - 60).mean(), 0.2, 4 * sigma / std::sqrt(double(N - 60)));
  // Offset-free: the measured output settles at r despite dy (up to the noise).
  EXPECT_LT(log.max_abs_error_after(130), 5 * sigma);
}

TEST(ClosedLoop, LogsStatusFallbackAndSolveTime) {
  const Model model = wang_model();
  const Index N = 80;
  // An input disturbance of +1 (beyond the input limit 0.5) drives y past the hard output
  // limit 1.005: the QP becomes infeasible and the controller applies its fallback.
  Ctrl ctrl = wang_controller(model, true);
  dmpc::LinearPlant<double> plant(model, Eigen::Vector2d::Zero());
  const auto du = [](Index k) { return VectorXd(Vec1(k >= 30 ? 1.0 : 0.0)); };
  const auto log = dmpc::simulate_loop(
      ctrl, plant, N,
      dmpc::Scenario<double>().reference(Vec1(1.0)).input_disturbance(du).measure_state());
  ASSERT_EQ(log.status.size(), std::size_t(N));
  ASSERT_EQ(log.fallback.size(), std::size_t(N));
  ASSERT_EQ(log.solve_seconds.size(), std::size_t(N));
  for (Index k = 0; k < 30; ++k) {
    EXPECT_EQ(log.status[std::size_t(k)], dmpc::QpStatus::optimal) << "k = " << k;
    EXPECT_FALSE(log.fallback[std::size_t(k)]);
  }
  EXPECT_GT(log.count(dmpc::QpStatus::infeasible), 0);
  EXPECT_GT(log.fallbacks(), 0);
  EXPECT_EQ(log.count(dmpc::QpStatus::optimal) + log.count(dmpc::QpStatus::infeasible) +
                log.count(dmpc::QpStatus::max_iterations) + log.count(dmpc::QpStatus::inaccurate) +
                log.count(dmpc::QpStatus::invalid_input),
            N);
  for (std::size_t k = 0; k < log.solve_seconds.size(); ++k) {
    EXPECT_GT(log.solve_seconds[k], 0.0) << "k = " << k;
    EXPECT_LT(log.solve_seconds[k], 1.0) << "k = " << k;
    EXPECT_EQ(log.fallback[k], log.status[k] != dmpc::QpStatus::optimal) << "k = " << k;
  }
}

// Wang's plant with a cubic spring: x1' = -0.1 x1 - 3 x2 - 0.5 x2^3 + u, x2' = x1; y = 10 x2.
VectorXd cubic_wang(const VectorXd& x, const VectorXd& u) {
  VectorXd xd(2);
  xd << -0.1 * x(0) - 3.0 * x(1) - 0.5 * x(1) * x(1) * x(1) + u(0), x(0);
  return xd;
}
VectorXd wang_output(const VectorXd& x) {
  return Vec1(10.0 * x(1));
}

TEST(ClosedLoop, NonlinearContinuousPlantIsTheHandLoopWithContinuousPlant) {
  const Model model = wang_model();
  const Index N = 100;
  Ctrl sim_ctrl = wang_controller(model), hand_ctrl = wang_controller(model);
  const VectorXd x0 = Eigen::Vector2d(0.05, -0.02);
  auto plant = dmpc::NonlinearPlant<double>::continuous(cubic_wang, wang_output, x0, 1, h,
                                                        dmpc::Integration::rk4, 4);
  EXPECT_EQ(plant.states(), 2);
  EXPECT_EQ(plant.inputs(), 1);
  EXPECT_EQ(plant.outputs(), 1);
  dmpc::Scenario<double> sc;
  sc.reference([](Index k) { return VectorXd(Vec1(k < 50 ? 1.0 : 0.5)); })
      .input_disturbance(Vec1(-0.05))
      .measure_state();
  const auto log = dmpc::simulate_loop(sim_ctrl, plant, N, sc);

  dmpc::ContinuousPlant<double> cp(cubic_wang, x0, 1, h, dmpc::Integration::rk4, 4);
  HandLog hand(2, 1, 1, N);
  for (Index k = 0; k < N; ++k) {
    hand.X.col(k) = cp.state();
    hand.Y.col(k) = wang_output(cp.state());
    hand.status.push_back(hand_ctrl.step(cp.state(), Vec1(k < 50 ? 1.0 : 0.5)));
    hand.fallback.push_back(hand_ctrl.used_fallback());
    hand.U.col(k) = hand_ctrl.input();
    cp.step(VectorXd(hand_ctrl.input() + Vec1(-0.05)));
  }
  expect_same(log, hand);
  EXPECT_TRUE(plant.state() == cp.state());
  EXPECT_EQ(log.R(0, 49), 1.0);
  EXPECT_EQ(log.R(0, 50), 0.5);
}

TEST(ClosedLoop, DiscreteNonlinearPlantOfTheModelMatchesLinearPlant) {
  const Model model = wang_model();
  const Index N = 60;
  Ctrl c1 = wang_controller(model), c2 = wang_controller(model);
  const MatrixXd Phi = model.Phi(), Gamma = model.Gamma(), C = model.C();
  auto nl = dmpc::NonlinearPlant<double>::discrete(
      [&](const VectorXd& x, const VectorXd& u) { return VectorXd(Phi * x + Gamma * u); },
      [&](const VectorXd& x) { return VectorXd(C * x); }, Eigen::Vector2d::Zero(), 1, h);
  dmpc::LinearPlant<double> lin(model, Eigen::Vector2d::Zero());
  dmpc::Scenario<double> sc;
  sc.reference(Vec1(1.0)).measure_state();
  const auto a = dmpc::simulate_loop(c1, nl, N, sc);
  const auto b = dmpc::simulate_loop(c2, lin, N, sc);
  EXPECT_LT((a.X - b.X).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((a.U - b.U).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(a.T == b.T);
  // An empty output map measures the state.
  auto full = dmpc::NonlinearPlant<double>::discrete(
      [&](const VectorXd& x, const VectorXd& u) { return VectorXd(Phi * x + Gamma * u); }, {},
      Eigen::Vector2d(1, 2), 1);
  EXPECT_EQ(full.outputs(), 2);
  EXPECT_TRUE(full.output() == Eigen::Vector2d(1, 2));
}

std::string g17(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(ClosedLoopCsv, HeaderAndRowsAreTheExamplesContract) {
  dmpc::ClosedLoopLog<double> log;
  log.T = Eigen::Vector2d(0.0, 0.1);
  log.U = Eigen::RowVector2d(1.0 / 3.0, -2.5e-7);
  log.Y = Eigen::RowVector2d(0.0, 1e300);
  log.X = (MatrixXd(2, 2) << 1.0, -0.0, 123456789.125, 2.0 / 3.0).finished();
  log.R = Eigen::RowVector2d(1.0, 1.0);
  log.extra_names = {"dhat"};
  log.extra = Eigen::RowVector2d(-1.0 / 7.0, 5.0);
  std::ostringstream os;
  dmpc::write_csv(log, os);
  const std::string expected =
      "k,t,u1,y1,x1,x2,dhat\n"
      "0,0," +
      g17(1.0 / 3.0) + ",0,1,123456789.125," + g17(-1.0 / 7.0) + "\n1," + g17(0.1) + "," +
      g17(-2.5e-7) + "," + g17(1e300) + ",-0," + g17(2.0 / 3.0) + ",5\n";
  EXPECT_EQ(os.str(), expected);
  EXPECT_THAT(
      os.str(),
      HasSubstr("\n1,0.10000000000000001,-2.4999999999999999e-07,1.0000000000000001e+300,-0,"));
}

TEST(ClosedLoopCsv, FileIsByteIdenticalToTheExamplesCsv) {
  const Model model = wang_model();
  auto mpc = wang_tracking(model);
  dmpc::LinearPlant<double> plant(model, Eigen::Vector2d::Zero());
  dmpc::Scenario<double> sc;
  sc.reference(Vec1(1.0)).gaussian_noise(Vec1(0.01), 7).record({"xhat1", "dhat"}, [&](Index) {
    return VectorXd(Eigen::Vector2d(mpc.state_estimate()(0), mpc.disturbance_estimate()(0)));
  });
  const auto log = dmpc::simulate_loop(mpc, plant, 40, sc);
  ASSERT_EQ(log.extra.rows(), 2);
  const std::string dir = testing::TempDir();
  {
    example::Csv csv(dir, "closed_loop_test_examples", 1, 1, 2, {"xhat1", "dhat"});
    for (Index k = 0; k < log.steps(); ++k)
      csv.row(long(k), double(k) * h, log.U.col(k), log.Y.col(k), log.X.col(k),
              {log.extra(0, k), log.extra(1, k)});
  }
  const std::string mine = dir + "/closed_loop_test_dmpc.csv";
  dmpc::write_csv(log, mine);
  const std::string theirs = read(dir + "/closed_loop_test_examples.csv");
  EXPECT_GT(theirs.size(), 1000u);
  EXPECT_EQ(read(mine), theirs);
  EXPECT_THROW(dmpc::write_csv(log, dir + "/no/such/dir/x.csv"), std::runtime_error);
}

TEST(ClosedLoop, BadSizesThrowNamingTheArgument) {
  const Model model = wang_model();
  Ctrl ctrl = wang_controller(model);
  dmpc::LinearPlant<double> plant(model, Eigen::Vector2d::Zero());
  using Sc = dmpc::Scenario<double>;
  const auto run = [&](const Sc& sc, Index N = 10) {
    return [&ctrl, &plant, sc, N] { dmpc::simulate_loop(ctrl, plant, N, sc); };
  };
  EXPECT_THAT(what_of(run(Sc().reference(Eigen::Vector2d(1, 1)))),
              HasSubstr("scenario.reference: wrong size: expected 1x1 (constant) or 1x10"));
  EXPECT_THAT(what_of(run(Sc().reference(Eigen::Vector2d(1, 1)))), HasSubstr("got 2x1"));
  EXPECT_THAT(what_of(run(Sc().input_disturbance(MatrixXd::Zero(1, 9)))),
              HasSubstr("scenario.input_disturbance: wrong size: expected 1x1 (constant) or "
                        "1x10 (one column per step), got 1x9"));
  EXPECT_THAT(
      what_of(run(Sc().output_disturbance([](Index k) { return VectorXd::Zero(k < 3 ? 1 : 2); }))),
      HasSubstr("scenario.output_disturbance(k) at k = 3: wrong size: expected 1, got 2"));
  EXPECT_THAT(what_of(run(Sc().gaussian_noise(Eigen::Vector2d(0.1, 0.1), 1))),
              HasSubstr("scenario.gaussian_noise: sigma: wrong size: expected 1, got 2"));
  EXPECT_THAT(what_of(run(Sc().gaussian_noise(Vec1(-0.1), 1))),
              HasSubstr("sigma(0) must be finite and >= 0"));
  EXPECT_THAT(what_of(run(Sc().measurement_noise(MatrixXd::Zero(3, 10)))),
              HasSubstr("scenario.noise: wrong size: expected 1x1 (constant) or 1x10"));
  EXPECT_THAT(what_of(run(Sc(), -1)), HasSubstr("simulate_loop: steps: must be >= 0, got -1"));
  EXPECT_THAT(what_of(run(Sc().record({"a", "b"}, [](Index) { return VectorXd::Zero(3); }))),
              HasSubstr("scenario.record(k) at k = 0: wrong size: expected 2x1, got 3x1"));
  // A plant with two inputs for a one-input controller.
  const dmpc::DiscreteModel<double> two(model.Phi(), MatrixXd::Ones(2, 2), model.C(), h);
  dmpc::LinearPlant<double> wide(two, Eigen::Vector2d::Zero());
  EXPECT_THAT(what_of([&] { dmpc::simulate_loop(ctrl, wide, 5); }),
              HasSubstr("simulate_loop: controller: input() has 1 entries, expected 2"));
  EXPECT_THAT(what_of([&] { dmpc::LinearPlant<double>(model, Eigen::Vector3d::Zero()); }),
              HasSubstr("LinearPlant: x0: wrong size: expected 2x1, got 3x1"));
  EXPECT_THAT(what_of([&] { plant.step(Eigen::Vector2d::Zero()); }),
              HasSubstr("LinearPlant::step: u: wrong size: expected 1x1, got 2x1"));
  EXPECT_THAT(what_of([&] {
                dmpc::NonlinearPlant<double>::continuous(
                    [](const VectorXd&, const VectorXd&) { return VectorXd::Zero(3); }, wang_output,
                    Eigen::Vector2d::Zero(), 1, h);
              }),
              HasSubstr("NonlinearPlant: f(x0, 0): wrong size: expected 2x1, got 3x1"));
  EXPECT_THAT(what_of([&] {
                dmpc::NonlinearPlant<double>::continuous(cubic_wang, wang_output,
                                                         Eigen::Vector2d::Zero(), 1, 0.0);
              }),
              HasSubstr("NonlinearPlant::continuous: h: sample time must be finite and > 0"));
  EXPECT_THAT(what_of([&] {
                dmpc::NonlinearPlant<double>::discrete(cubic_wang, {}, MatrixXd::Zero(2, 2), 1);
              }),
              HasSubstr("NonlinearPlant: x0: expected a column vector (n >= 1), got 2x2"));
  // Nothing ran: the plant is still at x0.
  EXPECT_TRUE(plant.state() == VectorXd::Zero(2));
}

}  // namespace
