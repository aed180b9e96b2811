// Tests of the accelerated dual gradient-projection solver (include/dmpc/qp/dual_gradient.hpp):
// agreement with the exact dual active-set solver, the KKT conditions, the certified iteration
// bound, equalities, warm start, +inf rows, invalid input, no allocation in solve(), float, and
// use inside the controller.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <dmpc/controller.hpp>
#include <dmpc/qp/dual_gradient.hpp>

#include "dmpc/qp/dual_active_set.hpp"
#include "dmpc/qp/kkt.hpp"
#include "test_helpers.hpp"

namespace {

using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;
using Gpad = dmpc::DualGradientSolver<double>;
using Exact = dmpc::DualActiveSetSolver<double>;
using dmpc::QpStatus;
using dmpc_test::random_matrix;
using dmpc_test::random_spd;
using dmpc_test::thrown_message;

const double kInf = std::numeric_limits<double>::infinity();

// Feasible strictly convex QP: x0 random, b = A x0 + slack (about a third of the slacks zero,
// so those rows are active candidates), b_eq = A_eq x0, random f scaled to activate rows.
struct Qp {
  Mat H, A, Aeq;
  Vec f, b, beq, x0;
};

Qp random_qp(int n, int m, int me, double lo = 0.5, double hi = 5.0) {
  Qp q;
  q.H = random_spd(n, lo, hi);
  q.A = random_matrix(m, n);
  q.Aeq = random_matrix(me, n);
  q.x0 = random_matrix(n, 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Vec slack(m);
  for (int i = 0; i < m; ++i) slack(i) = u(dmpc_test::rng()) < 0.33 ? 0.0 : u(dmpc_test::rng());
  q.b = q.A * q.x0 + slack;
  q.beq = q.Aeq * q.x0;
  q.f = 3.0 * random_matrix(n, 1);
  return q;
}

double objective(const Qp& q, const Vec& U) {
  return 0.5 * U.dot(q.H * U) + q.f.dot(U);
}

// Max violation (A U - b)^+ over finite rows and |A_eq U - b_eq|, written out.
double violation(const Qp& q, const Vec& U) {
  double v = 0;
  for (Eigen::Index i = 0; i < q.A.rows(); ++i)
    if (q.b(i) < kInf) v = std::max(v, q.A.row(i).dot(U) - q.b(i));
  if (q.Aeq.rows() > 0) v = std::max(v, (q.Aeq * U - q.beq).cwiseAbs().maxCoeff());
  return v;
}

struct Reference {
  Vec U, mu, lambda;
  double V = 0;
};

Reference exact_solution(const Qp& q) {
  Exact ex(q.H, q.A, q.Aeq);
  EXPECT_EQ(ex.solve(q.f, q.b, q.beq), QpStatus::optimal);
  Reference r{ex.solution(), ex.multipliers(), ex.eq_multipliers(), 0.0};
  r.V = objective(q, r.U);
  return r;
}

dmpc::DualGradientSettings<double> tight(double tol, int max_it = 200000, bool scale = false) {
  dmpc::DualGradientSettings<double> s;
  s.scale_rows = scale;
  s.primal_tolerance = tol;
  s.suboptimality_tolerance = tol;
  s.max_iterations = max_it;
  return s;
}

// --- agreement with the exact solver and the certificate -----------------------------------

// A returned point with violation <= eps_g and V - V* <= eps_V satisfies, by the saddle
// inequality with the exact multipliers y*:  1/2 |U - U*|_H^2 <= eps_V + |y*|_1 eps_g.
TEST(DualGradient, RandomQpsMeetCertificateAndMatchExactSolver) {
  const double tol = 1e-9;
  for (int trial = 0; trial < 24; ++trial) {
    const int n = 2 + trial % 7, m = (trial * 5) % 17, me = trial % 4 == 0 ? 1 : 0;
    const Qp q = random_qp(n, m, std::min(me, n - 1));
    const Reference ref = exact_solution(q);
    Gpad g(q.H, q.A, q.Aeq, tight(tol, 200000, trial % 2 == 1));  // half with row scaling
    ASSERT_EQ(g.solve(q.f, q.b, q.beq), QpStatus::optimal) << "trial " << trial;
    const Vec& U = g.solution();
    EXPECT_LE(violation(q, U), tol * (1 + 1e-9)) << "trial " << trial;
    EXPECT_LE(objective(q, U) - ref.V, tol + 1e-12 * std::max(1.0, std::abs(ref.V)));
    const double ystar1 = ref.mu.lpNorm<1>() + ref.lambda.lpNorm<1>();
    const Vec e = U - ref.U;
    EXPECT_LE(0.5 * e.dot(q.H * e), tol + ystar1 * tol + 1e-12) << "trial " << trial;
    // KKT of eq. (32) by the independent evaluator: primal feasibility to eps_g, mu >= 0,
    // stationarity and complementarity small (the multipliers are the next dual iterate).
    const auto kkt = dmpc::kkt_residuals(q.H, q.f, q.A, q.b, q.Aeq, q.beq, U, g.multipliers(),
                                         g.eq_multipliers());
    EXPECT_LE(kkt.primal_infeasibility, tol * (1 + 1e-9));
    EXPECT_EQ(kkt.dual_infeasibility, 0.0);
    EXPECT_LT(kkt.stationarity, 1e-3) << "trial " << trial;
    EXPECT_LT(kkt.complementarity, 1e-4) << "trial " << trial;
    if (m > 0) {
      EXPECT_LT((g.multipliers() - ref.mu).cwiseAbs().maxCoeff(), 1e-2) << "trial " << trial;
    }
  }
}

// Two-sided rows lo <= G U <= hi stacked as [G; -G] (and bounds [I; -I]): the solver stores
// each direction once; results must equal the exact solver's on the same stacked QP.
TEST(DualGradient, TwoSidedRowsMatchExactSolver) {
  for (int trial = 0; trial < 6; ++trial) {
    const int n = 4 + trial, p = 3 + trial;
    Qp q;
    q.H = random_spd(n, 0.2, 4.0);
    const Mat G = random_matrix(p, n);
    q.x0 = random_matrix(n, 1);
    const Vec lo = G * q.x0 - Vec::Constant(p, 0.1), hi = G * q.x0 + Vec::Constant(p, 0.2);
    const Vec lb = q.x0 - Vec::Constant(n, 0.3), ub = q.x0 + Vec::Constant(n, 0.3);
    q.A.resize(2 * p + 2 * n, n);
    q.A << G, -G, Mat::Identity(n, n), -Mat::Identity(n, n);
    q.b.resize(2 * p + 2 * n);
    q.b << hi, -lo, ub, -lb;
    q.Aeq.resize(0, n);
    q.beq.resize(0);
    q.f = 5.0 * random_matrix(n, 1);
    const Reference ref = exact_solution(q);
    Gpad g(q.H, q.A, tight(1e-10, 200000, trial % 2 == 1));
    ASSERT_EQ(g.solve(q.f, q.b), QpStatus::optimal) << "trial " << trial;
    EXPECT_LE(violation(q, g.solution()), 1e-10);
    const Vec e = g.solution() - ref.U;
    EXPECT_LE(0.5 * e.dot(q.H * e), 1e-10 * (1 + ref.mu.lpNorm<1>()) + 1e-13);
    // Opposite sides of a row are never both positive at a solution this accurate.
    for (int i = 0; i < p; ++i) EXPECT_EQ(g.multipliers()(i) * g.multipliers()(p + i), 0.0);
    // One direction per +- pair: two (n x k) matrices shrink by 2 n (p + n) entries compared
    // with the same rows when the lower sides are not exact negatives.
    Mat A2 = q.A;
    A2.middleRows(p, p) *= 1 + 1e-9;
    A2.bottomRows(n) *= 1 + 1e-9;
    const std::size_t saved = Gpad(q.H, A2).memory_bytes() - g.memory_bytes();
    EXPECT_GE(saved, 2 * std::size_t(n) * std::size_t(p + n) * sizeof(double));
  }
}

TEST(DualGradient, UnconstrainedQpIsTheNewtonPoint) {
  const Mat H = random_spd(5);
  const Vec f = random_matrix(5, 1);
  Gpad g(H, Mat(0, 5));
  ASSERT_EQ(g.solve(f, Vec(0)), QpStatus::optimal);
  EXPECT_LT((H * g.solution() + f).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(g.iterations(), 0);
}

// Equalities only: the KKT system [H A'; A 0][U; l] = [-f; b_eq] solved directly.
TEST(DualGradient, EqualityConstrainedQpMatchesKktSystem) {
  const int n = 6, me = 3;
  const Qp q = random_qp(n, 0, me);
  Mat K = Mat::Zero(n + me, n + me);
  K.topLeftCorner(n, n) = q.H;
  K.topRightCorner(n, me) = q.Aeq.transpose();
  K.bottomLeftCorner(me, n) = q.Aeq;
  Vec rhs(n + me);
  rhs << -q.f, q.beq;
  const Vec sol = K.fullPivLu().solve(rhs);
  Gpad g(q.H, q.A, q.Aeq, tight(1e-10));
  ASSERT_EQ(g.solve(q.f, q.b, q.beq), QpStatus::optimal);
  EXPECT_LT((g.solution() - sol.head(n)).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_LE((q.Aeq * g.solution() - q.beq).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((g.eq_multipliers() - sol.tail(me)).cwiseAbs().maxCoeff(), 1e-3);
}

// --- the certified bound -------------------------------------------------------------------

// theta_v lies between 1/(v+1) and 2/(v+2), so the certified count B = v + 1 for the threshold
// t = min(2 eps_V / (L |y0|^2), eps_g / (2 L D)) satisfies 1/sqrt(t) <= B <= 2/sqrt(t) - 1.
TEST(DualGradient, CertifiedIterationsWithinTheThetaEnvelope) {
  for (double L : {0.5, 3.0, 200.0})
    for (double D : {0.0, 0.1, 7.0})
      for (double y0 : {0.0, 2.0})
        for (double eps : {1e-2, 1e-5}) {
          const long long B = Gpad::certified_iterations(L, eps, eps, D + y0, y0);
          const double t = std::min(y0 > 0 ? 2 * eps / (L * y0 * y0) : kInf,
                                    D + y0 > 0 ? eps / (2 * L * (D + y0)) : kInf);
          if (!(t < kInf)) {
            EXPECT_EQ(B, 1);
            continue;
          }
          EXPECT_GE(double(B), std::min(1.0 / std::sqrt(t), 1.0 / std::sqrt(t)) - 1e-9);
          EXPECT_LE(double(B), std::max(1.0, 2.0 / std::sqrt(t) - 1.0) + 1e-9);
        }
  EXPECT_EQ(Gpad::certified_iterations(-1.0, 1e-3, 1e-3, 1.0), -1);
  EXPECT_EQ(Gpad::certified_iterations(1.0, 0.0, 1e-3, 1.0), -1);
  EXPECT_EQ(Gpad::certified_iterations(1.0, 1e-3, 1e-3, kInf), -1);
}

// Cold start (y0 = 0) with D = |y*| from the exact solver: every solve stops within the bound,
// and the averaged iterate after exactly `bound` iterations meets violation <= eps_g and
// V - V* <= eps_V (checked independently).
TEST(DualGradient, CertifiedBoundHoldsColdStart) {
  const double eps = 1e-3;
  for (int trial = 0; trial < 12; ++trial) {
    const Qp q = random_qp(3 + trial % 4, 4 + trial % 6, trial % 3 == 0 ? 1 : 0);
    const Reference ref = exact_solution(q);
    const double ynorm = std::sqrt(ref.mu.squaredNorm() + ref.lambda.squaredNorm());
    const bool scale = trial % 2 == 1;  // half with row scaling (bound in converted units)
    for (bool last : {true, false}) {
      auto s = tight(eps, 1000000, scale);
      s.accept_last_iterate = last;
      Gpad g(q.H, q.A, q.Aeq, s);
      const long long B = g.iteration_bound(ynorm);
      ASSERT_GE(B, 1);
      ASSERT_EQ(g.solve(q.f, q.b, q.beq), QpStatus::optimal);
      EXPECT_LE(g.iterations(), B) << "trial " << trial;
      if (!last) {
        // The certified output is the average: check what the certificate claims.
        EXPECT_TRUE(g.used_average());
        EXPECT_LE(violation(q, g.solution()), eps);
        EXPECT_LE(objective(q, g.solution()) - ref.V, eps);
      }
    }
    // B iterations with a tolerance that only an exactly feasible average meets (cold start:
    // V(Ub) <= V*, so such an average is optimal): the average is certified.
    const long long B =
        Gpad(q.H, q.A, q.Aeq, tight(eps, 1, scale)).iteration_bound(ynorm, eps, eps);
    auto s = tight(1e-300, static_cast<int>(B), scale);
    s.accept_last_iterate = false;
    Gpad g(q.H, q.A, q.Aeq, s);
    const QpStatus st = g.solve(q.f, q.b, q.beq);
    if (st == QpStatus::optimal) {
      EXPECT_TRUE(g.used_average());
      EXPECT_EQ(violation(q, g.averaged_solution()), 0.0);
    } else {
      EXPECT_EQ(st, QpStatus::max_iterations);
      EXPECT_EQ(g.iterations(), B);
    }
    const Vec& Ub = g.averaged_solution();
    EXPECT_LE(violation(q, Ub), eps) << "trial " << trial;
    EXPECT_LE(objective(q, Ub) - ref.V, eps) << "trial " << trial;
    // Cold start: the average is never worse than the optimum (V(Ub) <= V*, up to rounding).
    EXPECT_LE(objective(q, Ub) - ref.V, 1e-9 * std::max(1.0, std::abs(ref.V)));
  }
}

// Warm start: the bound uses D = |y*| + |y0| and the a-priori suboptimality L theta^2 |y0|^2/2.
TEST(DualGradient, CertifiedBoundHoldsWarmStart) {
  const double eps = 1e-4;
  const Qp q = random_qp(6, 10, 0);
  for (bool scale : {false, true}) {
    auto s = tight(eps, 1000000, scale);
    s.accept_last_iterate = false;
    Gpad g(q.H, q.A, s);
    for (int k = 0; k < 8; ++k) {
      Qp qk = q;
      qk.f = q.f + 0.5 * random_matrix(6, 1);
      const Reference ref = exact_solution(qk);
      const long long B = g.iteration_bound(ref.mu.norm());
      ASSERT_EQ(g.solve(qk.f, qk.b), QpStatus::optimal);
      if (k > 0) {
        EXPECT_GT(g.start_norm(), 0.0);
      }
      EXPECT_LE(g.iterations(), B) << "step " << k;
      EXPECT_LE(violation(qk, g.solution()), eps);
      EXPECT_LE(objective(qk, g.solution()) - ref.V, eps);
    }
  }
}

// Slater bound: |mu*|_2 <= (V(U_s) - Psi(0)) / min slack, checked against the exact multipliers.
TEST(DualGradient, SlaterBoundDominatesExactMultipliers) {
  for (int trial = 0; trial < 10; ++trial) {
    Qp q = random_qp(4, 8, 0);
    q.b = q.A * q.x0 + Vec::Constant(8, 0.05 + 0.1 * trial);  // x0 strictly feasible
    const Reference ref = exact_solution(q);
    Gpad g(q.H, q.A);
    const double bound = g.slater_dual_bound(q.f, q.b, q.x0);
    EXPECT_LT(bound, kInf);
    EXPECT_GE(bound, ref.mu.norm() * (1 - 1e-12)) << "trial " << trial;
    // Not strictly feasible / equalities present: no bound.
    Vec b2 = q.b;
    b2(0) = q.A.row(0).dot(q.x0) - 1e-3;
    EXPECT_EQ(g.slater_dual_bound(q.f, b2, q.x0), kInf);
  }
  const Qp qe = random_qp(4, 3, 1);
  EXPECT_EQ(Gpad(qe.H, qe.A, qe.Aeq).slater_dual_bound(qe.f, qe.b, qe.x0), kInf);
  EXPECT_NE(thrown_message([&] {
              Gpad(qe.H, qe.A, qe.Aeq).slater_dual_bound(qe.f, qe.b, Vec(2));
            }).find("U_s: wrong size"),
            std::string::npos);
}

// --- warm start, +inf rows -------------------------------------------------------------------

TEST(DualGradient, WarmStartSavesIterationsAndResetRestoresColdBehaviour) {
  const Qp q = random_qp(8, 16, 0);
  auto s = tight(1e-8);
  Gpad warm(q.H, q.A, s);
  s.warm_start = false;
  Gpad cold(q.H, q.A, s);
  long long iw = 0, ic = 0;
  for (int k = 0; k < 10; ++k) {
    const Vec f = q.f + 0.02 * k * Vec::Ones(8);
    Qp qk = q;
    qk.f = f;
    const Reference ref = exact_solution(qk);
    ASSERT_EQ(warm.solve(f, q.b), QpStatus::optimal);
    ASSERT_EQ(cold.solve(f, q.b), QpStatus::optimal);
    if (k > 0) iw += warm.iterations(), ic += cold.iterations();
    EXPECT_LT((warm.solution() - ref.U).cwiseAbs().maxCoeff(), 1e-3);
    EXPECT_LT((cold.solution() - ref.U).cwiseAbs().maxCoeff(), 1e-3);
    EXPECT_EQ(cold.start_norm(), 0.0);
  }
  EXPECT_LT(iw, ic);
  warm.reset_warm_start();
  EXPECT_EQ(warm.next_start_norm(), 0.0);
  warm.solve(q.f, q.b);
  cold.solve(q.f, q.b);
  EXPECT_EQ(warm.iterations(), cold.iterations());
  EXPECT_EQ((warm.solution() - cold.solution()).cwiseAbs().maxCoeff(), 0.0);
}

TEST(DualGradient, InfiniteRowsAreIgnored) {
  Qp q = random_qp(5, 10, 1);
  Vec b = q.b;
  std::vector<int> keep;
  for (int i = 0; i < 10; ++i) {
    if (i % 3 == 1)
      b(i) = kInf;
    else
      keep.push_back(i);
  }
  Qp r = q;
  r.A.resize(Eigen::Index(keep.size()), 5);
  r.b.resize(Eigen::Index(keep.size()));
  for (std::size_t k = 0; k < keep.size(); ++k) {
    r.A.row(Eigen::Index(k)) = q.A.row(keep[k]);
    r.b(Eigen::Index(k)) = q.b(keep[k]);
  }
  const Reference ref = exact_solution(r);
  Gpad g(q.H, q.A, q.Aeq, tight(1e-10));
  // First with all rows finite (warm multipliers on the rows that are then switched off).
  ASSERT_EQ(g.solve(q.f, q.b, q.beq), QpStatus::optimal);
  ASSERT_EQ(g.solve(q.f, b, q.beq), QpStatus::optimal);
  EXPECT_LT((g.solution() - ref.U).cwiseAbs().maxCoeff(), 1e-4);
  for (int i = 0; i < 10; ++i)
    if (i % 3 == 1) {
      EXPECT_EQ(g.multipliers()(i), 0.0);
    }
  EXPECT_TRUE(g.solution().allFinite());
}

// --- input checks --------------------------------------------------------------------------

TEST(DualGradient, InvalidSolveInputIsReportedAndStateKept) {
  const Qp q = random_qp(4, 6, 1);
  Gpad g(q.H, q.A, q.Aeq);
  ASSERT_EQ(g.solve(q.f, q.b, q.beq), QpStatus::optimal);
  const Vec U = g.solution();
  Vec fn = q.f;
  fn(1) = std::nan("");
  Vec bn = q.b;
  bn(2) = std::nan("");
  Vec bm = q.b;
  bm(0) = -kInf;
  Vec en = q.beq;
  en(0) = kInf;
  EXPECT_EQ(g.solve(fn, q.b, q.beq), QpStatus::invalid_input);
  EXPECT_EQ(g.solve(q.f, bn, q.beq), QpStatus::invalid_input);
  EXPECT_EQ(g.solve(q.f, bm, q.beq), QpStatus::invalid_input);
  EXPECT_EQ(g.solve(q.f, q.b, en), QpStatus::invalid_input);
  EXPECT_EQ(g.solve(Vec(3), q.b, q.beq), QpStatus::invalid_input);
  EXPECT_EQ(g.solve(q.f, Vec(5), q.beq), QpStatus::invalid_input);
  EXPECT_EQ(g.solve(q.f, q.b), QpStatus::invalid_input);  // m_eq = 1 but no b_eq
  EXPECT_EQ(g.status(), QpStatus::invalid_input);
  EXPECT_EQ(g.solution(), U);
}

TEST(DualGradient, ConstructorNamesTheFaultyArgument) {
  const Mat H = random_spd(3), A = random_matrix(2, 3), E = random_matrix(1, 3);
  Mat Hs = H;
  Hs(0, 1) += 1;
  Mat Hn = -H;
  auto msg = [](auto f) { return thrown_message(f); };
  EXPECT_NE(msg([&] { Gpad(Hs, A, E); }).find("DualGradientSolver: H: not symmetric"),
            std::string::npos);
  // The formula names the matrix, not the prefix (it read "max |DualGradientSolver: H - ...").
  EXPECT_NE(msg([&] { Gpad(Hs, A, E); }).find("(max |H - H'| = 1"), std::string::npos)
      << msg([&] { Gpad(Hs, A, E); });
  EXPECT_NE(msg([&] { Gpad(Hn, A, E); }).find("H: not positive definite"), std::string::npos);
  EXPECT_NE(msg([&] { Gpad(H, random_matrix(2, 4), E); }).find("A: wrong size"), std::string::npos);
  EXPECT_NE(msg([&] { Gpad(H, A, random_matrix(1, 2)); }).find("A_eq: wrong size"),
            std::string::npos);
  Mat An = A;
  An(1, 1) = std::nan("");
  EXPECT_NE(msg([&] { Gpad(H, An, E); }).find("A: non-finite"), std::string::npos);
  auto s = dmpc::DualGradientSettings<double>();
  s.max_iterations = 0;
  EXPECT_NE(msg([&] { Gpad(H, A, s); }).find("settings.max_iterations"), std::string::npos);
  s = {};
  s.primal_tolerance = 0;
  EXPECT_NE(msg([&] { Gpad(H, A, s); }).find("settings.primal_tolerance"), std::string::npos);
  s = {};
  s.suboptimality_tolerance = kInf;
  EXPECT_NE(msg([&] { Gpad(H, A, s); }).find("settings.suboptimality_tolerance"),
            std::string::npos);
}

TEST(DualGradient, InterfaceAndMemory) {
  const Qp q = random_qp(7, 9, 2);
  auto scaled = dmpc::DualGradientSettings<double>();
  scaled.scale_rows = true;
  Gpad g(q.H, q.A, q.Aeq, scaled);
  EXPECT_EQ(g.num_variables(), 7);
  EXPECT_EQ(g.num_inequalities(), 9);
  EXPECT_EQ(g.num_equalities(), 2);
  EXPECT_EQ(g.status(), QpStatus::not_run);
  EXPECT_TRUE(g.settings().scale_rows);
  // C and H^{-1}C' (11 x 7 each) and the factor of H (7 x 7) at least.
  EXPECT_GE(g.memory_bytes(), (2 * 11 * 7 + 7 * 7) * sizeof(double));
  EXPECT_LT(g.memory_bytes(), 10 * (2 * 11 * 7 + 7 * 7) * sizeof(double));
  // Row scales s_i = sqrt(c_i'H^{-1}c_i) and L = |C_s H^{-1} C_s'|_2, C_s = diag(1/s) C (up to
  // the solver's tiny margin), by an independent LDLT solve and eigenvalue computation.
  Mat C(11, 7);
  C << q.A, q.Aeq;
  const Mat HiC = q.H.ldlt().solve(C.transpose());
  ASSERT_EQ(g.row_scales().size(), 11);
  for (int i = 0; i < 11; ++i)
    EXPECT_NEAR(g.row_scales()(i), std::sqrt(C.row(i).dot(HiC.col(i))), 1e-12);
  const Mat Cs = g.row_scales().cwiseInverse().asDiagonal() * C;
  const Mat G = Cs * q.H.ldlt().solve(Cs.transpose());
  const double lmax = Eigen::SelfAdjointEigenSolver<Mat>(G).eigenvalues().maxCoeff();
  EXPECT_GE(g.lipschitz(), lmax * (1 - 1e-12));
  EXPECT_LE(g.lipschitz(), lmax * (1 + 1e-6));
  // Without scaling (the default): s = 1 and L = |C H^{-1} C'|_2.
  Gpad u(q.H, q.A, q.Aeq);
  EXPECT_EQ(u.row_scales(), Vec::Ones(11));
  const double l0 = Eigen::SelfAdjointEigenSolver<Mat>(C * HiC).eigenvalues().maxCoeff();
  EXPECT_GE(u.lipschitz(), l0 * (1 - 1e-12));
  EXPECT_LE(u.lipschitz(), l0 * (1 + 1e-6));
}

// --- real time ------------------------------------------------------------------------------

TEST(DualGradient, SolveDoesNotAllocate) {
  const Qp q = random_qp(6, 12, 2);
  Vec b = q.b;
  b(3) = kInf;
  auto s = tight(1e-7);
  Gpad g(q.H, q.A, q.Aeq, s);
  s.max_iterations = 3;
  Gpad short_budget(q.H, q.A, q.Aeq, s);
  QpStatus st1, st2, st3, st4;
  Eigen::internal::set_is_malloc_allowed(false);
  st1 = g.solve(q.f, q.b, q.beq);  // cold
  st2 = g.solve(q.f, b, q.beq);    // warm, one row off
  st3 = short_budget.solve(q.f, q.b, q.beq);
  st4 = g.solve(q.f, q.b);  // invalid (m_eq = 2)
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(st1, QpStatus::optimal);
  EXPECT_EQ(st2, QpStatus::optimal);
  EXPECT_EQ(st3, QpStatus::max_iterations);
  EXPECT_EQ(st4, QpStatus::invalid_input);
}

TEST(DualGradient, FloatCompilesAndSolves) {
  const Qp q = random_qp(4, 6, 0);
  const Reference ref = exact_solution(q);
  const Eigen::MatrixXf H = q.H.cast<float>(), A = q.A.cast<float>();
  dmpc::DualGradientSolver<float> g(H, A);
  ASSERT_EQ(g.solve(q.f.cast<float>(), q.b.cast<float>()), QpStatus::optimal);
  EXPECT_LT((g.solution().cast<double>() - ref.U).cwiseAbs().maxCoeff(), 5e-2);
  EXPECT_GT(g.memory_bytes(), 0u);
}

// --- in the controller ----------------------------------------------------------------------

dmpc::DiscreteModel<double> wang_model() {
  Eigen::Matrix2d A;
  A << -0.1, -3.0, 1.0, 0.0;
  const auto zoh = dmpc::c2d(A, Eigen::Vector2d(1, 0), 0.1);
  return dmpc::DiscreteModel<double>(Mat(zoh.Phi), Mat(zoh.Gamma), (Mat(1, 2) << 0, 10).finished());
}

// Drives the plant with the exact controller and feeds the same state to a GPAD controller;
// their sequences agree to the accuracy the certificate gives.
void compare_controllers(const dmpc::ConstraintBuilder<double>& cb, const Mat& Q, const Mat& R,
                         const Vec& r, const Vec& x0, int steps) {
  using GpadController =
      dmpc::Controller<double, dmpc::Dynamic, dmpc::Dynamic, dmpc::Dynamic, Gpad>;
  dmpc::Controller<double> exact(cb, Q, R);
  GpadController gpad(cb, Q, R, tight(1e-10));
  Vec x = x0;
  int active = 0;
  for (int k = 0; k < steps; ++k) {
    ASSERT_EQ(exact.step(x, r), QpStatus::optimal) << "step " << k;
    ASSERT_EQ(gpad.step(x, r), QpStatus::optimal) << "step " << k;
    EXPECT_FALSE(gpad.used_fallback());
    const double scale = std::max(1.0, exact.sequence().cwiseAbs().maxCoeff());
    EXPECT_LT((gpad.sequence() - exact.sequence()).cwiseAbs().maxCoeff(), 1e-4 * scale)
        << "step " << k;
    EXPECT_LE((exact.constraints().A * gpad.solver().solution() - gpad.b()).maxCoeff(), 1e-10);
    active += exact.num_active() > 0;
    gpad.set_previous_input(exact.input());
    const bool inc = cb.decision() == dmpc::DecisionVariable::increment;
    x = cb.model().next_state(x, inc ? exact.increment() : exact.input());
  }
  EXPECT_GT(active, 0);  // the constraints are really at work
}

TEST(DualGradient, ControllerWithGpadMatchesExactControllerWang) {
  const auto model = wang_model();
  dmpc::ConstraintBuilder<double> cb(model, 3, 3);
  cb.input_limits(-0.3, 0.5);
  compare_controllers(cb, Mat::Identity(1, 1), Mat::Constant(1, 1, 0.01), Vec::Ones(1),
                      Vec::Zero(2), 40);
}

TEST(DualGradient, ControllerWithGpadMatchesExactControllerIncrementWithRateLimits) {
  const auto model = wang_model();
  dmpc::ConstraintBuilder<double> cb(model, 8, 8, dmpc::DecisionVariable::increment);
  cb.input_limits(-0.3, 0.5).input_rate_limits(-0.1, 0.1).output_limits(-2.0, 1.05);
  compare_controllers(cb, Mat::Identity(1, 1), Mat::Constant(1, 1, 0.1), Vec::Ones(1), Vec::Zero(2),
                      30);
}

// Theorem 1's terminal equality x(k + Np | k) = 0 (equality rows in the solver).
TEST(DualGradient, ControllerWithGpadMatchesExactControllerTerminalEquality) {
  const auto model = wang_model();
  dmpc::ConstraintBuilder<double> cb(model, 20, 20);
  cb.input_limits(-0.6, 0.6).terminal_state();
  compare_controllers(cb, Mat::Identity(1, 1), Mat::Constant(1, 1, 0.01), Vec::Zero(1),
                      (Vec(2) << 0.3, -0.2).finished(), 20);
}

}  // namespace
