// Tests of the dense QP layer (include/dmpc/qp/): the independent KKT check, the exact dual
// active-set solver and the seed's first-order Lagrangian solver.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "dmpc/qp/qp.hpp"

namespace {

using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;
using Solver = dmpc::DualActiveSetSolver<double>;
using Lagrangian = dmpc::LagrangianSolver<double>;
using dmpc::QpStatus;

const double kInf = std::numeric_limits<double>::infinity();

// --- random problem generators -------------------------------------------------------------

struct Rng {
  std::mt19937 g;
  explicit Rng(unsigned seed) : g(seed) {}
  double normal() { return std::normal_distribution<double>()(g); }
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(g); }
  int integer(int a, int b) { return std::uniform_int_distribution<int>(a, b)(g); }
  Mat matrix(Eigen::Index r, Eigen::Index c) {
    return Mat::NullaryExpr(r, c, [this] { return normal(); });
  }
  Vec vector(Eigen::Index n) {
    return Vec::NullaryExpr(n, [this] { return normal(); });
  }
  // Symmetric positive definite with eigenvalues spread over [1, cond] (random basis).
  Mat spd(Eigen::Index n, double cond) {
    const Mat Q = Eigen::HouseholderQR<Mat>(matrix(n, n)).householderQ();
    Vec ev(n);
    for (Eigen::Index i = 0; i < n; ++i)
      ev(i) = n == 1 ? 1.0 : std::pow(cond, double(i) / double(n - 1));
    Mat H = Q * ev.asDiagonal() * Q.transpose();
    return 0.5 * (H + H.transpose());
  }
};

struct Qp {
  Mat H, A, Aeq;
  Vec f, b, beq;
  Vec Ustar;  // known exact solution (size 0 if unknown)
};

// Feasible QP: b = A x0 + slack (some slacks zero), b_eq = A_eq x0, random f.
Qp random_feasible(Rng& r, int n, int m, int me, double cond) {
  Qp q;
  q.H = r.spd(n, cond);
  q.A = r.matrix(m, n);
  q.Aeq = r.matrix(me, n);
  const Vec x0 = r.vector(n);
  q.b = q.A * x0;
  for (int i = 0; i < m; ++i) q.b(i) += r.integer(0, 4) == 0 ? 0.0 : std::abs(r.normal());
  q.beq = q.Aeq * x0;
  q.f = 10.0 * r.vector(n);
  return q;
}

// QP with a known solution U*, built from the KKT conditions: rows through U* with mu > 0 or
// mu = 0 (weakly active; there may be more than n such rows), duplicated and parallel (scaled)
// copies of active rows, inactive rows with slack, equalities with random lambda, and
// f = -(H U* + A'mu + A_eq'lambda). Strict convexity makes U* the unique minimiser.
Qp known_solution(Rng& r, int n, int m_active, int m_weak, int m_inactive, int me, int dups,
                  double cond) {
  Qp q;
  q.H = r.spd(n, cond);
  q.Ustar = r.vector(n);
  const int m = m_active + m_weak + m_inactive + 2 * dups;
  q.A.resize(m, n);
  q.b.resize(m);
  Vec mu = Vec::Zero(m);
  int i = 0;
  for (int k = 0; k < m_active; ++k, ++i) {
    q.A.row(i) = r.matrix(1, n);
    q.b(i) = q.A.row(i).dot(q.Ustar);
    mu(i) = r.uniform(0.1, 3.0);
  }
  for (int k = 0; k < m_weak; ++k, ++i) {
    q.A.row(i) = r.matrix(1, n);
    q.b(i) = q.A.row(i).dot(q.Ustar);
  }
  for (int k = 0; k < m_inactive; ++k, ++i) {
    q.A.row(i) = r.matrix(1, n);
    q.b(i) = q.A.row(i).dot(q.Ustar) + r.uniform(0.01, 2.0);
  }
  for (int k = 0; k < dups; ++k) {
    const int src = m_active > 0 ? r.integer(0, m_active - 1) : 0;
    if (m_active == 0) {
      q.A.row(i) = r.matrix(1, n);
      q.b(i) = q.A.row(i).dot(q.Ustar) + 1.0;
      ++i;
      q.A.row(i) = 2.0 * q.A.row(i - 1);
      q.b(i) = 2.0 * q.b(i - 1);
      ++i;
      continue;
    }
    q.A.row(i) = q.A.row(src);  // exact duplicate, shares the multiplier
    q.b(i) = q.b(src);
    const double share = r.uniform(0.0, 1.0);
    mu(i) = share * mu(src);
    mu(src) -= mu(i);
    ++i;
    const double scale = r.uniform(0.5, 3.0);  // parallel row, weakly active
    q.A.row(i) = scale * q.A.row(src);
    q.b(i) = scale * q.b(src);
    ++i;
  }
  q.Aeq = r.matrix(me, n);
  q.beq = q.Aeq * q.Ustar;
  const Vec lambda = r.vector(me);
  q.f = -(q.H * q.Ustar + q.A.transpose() * mu + q.Aeq.transpose() * lambda);
  return q;
}

dmpc::KktResiduals<double> rel_kkt(const Qp& q, const Solver& s) {
  return dmpc::kkt_residuals_relative(q.H, q.f, q.A, q.b, q.Aeq, q.beq, s.solution(),
                                      s.multipliers(), s.eq_multipliers());
}

std::string describe(const dmpc::KktResiduals<double>& k) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "stat %.2e prim %.2e dual %.2e comp %.2e", k.stationarity,
                k.primal_infeasibility, k.dual_infeasibility, k.complementarity);
  return buf;
}

double inf_norm(const Vec& v) {
  return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0;
}

// --- KKT residuals --------------------------------------------------------------------------

TEST(KktResiduals, HandComputedValues) {
  // min 1/2 U'HU + f'U, H = diag(2, 4), f = (-2, 0), U1 + U2 <= 0.5, U1 - U2 = 0.
  Mat H(2, 2);
  H << 2, 0, 0, 4;
  Vec f(2);
  f << -2, 0;
  Mat A(1, 2);
  A << 1, 1;
  Vec b(1);
  b << 0.5;
  Mat Aeq(1, 2);
  Aeq << 1, -1;
  Vec beq(1);
  beq << 0;
  // Point U = (1, 0.5), mu = -1, lambda = 0.25: residuals by hand.
  Vec U(2), mu(1), lam(1);
  U << 1, 0.5;
  mu << -1;
  lam << 0.25;
  const auto k = dmpc::kkt_residuals(H, f, A, b, Aeq, beq, U, mu, lam);
  // HU + f + A'mu + Aeq'lam = (2 - 2 - 1 + 0.25, 2 + 0 - 1 - 0.25) = (-0.75, 0.75)
  EXPECT_DOUBLE_EQ(k.stationarity, 0.75);
  // AU - b = 1, A_eq U - b_eq = 0.5
  EXPECT_DOUBLE_EQ(k.primal_infeasibility, 1.0);
  EXPECT_DOUBLE_EQ(k.dual_infeasibility, 1.0);
  EXPECT_DOUBLE_EQ(k.complementarity, 1.0);
  EXPECT_DOUBLE_EQ(k.max(), 1.0);
  // The true solution U = (0.25, 0.25): stationarity gives mu, lambda in closed form.
  // 2*0.25 - 2 + mu + lam = 0, 4*0.25 + mu - lam = 0  ->  mu = 0.25, lam = 1.25.
  U << 0.25, 0.25;
  mu << 0.25;
  lam << 1.25;
  const auto k2 = dmpc::kkt_residuals(H, f, A, b, Aeq, beq, U, mu, lam);
  EXPECT_LT(k2.max(), 1e-15);
  // +inf rows are ignored, but a multiplier on one is a complementarity violation.
  Vec binf(1);
  binf << kInf;
  EXPECT_EQ(dmpc::kkt_residuals(H, f, A, binf, Aeq, beq, U, mu, lam).complementarity, kInf);
  mu << 0;
  EXPECT_EQ(dmpc::kkt_residuals(H, f, A, binf, Aeq, beq, U, mu, lam).primal_infeasibility, 0.0);
  // NaN never looks like a small residual.
  U(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(dmpc::kkt_residuals(H, f, A, b, Aeq, beq, U, mu, lam).max() < 1.0);
}

TEST(KktResiduals, WrongSizeThrowsNamingArgument) {
  Mat H = Mat::Identity(2, 2);
  Vec f = Vec::Zero(2), U = Vec::Zero(3), mu = Vec::Zero(1), b = Vec::Zero(1);
  Mat A = Mat::Ones(1, 2);
  try {
    dmpc::kkt_residuals(H, f, A, b, U, mu);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("U"), std::string::npos) << e.what();
  }
}

// --- exact solver: seed problem and basics --------------------------------------------------

TEST(DualActiveSet, Spp7QuadprogExample) {
  // SPP 7: H = [4 1; 1 2], f = [1; 1], x >= 0, x1 + x2 = 1 -> x = (0.25, 0.75).
  Mat H(2, 2);
  H << 4, 1, 1, 2;
  Vec f(2);
  f << 1, 1;
  Mat A = -Mat::Identity(2, 2);
  Vec b = Vec::Zero(2);
  Mat Aeq(1, 2);
  Aeq << 1, 1;
  Vec beq(1);
  beq << 1;
  Solver s(H, A, Aeq);
  EXPECT_EQ(s.status(), QpStatus::not_run);
  ASSERT_EQ(s.solve(f, b, beq), QpStatus::optimal);
  EXPECT_NEAR(s.solution()(0), 0.25, 1e-14);
  EXPECT_NEAR(s.solution()(1), 0.75, 1e-14);
  EXPECT_EQ(s.num_active(), 0);
  // lambda from stationarity by hand: HU + f = (2.75, 2.75) = -lambda (1, 1).
  EXPECT_NEAR(s.eq_multipliers()(0), -2.75, 1e-13);
  EXPECT_NEAR(s.objective(), 0.5 * s.solution().dot(H * s.solution()) + f.dot(s.solution()), 1e-14);
  EXPECT_LT(
      dmpc::kkt_residuals(H, f, A, b, Aeq, beq, s.solution(), s.multipliers(), s.eq_multipliers())
          .max(),
      1e-14);
  // Same problem with f pushing x2 negative: bound becomes active, x = (1, 0).
  f << 1, 10;
  ASSERT_EQ(s.solve(f, b, beq), QpStatus::optimal);
  EXPECT_NEAR(s.solution()(0), 1.0, 1e-14);
  EXPECT_NEAR(s.solution()(1), 0.0, 1e-14);
  ASSERT_EQ(s.num_active(), 1);
  EXPECT_EQ(s.active_set()(0), 1);
  EXPECT_GT(s.multipliers()(1), 0.0);
  EXPECT_LT(
      dmpc::kkt_residuals(H, f, A, b, Aeq, beq, s.solution(), s.multipliers(), s.eq_multipliers())
          .max(),
      1e-13);
}

TEST(DualActiveSet, UnconstrainedAndBoxClosedForms) {
  Rng r(11);
  for (int n : {1, 3, 8}) {
    const Mat H = r.spd(n, 50.0);
    const Vec f = r.vector(n);
    Solver s0(H, Mat(0, n));
    ASSERT_EQ(s0.solve(f, Vec(0)), QpStatus::optimal);
    const Vec Uu = H.llt().solve(-f);
    EXPECT_LT(inf_norm(s0.solution() - Uu), 1e-12);
    EXPECT_EQ(s0.iterations(), 0);
    // Diagonal H with a box: the solution is the clipped unconstrained minimiser.
    const Vec d = Vec::NullaryExpr(n, [&] { return r.uniform(0.5, 4.0); });
    Mat A(2 * n, n);
    A << Mat::Identity(n, n), -Mat::Identity(n, n);
    Vec lo = Vec::Constant(n, -0.3), hi = Vec::Constant(n, 0.5);
    Vec b(2 * n);
    b << hi, -lo;
    Solver sb(Mat(d.asDiagonal()), A);
    ASSERT_EQ(sb.solve(f, b), QpStatus::optimal);
    const Vec clipped = (-f.cwiseQuotient(d)).cwiseMax(lo).cwiseMin(hi);
    EXPECT_LT(inf_norm(sb.solution() - clipped), 1e-14);
  }
}

// --- exact solver: random strictly convex QPs ------------------------------------------------

TEST(DualActiveSet, RandomQpsMeetKkt) {
  Rng r(2024);
  int count = 0;
  double worst = 0, worst_known = 0;
  for (int trial = 0; trial < 360; ++trial) {
    Qp q;
    const int kind = trial % 4;
    const int n = r.integer(1, 60);
    if (kind == 0) {  // random feasible, inequalities only
      q = random_feasible(r, n, r.integer(0, 150), 0, std::pow(10.0, r.uniform(0, 3)));
    } else if (kind == 1) {  // random feasible with equalities
      q = random_feasible(r, n, r.integer(0, 120), r.integer(1, std::max(1, n / 2)),
                          std::pow(10.0, r.uniform(0, 3)));
    } else {  // known solution, degenerate: weakly active rows (possibly > n), duplicates
      const int me = kind == 3 ? r.integer(0, std::max(0, n / 3)) : 0;
      const int act = r.integer(0, std::max(0, n - me));
      const int weak = r.integer(0, n);
      const int dups = r.integer(0, 10);
      const int inact = r.integer(0, std::max(0, 150 - act - weak - 2 * dups));
      q = known_solution(r, n, act, weak, inact, me, dups, std::pow(10.0, r.uniform(0, 2)));
    }
    Solver s(q.H, q.A, q.Aeq);
    const QpStatus st = s.solve(q.f, q.b, q.beq);
    ASSERT_EQ(st, QpStatus::optimal) << "trial " << trial << " n " << n << " m " << q.A.rows();
    const auto k = rel_kkt(q, s);
    EXPECT_LE(k.max(), 1e-9) << "trial " << trial << ": " << describe(k);
    worst = std::max(worst, k.max());
    if (q.Ustar.size()) {
      const double err = inf_norm(s.solution() - q.Ustar) / std::max(1.0, inf_norm(q.Ustar));
      EXPECT_LE(err, 1e-8) << "trial " << trial;
      worst_known = std::max(worst_known, err);
    }
    // Equalities hold to rounding.
    if (q.Aeq.rows()) {
      EXPECT_LE(inf_norm(q.Aeq * s.solution() - q.beq), 1e-9 * (1 + inf_norm(q.beq)));
    }
    ++count;
  }
  EXPECT_EQ(count, 360);
  RecordProperty("worst_relative_kkt", std::to_string(worst));
  RecordProperty("worst_known_solution_error", std::to_string(worst_known));
}

TEST(DualActiveSet, IllConditionedDegenerateQps) {
  // H with condition up to 1e6; rows duplicated, negated (a and -a: slabs and equalities) and
  // scaled copies of earlier rows; a third of the rows pass through the feasible point x0.
  Rng r(606);
  double worst = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int n = r.integer(1, 30), m = r.integer(0, 80);
    const int me = n > 1 ? r.integer(0, std::min(2, n - 1)) : 0;
    Qp q;
    q.H = r.spd(n, std::pow(10.0, r.uniform(0, 6)));
    q.A = r.matrix(m, n);
    for (int i = 1; i < m; ++i) {
      const int kind = r.integer(0, 9), src = r.integer(0, i - 1);
      if (kind == 0) q.A.row(i) = q.A.row(src);
      if (kind == 1) q.A.row(i) = -q.A.row(src);
      if (kind == 2) q.A.row(i) = (0.5 + r.integer(0, 3)) * q.A.row(src);
    }
    q.Aeq = r.matrix(me, n);
    const Vec x0 = r.vector(n);
    q.b = q.A * x0;
    for (int i = 0; i < m; ++i)
      if (r.integer(0, 2)) q.b(i) += std::abs(r.normal());
    q.beq = q.Aeq * x0;
    q.f = std::pow(10.0, r.integer(0, 3)) * r.vector(n);
    Solver s(q.H, q.A, q.Aeq);
    ASSERT_EQ(s.solve(q.f, q.b, q.beq), QpStatus::optimal) << "trial " << trial;
    const auto k = rel_kkt(q, s);
    EXPECT_LE(k.max(), 1e-9) << "trial " << trial << ": " << describe(k);
    worst = std::max(worst, k.max());
    for (int step = 0; step < 2; ++step) {  // warm re-solves agree with cold ones
      const Vec f = q.f + 0.3 * r.vector(n);
      ASSERT_EQ(s.solve(f, q.b, q.beq), QpStatus::optimal);
      Solver c(q.H, q.A, q.Aeq);
      ASSERT_EQ(c.solve(f, q.b, q.beq), QpStatus::optimal);
      EXPECT_LE(inf_norm(s.solution() - c.solution()) / (1 + inf_norm(c.solution())), 1e-8)
          << "trial " << trial;
    }
  }
  RecordProperty("worst_relative_kkt", std::to_string(worst));
}

TEST(DualActiveSet, DegenerateVertexIllConditioned) {
  // The solution is a vertex with n strongly active rows and up to n more rows through it
  // (weakly active); rounding makes those look slightly violated and linearly dependent,
  // which must not be mistaken for infeasibility.
  Rng r(515);
  for (int trial = 0; trial < 150; ++trial) {
    const int n = r.integer(2, 30);
    Qp q = known_solution(r, n, n, r.integer(1, n), r.integer(0, 30), 0, r.integer(0, 3),
                          std::pow(10.0, r.uniform(4, 10)));
    for (double tol : {1e-10, 1e-13}) {  // a tight tolerance makes rounding look like violation
      dmpc::DualActiveSetSettings<double> st;
      st.primal_tolerance = tol;
      Solver s(q.H, q.A, q.Aeq, st);
      ASSERT_EQ(s.solve(q.f, q.b, q.beq), QpStatus::optimal) << "trial " << trial << " " << tol;
      EXPECT_LE(rel_kkt(q, s).max(), 1e-9) << "trial " << trial;
      EXPECT_LE(inf_norm(s.solution() - q.Ustar) / (1 + inf_norm(q.Ustar)), 1e-6) << trial;
    }
  }
}

TEST(DualActiveSet, EqualityOnlyMatchesKktLinearSystem) {
  Rng r(7);
  for (int trial = 0; trial < 40; ++trial) {
    const int n = r.integer(1, 40), me = r.integer(1, n);
    const Mat H = r.spd(n, 100.0);
    const Mat Aeq = r.matrix(me, n);
    const Vec f = r.vector(n), beq = r.vector(me);
    Mat K = Mat::Zero(n + me, n + me);
    K.topLeftCorner(n, n) = H;
    K.topRightCorner(n, me) = Aeq.transpose();
    K.bottomLeftCorner(me, n) = Aeq;
    Vec rhs(n + me);
    rhs << -f, beq;
    const Vec sol = K.fullPivLu().solve(rhs);
    Solver s(H, Mat(0, n), Aeq);
    ASSERT_EQ(s.solve(f, Vec(0), beq), QpStatus::optimal);
    const double scale = 1 + inf_norm(sol);
    EXPECT_LT(inf_norm(s.solution() - sol.head(n)), 1e-10 * scale) << trial;
    EXPECT_LT(inf_norm(s.eq_multipliers() - sol.tail(me)), 1e-9 * scale) << trial;
    EXPECT_LT(inf_norm(Aeq * s.solution() - beq), 1e-11 * scale);
  }
}

TEST(DualActiveSet, InfiniteRowsAreIgnored) {
  Rng r(5);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = r.integer(2, 20);
    Qp q = random_feasible(r, n, 30, 1, 10.0);
    // Switch off a third of the rows; the result must equal the solve without them.
    std::vector<int> keep;
    Vec b = q.b;
    for (int i = 0; i < q.A.rows(); ++i) {
      if (i % 3 == 0)
        b(i) = kInf;
      else
        keep.push_back(i);
    }
    Mat Ak(keep.size(), n);
    Vec bk(keep.size());
    for (std::size_t j = 0; j < keep.size(); ++j) {
      Ak.row(j) = q.A.row(keep[j]);
      bk(j) = q.b(keep[j]);
    }
    Solver s(q.H, q.A, q.Aeq), sk(q.H, Ak, q.Aeq);
    ASSERT_EQ(s.solve(q.f, q.b, q.beq), QpStatus::optimal);  // warm set from the full problem
    ASSERT_EQ(s.solve(q.f, b, q.beq), QpStatus::optimal);
    ASSERT_EQ(sk.solve(q.f, bk, q.beq), QpStatus::optimal);
    EXPECT_LT(inf_norm(s.solution() - sk.solution()), 1e-9 * (1 + inf_norm(sk.solution())));
    for (int i = 0; i < q.A.rows(); i += 3) EXPECT_EQ(s.multipliers()(i), 0.0);
  }
}

// --- warm start ------------------------------------------------------------------------------

TEST(DualActiveSet, WarmAndColdSolvesAgree) {
  Rng r(99);
  double worst = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const int n = r.integer(1, 50), m = r.integer(1, 120), me = r.integer(0, std::min(3, n - 1));
    Qp q = random_feasible(r, n, m, me, 100.0);
    Solver warm(q.H, q.A, q.Aeq);
    dmpc::DualActiveSetSettings<double> cold_settings;
    cold_settings.warm_start = false;
    Solver cold_flag(q.H, q.A, q.Aeq, cold_settings);
    for (int step = 0; step < 8; ++step) {
      // Small drifts (MPC-like) and, every third step, a large change that invalidates the
      // stored active set (multipliers turn negative, rows switch off).
      const double size = step % 3 == 2 ? 10.0 : 0.1;
      const Vec f = q.f + size * r.vector(n);
      Vec b = q.b + size * 0.1 * r.vector(m).cwiseAbs();
      if (step % 4 == 3) b(r.integer(0, m - 1)) = kInf;
      ASSERT_EQ(warm.solve(f, b, q.beq), QpStatus::optimal);
      Solver fresh(q.H, q.A, q.Aeq);
      ASSERT_EQ(fresh.solve(f, b, q.beq), QpStatus::optimal);
      ASSERT_EQ(cold_flag.solve(f, b, q.beq), QpStatus::optimal);
      const double scale = 1 + inf_norm(fresh.solution());
      const double dev = inf_norm(warm.solution() - fresh.solution()) / scale;
      EXPECT_LE(dev, 1e-9) << "trial " << trial << " step " << step;
      EXPECT_LE(inf_norm(cold_flag.solution() - fresh.solution()) / scale, 1e-12);
      worst = std::max(worst, dev);
      Qp qk = q;
      qk.f = f;
      qk.b = b;
      EXPECT_LE(rel_kkt(qk, warm).max(), 1e-9);
    }
  }
  RecordProperty("worst_warm_cold_deviation", std::to_string(worst));
}

TEST(DualActiveSet, WarmStartSavesIterationsOnRepeatedData) {
  Rng r(3);
  Qp q = random_feasible(r, 30, 80, 2, 10.0);
  Solver s(q.H, q.A, q.Aeq);
  ASSERT_EQ(s.solve(q.f, q.b, q.beq), QpStatus::optimal);
  ASSERT_GT(s.iterations(), 0);
  const Vec U1 = s.solution();
  ASSERT_EQ(s.solve(q.f, q.b, q.beq), QpStatus::optimal);
  EXPECT_EQ(s.iterations(), 0);  // the stored active set is already optimal
  EXPECT_LT(inf_norm(s.solution() - U1), 1e-12 * (1 + inf_norm(U1)));
  s.reset_warm_start();
  ASSERT_EQ(s.solve(q.f, q.b, q.beq), QpStatus::optimal);
  EXPECT_GT(s.iterations(), 0);
}

TEST(DualActiveSet, FactorRefreshKeepsResults) {
  Rng r(17);
  Qp q = random_feasible(r, 20, 60, 1, 30.0);
  dmpc::DualActiveSetSettings<double> st;
  st.refresh_rotations = 1;  // rebuild the factorization at every warm solve
  Solver s(q.H, q.A, q.Aeq, st), ref(q.H, q.A, q.Aeq);
  for (int step = 0; step < 10; ++step) {
    const Vec f = q.f + r.vector(20);
    ASSERT_EQ(s.solve(f, q.b, q.beq), QpStatus::optimal);
    ASSERT_EQ(ref.solve(f, q.b, q.beq), QpStatus::optimal);
    EXPECT_LT(inf_norm(s.solution() - ref.solution()), 1e-10 * (1 + inf_norm(ref.solution())));
  }
}

// --- infeasibility and limits ---------------------------------------------------------------

TEST(DualActiveSet, InfeasibleProblemsAreReported) {
  Rng r(31);
  for (int trial = 0; trial < 150; ++trial) {
    const int n = r.integer(1, 30);
    Qp q = random_feasible(r, n, r.integer(0, 60), trial % 3 == 0 ? 1 : 0,
                           std::pow(10.0, r.uniform(0, 4)));
    // Farkas certificate: rows a_1..a_k, a_{k+1} = -sum w_i a_i (w > 0) with
    // b_{k+1} = -sum w_i b_i - gap, so y = (w, 1) >= 0 has A'y = 0 and b'y = -gap < 0.
    const int k = r.integer(1, 4);
    Mat extra(k + 1, n);
    Vec bextra(k + 1);
    Vec comb = Vec::Zero(n);
    double bcomb = 0;
    for (int i = 0; i < k; ++i) {
      extra.row(i) = r.matrix(1, n);
      bextra(i) = r.normal();
      const double w = r.uniform(0.2, 2.0);
      comb += w * extra.row(i).transpose();
      bcomb += w * bextra(i);
    }
    extra.row(k) = -comb.transpose();
    bextra(k) = -bcomb - std::pow(10.0, -r.integer(0, 6));
    Mat A(q.A.rows() + k + 1, n);
    A << q.A, extra;
    Vec b(A.rows());
    b << q.b, bextra;
    // Shuffle rows so the contradiction is not always last.
    Eigen::PermutationMatrix<Eigen::Dynamic> P(A.rows());
    P.setIdentity();
    std::shuffle(P.indices().data(), P.indices().data() + P.indices().size(), r.g);
    A = P * A;
    b = P * b;
    Solver s(q.H, A, q.Aeq);
    EXPECT_EQ(s.solve(q.f, b, q.beq), QpStatus::infeasible) << "trial " << trial;
    EXPECT_TRUE(s.solution().allFinite());
    // The same solver recovers on feasible data afterwards.
    Vec bf = b;
    for (int i = 0; i < A.rows(); ++i) bf(i) = kInf;
    Solver ref(q.H, Mat(0, n), q.Aeq);
    ASSERT_EQ(ref.solve(q.f, Vec(0), q.beq), QpStatus::optimal);
    ASSERT_EQ(s.solve(q.f, bf, q.beq), QpStatus::optimal);
    EXPECT_LT(inf_norm(s.solution() - ref.solution()), 1e-10 * (1 + inf_norm(ref.solution())));
  }
}

TEST(DualActiveSet, InfeasibleSpecialCases) {
  Mat H = Mat::Identity(2, 2);
  Vec f = Vec::Zero(2);
  // Contradictory parallel rows: x1 <= 0 and x1 >= 1.
  Mat A(2, 2);
  A << 1, 0, -1, 0;
  Vec b(2);
  b << 0, -1;
  EXPECT_EQ(Solver(H, A).solve(f, b), QpStatus::infeasible);
  // A zero row with a negative right-hand side.
  Mat Z = Mat::Zero(1, 2);
  Vec bz(1);
  bz << -1e-3;
  EXPECT_EQ(Solver(H, Z).solve(f, bz), QpStatus::infeasible);
  bz << 0;
  EXPECT_EQ(Solver(H, Z).solve(f, bz), QpStatus::optimal);
  // Equality outside the inequality region: x1 + x2 = 3, x <= 1.
  Mat Aeq(1, 2);
  Aeq << 1, 1;
  Vec beq(1);
  beq << 3;
  Vec b1 = Vec::Ones(2);
  EXPECT_EQ(Solver(H, Mat(Mat::Identity(2, 2)), Aeq).solve(f, b1, beq), QpStatus::infeasible);
  // Linearly dependent equalities: implied by the others when b_eq is consistent (solved, the
  // dependent row's multiplier 0), infeasible with a certificate otherwise; never NaN.
  Mat Aeq2(2, 2);
  Aeq2 << 1, 1, 2, 2;
  Vec beq2(2);
  beq2 << 1, 2;
  Solver sd(H, A, Aeq2);
  EXPECT_TRUE(sd.equalities_dependent());
  ASSERT_EQ(sd.solve(f, b1, beq2), QpStatus::optimal);
  EXPECT_NEAR(sd.solution().sum(), 1.0, 1e-12);
  EXPECT_LE(dmpc::kkt_residuals_relative(H, f, A, b1, Aeq2, beq2, sd.solution(), sd.multipliers(),
                                         sd.eq_multipliers())
                .max(),
            1e-12);
  beq2 << 1, 2.5;  // 2 (x1 + x2) = 2.5 contradicts x1 + x2 = 1
  EXPECT_EQ(sd.solve(f, b1, beq2), QpStatus::infeasible);
  EXPECT_TRUE(sd.solution().allFinite());
  EXPECT_TRUE(dmpc::farkas_residuals(A, b1, Aeq2, beq2, sd.infeasibility_certificate(),
                                     sd.eq_infeasibility_certificate())
                  .certifies(1e-9));
  Mat Aeq3(3, 2);  // more equalities than variables
  Aeq3 << 1, 0, 0, 1, 1, 1;
  Solver s3(H, Mat(0, 2), Aeq3);
  EXPECT_EQ(s3.solve(f, Vec(0), Vec::Ones(3)), QpStatus::infeasible);  // 1 + 1 != 1
  EXPECT_TRUE(dmpc::farkas_residuals(Mat(0, 2), Vec(0), Aeq3, Vec::Ones(3),
                                     s3.infeasibility_certificate(),
                                     s3.eq_infeasibility_certificate())
                  .certifies(1e-9));
  const Vec beq3 = (Vec(3) << 1, 1, 2).finished();  // consistent: x = (1, 1)
  ASSERT_EQ(s3.solve(f, Vec(0), beq3), QpStatus::optimal);
  EXPECT_NEAR((s3.solution() - Vec::Ones(2)).norm(), 0.0, 1e-12);
}

TEST(DualActiveSet, IterationBudget) {
  Rng r(8);
  Qp q = known_solution(r, 20, 12, 0, 20, 0, 0, 10.0);
  dmpc::DualActiveSetSettings<double> st;
  st.max_iterations = 3;
  Solver s(q.H, q.A, st);
  EXPECT_EQ(s.solve(q.f, q.b), QpStatus::max_iterations);
  EXPECT_EQ(s.iterations(), 3);
  EXPECT_TRUE(s.solution().allFinite());
  // Dual feasibility holds at every iterate of the dual method.
  EXPECT_GE(s.multipliers().minCoeff(), 0.0);
  Solver full(q.H, q.A);
  ASSERT_EQ(full.solve(q.f, q.b), QpStatus::optimal);
  EXPECT_GT(full.iterations(), 3);
}

// --- invalid input --------------------------------------------------------------------------

template <typename F>
void expect_throw_naming(F&& make, const std::string& name) {
  try {
    make();
    ADD_FAILURE() << "no exception, expected one naming " << name;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
}

TEST(DualActiveSet, MemoryBytesCountsItsStorage) {
  // Lower bound from the storage the method needs whatever its layout: H, J = L^{-T}, the
  // equality-only copy of J and R (n x n each), plus the distinct constraint directions (n x k,
  // here k = m / 2 general rows stacked as [-G; G]); and the count grows with n, m and Scalar.
  const Eigen::Index n = 8, k = 5;
  const Mat Hb = Mat::Identity(2 * n, 2 * n) + Mat::Constant(2 * n, 2 * n, 0.1);  // SPD
  const Mat H = Hb.topLeftCorner(n, n);
  Mat G(k, n);
  for (Eigen::Index i = 0; i < k; ++i)
    for (Eigen::Index j = 0; j < n; ++j) G(i, j) = std::cos(double(3 * i + j + 1));
  Mat A(2 * k, n);
  A << -G, G;
  const Solver s(H, A), s0(H, Mat(0, n)), s_big(Hb, Mat(0, 2 * n));
  const std::size_t d = sizeof(double);
  EXPECT_GE(s.memory_bytes(), (4 * n * n + n * k) * d);
  EXPECT_GE(s0.memory_bytes(), 4 * n * n * d);
  EXPECT_GT(s.memory_bytes(), s0.memory_bytes());
  EXPECT_GE(s_big.memory_bytes(), 3 * s0.memory_bytes());  // O(n^2)
  const dmpc::DualActiveSetSolver<float> sf(H.cast<float>(), A.cast<float>());
  EXPECT_LT(sf.memory_bytes(), s.memory_bytes());
  EXPECT_GE(sf.memory_bytes(), (4 * n * n + n * k) * sizeof(float));
}

TEST(DualActiveSet, InvalidConstructionThrowsNamingArgument) {
  Mat H = Mat::Identity(3, 3);
  Mat A = Mat::Ones(2, 3), Aeq = Mat::Ones(1, 3);
  Mat Hns = H;
  Hns(0, 1) = 0.5;
  expect_throw_naming([&] { Solver(Hns, A); }, "H: not symmetric");
  Mat Hnpd = -H;
  expect_throw_naming([&] { Solver(Hnpd, A); }, "H: not positive definite");
  Mat Hsing = Mat::Zero(3, 3);
  Hsing(0, 0) = 1;
  expect_throw_naming([&] { Solver(Hsing, A); }, "H: not positive definite");
  Mat Hnan = H;
  Hnan(1, 1) = std::numeric_limits<double>::quiet_NaN();
  expect_throw_naming([&] { Solver(Hnan, A); }, "H: non-finite");
  expect_throw_naming([&] { Solver(Mat(Mat::Identity(3, 2)), A); }, "H: must be square");
  expect_throw_naming([&] { Solver(H, Mat(Mat::Ones(2, 4))); }, "A: wrong size");
  Mat Anan = A;
  Anan(1, 2) = kInf;
  expect_throw_naming([&] { Solver(H, Anan); }, "A: non-finite");
  expect_throw_naming([&] { Solver(H, A, Mat(Mat::Ones(1, 2))); }, "A_eq: wrong size");
  dmpc::DualActiveSetSettings<double> st;
  st.max_iterations = 0;
  expect_throw_naming([&] { Solver(H, A, st); }, "settings.max_iterations");
  st = {};
  st.primal_tolerance = -1;
  expect_throw_naming([&] { Solver(H, A, st); }, "settings.primal_tolerance");
}

TEST(DualActiveSet, InvalidSolveDataReturnsStatus) {
  Mat H = Mat::Identity(2, 2);
  Mat A = Mat::Identity(2, 2), Aeq = Mat::Ones(1, 2);
  Solver s(H, A, Aeq);
  Vec f = Vec::Ones(2), b = Vec::Ones(2), beq = Vec::Zero(1);
  ASSERT_EQ(s.solve(f, b, beq), QpStatus::optimal);
  const Vec U = s.solution();
  Vec bad = f;
  bad(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(s.solve(bad, b, beq), QpStatus::invalid_input);
  bad(0) = kInf;
  EXPECT_EQ(s.solve(bad, b, beq), QpStatus::invalid_input);
  Vec bb = b;
  bb(1) = -kInf;
  EXPECT_EQ(s.solve(f, bb, beq), QpStatus::invalid_input);
  bb(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(s.solve(f, bb, beq), QpStatus::invalid_input);
  EXPECT_EQ(s.solve(f, Vec::Ones(3), beq), QpStatus::invalid_input);
  EXPECT_EQ(s.solve(f, b), QpStatus::invalid_input);  // equalities exist but no b_eq
  EXPECT_EQ(s.status(), QpStatus::invalid_input);
  EXPECT_EQ(U, s.solution());  // previous result kept
  EXPECT_STREQ(dmpc::to_string(QpStatus::invalid_input), "invalid_input");
  EXPECT_STREQ(dmpc::to_string(QpStatus::optimal), "optimal");
  EXPECT_STREQ(dmpc::to_string(QpStatus::infeasible), "infeasible");
  EXPECT_STREQ(dmpc::to_string(QpStatus::max_iterations), "max_iterations");
  EXPECT_STREQ(dmpc::to_string(QpStatus::not_run), "not_run");
}

TEST(DualActiveSet, FloatInstantiation) {
  Eigen::MatrixXf H(2, 2);
  H << 4, 1, 1, 2;
  Eigen::VectorXf f(2);
  f << 1, 1;
  Eigen::MatrixXf A = -Eigen::MatrixXf::Identity(2, 2), Aeq(1, 2);
  Aeq << 1, 1;
  Eigen::VectorXf b = Eigen::VectorXf::Zero(2), beq = Eigen::VectorXf::Ones(1);
  dmpc::DualActiveSetSolver<float> s(H, A, Aeq);
  ASSERT_EQ(s.solve(f, b, beq), QpStatus::optimal);
  EXPECT_NEAR(s.solution()(0), 0.25f, 1e-5f);
  EXPECT_NEAR(s.solution()(1), 0.75f, 1e-5f);
  dmpc::LagrangianSolver<float> l(H, A, Aeq);
  EXPECT_NE(l.solve(f, b, beq), QpStatus::invalid_input);
}

// --- no allocation in solve() ----------------------------------------------------------------

TEST(DualActiveSet, SolveDoesNotAllocate) {
  Rng r(4);
  Qp q = random_feasible(r, 25, 70, 2, 100.0);
  Solver s(q.H, q.A, q.Aeq);
  Vec f = q.f, b = q.b, bad = q.f;
  bad(0) = kInf;
  QpStatus st[6];
  Eigen::internal::set_is_malloc_allowed(false);
  st[0] = s.solve(f, b, q.beq);  // cold
  f *= 1.5;
  b(0) = kInf;
  st[1] = s.solve(f, b, q.beq);  // warm, with a row switched off
  f = -10 * f;
  st[2] = s.solve(f, b, q.beq);  // warm set invalid: drops
  st[3] = s.solve(bad, b, q.beq);
  (void)s.objective();
  Eigen::internal::set_is_malloc_allowed(true);
  Mat A2(2, 25);
  A2.setZero();
  A2(0, 0) = 1;
  A2(1, 0) = -1;
  Vec b2(2);
  b2 << 0, -1;
  const Vec b2ok = b2.cwiseAbs();
  Solver si(q.H, A2, q.Aeq);
  Eigen::internal::set_is_malloc_allowed(false);
  st[4] = si.solve(q.f, b2, q.beq);  // infeasible
  st[5] = si.solve(q.f, b2ok, q.beq);
  Eigen::internal::set_is_malloc_allowed(true);
  dmpc::DualActiveSetSettings<double> refresh;
  refresh.refresh_rotations = 1;
  Solver sr(q.H, q.A, q.Aeq, refresh);
  QpStatus st_refresh[2];
  Eigen::internal::set_is_malloc_allowed(false);
  st_refresh[0] = sr.solve(q.f, q.b, q.beq);
  st_refresh[1] = sr.solve(f, q.b, q.beq);  // rebuilds the factorization first
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(st_refresh[0], QpStatus::optimal);
  EXPECT_EQ(st_refresh[1], QpStatus::optimal);
  EXPECT_EQ(st[0], QpStatus::optimal);
  EXPECT_EQ(st[1], QpStatus::optimal);
  EXPECT_EQ(st[2], QpStatus::optimal);
  EXPECT_EQ(st[3], QpStatus::invalid_input);
  EXPECT_EQ(st[4], QpStatus::infeasible);
  EXPECT_EQ(st[5], QpStatus::optimal);
}

// --- first-order Lagrangian solver -----------------------------------------------------------

// Straightforward transcription of the seed loop (Example 4 / SPP 6), used as the reference.
struct SeedLoop {
  Vec U, mu, lam;
  int iterations = 0;
  void run(const Qp& q, double alpha, double beta, int max_it, double tol) {
    for (int i = 1; i <= max_it; ++i) {
      iterations = i;
      const Vec gf = q.H * U + q.f + q.A.transpose() * mu + q.Aeq.transpose() * lam;
      const Vec g_con = q.A * U - q.b;
      const Vec g_eq = q.Aeq * U - q.beq;
      const Vec next_U = U - alpha * gf;
      mu = (mu + beta * g_con).cwiseMax(0.0);
      lam = lam + beta * g_eq;
      if (tol > 0 && (next_U - U).cwiseAbs().maxCoeff() < tol) break;
      U = next_U;
    }
  }
};

TEST(Lagrangian, ReproducesSeedLoopStepForStep) {
  Rng r(12);
  for (int trial = 0; trial < 5; ++trial) {
    Qp q = random_feasible(r, r.integer(1, 8), r.integer(1, 10), trial % 2, 5.0);
    dmpc::LagrangianSettings<double> st;
    st.alpha = 0.05;
    st.beta = 0.03;
    st.max_iterations = 1;  // one seed iteration per solve; warm start continues the sequence
    Lagrangian l(q.H, q.A, q.Aeq, st);
    SeedLoop ref{Vec::Zero(q.H.rows()), Vec::Zero(q.A.rows()), Vec::Zero(q.Aeq.rows())};
    for (int step = 0; step < 60; ++step) {
      l.solve(q.f, q.b, q.beq);
      ref.run(q, st.alpha, st.beta, 1, 0.0);
      const double scale = 1 + inf_norm(ref.U) + inf_norm(ref.mu);
      ASSERT_LT(inf_norm(l.solution() - ref.U), 1e-13 * scale) << "step " << step;
      ASSERT_LT(inf_norm(l.multipliers() - ref.mu), 1e-13 * scale) << "step " << step;
      ASSERT_LT(inf_norm(l.eq_multipliers() - ref.lam), 1e-13 * scale) << "step " << step;
      EXPECT_EQ(l.iterations(), 1);
    }
    // A 200-iteration solve from zero equals 200 reference iterations (Example 4's loop).
    dmpc::LagrangianSettings<double> st200 = st;
    st200.max_iterations = 200;
    Lagrangian l200(q.H, q.A, q.Aeq, st200);
    l200.solve(q.f, q.b, q.beq);
    SeedLoop ref200{Vec::Zero(q.H.rows()), Vec::Zero(q.A.rows()), Vec::Zero(q.Aeq.rows())};
    ref200.run(q, st.alpha, st.beta, 200, 0.0);
    EXPECT_EQ(l200.iterations(), 200);
    EXPECT_LT(inf_norm(l200.solution() - ref200.U), 1e-12 * (1 + inf_norm(ref200.U)));
  }
}

TEST(Lagrangian, Spp6StoppingRule) {
  Rng r(21);
  Qp q = random_feasible(r, 4, 6, 0, 3.0);
  dmpc::LagrangianSettings<double> st;
  st.alpha = 0.01;
  st.beta = 0.01;
  st.max_iterations = 100000;
  st.tolerance = 1e-5;  // SPP 6: if abs(next_x - x) < 1.0e-5, break
  Lagrangian l(q.H, q.A, st);
  l.solve(q.f, q.b);
  SeedLoop ref{Vec::Zero(4), Vec::Zero(6), Vec::Zero(0)};
  ref.run(q, st.alpha, st.beta, st.max_iterations, st.tolerance);
  EXPECT_EQ(l.iterations(), ref.iterations);
  EXPECT_LT(l.iterations(), st.max_iterations);
  EXPECT_LT(inf_norm(l.solution() - ref.U), 1e-12 * (1 + inf_norm(ref.U)));
  EXPECT_LT(inf_norm(l.multipliers() - ref.mu), 1e-12 * (1 + inf_norm(ref.mu)));
}

TEST(Lagrangian, SpectrumMatchesIndependentComputation) {
  Rng r(41);
  for (int trial = 0; trial < 10; ++trial) {
    const int n = r.integer(1, 12);
    Qp q = random_feasible(r, n, r.integer(0, 20), r.integer(0, 2), 50.0);
    const auto sp = Lagrangian::spectrum(q.H, q.A, q.Aeq);
    const Vec ev = Eigen::EigenSolver<Mat>(q.H).eigenvalues().real();
    EXPECT_NEAR(sp.h_min, ev.minCoeff(), 1e-10 * ev.maxCoeff());
    EXPECT_NEAR(sp.h_max, ev.maxCoeff(), 1e-10 * ev.maxCoeff());
    Mat C(q.A.rows() + q.Aeq.rows(), n);
    C << q.A, q.Aeq;
    double lam = 0;
    if (C.rows()) {
      const Mat S = C * q.H.ldlt().solve(C.transpose());
      lam = Eigen::EigenSolver<Mat>(S).eigenvalues().real().maxCoeff();
    }
    EXPECT_NEAR(sp.constraint_max, lam, 1e-9 * std::max(1.0, lam));
  }
}

// Spectral radius of the linear iteration map M = [[I - aH, -aC'], [bC, I]] (file comment (1)).
double map_radius(const Mat& H, const Mat& C, double a, double b) {
  const Eigen::Index n = H.rows(), m = C.rows();
  Mat M(n + m, n + m);
  M << Mat::Identity(n, n) - a * H, -a * C.transpose(), b * C, Mat::Identity(m, m);
  return Eigen::EigenSolver<Mat>(M).eigenvalues().cwiseAbs().maxCoeff();
}

TEST(Lagrangian, LinearMapIsStableUnderBothRules) {
  Rng r(43);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = r.integer(1, 6), m = r.integer(1, n);  // full row rank C: no neutral modes
    const Mat H = r.spd(n, std::pow(10.0, r.uniform(0, 2)));
    const Mat C = r.matrix(m, n);
    const auto sp = Lagrangian::spectrum(H, C, Mat(0, n));
    const auto safe = Lagrangian::safe_settings(H, C);
    EXPECT_LT(map_radius(H, C, safe.alpha, safe.beta), 1.0) << trial;
    EXPECT_LT(map_radius(H, C, 1.0 / sp.h_max, 0.99 * sp.linear_beta_bound()), 1.0) << trial;
    EXPECT_LT(safe.beta, sp.linear_beta_bound());  // rule (3) is the more conservative
  }
  // Sharpness of beta < 1/Lambda when H and C'C commute (H = hI, one row): 1.02/Lambda fails.
  const Mat H = 2.0 * Mat::Identity(3, 3);
  const Mat C = r.matrix(1, 3);
  const auto sp = Lagrangian::spectrum(H, C, Mat(0, 3));
  EXPECT_GT(map_radius(H, C, 0.25, 1.02 * sp.linear_beta_bound()), 1.0);
  EXPECT_LT(map_radius(H, C, 0.25, 0.98 * sp.linear_beta_bound()), 1.0);
}

TEST(Lagrangian, SafeRuleConvergesToActiveSetSolution) {
  Rng r(77);
  double worst = 0;
  for (int trial = 0; trial < 24; ++trial) {
    const int n = r.integer(1, 6), m = r.integer(1, 8), me = trial % 3 == 0 ? 1 : 0;
    Qp q = random_feasible(r, n, m, std::min(me, n), 5.0);
    for (int i = 0; i < m; ++i) q.b(i) += 0.05;  // strictly feasible (bounded multipliers)
    q.f /= 5.0;
    Solver exact(q.H, q.A, q.Aeq);
    ASSERT_EQ(exact.solve(q.f, q.b, q.beq), QpStatus::optimal);
    dmpc::LagrangianSettings<double> base;
    base.max_iterations = 200000;  // no early stop: max|dU| is small long before convergence
    const auto st = Lagrangian::safe_settings(q.H, q.A, q.Aeq, base);
    Lagrangian l(q.H, q.A, q.Aeq, st);
    l.solve(q.f, q.b, q.beq);
    const double err = inf_norm(l.solution() - exact.solution()) / (1 + inf_norm(exact.solution()));
    EXPECT_LT(err, 1e-6) << "trial " << trial << " iterations " << l.iterations();
    EXPECT_EQ(l.status(), QpStatus::optimal) << "kkt " << l.kkt_residual();
    EXPECT_LE(l.primal_infeasibility(), 1e-6 * (1 + inf_norm(q.b)));
    worst = std::max(worst, err);
  }
  RecordProperty("worst_safe_rule_error", std::to_string(worst));
  // SPP 7 with the safe rule.
  Mat H(2, 2);
  H << 4, 1, 1, 2;
  Vec f(2);
  f << 1, 1;
  Mat Aeq(1, 2);
  Aeq << 1, 1;
  dmpc::LagrangianSettings<double> base;
  base.max_iterations = 20000;
  Lagrangian l(H, Mat(-Mat::Identity(2, 2)), Aeq,
               Lagrangian::safe_settings(H, Mat(-Mat::Identity(2, 2)), Aeq, base));
  EXPECT_EQ(l.solve(f, Vec::Zero(2), Vec::Ones(1)), QpStatus::optimal);
  EXPECT_NEAR(l.solution()(0), 0.25, 1e-8);
  EXPECT_NEAR(l.solution()(1), 0.75, 1e-8);
}

TEST(Lagrangian, WarmStartStartPointAndStatus) {
  Rng r(5);
  Qp q = random_feasible(r, 5, 7, 1, 4.0);
  dmpc::LagrangianSettings<double> st;
  st.alpha = 0.05;
  st.beta = 0.05;
  st.max_iterations = 30;
  st.warm_start = false;
  Lagrangian cold(q.H, q.A, q.Aeq, st);
  EXPECT_EQ(cold.status(), QpStatus::not_run);
  cold.solve(q.f, q.b, q.beq);
  const Vec U1 = cold.solution();
  cold.solve(q.f, q.b, q.beq);
  EXPECT_EQ(U1, cold.solution());                      // restarted from zero: same result
  EXPECT_EQ(cold.status(), QpStatus::max_iterations);  // 30 iterations are not enough
  EXPECT_GT(cold.kkt_residual(), st.kkt_tolerance);
  // Explicit start point: 30 iterations from (U0, mu0, lambda0) equal the reference loop.
  SeedLoop ref{r.vector(5), r.vector(7).cwiseAbs(), r.vector(1)};
  cold.set_start(ref.U, ref.mu, ref.lam);
  cold.solve(q.f, q.b, q.beq);
  ref.run(q, st.alpha, st.beta, 30, 0);
  EXPECT_LT(inf_norm(cold.solution() - ref.U), 1e-12 * (1 + inf_norm(ref.U)));
  // Reported residuals are the independent KKT evaluation of the returned point.
  const auto k = dmpc::kkt_residuals(q.H, q.f, q.A, q.b, q.Aeq, q.beq, cold.solution(),
                                     cold.multipliers(), cold.eq_multipliers());
  EXPECT_DOUBLE_EQ(cold.kkt().stationarity, k.stationarity);
  EXPECT_DOUBLE_EQ(cold.primal_infeasibility(), k.primal_infeasibility);
  // Warm start: two solves of 30 equal one of 60.
  st.warm_start = true;
  Lagrangian w(q.H, q.A, q.Aeq, st);
  w.solve(q.f, q.b, q.beq);
  w.solve(q.f, q.b, q.beq);
  st.max_iterations = 60;
  Lagrangian w60(q.H, q.A, q.Aeq, st);
  w60.solve(q.f, q.b, q.beq);
  EXPECT_LT(inf_norm(w.solution() - w60.solution()), 1e-13 * (1 + inf_norm(w60.solution())));
  w.reset_warm_start();
  w.solve(q.f, q.b, q.beq);
  Lagrangian w30(q.H, q.A, q.Aeq, [&] {
    auto s = st;
    s.max_iterations = 30;
    return s;
  }());
  w30.solve(q.f, q.b, q.beq);
  EXPECT_LT(inf_norm(w.solution() - w30.solution()), 1e-14 * (1 + inf_norm(w30.solution())));
}

TEST(Lagrangian, DivergenceAndInvalidInput) {
  Rng r(6);
  Qp q = random_feasible(r, 4, 5, 0, 10.0);
  dmpc::LagrangianSettings<double> st;
  st.alpha = 100.0;  // far beyond 2/h_max: diverges
  st.max_iterations = 5000;
  Lagrangian l(q.H, q.A, st);
  EXPECT_EQ(l.solve(q.f, q.b), QpStatus::max_iterations);
  EXPECT_TRUE(l.solution().allFinite());
  EXPECT_FALSE(l.kkt_residual() < 1.0);
  Vec bad = q.f;
  bad(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(l.solve(bad, q.b), QpStatus::invalid_input);
  EXPECT_EQ(l.solve(q.f, Vec::Ones(3)), QpStatus::invalid_input);
  Mat Hns = q.H;
  Hns(0, 1) += 1;
  expect_throw_naming([&] { Lagrangian(Hns, q.A); }, "H: not symmetric");
  expect_throw_naming([&] { Lagrangian(q.H, Mat(Mat::Ones(2, 3))); }, "A: wrong size");
  expect_throw_naming([&] { Lagrangian(q.H, q.A, Mat(Mat::Ones(1, 5))); }, "A_eq: wrong size");
  dmpc::LagrangianSettings<double> neg;
  neg.beta = 0;
  expect_throw_naming([&] { Lagrangian(q.H, q.A, neg); }, "settings.beta");
  expect_throw_naming([&] { l.set_start(Vec::Zero(3), Vec::Zero(5)); }, "U0");
  expect_throw_naming([&] { l.set_start(Vec::Zero(4), Vec::Zero(4)); }, "mu0");
  expect_throw_naming([&] { Lagrangian::safe_settings(Hns, q.A); }, "H: not symmetric");
}

TEST(Lagrangian, InfiniteRowsGetZeroMultiplier) {
  Rng r(9);
  Qp q = random_feasible(r, 3, 4, 0, 2.0);
  q.b(2) = kInf;
  Lagrangian l(q.H, q.A);
  l.solve(q.f, q.b);
  EXPECT_EQ(l.multipliers()(2), 0.0);
  EXPECT_TRUE(l.solution().allFinite());
}

TEST(Lagrangian, SolveDoesNotAllocate) {
  Rng r(10);
  Qp q = random_feasible(r, 12, 20, 2, 10.0);
  dmpc::LagrangianSettings<double> st;
  st.tolerance = 1e-9;
  Lagrangian l(q.H, q.A, q.Aeq, st);
  QpStatus s1, s2;
  Eigen::internal::set_is_malloc_allowed(false);
  s1 = l.solve(q.f, q.b, q.beq);
  s2 = l.solve(q.f, q.b, q.beq);
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_NE(s1, QpStatus::invalid_input);
  EXPECT_NE(s2, QpStatus::invalid_input);
}

// --- benchmark sequences P1-P3 (/work/shared/bench/qp-sequences) -------------------------------

std::string bench_dir() {
  const char* env = std::getenv("DMPC_QP_SEQUENCES");
  return env ? env : "/work/shared/bench/qp-sequences";
}

bool load_matrix(const std::string& path, Mat& X) {
  std::ifstream in(path);
  if (!in) return false;
  Eigen::Index rows = 0, cols = 0;
  in >> rows >> cols;
  X.resize(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) {
      std::string tok;
      in >> tok;
      X(i, j) = std::stod(tok);  // accepts inf / nan spellings
    }
  return static_cast<bool>(in);
}

void check_sequence(const std::string& name) {
  const std::string dir = bench_dir() + "/" + name;
  Mat H, A, B, F, Uref;
  if (!load_matrix(dir + "/H.txt", H) || !load_matrix(dir + "/A.txt", A) ||
      !load_matrix(dir + "/b.txt", B) || !load_matrix(dir + "/f.txt", F) ||
      !load_matrix(dir + "/Uref.txt", Uref))
    GTEST_SKIP() << "benchmark sequence not found: " << dir;
  const Mat Hs = 0.5 * (H + H.transpose());  // files carry 17 digits; symmetric to rounding
  Solver s(Hs, A);
  const Mat Bt = B.transpose(), Ft = F.transpose();
  double max_dev = 0, max_kkt = 0;
  int looser = 0;
  std::vector<double> times;
  for (Eigen::Index k = 0; k < F.rows(); ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    const QpStatus st = s.solve(Ft.col(k), Bt.col(k));
    times.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    ASSERT_EQ(st, QpStatus::optimal) << name << " step " << k;
    const Vec f = Ft.col(k), b = Bt.col(k), ur = Uref.row(k).transpose();
    const auto kk = dmpc::kkt_residuals_relative(Hs, f, A, b, Mat(0, Hs.rows()), Vec(0),
                                                 s.solution(), s.multipliers(), Vec(0));
    EXPECT_LE(kk.max(), 1e-9) << name << " step " << k << ": " << describe(kk);
    max_kkt = std::max(max_kkt, kk.max());
    const double dev = inf_norm(s.solution() - ur);
    max_dev = std::max(max_dev, dev);
    if (dev > 1e-8) {
      // Uref is looser here: give it the best multipliers on our active set (least squares)
      // and require our point to have the smaller KKT residual.
      ++looser;
      const auto act = s.active_set();
      Mat AS(act.size(), Hs.rows());
      for (Eigen::Index i = 0; i < act.size(); ++i) AS.row(i) = A.row(act(i));
      Vec mu_ref = Vec::Zero(A.rows());
      if (act.size()) {
        const Vec ms = AS.transpose().colPivHouseholderQr().solve(Vec(-(Hs * ur + f)));
        for (Eigen::Index i = 0; i < act.size(); ++i) mu_ref(act(i)) = ms(i);
      }
      const auto kr =
          dmpc::kkt_residuals_relative(Hs, f, A, b, Mat(0, Hs.rows()), Vec(0), ur, mu_ref, Vec(0));
      EXPECT_LT(kk.max(), kr.max()) << name << " step " << k << " dev " << dev;
    }
  }
  std::sort(times.begin(), times.end());
  ::testing::Test::RecordProperty(name + "_max_dev_vs_Uref", std::to_string(max_dev));
  ::testing::Test::RecordProperty(name + "_max_rel_kkt", std::to_string(max_kkt));
  ::testing::Test::RecordProperty(name + "_steps_looser_Uref", looser);
  ::testing::Test::RecordProperty(name + "_median_solve_us",
                                  std::to_string(times[times.size() / 2]));
  std::printf(
      "[ %s ] max |U - Uref| = %.3g, max rel KKT = %.3g, steps with |dU| > 1e-8: %d, "
      "median solve %.3g us (this build)\n",
      name.c_str(), max_dev, max_kkt, looser, times[times.size() / 2]);
}

TEST(BenchSequences, P1Wang) {
  check_sequence("wang");
}
TEST(BenchSequences, P2Robot) {
  check_sequence("robot");
}
TEST(BenchSequences, P2RobotR02) {
  check_sequence("robot_r02");
}
TEST(BenchSequences, P3Masses) {
  check_sequence("masses");
}

}  // namespace

namespace {

// The rounding-level term of the solver's row tolerance, 16 eps |b|inf, in units of
// primal_tolerance (1e-10).
double bfloor(const Qp& q) {
  double bmax = 0;
  for (Eigen::Index i = 0; i < q.b.size(); ++i)
    if (std::isfinite(q.b(i))) bmax = std::max(bmax, std::abs(q.b(i)));
  return 16 * std::numeric_limits<double>::epsilon() * bmax / 1e-10;
}

// The factor of |a_i| in the solver's row tolerance, in units of primal_tolerance (1e-10):
// |U| + 16 eps |f|inf / max H_ii / 1e-10 (recomputed from the data, see
// DualActiveSetSettings::primal_tolerance).
double u_scale(const Qp& q, const Vec& U) {
  return U.norm() + 16 * std::numeric_limits<double>::epsilon() * inf_norm(q.f) /
                        q.H.diagonal().maxCoeff() / 1e-10;
}

// --- reliability battery (issue: statuses that are always true) ----------------------------
// Random strictly convex QPs by family, each solved cold and then warm after a perturbation.
// A status is checked against what is known by construction and by independent evaluation:
// `optimal` must meet relative KKT <= 1e-9 (cond(H) <= 1e8; the figure above is reported) and
// every row within the solver's relative primal tolerance; `infeasible` must come with a
// certificate that farkas_residuals() accepts, and only for problems built infeasible;
// `max_iterations`/`inaccurate` only where the KKT conditions are not met.
// DMPC_BATTERY_SCALE multiplies the number of problems (the labelled ctest run `qp.battery_large`).

enum class Family {
  plain,
  degenerate,
  duplicated,
  scaled_parallel,
  equality_as_two,
  nearly_parallel,
  row_scaling,
  eq_mix,
  thin_slab,
  mpc_like,
  infeasible
};

const char* family_name(Family f) {
  switch (f) {
    case Family::plain:
      return "plain";
    case Family::degenerate:
      return "degenerate";
    case Family::duplicated:
      return "duplicated";
    case Family::scaled_parallel:
      return "scaled_parallel";
    case Family::equality_as_two:
      return "equality_as_two";
    case Family::nearly_parallel:
      return "nearly_parallel";
    case Family::row_scaling:
      return "row_scaling";
    case Family::eq_mix:
      return "eq_mix";
    case Family::thin_slab:
      return "thin_slab";
    case Family::mpc_like:
      return "mpc_like";
    case Family::infeasible:
      return "infeasible";
  }
  return "?";
}

struct BatteryQp {
  Qp qp;
  double cond = 1;
  bool feasible = true;
};

// Rows through a point x0 (active) and with slack, then the family's twist; f random.
BatteryQp make_battery_qp(Rng& r, Family fam) {
  BatteryQp out;
  const int n = r.integer(1, 30);
  out.cond = std::pow(10.0, r.uniform(0, 10));
  Qp& q = out.qp;
  q.H = r.spd(n, out.cond);
  const double fscale = std::pow(10.0, r.uniform(-1, 3));
  q.f = fscale * r.vector(n);
  const Vec x0 = r.vector(n);
  int m = r.integer(1, 3 * n + 5);
  q.A = r.matrix(m, n);
  q.b = q.A * x0;
  for (int i = 0; i < m; ++i) q.b(i) += r.integer(0, 2) == 0 ? 0.0 : r.uniform(0, 2);
  q.Aeq.resize(0, n);
  q.beq.resize(0);
  auto append = [&](const Eigen::RowVectorXd& a, double bi) {
    q.A.conservativeResize(q.A.rows() + 1, Eigen::NoChange);
    q.b.conservativeResize(q.b.size() + 1);
    q.A.row(q.A.rows() - 1) = a;
    q.b(q.b.size() - 1) = bi;
  };
  switch (fam) {
    case Family::plain:
      break;
    case Family::degenerate: {  // many rows through one vertex
      const int extra = r.integer(n, 3 * n);
      for (int k = 0; k < extra; ++k) {
        const Eigen::RowVectorXd a = r.matrix(1, n);
        append(a, a.dot(x0));
      }
      q.f = -(q.H * x0) - fscale * q.A.bottomRows(extra).transpose() *
                              Vec::NullaryExpr(extra, [&] { return r.uniform(0, 1); });
      break;
    }
    case Family::duplicated:
      for (int k = 0, c = r.integer(1, m); k < c; ++k) {
        const int i = r.integer(0, int(q.A.rows()) - 1);
        append(q.A.row(i), q.b(i));
      }
      break;
    case Family::scaled_parallel:
      for (int k = 0, c = r.integer(1, m); k < c; ++k) {
        const int i = r.integer(0, int(q.A.rows()) - 1);
        const double s = std::pow(10.0, r.uniform(-3, 3));
        append(s * q.A.row(i), s * q.b(i));
      }
      break;
    case Family::equality_as_two:
      for (int k = 0, c = r.integer(1, std::max(1, n - 1)); k < c; ++k) {
        const Eigen::RowVectorXd a = r.matrix(1, n);
        const double s = std::pow(10.0, r.uniform(-2, 2));
        append(a, a.dot(x0));
        append(-s * a, -s * a.dot(x0));
      }
      break;
    case Family::nearly_parallel:
      for (int k = 0, c = r.integer(1, m); k < c; ++k) {
        const int i = r.integer(0, int(q.A.rows()) - 1);
        const Eigen::RowVectorXd a = q.A.row(i) + 1e-7 * r.matrix(1, n);
        append(a, std::max(a.dot(x0), q.b(i)));
      }
      break;
    case Family::row_scaling:
      for (Eigen::Index i = 0; i < q.A.rows(); ++i) {
        const double s = std::pow(10.0, r.uniform(-6, 6));
        q.A.row(i) *= s;
        q.b(i) *= s;
      }
      break;
    case Family::eq_mix: {
      const int me = r.integer(1, n);
      q.Aeq = r.matrix(me, n);
      q.beq = q.Aeq * x0;
      break;
    }
    case Family::thin_slab:
      for (int k = 0, c = r.integer(1, n); k < c; ++k) {
        const Eigen::RowVectorXd a = r.matrix(1, n);
        const double w = std::pow(10.0, r.uniform(-9, -4)) * (1 + std::abs(a.dot(x0)));
        append(a, a.dot(x0) + w);
        append(-a, -a.dot(x0));
      }
      break;
    case Family::mpc_like: {  // bounds [-1, 1] on U plus lower-triangular rows, both sides
      const Mat L = r.matrix(n, n).triangularView<Eigen::Lower>();
      q.A.resize(4 * n, n);
      q.A << Mat::Identity(n, n), -Mat::Identity(n, n), L, -L;
      q.b.resize(4 * n);
      q.b.head(2 * n).setOnes();
      q.b.tail(2 * n).setConstant(r.uniform(0.5, 5));
      q.f *= 10;
      break;
    }
    case Family::infeasible: {  // y >= 0 on k rows with A'y = 0 and b'y < 0
      out.feasible = false;
      const int k = r.integer(2, std::min(int(q.A.rows()) + 1, n + 2));
      Vec y(k);
      for (int j = 0; j < k; ++j) y(j) = r.uniform(0.1, 2);
      Eigen::RowVectorXd s = Eigen::RowVectorXd::Zero(n);
      for (int j = 0; j + 1 < k; ++j) s += y(j) * q.A.row(j % q.A.rows());
      append(-s / y(k - 1), 0);
      double gap = 0;
      for (int j = 0; j + 1 < k; ++j) gap += y(j) * q.b(j % q.A.rows());
      // b_last y_last + gap = -delta < 0
      q.b(q.b.size() - 1) = (-gap - r.uniform(0.01, 1) * (1 + std::abs(gap))) / y(k - 1);
      break;
    }
  }
  return out;
}

struct BatteryCount {
  int tried = 0, optimal = 0, infeasible = 0, other = 0, other_low = 0;
  int at_rounding_level = 0;  // optimal with stationarity at H U's rounding level (any cond)
  double worst_kkt = 0, worst_kkt_above_1e8 = 0;
};

// Checks one solve; returns an empty string or what is wrong.
std::string check_status(const BatteryQp& bq, const Solver& s, QpStatus st, BatteryCount& c) {
  const Qp& q = bq.qp;
  ++c.tried;
  const auto k = rel_kkt(q, s);
  // The solver's own primal promise, row by row (independent evaluation).
  const double ptol = s.settings().primal_tolerance;
  double worst_row = 0;
  for (Eigen::Index i = 0; i < q.A.rows(); ++i) {
    const double scale =
        q.A.row(i).norm() * u_scale(q, s.solution()) + std::abs(q.b(i)) + bfloor(q);
    worst_row = std::max(worst_row, (q.A.row(i).dot(s.solution()) - q.b(i)) / (ptol * scale));
  }
  if (st == QpStatus::optimal) {
    ++c.optimal;
    if (bq.cond <= 1e8)
      c.worst_kkt = std::max(c.worst_kkt, k.max());
    else
      c.worst_kkt_above_1e8 = std::max(c.worst_kkt_above_1e8, k.max());
    if (!bq.feasible) return "optimal on an infeasible QP";
    if (worst_row > 1.0 + 1e-6) return "optimal with a row beyond the primal tolerance";
    if (k.dual_infeasibility > 1e-9) return "optimal with a negative multiplier";
    // Stationarity and the sign of the multipliers relative as kkt_residuals_relative; the rows
    // (and so complementarity) by the per-row promise above, which is what rounding allows.
    // Where H U or A_eq'lambda cancel (nearly flat directions of H, nearly dependent equality
    // rows) the solver may accept, after its repairs, the rounding level of those terms,
    // 16 eps (|H|inf |U|inf + max_j (|A_eq|'|lambda|)_j)
    // (DualActiveSetSettings::kkt_tolerance): such solves are counted, and must meet that level
    // as evaluated here (twice the solver's floor: this evaluation rounds as well).
    if (std::max(k.stationarity, k.dual_infeasibility) > 1e-9) {
      if (k.dual_infeasibility > 1e-9) return "optimal with relative KKT " + describe(k);
      const Vec g = q.H * s.solution() + q.f + q.A.transpose() * s.multipliers() +
                    q.Aeq.transpose() * s.eq_multipliers();
      const double S = std::max({inf_norm(q.H * s.solution()), inf_norm(q.f),
                                 inf_norm(q.A.transpose() * s.multipliers()),
                                 inf_norm(q.Aeq.transpose() * s.eq_multipliers())});
      const double hinf = q.H.cwiseAbs().rowwise().sum().maxCoeff();
      const double terms = inf_norm(q.Aeq.cwiseAbs().transpose() * s.eq_multipliers().cwiseAbs());
      const double floor =
          32 * std::numeric_limits<double>::epsilon() * (hinf * inf_norm(s.solution()) + terms);
      if (inf_norm(g) > 1e-9 * S + floor) return "optimal with relative KKT " + describe(k);
      ++c.at_rounding_level;
    }
    double worst_active = 0;
    for (Eigen::Index i = 0; i < q.A.rows(); ++i) {
      if (s.multipliers()(i) == 0.0) continue;
      const double scale =
          q.A.row(i).norm() * u_scale(q, s.solution()) + std::abs(q.b(i)) + bfloor(q);
      worst_active =
          std::max(worst_active, std::abs(q.A.row(i).dot(s.solution()) - q.b(i)) / (ptol * scale));
    }
    if (worst_active > 1.0 + 1e-6) return "optimal with an active row off its bound";
    return "";
  }
  if (st == QpStatus::infeasible) {
    ++c.infeasible;
    if (bq.feasible) return "infeasible on a feasible QP";
    const auto fr = dmpc::farkas_residuals(q.A, q.b, q.Aeq, q.beq, s.infeasibility_certificate(),
                                           s.eq_infeasibility_certificate());
    if (!fr.certifies(1e-9))
      return "infeasible without a certificate: dual " + std::to_string(fr.dual) + " gap " +
             std::to_string(fr.gap);
    return "";
  }
  ++c.other;
  if (bq.cond <= 1e8) ++c.other_low;
  if (bq.feasible && k.max() <= 1e-12 && st == QpStatus::max_iterations)
    return "max_iterations at a point that meets KKT";
  // max_iterations / inaccurate on an infeasible QP claim nothing false (no KKT point exists);
  // they are counted as "other" and reported.
  return "";
}

int battery_scale() {
  const char* e = std::getenv("DMPC_BATTERY_SCALE");
  const int s = e ? std::atoi(e) : 1;
  return s > 0 ? s : 1;
}

void run_family(Family fam, int count, unsigned seed) {
  Rng r(seed);
  BatteryCount c;
  std::vector<std::string> wrong;
  for (int t = 0; t < count * battery_scale(); ++t) {
    BatteryQp bq = make_battery_qp(r, fam);
    Solver s(bq.qp.H, bq.qp.A, bq.qp.Aeq);
    const QpStatus st = s.solve(bq.qp.f, bq.qp.b, bq.qp.beq);
    std::string w = check_status(bq, s, st, c);
    if (!w.empty()) wrong.push_back("trial " + std::to_string(t) + " cold: " + w);
    // Warm: the same problem with f perturbed (the warm start's working set is reused).
    bq.qp.f += 0.1 * (1 + bq.qp.f.lpNorm<Eigen::Infinity>()) * r.vector(bq.qp.f.size());
    const QpStatus st2 = s.solve(bq.qp.f, bq.qp.b, bq.qp.beq);
    w = check_status(bq, s, st2, c);
    if (!w.empty()) wrong.push_back("trial " + std::to_string(t) + " warm: " + w);
  }
  std::printf(
      "battery %-16s tried %5d optimal %5d (%d at H U's rounding level) infeasible %4d other %3d "
      "(%d at cond <= 1e8) wrong %zu  worst KKT %.1e (cond <= 1e8) %.1e (above)\n",
      family_name(fam), c.tried, c.optimal, c.at_rounding_level, c.infeasible, c.other, c.other_low,
      wrong.size(), c.worst_kkt, c.worst_kkt_above_1e8);
  for (std::size_t i = 0; i < std::min<std::size_t>(wrong.size(), 5); ++i)
    ADD_FAILURE() << family_name(fam) << ": " << wrong[i];
  EXPECT_TRUE(wrong.empty()) << wrong.size() << " wrong statuses in " << family_name(fam);
}

}  // namespace

TEST(Battery, Plain) {
  run_family(Family::plain, 150, 101);
}
TEST(Battery, DegenerateVertices) {
  run_family(Family::degenerate, 150, 102);
}
TEST(Battery, DuplicatedRows) {
  run_family(Family::duplicated, 150, 103);
}
TEST(Battery, ScaledParallelRows) {
  run_family(Family::scaled_parallel, 150, 104);
}
TEST(Battery, EqualitiesWrittenAsTwoInequalities) {
  run_family(Family::equality_as_two, 150, 105);
}
TEST(Battery, NearlyParallelRows) {
  run_family(Family::nearly_parallel, 150, 106);
}
TEST(Battery, RowsScaled1e6) {
  run_family(Family::row_scaling, 150, 107);
}
TEST(Battery, EqualityInequalityMix) {
  run_family(Family::eq_mix, 150, 108);
}
TEST(Battery, ThinFeasibleSlabs) {
  run_family(Family::thin_slab, 150, 109);
}
TEST(Battery, MpcLike) {
  run_family(Family::mpc_like, 150, 110);
}
TEST(Battery, InfeasibleFromAFarkasCertificate) {
  run_family(Family::infeasible, 150, 111);
}

namespace {

// --- regressions: the QPs of tests/data/reliability (found by an independent battery) ------

struct FileQp {
  Qp qp;
  bool ok = false;
};

// Format of tests/data/reliability/README.md: "n m me", then H, f, A, b (1e300 = +inf), A_eq,
// b_eq, row-major, one number per line.
FileQp load_qp(const std::string& name) {
  FileQp out;
  std::ifstream in(std::string(DMPC_TEST_DATA_DIR) + "/reliability/" + name);
  int n = 0, m = 0, me = 0;
  if (!(in >> n >> m >> me)) return out;
  auto read = [&](Eigen::Index r, Eigen::Index c) {
    Mat M(r, c);
    for (Eigen::Index i = 0; i < r; ++i)
      for (Eigen::Index j = 0; j < c; ++j) in >> M(i, j);
    return M;
  };
  Qp& q = out.qp;
  q.H = read(n, n);
  q.f = read(n, 1);
  q.A = read(m, n);
  q.b = read(m, 1);
  for (Eigen::Index i = 0; i < m; ++i)
    if (q.b(i) >= 1e300) q.b(i) = kInf;
  q.Aeq = read(me, n);
  q.beq = read(me, 1);
  out.ok = bool(in);
  return out;
}

// What `optimal` promises (DualActiveSetSettings): stationarity and multiplier signs relative
// as kkt_residuals_relative, every row within primal_tolerance * (|a_i| |U|_s + |b_i|), active
// rows on both sides.
void expect_optimal_promise(const Qp& q, const Solver& s) {
  const auto k = rel_kkt(q, s);
  EXPECT_LE(k.stationarity, 1e-9) << describe(k);
  EXPECT_LE(k.dual_infeasibility, 0.0) << describe(k);
  const double ptol = s.settings().primal_tolerance;
  for (Eigen::Index i = 0; i < q.A.rows(); ++i) {
    if (q.b(i) == kInf) continue;
    const double scale =
        q.A.row(i).norm() * u_scale(q, s.solution()) + std::abs(q.b(i)) + bfloor(q);
    const double g = q.A.row(i).dot(s.solution()) - q.b(i);
    EXPECT_LE(g, ptol * scale) << "row " << i;
    if (s.multipliers()(i) > 0) {
      EXPECT_GE(g, -ptol * scale) << "active row " << i;
    }
  }
  for (Eigen::Index i = 0; i < q.Aeq.rows(); ++i) {
    const double scale = q.Aeq.row(i).norm() * u_scale(q, s.solution()) + std::abs(q.beq(i));
    EXPECT_LE(std::abs(q.Aeq.row(i).dot(s.solution()) - q.beq(i)), ptol * scale) << "eq " << i;
  }
}

// Cold, then warm on the same data, then warm after the data changed and came back: each
// status must be true (optimal: relative KKT <= 1e-9; infeasible: a valid certificate).
void expect_true_statuses(const std::string& name) {
  const FileQp fq = load_qp(name);
  ASSERT_TRUE(fq.ok) << "cannot read tests/data/reliability/" << name;
  const Qp& q = fq.qp;
  Solver s(q.H, q.A, q.Aeq);
  for (int pass = 0; pass < 3; ++pass) {
    if (pass == 2) {  // move away and back: a different warm start
      const Vec f2 = q.f * 0.5;
      s.solve(f2, q.b, q.beq);
    }
    const QpStatus st = s.solve(q.f, q.b, q.beq);
    SCOPED_TRACE(name + " pass " + std::to_string(pass) + ": " + dmpc::to_string(st));
    if (st == QpStatus::infeasible) {
      const auto fr = dmpc::farkas_residuals(q.A, q.b, q.Aeq, q.beq, s.infeasibility_certificate(),
                                             s.eq_infeasibility_certificate());
      EXPECT_TRUE(fr.certifies(1e-9)) << "dual " << fr.dual << " gap " << fr.gap;
      continue;
    }
    ASSERT_EQ(st, QpStatus::optimal);
    expect_optimal_promise(q, s);
  }
}

}  // namespace

TEST(ReliabilityFiles, OptimalWithViolatedRow) {
  expect_true_statuses("optimal_with_violated_row.txt");
}
TEST(ReliabilityFiles, ActiveRowDriftedInside) {
  expect_true_statuses("active_row_drifted_inside.txt");
}
TEST(ReliabilityFiles, NegativeMultiplierOptimal) {
  expect_true_statuses("negative_multiplier_optimal.txt");
}
TEST(ReliabilityFiles, FalseMaxIterationsLargeU) {
  expect_true_statuses("false_max_iterations_large_U.txt");
}

TEST(ReliabilityFiles, HugeStateQpIsNotOptimalWithAViolatedRow) {
  // The QP of a Controller step at |x| = 1e200: whatever the status, it must be true.
  const FileQp fq = load_qp("huge_state_qp.txt");
  ASSERT_TRUE(fq.ok);
  const Qp& q = fq.qp;
  Solver s(q.H, q.A, q.Aeq);
  const QpStatus st = s.solve(q.f, q.b, q.beq);
  if (st == QpStatus::optimal) {
    expect_optimal_promise(q, s);
  } else if (st == QpStatus::infeasible) {
    EXPECT_TRUE(dmpc::farkas_residuals(q.A, q.b, q.Aeq, q.beq, s.infeasibility_certificate(),
                                       s.eq_infeasibility_certificate())
                    .certifies(1e-9));
  }
}

TEST(ReliabilityFiles, DependentRowsWithCancellingCoefficientsAreInfeasible) {
  // Fuzz finding (CI, seed 1; tests/fuzz/corpus/finding_nearly_dependent_row_step): the QP of a
  // Δu controller whose two inputs act identically (A has rank 10 of 20), cond(H) = 6e6. Eleven
  // output rows are exactly dependent, a_p = sum_k c_k a_k with |c| up to 8e3, and the data are
  // infeasible by 5e-7 (a y >= 0 with A'y = 0, b'y < 0). J'a_p then showed |d2| / |d| = 8e-10,
  // the factor's rounding times |c|: above the dependency test relative to |d| alone, so the
  // row was "added" with a step of 4e16 (U -> 5e7) and the solve ended `inaccurate`. The test
  // is now relative to sum_k |c_k| |J'a_k| too (DualActiveSetSettings::dependency_tolerance).
  const FileQp fq = load_qp("nearly_dependent_rows_infeasible.txt");
  ASSERT_TRUE(fq.ok);
  const Qp& q = fq.qp;
  // Independently of the solver: the rows span 10 dimensions only (singular values of A).
  Eigen::JacobiSVD<Mat> svd(q.A);
  EXPECT_LT(svd.singularValues()(10), 1e-12 * svd.singularValues()(0));
  for (int pass = 0; pass < 2; ++pass) {
    Solver s(q.H, q.A, q.Aeq);
    if (pass == 1) s.solve(q.f * 0.5, q.b, q.beq);  // a warm start from elsewhere
    ASSERT_EQ(s.solve(q.f, q.b, q.beq), QpStatus::infeasible) << "pass " << pass;
    const auto fr = dmpc::farkas_residuals(q.A, q.b, q.Aeq, q.beq, s.infeasibility_certificate(),
                                           s.eq_infeasibility_certificate());
    EXPECT_TRUE(fr.certifies(1e-9)) << "pass " << pass;
    // Infeasible by far more than the tolerance: with A'y = 0, every U violates some row by
    // at least -b'y / sum_i y_i (harness's phase 1 finds no point better than 4e-7).
    const Vec y = s.infeasibility_certificate();
    EXPECT_GT(-q.b.dot(y) / y.sum(), 1e-9);
  }
}

// Fuzz findings (seeds 7 and 3): the rounding level of U that every row's tolerance allows,
// 16 eps |f|inf / max H_ii per unit of |a_i| (the terms U is formed from), is global. With |f|
// 1e29..1e45 it reached 2e7 and let rows that a working-set solve meets exactly stand off by up
// to 1e6. A row is now held to the rounding of the entries of U it reads, at the current working
// set, whenever the global term is what it passes by (uf = 16 eps (|J1||J1'HU| + |J2||J2|'|f|)).
TEST(ReliabilityFiles, DecoupledSlackBesideAHugeInputKeepsItsBound) {
  // A Controller's QP (fuzz seed 7): input U0, its increment-like U1 with f1 = 3.5e29 (the state
  // is huge), a soft slack U2 >= 0 with l1 = 0.01, l2 = 1e-4. Exact optimum: 0 <= U0 + U1 <=
  // 4.17 and U0 <= 4.17 pin U0 = 4.1666..., U1 = -U0; the slack's own optimum (-100) is cut at
  // 0. Was `optimal` with U2 = -100, then (slack fixed) U1 = -2^20 with U0 + U1 >= 0 off by 1e6.
  Mat H = Mat::Zero(3, 3);
  H.diagonal() << 9876544.92894875, 59259260.9783315, 0.0001;
  Vec f(3);
  f << 22496118.5185185, 3.51922236299112e+29, 0.01;
  Mat A = Mat::Zero(19, 3);
  Vec b = Vec::Zero(19);
  for (int i = 0; i < 14; ++i) A(i, 2) = -1;  // the slack's rows, one per soft row
  A(14, 0) = -1, A(15, 0) = 1, b(15) = 4.16666666666667;
  A(16, 0) = A(16, 1) = -1, A(17, 0) = A(17, 1) = 1, b(17) = 4.16666666666667;
  A(18, 2) = -1;
  Solver s(H, A);
  for (int pass = 0; pass < 2; ++pass) {  // cold, then warm
    SCOPED_TRACE("pass " + std::to_string(pass));
    ASSERT_EQ(s.solve(f, b), QpStatus::optimal);
    const Vec& U = s.solution();
    EXPECT_NEAR(U(0), 4.16666666666667, 1e-12);
    EXPECT_NEAR(U(1), -4.16666666666667, 1e-12);
    EXPECT_NEAR(U(2), 0.0, 1e-12);
    EXPECT_LE((A * U - b).maxCoeff(), 1e-12);
  }
}

TEST(ReliabilityFiles, OppositeBoundsPinAVariableExactly) {
  // n = 1 (fuzz seed 3): -U <= 3.076..., U <= -3.076... pin U = -3.076...; the unconstrained
  // optimum -f/H = -4.6e9. The step to the first bound leaves U off by 4e-7 (its rounding at
  // 4.6e9), which the global term (1.6e-5) accepted at the second; was `optimal` 4e-7 outside.
  const Mat H = Mat::Constant(1, 1, 2.90327931265872e+35);
  const Vec f = Vec::Constant(1, 1.34623603634261e+45);
  const Mat A = (Mat(2, 1) << -1, 1).finished();
  const Vec b = (Vec(2) << 3.07638888888889, -3.07638888888889).finished();
  Solver s(H, A);
  for (int pass = 0; pass < 2; ++pass) {
    SCOPED_TRACE("pass " + std::to_string(pass));
    ASSERT_EQ(s.solve(f, b), QpStatus::optimal);
    EXPECT_NEAR(s.solution()(0), -3.07638888888889, 1e-14);
  }
}

TEST(ReliabilityFiles, ScaledCopiesOfTwoDirectionsAreFeasible) {
  // The minimal reproducer: x0 meets every row exactly; was `infeasible`.
  Mat H = Mat::Identity(2, 2);
  Vec f(2), b(4), x0(2);
  Mat A(4, 2);
  f << 2097.9552529021321, 2700.6383147654747;
  A << -1.6881312943219529, 1.4447154104168898, 168.8131294321953, -144.47154104168897,
      16.881312943219527, -14.447154104168899, -168.8131294321953, 144.47154104168897;
  b << 2.9761980985988057, -297.6198098598806, -29.76198098598806, 297.6198098598806;
  x0 << -1.0322066427315473, 0.85393825932865441;
  Solver s(H, A);
  ASSERT_EQ(s.solve(f, b), QpStatus::optimal);
  const Vec none(0);
  const auto k = dmpc::kkt_residuals_relative(H, f, A, b, Mat(0, 2), none, s.solution(),
                                              s.multipliers(), none);
  EXPECT_LE(k.max(), 1e-9) << describe(k);
}

TEST(ReliabilityFiles, CancellingHessianProductIsOptimalAtItsRoundingLevel) {
  // Fuzz finding (seed 7): f = 0 and H = blkdiag([1e6 + a, 1e6; 1e6, 1e6 + b], c): the optimum
  // U = (-1.93, 1.93, 0, ...) lies along H's nearly flat direction, so H U is formed from terms
  // of 2e6 that cancel to 0.03 and the evaluated stationarity residual (4e-10) is rounding of
  // H U itself, above 1e-9 * S; refinement cannot lower it. Was `inaccurate`; now `optimal` at
  // the documented rounding level 16 eps |H|inf |U|inf (DualActiveSetSettings::kkt_tolerance).
  Mat H = Mat::Zero(6, 6);
  H(0, 0) = 1000000.02135068, H(0, 1) = H(1, 0) = 1000000, H(1, 1) = 1000000.03476774;
  H(2, 2) = 0.0200214629304237;
  H.block(3, 3, 3, 3) = H.block(0, 0, 3, 3);
  Mat A = Mat::Zero(8, 6);
  A(0, 1) = 0.151577503429355, A(1, 1) = -0.231824417009602;
  A(2, 1) = -0.151577503429355, A(3, 1) = 0.231824417009602;
  Vec b(8);
  b << 4.52669410150892, 2.15225651577503, -0.29289780521262, 5.20653978052126, 5.16898148148148,
      2.41898148148148, 1.58333333333333, 1.58333333333333;
  const Vec f = Vec::Zero(6);
  Solver s(H, A);
  ASSERT_EQ(s.solve(f, b), QpStatus::optimal);
  // Independent: the active row 2 gives U_1 = b_2 / A_21, U_0 = -H_01 U_1 / H_00, the rest 0.
  const double u1 = b(2) / A(2, 1), u0 = -H(0, 1) * u1 / H(0, 0);
  EXPECT_NEAR(s.solution()(1), u1, 1e-12 * std::abs(u1));
  EXPECT_NEAR(s.solution()(0), u0, 1e-9 * std::abs(u0));
  EXPECT_LE(inf_norm(s.solution().tail(4)), 1e-12);
  EXPECT_GT(s.multipliers()(2), 0.0);
  const Vec g = H * s.solution() + f + A.transpose() * s.multipliers();
  const double hinf = H.cwiseAbs().rowwise().sum().maxCoeff();
  EXPECT_LE(inf_norm(g),
            32 * std::numeric_limits<double>::epsilon() * hinf * inf_norm(s.solution()));
}

TEST(ReliabilityFiles, InputsPinnedAtZeroAreOptimal) {
  // Fuzz finding (Controller, Δu form with min = max = 0 on the input): A U <= 0 with the rows
  // ±(cumulative sums), so the optimum is U = 0 with every row active. A row tolerance
  // proportional to |U| alone could not be met there (refinement only shrinks U to 1e-48);
  // was `inaccurate` cold and warm.
  Mat H(4, 4);
  H << 57.1028938374068, 19.7358347447591, 11.3448765750224, -26.6664135331451, 19.7358347447591,
      46.2600748353512, 10.4713440031276, -21.9489037273714, 11.3448765750224, 10.4713440031276,
      38.344163974393, -17.1402179373397, -26.666413533145, -21.9489037273714, -17.1402179373397,
      44.2299185955079;
  Vec f(4);
  f << 68.6336312124307, 45.1336862643666, 23.731222470739, -74.3391281761218;
  Mat A = Mat::Zero(8, 4);
  for (Eigen::Index j = 0; j < 4; ++j) {
    A.row(2 * j).head(j + 1).setConstant(-1.0);
    A.row(2 * j + 1).head(j + 1).setConstant(1.0);
  }
  Qp q;
  q.H = H, q.f = f, q.A = A, q.b = Vec::Zero(8), q.Aeq = Mat(0, 4), q.beq = Vec(0);
  Solver s(q.H, q.A);
  for (int pass = 0; pass < 3; ++pass) {  // cold, warm, warm after another f
    if (pass == 2) s.solve(Vec(-f), q.b);
    SCOPED_TRACE("pass " + std::to_string(pass));
    ASSERT_EQ(s.solve(q.f, q.b), QpStatus::optimal);
    EXPECT_LE(inf_norm(s.solution()), 1e-14);
    expect_optimal_promise(q, s);
  }
}

namespace {}  // namespace
