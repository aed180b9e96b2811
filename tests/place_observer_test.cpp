// Tests of dmpc/place.hpp and dmpc/observer.hpp: pole placement against an independent
// eigenvalue computation, the seed's Example 4 observer, error dynamics of both observers against
// closed forms (matrix exponential, e[k+1] = (Φ - LC) e[k]) and allocation-free updates.
#define EIGEN_RUNTIME_NO_MALLOC
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <complex>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

#include "test_helpers.hpp"

#include "dmpc/observer.hpp"
#include "dmpc/place.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXcd;
using Eigen::VectorXd;
using cd = std::complex<double>;

// Every member of the class templates must compile, float and double, fixed and dynamic.
}  // namespace
template class dmpc::LuenbergerObserver<float, 4, 2, 2>;
template class dmpc::LuenbergerObserver<double>;
template class dmpc::DiscreteLuenbergerObserver<float>;
template class dmpc::DiscreteLuenbergerObserver<double, 4, 2, 2>;
namespace {

MatrixXd randn(std::mt19937& g, Eigen::Index r, Eigen::Index c) {
  std::normal_distribution<double> d(0.0, 1.0);
  MatrixXd M(r, c);
  for (Eigen::Index j = 0; j < c; ++j)
    for (Eigen::Index i = 0; i < r; ++i) M(i, j) = d(g);
  return M;
}

// Largest |achieved - requested| / max(1, |requested|) after greedy nearest pairing.
double pole_error(const VectorXcd& achieved, const VectorXcd& requested) {
  EXPECT_EQ(achieved.size(), requested.size());
  std::vector<bool> used(std::size_t(achieved.size()), false);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < requested.size(); ++i) {
    Eigen::Index best = -1;
    for (Eigen::Index j = 0; j < achieved.size(); ++j) {
      if (used[std::size_t(j)]) continue;
      if (best < 0 ||
          std::abs(achieved(j) - requested(i)) < std::abs(achieved(best) - requested(i)))
        best = j;
    }
    used[std::size_t(best)] = true;
    worst = std::max(
        worst, std::abs(achieved(best) - requested(i)) / std::max(1.0, std::abs(requested(i))));
  }
  return worst;
}

VectorXcd eigenvalues(const MatrixXd& M) {
  return Eigen::EigenSolver<MatrixXd>(M, false).eigenvalues();
}

// Random self-conjugate pole set of size n with `pairs` complex pairs, distinct.
VectorXcd random_poles(std::mt19937& g, Eigen::Index n, Eigen::Index pairs) {
  std::uniform_real_distribution<double> re(-6.0, -0.5), im(0.3, 3.0);
  VectorXcd p(n);
  Eigen::Index k = 0;
  for (Eigen::Index i = 0; i < pairs; ++i) {
    const cd z(re(g), im(g));
    p(k++) = z;
    p(k++) = std::conj(z);
  }
  while (k < n) p(k++) = cd(re(g), 0.0);
  return p;
}

// Seed, Example 4: the printed linearisation of the θ-r robot.
MatrixXd seed_A() {
  MatrixXd A(4, 4);
  A << 0, 1, 0, 0, 5.0449, 0, -0.9992, 0, 0, 0, 0, 1, -6.9367, 0, 0, 0;
  return A;
}
MatrixXd seed_B() {
  MatrixXd B(4, 2);
  B << 0, 0, 0.0455, 0, 0, 0, 0, 0.3333;
  return B;
}
MatrixXd seed_C() {
  MatrixXd C(2, 4);
  C << 1, 0, 0, 0, 0, 0, 1, 0;
  return C;
}
VectorXcd seed_poles() {
  VectorXcd p(4);
  p << cd(-7, 1), cd(-7, -1), cd(-7.5, 1), cd(-7.5, -1);
  return p;
}

// ---------------------------------------------------------------- place

// 2-norm condition number of the unit-column eigenvector matrix of M (EigenSolver).
double eigenvector_condition(const MatrixXd& M) {
  const Eigen::MatrixXcd V = Eigen::EigenSolver<MatrixXd>(M).eigenvectors();
  const VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXcd>(V).singularValues();
  return sv(0) / sv(sv.size() - 1);
}

TEST(Place, RandomControllableSystemsRealAndComplexPoles) {
  // Forward accuracy 1e-8 is asserted where the closed loop is well conditioned (eigenvector
  // condition <= 1e4, computed independently with EigenSolver); single-input problems of order
  // 8-10 are intrinsically ill conditioned (K is unique), so for every problem the backward
  // error is checked too: each requested pole is an eigenvalue of a matrix within
  // sigma_min(A - BK - pI) of A - BK.
  std::mt19937 g(12345);
  double worst = 0.0, worst_backward = 0.0;
  int trials = 0, well = 0;
  for (int n = 1; n <= 10; ++n) {
    for (int m = 1; m <= std::min(4, n); ++m) {
      for (int rep = 0; rep < 6; ++rep) {
        const MatrixXd A = randn(g, n, n), B = randn(g, n, m);
        ASSERT_TRUE(dmpc::is_controllable(A, B));
        const Eigen::Index pairs = std::uniform_int_distribution<int>(0, n / 2)(g);
        const VectorXcd poles = random_poles(g, n, pairs);
        const dmpc::PlaceResult<double> res = dmpc::place_detailed(A, B, poles);
        const MatrixXd K = dmpc::place(A, B, poles);
        ASSERT_EQ(K.rows(), m);
        ASSERT_EQ(K.cols(), n);
        EXPECT_EQ(K, res.K);
        const MatrixXd Acl = A - B * K;
        const double cond = eigenvector_condition(Acl);
        const double err = pole_error(eigenvalues(Acl), poles);
        if (cond <= 1e4) {
          EXPECT_LE(err, 1e-8) << "n=" << n << " m=" << m << " pairs=" << pairs << " cond=" << cond;
          worst = std::max(worst, err);
          ++well;
        }
        // the multi-input freedom keeps small problems well conditioned
        if (m >= 2 && n <= 6) {
          EXPECT_LE(cond, 1e4) << "n=" << n << " m=" << m;
        }
        // the reported condition number is that of the closed loop's eigenvectors (where
        // EigenSolver's eigenvectors are themselves accurate)
        if (cond <= 1e6) {
          EXPECT_NEAR(res.condition, cond, 1e-6 * cond);
        }
        const double scale = A.norm() + B.norm() * K.norm();
        for (Eigen::Index i = 0; i < n; ++i) {
          const Eigen::MatrixXcd S = Acl.cast<cd>() - poles(i) * Eigen::MatrixXcd::Identity(n, n);
          const double smin = Eigen::JacobiSVD<Eigen::MatrixXcd>(S).singularValues()(n - 1);
          worst_backward = std::max(worst_backward, smin / scale);
          EXPECT_LE(smin, 1e-13 * scale) << "n=" << n << " m=" << m;
        }
        // the reported eigenstructure is the closed loop's: (A - BK) X = X Λ
        const MatrixXd resid = Acl * res.X - res.X * res.Lambda;
        EXPECT_LE(resid.norm(), 1e-12 * scale * res.X.norm());
        ++trials;
      }
    }
  }
  std::printf(
      "[place] %d random systems (n<=10, m<=4); %d well conditioned: worst relative pole "
      "error %.3e; worst backward error (all) %.3e\n",
      trials, well, worst, worst_backward);
}

TEST(Place, RealInputVectorAndListOverload) {
  std::mt19937 g(7);
  const MatrixXd A = randn(g, 3, 3), B = randn(g, 3, 2);
  VectorXd real_poles(3);
  real_poles << -1, -2, -3;
  const MatrixXd K1 = dmpc::place(A, B, real_poles);
  EXPECT_LE(pole_error(eigenvalues(A - B * K1), real_poles.cast<cd>()), 1e-10);
  const Eigen::RowVector3d row(-1, -2, -3);
  const MatrixXd K2 = dmpc::place(A, B, row);
  EXPECT_LE((K1 - K2).norm(), 1e-12 * K1.norm());
  const MatrixXd K3 = dmpc::place(A, B, {cd(-1, 2), cd(-1, -2), cd(-4, 0)});
  VectorXcd p(3);
  p << cd(-1, 2), cd(-1, -2), cd(-4, 0);
  EXPECT_LE(pole_error(eigenvalues(A - B * K3), p), 1e-10);
  // fixed-size arguments give a fixed-size gain
  const Eigen::Matrix3d Af = A;
  const Eigen::Matrix<double, 3, 2> Bf = B;
  const Eigen::Matrix<double, 2, 3> Kf = dmpc::place(Af, Bf, real_poles);
  EXPECT_LE((Kf - K1).norm(), 1e-12 * K1.norm());
}

TEST(Place, RepeatedPolesUpToMultiplicityRankB) {
  std::mt19937 g(99);
  struct Case {
    int n, m;
    std::vector<cd> poles;
  };
  const std::vector<Case> cases = {
      {6, 3, {-1, -1, -1, -2, -2, -3}},
      {4, 4, {-2, -2, -2, -2}},
      {6, 2, {cd(-1, 2), cd(-1, -2), cd(-1, 2), cd(-1, -2), -3, -3}},
      {10, 4, {-1, -1, -1, -1, cd(-2, 1), cd(-2, -1), cd(-2, 1), cd(-2, -1), -5, -0.5}},
      {5, 2, {-3, -3, cd(-1, 1), cd(-1, -1), -2}},
  };
  for (const Case& c : cases) {
    for (int rep = 0; rep < 5; ++rep) {
      const MatrixXd A = randn(g, c.n, c.n), B = randn(g, c.n, c.m);
      const VectorXcd poles = Eigen::Map<const VectorXcd>(c.poles.data(), c.n);
      const MatrixXd K = dmpc::place(A, B, poles);
      const MatrixXd Acl = A - B * K;
      EXPECT_LE(pole_error(eigenvalues(Acl), poles), 1e-8) << "n=" << c.n << " m=" << c.m;
      // a repeated pole has full geometric multiplicity (non-defective closed loop):
      // A - BK - λI has as many (near-)zero singular values as λ is repeated.
      for (const cd& lam : c.poles) {
        const long mult = std::count(c.poles.begin(), c.poles.end(), lam);
        const Eigen::MatrixXcd S = Acl.cast<cd>() - lam * Eigen::MatrixXcd::Identity(c.n, c.n);
        const VectorXd sv = Eigen::JacobiSVD<Eigen::MatrixXcd>(S).singularValues();
        const double scale = std::max(1.0, Acl.norm());
        for (long k = 0; k < mult; ++k) EXPECT_LE(sv(c.n - 1 - k), 1e-9 * scale);
        if (mult < c.n) {
          EXPECT_GT(sv(c.n - 1 - mult), 1e-6 * scale);
        }
      }
    }
  }
}

TEST(Place, SquareInvertibleBGivesOrthogonalEigenvectors) {
  // S_j is the whole space, so the conditioning iteration must reach cond(X) = 1.
  std::mt19937 g(5);
  for (int n = 2; n <= 6; ++n) {
    const MatrixXd A = randn(g, n, n), B = randn(g, n, n);
    const VectorXcd poles = random_poles(g, n, n / 2);
    const dmpc::PlaceResult<double> res = dmpc::place_detailed(A, B, poles);
    EXPECT_NEAR(res.condition, 1.0, 1e-6) << "n=" << n;
    const MatrixXd Acl = A - B * res.K;
    // independent check: the closed loop is then a normal matrix, Acl Acl' = Acl' Acl
    EXPECT_LE((Acl * Acl.transpose() - Acl.transpose() * Acl).norm(), 1e-9 * Acl.squaredNorm());
    EXPECT_LE(pole_error(eigenvalues(Acl), poles), 1e-10);
  }
}

TEST(Place, MoreInputsThanStatesGivesTheMinimumNormGain) {
  // B wide (m > n), also with repeated columns (rank(B) < m): the staircase takes B's SVD through
  // its transpose. Independent checks: the poles (EigenSolver), K = B^+ B K (minimum norm: the
  // rows of K lie in range(B')), and rank(B) against Eigen's preconditioned SVD.
  std::mt19937 g(77);
  for (int n = 1; n <= 4; ++n) {
    for (int m = n + 1; m <= n + 3; ++m) {
      MatrixXd B = randn(g, n, m);
      if (m >= 3) B.col(m - 1) = 2.0 * B.col(0);  // rank deficient in the columns
      const MatrixXd A = randn(g, n, n);
      const VectorXcd poles = random_poles(g, n, n / 2);
      const dmpc::PlaceResult<double> res = dmpc::place_detailed(A, B, poles);
      EXPECT_LE(pole_error(eigenvalues(A - B * res.K), poles), 1e-9) << "n=" << n << " m=" << m;
      const Eigen::JacobiSVD<MatrixXd> svd(B, Eigen::ComputeThinU | Eigen::ComputeThinV);
      EXPECT_EQ(res.controllability.input_rank, svd.rank()) << "n=" << n << " m=" << m;
      const MatrixXd Bplus = svd.solve(MatrixXd::Identity(n, n));  // m x n pseudo-inverse
      EXPECT_LE((Bplus * (B * res.K) - res.K).norm(), 1e-10 * res.K.norm())
          << "n=" << n << " m=" << m;
    }
  }
}

TEST(PlaceInternals, FullSvdFactorsAreOrthogonalAndReproduceM) {
  // detail::full_svd builds every factor from unpreconditioned square Jacobi SVDs; checked
  // against the definition and Eigen's preconditioned JacobiSVD, tall, square and wide.
  std::mt19937 g(3);
  for (int r = 1; r <= 6; ++r) {
    for (int c = 1; c <= 6; ++c) {
      MatrixXd M = randn(g, r, c);
      if (c >= 2) M.col(c - 1) = M.col(0) - M.col(1);  // rank deficient too
      const dmpc::detail::FullSvd<double> f = dmpc::detail::full_svd<double>(M);
      const Eigen::Index k = std::min(r, c);
      ASSERT_EQ(f.U.rows(), r);
      ASSERT_EQ(f.U.cols(), r);
      ASSERT_EQ(f.s.size(), k);
      ASSERT_EQ(f.V.rows(), c);
      ASSERT_EQ(f.V.cols(), k);
      const std::string at = "r=" + std::to_string(r) + " c=" + std::to_string(c);
      EXPECT_LE((f.U.transpose() * f.U - MatrixXd::Identity(r, r)).norm(), 1e-14) << at;
      EXPECT_LE((f.V.transpose() * f.V - MatrixXd::Identity(k, k)).norm(), 1e-14) << at;
      EXPECT_LE((f.U.leftCols(k) * f.s.asDiagonal() * f.V.transpose() - M).norm(), 1e-14 * M.norm())
          << at;
      const VectorXd ref = Eigen::JacobiSVD<MatrixXd>(M).singularValues();
      EXPECT_LE((f.s - ref).norm(), 1e-14 * M.norm()) << at;
      for (Eigen::Index i = 1; i < k; ++i) EXPECT_LE(f.s(i), f.s(i - 1)) << at;
      if (r > k) {  // the trailing columns of U are orthogonal to range(M)
        EXPECT_LE((f.U.rightCols(r - k).transpose() * M).norm(), 1e-14 * M.norm()) << at;
      }
    }
  }
}

TEST(PlaceInternals, LeastSquaresIsTheMinimumNormSolution) {
  // detail::least_squares (equilibrium_input's Gauss–Newton step, the SQP's correction) against
  // Eigen's preconditioned JacobiSVD solve, which returns the minimum-norm least-squares
  // solution; tall, square, wide, and rank deficient (a repeated column).
  std::mt19937 g(8);
  for (int r = 1; r <= 5; ++r) {
    for (int c = 1; c <= 5; ++c) {
      for (int deficient = 0; deficient <= (c >= 2 ? 1 : 0); ++deficient) {
        MatrixXd A = randn(g, r, c);
        if (deficient) A.col(c - 1) = A.col(0);
        const VectorXd b = randn(g, r, 1);
        Eigen::Index rank = -1;
        const VectorXd x = dmpc::detail::least_squares<double>(A, b, &rank);
        const Eigen::JacobiSVD<MatrixXd> ref(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
        const std::string at =
            "r=" + std::to_string(r) + " c=" + std::to_string(c) + (deficient ? " deficient" : "");
        EXPECT_EQ(rank, ref.rank()) << at;
        EXPECT_LE((x - ref.solve(b)).norm(), 1e-12 * (1.0 + x.norm())) << at;
        // optimality: the residual is orthogonal to range(A)
        EXPECT_LE((A.transpose() * (A * x - b)).norm(), 1e-12 * A.squaredNorm() * (1.0 + x.norm()))
            << at;
      }
    }
  }
}

TEST(PlaceInternals, NullBasisIsOrthonormalAndAnnihilatesRealAndComplex) {
  std::mt19937 g(4);
  for (int rows = 1; rows <= 4; ++rows) {
    for (int extra = 1; extra <= 3; ++extra) {
      const int n = rows + extra;
      const MatrixXd M = randn(g, rows, n);
      const MatrixXd N = dmpc::detail::null_basis<MatrixXd>(M, extra);
      ASSERT_EQ(N.cols(), extra);
      EXPECT_LE((M * N).norm(), 1e-14 * M.norm());
      EXPECT_LE((N.transpose() * N - MatrixXd::Identity(extra, extra)).norm(), 1e-14);
      const Eigen::MatrixXcd Mc = M.cast<cd>() + cd(0, 1) * randn(g, rows, n).cast<cd>();
      const Eigen::MatrixXcd Nc = dmpc::detail::null_basis<Eigen::MatrixXcd>(Mc, extra);
      EXPECT_LE((Mc * Nc).norm(), 1e-14 * Mc.norm());
      EXPECT_LE((Nc.adjoint() * Nc - Eigen::MatrixXcd::Identity(extra, extra)).norm(), 1e-14);
    }
  }
}

TEST(Place, UncontrollableModeMustBeRequested) {
  // blockdiag([0 1; -2 -3], 3) with B reaching only the first block, in rotated coordinates
  std::mt19937 g(3);
  MatrixXd A0 = MatrixXd::Zero(3, 3), B0 = MatrixXd::Zero(3, 1);
  A0.topLeftCorner(2, 2) << 0, 1, -2, -3;
  A0(2, 2) = 3.0;
  B0(1, 0) = 1.0;
  const MatrixXd Q = Eigen::HouseholderQR<MatrixXd>(randn(g, 3, 3)).householderQ();
  const MatrixXd A = Q * A0 * Q.transpose(), B = Q * B0;

  EXPECT_FALSE(dmpc::is_controllable(A, B));
  const dmpc::ControllabilityReport<double> rep = dmpc::controllability(A, B);
  EXPECT_EQ(rep.controllable_states, 2);
  EXPECT_EQ(rep.input_rank, 1);
  ASSERT_EQ(rep.uncontrollable_modes.size(), 1);
  EXPECT_NEAR(std::abs(rep.uncontrollable_modes(0) - cd(3, 0)), 0.0, 1e-10);

  VectorXd bad(3), good(3);
  bad << -1, -2, -4;
  good << -1, 3, -2;
  const std::string msg = dmpc_test::thrown_message([&] { dmpc::place(A, B, bad); });
  EXPECT_NE(msg.find("dmpc: place: poles: uncontrollable mode 3"), std::string::npos) << msg;
  const MatrixXd K = dmpc::place(A, B, good);
  EXPECT_LE(pole_error(eigenvalues(A - B * K), good.cast<cd>()), 1e-9);

  // zero B: nothing moves; the poles must be eig(A) and K = 0
  const MatrixXd Z = MatrixXd::Zero(3, 2);
  VectorXd eig_a(3);
  eig_a << -1, -2, 3;
  const MatrixXd K0 = dmpc::place(A, Z, eig_a);
  EXPECT_EQ(K0.norm(), 0.0);
  EXPECT_NE(
      dmpc_test::thrown_message([&] { dmpc::place(A, Z, good * 2.0); }).find("uncontrollable mode"),
      std::string::npos);

  // an uncontrollable complex pair
  MatrixXd A2 = MatrixXd::Zero(4, 4), B2 = MatrixXd::Zero(4, 1);
  A2.topLeftCorner(2, 2) << 0, 1, -2, -3;
  A2.bottomRightCorner(2, 2) << -1, 2, -2, -1;  // eigenvalues -1 ± 2i
  B2(1, 0) = 1.0;
  VectorXcd p2(4);
  p2 << cd(-1, 2), cd(-1, -2), -5, -6;
  const MatrixXd K2 = dmpc::place(A2, B2, p2);
  EXPECT_LE(pole_error(eigenvalues(A2 - B2 * K2), p2), 1e-9);
  p2 << cd(-1, 3), cd(-1, -3), -5, -6;
  EXPECT_NE(
      dmpc_test::thrown_message([&] { dmpc::place(A2, B2, p2); }).find("uncontrollable mode -1+2i"),
      std::string::npos);
}

TEST(Place, ArgumentErrorsNameArgumentAndFault) {
  std::mt19937 g(11);
  const MatrixXd A = randn(g, 3, 3), B = randn(g, 3, 1);
  VectorXcd p(3);
  p << cd(-1, 1), cd(-1, -1), -2;
  auto has = [](const std::string& msg, const std::string& part) {
    return msg.find(part) != std::string::npos;
  };
  std::string msg;
  msg = dmpc_test::thrown_message([&] { dmpc::place(randn(g, 3, 2), B, p); });
  EXPECT_TRUE(has(msg, "dmpc: place: A: must be square")) << msg;
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, randn(g, 2, 1), p); });
  EXPECT_TRUE(has(msg, "dmpc: place: B: wrong number of rows")) << msg;
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, B, p.head(2)); });
  EXPECT_TRUE(has(msg, "dmpc: place: poles: wrong size: expected 3")) << msg;
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, B, MatrixXd::Ones(3, 3)); });
  EXPECT_TRUE(has(msg, "dmpc: place: poles: must be a vector")) << msg;
  MatrixXd An = A;
  An(1, 2) = std::nan("");
  msg = dmpc_test::thrown_message([&] { dmpc::place(An, B, p); });
  EXPECT_TRUE(has(msg, "dmpc: place: A: non-finite entry")) << msg;
  MatrixXd Bn = B;
  Bn(0, 0) = INFINITY;
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, Bn, p); });
  EXPECT_TRUE(has(msg, "dmpc: place: B: non-finite entry")) << msg;
  VectorXcd pn = p;
  pn(2) = cd(std::nan(""), 0);
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, B, pn); });
  EXPECT_TRUE(has(msg, "dmpc: place: poles: non-finite entry")) << msg;
  // complex poles not in conjugate pairs
  VectorXcd pc(3);
  pc << cd(-1, 1), cd(-1, -2), -2;
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, B, pc); });
  EXPECT_TRUE(has(msg, "dmpc: place: poles: complex pole -1+1i at index 0 has no complex-")) << msg;
  pc << cd(-1, 1), cd(-1, 1), -2;
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, B, pc); });
  EXPECT_TRUE(has(msg, "no complex-conjugate partner")) << msg;
  // multiplicity above rank(B)
  VectorXd pr(3);
  pr << -1, -1, -2;
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, B, pr); });
  EXPECT_TRUE(has(msg, "dmpc: place: poles: pole -1 is requested 2 times")) << msg;
  EXPECT_TRUE(has(msg, "more than rank(B) = 1")) << msg;
  // rank-deficient B (two parallel columns): allowed, multiplicity limited by rank(B) = 1
  MatrixXd Bd(3, 2);
  Bd << B, 2.0 * B;
  const dmpc::PlaceResult<double> res = dmpc::place_detailed(A, Bd, p);
  EXPECT_EQ(res.controllability.input_rank, 1);
  EXPECT_LE(pole_error(eigenvalues(A - Bd * res.K), p), 1e-9);
  // minimum-norm: K lies in the row space of B (K = B^+ B K)
  const MatrixXd proj = Bd.completeOrthogonalDecomposition().pseudoInverse() * Bd;
  EXPECT_LE((proj * res.K - res.K).norm(), 1e-10 * res.K.norm());
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, Bd, pr); });
  EXPECT_TRUE(has(msg, "more than rank(B) = 1")) << msg;
  // options
  dmpc::PlaceOptions bad_opt;
  bad_opt.max_sweeps = 0;
  msg = dmpc_test::thrown_message([&] { dmpc::place(A, B, p, bad_opt); });
  EXPECT_TRUE(has(msg, "dmpc: place: options.max_sweeps")) << msg;
}

TEST(Place, FloatCompilesAndPlaces) {
  Eigen::Matrix3f A;
  A << 0, 1, 0, 0, 0, 1, 2, -1, 0.5f;
  Eigen::Matrix<float, 3, 2> B;
  B << 0, 0, 1, 0, 0, 1;
  Eigen::Vector3cf p(std::complex<float>(-1, 1), std::complex<float>(-1, -1), -2);
  const Eigen::Matrix<float, 2, 3> K = dmpc::place(A, B, p);
  const MatrixXd Acl = (A - B * K).cast<double>();
  EXPECT_LE(pole_error(eigenvalues(Acl), p.cast<cd>()), 1e-4);
}

// ---------------------------------------------------------------- observer gain

TEST(ObserverGain, SeedExample4) {
  const MatrixXd A = seed_A(), C = seed_C();
  const VectorXcd poles = seed_poles();
  const MatrixXd L = dmpc::observer_gain(A, C, poles);
  ASSERT_EQ(L.rows(), 4);
  ASSERT_EQ(L.cols(), 2);
  const VectorXcd achieved = eigenvalues(A - L * C);
  const double err = pole_error(achieved, poles);
  EXPECT_LE(err, 1e-10);
  // duality, computed independently through place on the transposed pair
  const MatrixXd Lt = dmpc::place(MatrixXd(A.transpose()), MatrixXd(C.transpose()), poles);
  EXPECT_LE((Lt.transpose() - L).norm(), 1e-12 * L.norm());
  EXPECT_TRUE(dmpc::is_observable(A, C));
  // robustness: an independent Tits-Yang implementation (SciPy place_poles, converged) reaches
  // an eigenvector condition number of 52.86 here; a local optimum must be close to it.
  const double cond = eigenvector_condition(A - L * C);
  EXPECT_LE(cond, 55.0);
  std::printf("[seed Example 4] cond(eigenvectors of A - LC) = %.4f\n", cond);
  Eigen::IOFormat fmt(8, 0, "  ", "\n", "    [", "]");
  std::printf("[seed Example 4] L = place(A', C', [-7+-i, -7.5+-i])' =\n%s\n",
              [&] {
                std::ostringstream os;
                os << L.format(fmt);
                return os.str();
              }()
                  .c_str());
  std::printf("[seed Example 4] eig(A - L C) =");
  for (Eigen::Index i = 0; i < achieved.size(); ++i)
    std::printf(" %.12f%+.12fi", achieved(i).real(), achieved(i).imag());
  std::printf("\n[seed Example 4] max relative pole error %.3e\n", err);
}

TEST(ObserverGain, UnobservableModeAndSizeErrors) {
  // the third state is not seen by C
  MatrixXd A = MatrixXd::Zero(3, 3);
  A.topLeftCorner(2, 2) << 0, 1, -2, -3;
  A(2, 2) = -0.5;
  MatrixXd C(1, 3);
  C << 1, 0, 0;
  EXPECT_FALSE(dmpc::is_observable(A, C));
  VectorXd p(3);
  p << -4, -5, -6;
  std::string msg = dmpc_test::thrown_message([&] { dmpc::observer_gain(A, C, p); });
  EXPECT_NE(msg.find("dmpc: observer_gain: poles: unobservable mode -0.5 of (A, C)"),
            std::string::npos)
      << msg;
  p << -4, -5, -0.5;
  const MatrixXd L = dmpc::observer_gain(A, C, p);
  EXPECT_LE(pole_error(eigenvalues(A - L * C), p.cast<cd>()), 1e-9);
  msg = dmpc_test::thrown_message([&] { dmpc::observer_gain(A, MatrixXd::Ones(1, 2), p); });
  EXPECT_NE(msg.find("dmpc: observer_gain: C: wrong number of columns"), std::string::npos) << msg;
  p << -4, -4, -0.5;
  msg = dmpc_test::thrown_message([&] { dmpc::observer_gain(A, C, p); });
  EXPECT_NE(msg.find("more than rank(C) = 1"), std::string::npos) << msg;
}

// ---------------------------------------------------------------- observers

TEST(LuenbergerObserver, ErrorDecaysLikeMatrixExponentialRK4) {
  // Plant at a constant operating point: Δx_e = -A^{-1} B Δu, so y is constant and the error
  // e = Δx_e - z obeys e' = (A - LC) e exactly; RK4 must follow exp((A - LC) t) e0 with a
  // deviation of order h^4.
  std::mt19937 g(21);
  const MatrixXd A = seed_A(), B = seed_B(), C = seed_C();
  const double h = 0.01;
  const VectorXd ue = randn(g, 2, 1), ye = randn(g, 2, 1), du = randn(g, 2, 1);
  const VectorXd dx = -A.partialPivLu().solve(B * du);
  const VectorXd z0 = randn(g, 4, 1);
  const VectorXd u = ue + du, y = ye + C * dx;
  const VectorXd e0 = dx - z0;
  auto run = [&](int substeps) {
    auto obs = dmpc::LuenbergerObserver<double, 4, 2, 2>::from_poles(
        A, B, C, seed_poles(), h, dmpc::Integration::rk4, substeps);
    obs.set_offsets(ue, ye);
    obs.reset(z0);
    const MatrixXd E = A - obs.gain() * C;
    EXPECT_LE((MatrixXd(obs.error_matrix()) - E).norm(), 1e-14 * E.norm());
    EXPECT_LE(pole_error(obs.eigenvalues(), seed_poles()), 1e-10);
    double worst = 0.0;
    for (int k = 1; k <= 200; ++k) {
      EXPECT_EQ(obs.update(u, y), dmpc::ObserverStatus::ok);
      const VectorXd expected = (E * (k * h)).exp() * e0;
      worst = std::max(worst, (dx - VectorXd(obs.estimate()) - expected).norm() / e0.norm());
    }
    // after 2 s the error has shrunk like exp(-7 t) (slowest observer pole real part -7)
    EXPECT_LE((dx - VectorXd(obs.estimate())).norm(), 1e-4 * e0.norm());
    return worst;
  };
  const double coarse = run(4), fine = run(8);
  EXPECT_LE(fine, 2e-9);
  EXPECT_GT(coarse / fine, 12.0);  // fourth order: halving the step divides the error by ~16
  EXPECT_LT(coarse / fine, 20.0);
  std::printf(
      "[observer] RK4 (h=0.01, 4 / 8 sub-steps) vs expm over 2 s: worst rel. deviation "
      "%.3e / %.3e (ratio %.2f)\n",
      coarse, fine, coarse / fine);
}

TEST(LuenbergerObserver, EulerIsTheSeedsUpdate) {
  std::mt19937 g(8);
  const MatrixXd A = seed_A(), B = seed_B(), C = seed_C();
  const MatrixXd L = dmpc::observer_gain(A, C, seed_poles());
  const double h = 0.05;
  dmpc::LuenbergerObserver<double> obs(A, B, C, L, h);
  const VectorXd ue = randn(g, 2, 1), ye = randn(g, 2, 1);
  obs.set_offsets(ue, ye);
  obs.reset(randn(g, 4, 1));
  for (int k = 0; k < 5; ++k) {
    const VectorXd z = obs.estimate();
    const VectorXd u = randn(g, 2, 1), y = randn(g, 2, 1);
    ASSERT_EQ(obs.update(u, y), dmpc::ObserverStatus::ok);
    // the seed: zdot=(A-L*C)*z+B*(u-ue)+L*(y-ye); z_new=z+zdot*h; za=[z_new-z; y]
    const VectorXd zdot = (A - L * C) * z + B * (u - ue) + L * (y - ye);
    const VectorXd z_new = z + zdot * h;
    EXPECT_LE((VectorXd(obs.estimate()) - z_new).norm(), 1e-13 * (1.0 + z_new.norm()));
    EXPECT_EQ(VectorXd(obs.previous_estimate()), z);
    EXPECT_LE((VectorXd(obs.increment()) - (z_new - z)).norm(), 1e-13 * (1.0 + z_new.norm()));
  }
}

TEST(DiscreteLuenbergerObserver, ErrorObeysPhiMinusLC) {
  // ZOH discretisation of the seed model (Example 4, h = 0.05) computed here from expm of
  // [A B; 0 0] h; observer poles exp(p h) for the seed's continuous poles.
  std::mt19937 g(4);
  const double h = 0.05;
  const MatrixXd A = seed_A(), B = seed_B(), C = seed_C();
  MatrixXd M = MatrixXd::Zero(6, 6);
  M.topLeftCorner(4, 4) = A * h;
  M.topRightCorner(4, 2) = B * h;
  const MatrixXd eM = M.exp();
  const MatrixXd Phi = eM.topLeftCorner(4, 4), Gamma = eM.topRightCorner(4, 2);
  const VectorXcd pz = (seed_poles() * h).array().exp();
  auto obs = dmpc::DiscreteLuenbergerObserver<double>::from_poles(Phi, Gamma, C, pz);
  EXPECT_LE(pole_error(obs.eigenvalues(), pz), 1e-10);
  EXPECT_LE(pole_error(eigenvalues(Phi - obs.gain() * C), pz), 1e-10);
  const VectorXd ue = randn(g, 2, 1), ye = randn(g, 2, 1);
  obs.set_offsets(ue, ye);
  const MatrixXd F = Phi - obs.gain() * C;
  VectorXd x = randn(g, 4, 1);  // deviation state Δx
  for (int k = 0; k < 60; ++k) {
    const VectorXd du = randn(g, 2, 1);
    const VectorXd e = x - VectorXd(obs.estimate());
    ASSERT_EQ(obs.update(ue + du, ye + C * x), dmpc::ObserverStatus::ok);
    x = Phi * x + Gamma * du;
    const VectorXd e_next = x - VectorXd(obs.estimate());
    EXPECT_LE((e_next - F * e).norm(), 1e-12 * (1.0 + x.norm()));
  }
}

TEST(Observers, UpdateDoesNotAllocateDynamicSizes) {
  std::mt19937 g(17);
  const MatrixXd A = seed_A(), B = seed_B(), C = seed_C();
  const MatrixXd L = dmpc::observer_gain(A, C, seed_poles());
  dmpc::LuenbergerObserver<double> euler(A, B, C, L, 0.05);
  dmpc::LuenbergerObserver<double> rk4(A, B, C, L, 0.05, dmpc::Integration::rk4, 3);
  dmpc::DiscreteLuenbergerObserver<double> disc(A, B, C, L);
  const VectorXd u = randn(g, 2, 1), y = randn(g, 2, 1);
  VectorXd xa(6);
  Eigen::internal::set_is_malloc_allowed(false);
  dmpc::ObserverStatus s1 = euler.update(u, y), s2 = rk4.update(u, y), s3 = disc.update(u, y);
  xa << euler.increment(), y;
  const dmpc::ObserverStatus s4 = euler.update(u.head(1), y);
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(s1, dmpc::ObserverStatus::ok);
  EXPECT_EQ(s2, dmpc::ObserverStatus::ok);
  EXPECT_EQ(s3, dmpc::ObserverStatus::ok);
  EXPECT_EQ(s4, dmpc::ObserverStatus::size_mismatch);
  EXPECT_LE((xa.head(4) - (euler.estimate() - euler.previous_estimate())).norm(), 0.0);
}

TEST(ObserversDeathTest, MallocGuardIsLive) {
  // the allocation check above can fail: an allocation while disallowed aborts
  EXPECT_DEATH(
      {
        Eigen::internal::set_is_malloc_allowed(false);
        VectorXd v(64);
        v.setOnes();
        Eigen::internal::set_is_malloc_allowed(true);
        std::printf("%g\n", v.sum());
      },
      "");
}

TEST(Observers, BadInputsLeaveEstimateUnchangedAndBuildErrorsThrow) {
  const MatrixXd A = seed_A(), B = seed_B(), C = seed_C();
  const MatrixXd L = dmpc::observer_gain(A, C, seed_poles());
  dmpc::LuenbergerObserver<double> obs(A, B, C, L, 0.05);
  obs.reset(Eigen::Vector4d(1, 2, 3, 4));
  Eigen::Vector2d u(1, 1), y(0, std::nan(""));
  EXPECT_EQ(obs.update(u, y), dmpc::ObserverStatus::non_finite_input);
  EXPECT_EQ(obs.update(Eigen::Vector3d(1, 1, 1), u), dmpc::ObserverStatus::size_mismatch);
  EXPECT_EQ(VectorXd(obs.estimate()), Eigen::Vector4d(1, 2, 3, 4));

  auto has = [](const std::string& msg, const std::string& part) {
    return msg.find(part) != std::string::npos;
  };
  std::string msg;
  msg = dmpc_test::thrown_message(
      [&] { dmpc::LuenbergerObserver<double> o(A, B, C, L.transpose(), 0.05); });
  EXPECT_TRUE(has(msg, "dmpc: LuenbergerObserver: L: wrong size")) << msg;
  msg = dmpc_test::thrown_message([&] { dmpc::LuenbergerObserver<double> o(A, B, C, L, 0.0); });
  EXPECT_TRUE(has(msg, "dmpc: LuenbergerObserver: h: must be finite and > 0")) << msg;
  msg = dmpc_test::thrown_message(
      [&] { dmpc::LuenbergerObserver<double, 3, 2, 2> o(A, B, C, L, 0.05); });
  EXPECT_TRUE(has(msg, "dmpc: LuenbergerObserver: A: 4 states but the observer type has 3")) << msg;
  msg = dmpc_test::thrown_message(
      [&] { dmpc::DiscreteLuenbergerObserver<double> o(A, B.topRows(3), C, L); });
  EXPECT_TRUE(has(msg, "dmpc: DiscreteLuenbergerObserver: Gamma: wrong size")) << msg;
  msg = dmpc_test::thrown_message(
      [&] { obs.set_offsets(Eigen::Vector3d::Zero(), Eigen::Vector2d::Zero()); });
  EXPECT_TRUE(has(msg, "dmpc: LuenbergerObserver: u_e: wrong size")) << msg;
  msg = dmpc_test::thrown_message(
      [&] { dmpc::LuenbergerObserver<double> o(A, B, C, L, 0.05, dmpc::Integration::rk4, 0); });
  EXPECT_TRUE(has(msg, "substeps")) << msg;
}

TEST(Observers, FixedSizeFloatRuns) {
  const Eigen::Matrix4f A = seed_A().cast<float>();
  const Eigen::Matrix<float, 4, 2> B = seed_B().cast<float>();
  const Eigen::Matrix<float, 2, 4> C = seed_C().cast<float>();
  auto obs = dmpc::LuenbergerObserver<float, 4, 2, 2>::from_poles(
      A, B, C, seed_poles().cast<std::complex<float>>(), 0.01f, dmpc::Integration::rk4);
  EXPECT_LE(pole_error(obs.eigenvalues().cast<cd>(), seed_poles()), 1e-4);
  // zero input, zero output: the estimate decays from z0 with the observer poles
  obs.reset(Eigen::Vector4f(1, -1, 0.5f, 2));
  for (int k = 0; k < 300; ++k) obs.update(Eigen::Vector2f::Zero(), Eigen::Vector2f::Zero());
  EXPECT_LE(obs.estimate().norm(), 1e-6f * 3.0f);
}

}  // namespace

// Build-time validation of place / observer_gain (docs/reliability.md): the message names the
// function, the argument and the fault.
TEST(Validation, PlaceAndObserverGainNameTheFaultyArgument) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  MatrixXd A(2, 2);
  A << 0, 1, -2, -3;
  const MatrixXd B = (MatrixXd(2, 1) << 0, 1).finished(), C = (MatrixXd(1, 2) << 1, 0).finished();
  auto expect = [](const std::string& msg, const char* a, const char* b) {
    EXPECT_EQ(msg.rfind("dmpc: ", 0), 0u) << msg;
    EXPECT_NE(msg.find(a), std::string::npos) << msg;
    EXPECT_NE(msg.find(b), std::string::npos) << msg;
  };
  expect(dmpc_test::thrown_message(
             [&] { dmpc::observer_gain(A, MatrixXd::Ones(1, 3), VectorXd::Constant(2, -1.0)); }),
         "observer_gain: C", "wrong number of columns");
  expect(dmpc_test::thrown_message([&] { dmpc::observer_gain(A, C, VectorXd::Constant(3, -1.0)); }),
         "observer_gain: poles", "wrong size");
  expect(dmpc_test::thrown_message([&] { dmpc::place(A, B, (VectorXd(2) << -1, nan).finished()); }),
         "place: poles", "non-finite entry");
  expect(dmpc_test::thrown_message(
             [&] { dmpc::place(A, MatrixXd::Ones(3, 1), VectorXd::Constant(2, -1.0)); }),
         "place: B", "wrong number of rows");
}
