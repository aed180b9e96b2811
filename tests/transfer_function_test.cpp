// Transfer functions, state-space models with delays, minreal and c2d with delays absorbed
// (include/dmpc/transfer_function.hpp, include/dmpc/state_space.hpp), each against an
// independent computation: the analytic continuous step response of the transfer function at
// the sample instants, a one-sample pulse as the difference of two steps, hand-counted
// minimal orders, and the defining equations of dcgain, poles and zeros.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <vector>

#include <dmpc/controller.hpp>
#include <dmpc/transfer_function.hpp>

#include "test_helpers.hpp"

namespace {

using TF = dmpc::TransferFunction<double>;
using TM = dmpc::TransferMatrix<double>;
using Eigen::MatrixXd;
using Eigen::VectorXd;
using ::testing::HasSubstr;

// y[k] (k = 0..K−1) of output i when input j is driven by u_j[k] = input(k), from rest.
std::vector<double> response(const dmpc::DiscreteModel<double>& M, Eigen::Index i, Eigen::Index j,
                             int K, const std::function<double(int)>& input) {
  VectorXd x = VectorXd::Zero(M.states());
  std::vector<double> y;
  for (int k = 0; k < K; ++k) {
    y.push_back((M.C() * x)(i));
    VectorXd u = VectorXd::Zero(M.inputs());
    u(j) = input(k);
    x = M.Phi() * x + M.Gamma() * u;
  }
  return y;
}

// max_k |y[k] − y_a(k h)| / max_k |y_a(k h)|.
double relative_error(const std::vector<double>& y, const std::function<double(double)>& ya,
                      double h) {
  double err = 0, scale = 0;
  for (std::size_t k = 0; k < y.size(); ++k) {
    const double a = ya(double(k) * h);
    err = std::max(err, std::abs(y[k] - a));
    scale = std::max(scale, std::abs(a));
  }
  return err / scale;
}

// The step response of channel (i, j) and its response to a unit pulse of one sample (the step
// minus the step one sample later) both match `step(t)`, the analytic continuous step response.
void expect_matches_analytic(const dmpc::DiscreteModel<double>& M, Eigen::Index i, Eigen::Index j,
                             const std::function<double(double)>& step, double h, int K = 80,
                             double tol = 1e-12) {
  const auto ys = response(M, i, j, K, [](int) { return 1.0; });
  EXPECT_LE(relative_error(ys, step, h), tol) << "step, channel " << i << "," << j;
  const auto yp = response(M, i, j, K, [](int k) { return k == 0 ? 1.0 : 0.0; });
  const auto pulse = [&](double t) { return step(t) - step(t - h); };
  EXPECT_LE(relative_error(yp, pulse, h), tol) << "pulse, channel " << i << "," << j;
}

// K (1 − e^{−(t−θ)/τ}) for t ≥ θ: the step response of K e^{−θ s} / (τ s + 1).
std::function<double(double)> fopdt(double K, double tau, double theta) {
  return [=](double t) { return t < theta ? 0.0 : K * (1.0 - std::exp(-(t - theta) / tau)); };
}

TM wood_berry(double g = 1.0) {
  return {{TF({12.8 * g}, {16.7, 1}, 1), TF({-18.9 * g}, {21, 1}, 3)},
          {TF({6.6 * g}, {10.9, 1}, 7), TF({-19.4 * g}, {14.4, 1}, 3)}};
}

TEST(TransferFunction, FirstOrderPlusDeadTimeMatchesTheContinuousResponse) {
  const double h = 0.5;
  for (double theta_samples : {0.0, 0.3, 1.0, 2.5, 4.0, 7.75}) {
    const double theta = theta_samples * h;
    const auto M = dmpc::c2d(TF({2.0}, {4.0, 1.0}, theta), h);
    // d whole samples of shift states, one more with a fraction (the modified z-transform).
    const auto expected_states = 1 + Eigen::Index(std::ceil(theta_samples - 1e-12));
    EXPECT_EQ(M.states(), expected_states) << "theta = " << theta_samples << " h";
    expect_matches_analytic(M, 0, 0, fopdt(2.0, 4.0, theta), h);
  }
}

TEST(TransferFunction, HigherOrderAndBiproperChannelsMatchTheirResponses) {
  const double h = 0.2;
  // (s + 3) / ((s + 1)(s + 2)) = 2/(s + 1) − 1/(s + 2), delay 1.7 h.
  const double th = 1.7 * h;
  expect_matches_analytic(
      dmpc::c2d(TF({1, 3}, {1, 3, 2}, th), h), 0, 0,
      [=](double t) {
        const double s = t - th;
        return s < 0 ? 0.0 : 2 * (1 - std::exp(-s)) - 0.5 * (1 - std::exp(-2 * s));
      },
      h);
  // ω² / (s² + 2ζω s + ω²), ω = 3, ζ = 0.2, delay 0.4 h: an oscillating step response.
  const double w = 3, z = 0.2, wd = w * std::sqrt(1 - z * z), t0 = 0.4 * h;
  expect_matches_analytic(
      dmpc::c2d(TF({w * w}, {1, 2 * z * w, w * w}, t0), h), 0, 0,
      [=](double t) {
        const double s = t - t0;
        return s < 0 ? 0.0
                     : 1 - std::exp(-z * w * s) *
                               (std::cos(wd * s) + z / std::sqrt(1 - z * z) * std::sin(wd * s));
      },
      h);
  // (2 s + 1) / (s + 1) e^{−1.5 s} = (2 − 1/(s + 1)) e^{−1.5 s}: a jump of 2 at θ, then 1 +
  // e^{−t'}.
  expect_matches_analytic(
      dmpc::c2d(TF({2, 1}, {1, 1}, 1.5), 1.0), 0, 0,
      [](double t) { return t < 1.5 ? 0.0 : 1 + std::exp(-(t - 1.5)); }, 1.0);
  // The same with a whole-sample delay: y jumps at the instant θ itself (right-continuous).
  expect_matches_analytic(
      dmpc::c2d(TF({2, 1}, {1, 1}, 2.0), 1.0), 0, 0,
      [](double t) { return t < 2.0 - 1e-12 ? 0.0 : 1 + std::exp(-(t - 2.0)); }, 1.0);
}

TEST(TransferFunction, WoodBerryRealisationHasFourteenStatesAndExactChannels) {
  const auto M = dmpc::c2d(wood_berry(), 1.0);
  // Four first-order lags; u1's tapped line serves delays 1 and 7, u2's delays 3 and 3.
  EXPECT_EQ(M.states(), 14);
  EXPECT_EQ(M.inputs(), 2);
  EXPECT_EQ(M.outputs(), 2);
  EXPECT_DOUBLE_EQ(M.sample_time(), 1.0);
  expect_matches_analytic(M, 0, 0, fopdt(12.8, 16.7, 1), 1.0, 200);
  expect_matches_analytic(M, 0, 1, fopdt(-18.9, 21.0, 3), 1.0, 200);
  expect_matches_analytic(M, 1, 0, fopdt(6.6, 10.9, 7), 1.0, 200);
  expect_matches_analytic(M, 1, 1, fopdt(-19.4, 14.4, 3), 1.0, 200);
  // Fractional dead times on the same tapped lines (u1: 1.5 and 7.25 samples).
  const TM G{{TF({12.8}, {16.7, 1}, 1.5), TF({-18.9}, {21, 1}, 3)},
             {TF({6.6}, {10.9, 1}, 7.25), TF({-19.4}, {14.4, 1}, 3)}};
  const auto F = dmpc::c2d(G, 1.0);
  EXPECT_EQ(F.states(), 4 + 8 + 3);
  expect_matches_analytic(F, 0, 0, fopdt(12.8, 16.7, 1.5), 1.0, 200);
  expect_matches_analytic(F, 1, 0, fopdt(6.6, 10.9, 7.25), 1.0, 200);
  expect_matches_analytic(F, 1, 1, fopdt(-19.4, 14.4, 3), 1.0, 200);
}

// A channel Σ r_i / (s − p_i) (distinct real poles) as num / den, with its analytic step
// response Σ r_i / p_i (e^{p_i t} − 1) after the dead time θ.
struct PartialFractions {
  std::vector<double> poles, residues;
  double theta;
  TF tf() const {
    std::vector<double> den{1.0}, num(poles.size(), 0.0);
    for (double p : poles) {  // den ← den · (s − p)
      std::vector<double> next(den.size() + 1, 0.0);
      for (std::size_t k = 0; k < den.size(); ++k) {
        next[k] += den[k];
        next[k + 1] -= p * den[k];
      }
      den = next;
    }
    for (std::size_t i = 0; i < poles.size(); ++i) {  // num += r_i Π_{j≠i} (s − p_j)
      std::vector<double> term{residues[i]};
      for (std::size_t j = 0; j < poles.size(); ++j) {
        if (j == i) continue;
        std::vector<double> next(term.size() + 1, 0.0);
        for (std::size_t k = 0; k < term.size(); ++k) {
          next[k] += term[k];
          next[k + 1] -= poles[j] * term[k];
        }
        term = next;
      }
      for (std::size_t k = 0; k < term.size(); ++k) num[num.size() - term.size() + k] += term[k];
    }
    return TF(num, den, theta);
  }
  double step(double t) const {
    if (t < theta) return 0.0;
    double y = 0;
    for (std::size_t i = 0; i < poles.size(); ++i)
      y += residues[i] / poles[i] * (std::exp(poles[i] * (t - theta)) - 1.0);
    return y;
  }
};

TEST(TransferFunction, RandomTransferMatricesMatchTheirPartialFractions) {
  // 3 x 2 matrices of channels of order 1-3 with random poles, residues and dead times (whole,
  // fractional, and shared within a column or a row, so that lines, groups and minreal all
  // work); every channel's step and pulse response against its analytic response.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pole(-1.0, -0.2), res(-2.0, 2.0), delay(0.0, 4.0);
  std::uniform_int_distribution<int> order(1, 3), coin(0, 2);
  const double h = 0.5;
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<std::vector<PartialFractions>> ch(3, std::vector<PartialFractions>(2));
    std::vector<std::vector<TF>> rows(3);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 2; ++j) {
        PartialFractions& c = ch[std::size_t(i)][std::size_t(j)];
        const int n = order(rng);
        for (int k = 0; k < n; ++k) {
          c.poles.push_back(pole(rng) - 1.0 * k);  // at least 0.2 apart
          c.residues.push_back(res(rng));
        }
        const int pick = coin(rng);  // a fresh delay, the column's first, or a whole number
        c.theta = pick == 0 || i == 0 ? delay(rng) * h
                  : pick == 1         ? ch[0][std::size_t(j)].theta
                                      : std::round(delay(rng)) * h;
        if (trial % 4 == 0)
          c.poles = ch[0][0].poles.size() == c.poles.size() && i + j > 0
                        ? ch[0][0].poles
                        : c.poles;  // shared dynamics: minreal has work
        rows[std::size_t(i)].push_back(c.tf());
      }
    const auto M = dmpc::c2d(TM(rows), h);
    for (Eigen::Index i = 0; i < 3; ++i)
      for (Eigen::Index j = 0; j < 2; ++j) {
        const PartialFractions& c = ch[std::size_t(i)][std::size_t(j)];
        expect_matches_analytic(
            M, i, j, [&](double t) { return c.step(t); }, h, 60);
      }
  }
}

TEST(TransferFunction, DelayCommonToAnOutputIsOneShiftRegister) {
  // One output, two inputs, both delayed 5 samples: five output shift states, not ten.
  const TM G{{TF({1}, {3, 1}, 5), TF({2}, {6, 1}, 5)}};
  const auto M = dmpc::c2d(G, 1.0);
  EXPECT_EQ(M.states(), 2 + 5);
  expect_matches_analytic(M, 0, 0, fopdt(1, 3, 5), 1.0);
  expect_matches_analytic(M, 0, 1, fopdt(2, 6, 5), 1.0);
  // A delay common to an input's channels: one line of three states serves both outputs.
  const TM H{{TF({1}, {3, 1}, 3)}, {TF({2}, {6, 1}, 3)}};
  const auto N = dmpc::c2d(H, 1.0);
  EXPECT_EQ(N.states(), 2 + 3);
  expect_matches_analytic(N, 1, 0, fopdt(2, 6, 3), 1.0);
}

TEST(TransferFunction, DiscreteTransferFunctionsAbsorbTheirDelay) {
  // 0.5 / (z − 0.5) z^{-3}: y[k] = 0.5 y[k−1] + 0.5 u[k−4], so the step gives 1 − 0.5^{k−3}.
  const auto M = dmpc::absorb_delay(TM(TF({0.5}, {1, -0.5}, 3, 0.1)));
  EXPECT_EQ(M.states(), 4);
  EXPECT_DOUBLE_EQ(M.sample_time(), 0.1);
  const auto y = response(M, 0, 0, 20, [](int) { return 1.0; });
  for (int k = 0; k < 20; ++k)
    EXPECT_NEAR(y[std::size_t(k)], k < 3 ? 0.0 : 1 - std::pow(0.5, k - 3), 1e-15) << k;
  EXPECT_DOUBLE_EQ(dmpc::dcgain(TF({0.5}, {1, -0.5}, 0, 0.1)), 1.0);
}

TEST(StateSpace, InputAndOutputDelaysMatchTheContinuousResponse) {
  // x1' = −x1/2 + u1, x2' = −x2 + u2; y1 = x1 + x2, y2 = x2.
  MatrixXd A(2, 2), B = MatrixXd::Identity(2, 2), C(2, 2), D = MatrixXd::Zero(2, 2);
  A << -0.5, 0, 0, -1;
  C << 1, 1, 0, 1;
  const double h = 0.25;
  dmpc::StateSpace<double> sys(A, B, C, D);
  sys.input_delay(Eigen::Vector2d(0.6 * h, 2 * h)).output_delay(Eigen::Vector2d(h, 0));
  const auto M = dmpc::c2d(sys, h);
  EXPECT_EQ(M.states(), 2 + 1 + 2 + 1);
  const auto lag = [](double K, double tau, double theta) { return fopdt(K, tau, theta); };
  expect_matches_analytic(M, 0, 0, lag(2, 2, 1.6 * h), h);
  expect_matches_analytic(M, 0, 1, lag(1, 1, 3 * h), h);
  expect_matches_analytic(M, 1, 1, lag(1, 1, 2 * h), h);
  // A fractional output delay (inputs with whole delays): one state more than its whole part.
  dmpc::StateSpace<double> out(A, B, C, D);
  out.input_delay(Eigen::Vector2d(h, 0)).output_delay(Eigen::Vector2d(2.5 * h, 0.5 * h));
  const auto O = dmpc::c2d(out, h);
  EXPECT_EQ(O.states(), 2 + 1 + 3 + 1);
  expect_matches_analytic(O, 0, 0, lag(2, 2, 3.5 * h), h);
  expect_matches_analytic(O, 0, 1, lag(1, 1, 2.5 * h), h);
  expect_matches_analytic(O, 1, 1, lag(1, 1, 0.5 * h), h);
  // A discrete model's delays: absorb_delay.
  dmpc::StateSpace<double> dsys(MatrixXd::Constant(1, 1, 0.5), MatrixXd::Ones(1, 1),
                                MatrixXd::Ones(1, 1), MatrixXd::Zero(1, 1), 0.1);
  dsys.input_delay(VectorXd::Constant(1, 2)).output_delay(VectorXd::Constant(1, 1));
  const auto Dm = dmpc::absorb_delay(dsys);
  EXPECT_EQ(Dm.states(), 4);
  const auto y = response(Dm, 0, 0, 12, [](int) { return 1.0; });
  for (int k = 0; k < 12; ++k)  // y[k] = Σ_{i<k−3} 0.5^i = 2 (1 − 0.5^{k−3})
    EXPECT_NEAR(y[std::size_t(k)], k <= 3 ? 0.0 : 2 * (1 - std::pow(0.5, k - 3)), 1e-15) << k;
}

TEST(StateSpace, SsOfATransferMatrixSplitsItsDelays) {
  const TM G{{TF({1}, {1, 1}, 2), TF({1}, {1, 2}, 3)}, {TF({1}, {1, 3}, 4), TF({1}, {1, 4}, 5)}};
  const auto sys = dmpc::ss(G);
  EXPECT_EQ(sys.states(), 4);
  EXPECT_EQ(sys.output_delays(), Eigen::Vector2d(2, 4));
  EXPECT_EQ(sys.input_delays(), Eigen::Vector2d(0, 1));
  // Discretised either way, the channels agree (both exact).
  const auto A = dmpc::c2d(sys, 0.5), B = dmpc::c2d(G, 0.5);
  for (Eigen::Index i = 0; i < 2; ++i)
    for (Eigen::Index j = 0; j < 2; ++j) {
      const auto ya = response(A, i, j, 40, [](int) { return 1.0; });
      const auto yb = response(B, i, j, 40, [](int) { return 1.0; });
      for (std::size_t k = 0; k < ya.size(); ++k) EXPECT_NEAR(ya[k], yb[k], 1e-13);
    }
  try {
    (void)dmpc::ss(wood_berry());
    ADD_FAILURE() << "Wood-Berry's delays do not split into input and output delays";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("channel (0,1)"));
  }
}

TEST(Minreal, RemovesExactlyTheStatesItShould) {
  // A common factor: (s + 1) / ((s + 1)(s + 2)) = 1 / (s + 2).
  EXPECT_EQ(dmpc::ss(TM(TF({1, 1}, {1, 3, 2}))).states(), 1);
  EXPECT_EQ(dmpc::c2d(TF({1, 1}, {1, 3, 2}), 0.1).states(), 1);
  // One pole shared by a column, by a row; two distinct poles; a diagonal (cannot shrink).
  EXPECT_EQ(dmpc::ss(TM{{TF({1}, {1, 1})}, {TF({2}, {1, 1})}}).states(), 1);
  EXPECT_EQ(dmpc::ss(TM{{TF({1}, {1, 1}), TF({3}, {1, 1})}}).states(), 1);
  EXPECT_EQ(dmpc::ss(TM{{TF({1}, {1, 1}), TF({1}, {1, 2})}}).states(), 2);
  EXPECT_EQ(dmpc::ss(TM{{TF({1}, {1, 1}), TF({0}, {1})}, {TF({0}, {1}), TF({1}, {1, 1})}}).states(),
            2);
  // A rank-one 2 x 2 with one pole: [1 2; 2 4] / (s + 1) has McMillan degree 1.
  EXPECT_EQ(
      dmpc::ss(TM{{TF({1}, {1, 1}), TF({2}, {1, 1})}, {TF({2}, {1, 1}), TF({4}, {1, 1})}}).states(),
      1);
  // State space: an unreachable and an unobservable mode removed, the transfer kept.
  MatrixXd A = MatrixXd::Zero(3, 3), B(3, 1), C(1, 3);
  A.diagonal() << -1, -2, -3;
  B << 1, 0, 1;  // mode −2 unreachable
  C << 1, 1, 0;  // mode −3 unobservable
  const dmpc::StateSpace<double> sys(A, B, C, MatrixXd::Zero(1, 1));
  const auto r = dmpc::minreal(sys);
  ASSERT_EQ(r.states(), 1);
  EXPECT_NEAR(r.A()(0, 0), -1.0, 1e-14);
  EXPECT_NEAR((r.C() * r.B())(0, 0), 1.0, 1e-14);
  EXPECT_NEAR(dmpc::dcgain(r)(0, 0), 1.0, 1e-14);
  // A tolerance: a mode reachable only through 1e-10 goes with tol = 1e-6, stays with 1e-12.
  B(1) = 1e-10;
  C(2) = 0;
  const dmpc::StateSpace<double> weak(A, B, C, MatrixXd::Zero(1, 1));
  EXPECT_EQ(dmpc::minreal(weak, 1e-6).states(), 1);
  EXPECT_EQ(dmpc::minreal(weak, 1e-12).states(), 2);
}

TEST(TransferFunction, DcgainPolesAndZeros) {
  const MatrixXd K = dmpc::dcgain(wood_berry());
  MatrixXd expected(2, 2);
  expected << 12.8, -18.9, 6.6, -19.4;
  EXPECT_LE((K - expected).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_TRUE(std::isinf(dmpc::dcgain(TF({1}, {1, 0}))));        // 1/s
  EXPECT_TRUE(std::isinf(dmpc::dcgain(TF({1, 0}, {1, 0, 0}))));  // s/s² = 1/s
  EXPECT_NEAR(dmpc::dcgain(TF({1, 0}, {1, 1, 0})), 1.0, 1e-14);  // s/(s(s+1))
  // (s + 3) / (s² + 3 s + 2): poles −1, −2, zero −3; p(pole) = 0, n(zero) = 0.
  const TF g({1, 3}, {1, 3, 2});
  auto p = dmpc::poles(g);
  ASSERT_EQ(p.size(), 2);
  std::vector<double> pr{p(0).real(), p(1).real()};
  std::sort(pr.begin(), pr.end());
  EXPECT_NEAR(pr[0], -2, 1e-14);
  EXPECT_NEAR(pr[1], -1, 1e-14);
  const auto z = dmpc::zeros(g);
  ASSERT_EQ(z.size(), 1);
  EXPECT_NEAR(z(0).real(), -3, 1e-14);
  EXPECT_EQ(dmpc::zeros(TF({2}, {1, 1})).size(), 0);
  // Poles of a transfer matrix: those of its minimal realisation.
  EXPECT_EQ(dmpc::poles(wood_berry()).size(), 4);
  // det [1/(s+1) 2/(s+3); 1/(s+1) 1/(s+1)] = (1 − s) / ((s+1)² (s+3)): one transmission zero at 1.
  const TM G{{TF({1}, {1, 1}), TF({2}, {1, 3})}, {TF({1}, {1, 1}), TF({1}, {1, 1})}};
  const auto tz = dmpc::zeros(G);
  ASSERT_EQ(tz.size(), 1);
  EXPECT_NEAR(tz(0).real(), 1.0, 1e-10);
  EXPECT_NEAR(tz(0).imag(), 0.0, 1e-10);
}

TEST(TransferFunction, StoresNormalisedCoefficients) {
  const TF g({0, 0, 4}, {2, 6, 4}, 0.5);  // 4 / (2 s² + 6 s + 4) = 2 / (s² + 3 s + 2)
  EXPECT_EQ(g.order(), 2);
  EXPECT_EQ(g.denominator(), Eigen::Vector3d(1, 3, 2));
  EXPECT_EQ(g.numerator(), Eigen::Vector3d(0, 0, 2));
  EXPECT_TRUE(g.is_strictly_proper());
  EXPECT_FALSE(g.is_discrete());
  EXPECT_DOUBLE_EQ(g.delay(), 0.5);
  EXPECT_TRUE(TF({0}, {1, 1}).is_zero());
  EXPECT_EQ(wood_berry().delays(), (MatrixXd(2, 2) << 1, 3, 7, 3).finished());
}

void expect_throws_with(const std::function<void()>& f, const std::string& what) {
  EXPECT_THAT(dmpc_test::what_of(f), HasSubstr(what));
}

TEST(TransferFunction, BadInputGetsAClearError) {
  expect_throws_with(
      [] {
        TF({1, 0, 0}, {1, 1});
      },
      "not proper: numerator degree 2 exceeds "
      "denominator degree 1");
  expect_throws_with([] { TF({1}, {1, 1}, -0.5); }, "delay must be finite and >= 0, got -0.5");
  expect_throws_with([] { TF({1}, {0, 0}); }, "denominator: zero polynomial");
  expect_throws_with([] { TF({1}, {}); }, "denominator: no coefficients");
  expect_throws_with([] { TF({NAN}, {1, 1}); }, "numerator: non-finite coefficient");
  expect_throws_with([] { TF({1}, {1, 1}, 1.5, 0.1); }, "whole number of samples, got 1.5");
  expect_throws_with([] { TF({1}, {1, 1}, 0, -1); }, "sample time must be finite and >= 0");
  expect_throws_with(
      [] {
        TM{{TF({1}, {1, 1}), TF({1}, {1, 1})}, {TF({1}, {1, 1})}};
      },
      "row 1 has 1 entries, expected 2 (the inputs m)");
  expect_throws_with(
      [] {
        TM{{TF({1}, {1, 1}), TF({1}, {1, 1}, 0, 0.1)}};
      },
      "entry (0,1) has sample time 0.1");
  expect_throws_with(
      [] {
        (void)dmpc::c2d(TF({2, 1}, {1, 1}), 0.1);
      },
      "output 0 depends on input 0 with no delay (a direct feedthrough D)");
  expect_throws_with(
      [] {
        (void)dmpc::c2d(TF({1}, {1, 1}), 0.0);
      },
      "h: sampling time must be finite and > 0");
  expect_throws_with([] { (void)dmpc::c2d(TF({1}, {1}), 0.1); }, "no state (a static gain)");
  expect_throws_with([] { (void)dmpc::c2d(TM(TF({1}, {1, 1}, 0, 0.1)), 0.1); }, "already discrete");
  expect_throws_with([] { (void)dmpc::absorb_delay(TM(TF({1}, {1, 1}))); }, "G is continuous");
  expect_throws_with(
      [] {
        (void)dmpc::zeros(TM{{TF({1}, {1, 1}), TF({1}, {1, 2})}});
      },
      "G must be square (p = m), got 1x2");
}

TEST(StateSpace, BadInputGetsAClearError) {
  const MatrixXd A = -MatrixXd::Identity(2, 2), B = MatrixXd::Ones(2, 1), C = MatrixXd::Ones(1, 2);
  const MatrixXd D = MatrixXd::Zero(1, 1);
  expect_throws_with([&] { dmpc::StateSpace<double>(A, MatrixXd::Ones(3, 1), C, D); },
                     "B (n x m: rows of A, columns of D): wrong size: expected 2x1, got 3x1");
  expect_throws_with([&] { dmpc::StateSpace<double>(A, B, MatrixXd::Ones(1, 3), D); },
                     "C (p x n: rows of D, rows of A): wrong size: expected 1x2, got 1x3");
  expect_throws_with([&] { dmpc::StateSpace<double>(MatrixXd::Ones(2, 3), B, C, D); },
                     "A: must be square");
  dmpc::StateSpace<double> sys(A, B, C, D);
  expect_throws_with([&] { sys.input_delay(Eigen::Vector2d(1, 1)); },
                     "input_delay (one per input): wrong size: expected 1x1, got 2x1");
  expect_throws_with([&] { sys.output_delay(VectorXd::Constant(1, -1)); },
                     "output_delay (one per output): a delay must be finite and >= 0, got -1");
  dmpc::StateSpace<double> frac(A, B, C, D);
  frac.input_delay(VectorXd::Constant(1, 0.05)).output_delay(VectorXd::Constant(1, 0.15));
  expect_throws_with([&] { (void)dmpc::c2d(frac, 0.1); }, "fractional too: not supported");
  expect_throws_with([&] { (void)dmpc::absorb_delay(sys); }, "the model is continuous");
  expect_throws_with([&] { (void)dmpc::minreal(sys, 2.0); }, "minreal: tol must be in (0, 1)");
}

TEST(TransferFunction, ADelayedModelFeedsTheControllerUnchanged) {
  // A first-order-plus-dead-time plant (θ = 2.5 h) under the constrained MPC of the text: the
  // shift states are ordinary states of the model; the loop settles at r within the limits.
  const auto M = dmpc::c2d(TF({2.0}, {4.0, 1.0}, 1.25), 0.5);
  dmpc::ConstraintBuilder<double> cb(M, 20, 4);
  cb.input_limits(-0.4, 0.8);
  dmpc::Controller<double> mpc(cb, MatrixXd::Identity(1, 1), 0.1 * MatrixXd::Identity(1, 1));
  VectorXd x = VectorXd::Zero(M.states());
  double u_max = 0;
  for (int k = 0; k < 120; ++k) {
    ASSERT_EQ(mpc.step(x, VectorXd::Constant(1, 1.0)), dmpc::QpStatus::optimal);
    u_max = std::max(u_max, mpc.input()(0));
    x = M.next_state(x, mpc.input());
  }
  EXPECT_LE(u_max, 0.8);
  EXPECT_GT(u_max, 0.79);  // the limit was active on the way
  // The input form without integral action settles with the LQ offset, near r on this plant.
  EXPECT_NEAR(M.output(x)(0), 1.0, 0.1);
}

TEST(TransferFunction, SinglePrecisionAgreesWithDouble) {
  using TFf = dmpc::TransferFunction<float>;
  const dmpc::TransferMatrix<float> G{{TFf({12.8f}, {16.7f, 1}, 1), TFf({-18.9f}, {21, 1}, 3)},
                                      {TFf({6.6f}, {10.9f, 1}, 7), TFf({-19.4f}, {14.4f, 1}, 3)}};
  const auto Mf = dmpc::c2d(G, 1.0f);
  const auto Md = dmpc::c2d(wood_berry(), 1.0);
  ASSERT_EQ(Mf.states(), Md.states());
  EXPECT_LE((Mf.Phi().cast<double>() - Md.Phi()).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_LE((Mf.C().cast<double>() * Mf.Gamma().cast<double>() - Md.C() * Md.Gamma())
                .cwiseAbs()
                .maxCoeff(),
            1e-4);
}

}  // namespace
