#pragma once
// Random-problem generators and small checks shared by dmpc's tests.
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>

namespace dmpc_test {

/// Deterministic generator for reproducible random problems.
inline std::mt19937& rng() {
  static std::mt19937 gen(20261212);
  return gen;
}

inline Eigen::MatrixXd random_matrix(Eigen::Index r, Eigen::Index c) {
  std::normal_distribution<double> d(0.0, 1.0);
  Eigen::MatrixXd M(r, c);
  for (Eigen::Index j = 0; j < c; ++j)
    for (Eigen::Index i = 0; i < r; ++i) M(i, j) = d(rng());
  return M;
}

/// A random square matrix scaled to the given spectral radius.
inline Eigen::MatrixXd random_dynamics(Eigen::Index n, double radius) {
  Eigen::MatrixXd A = random_matrix(n, n);
  const double rho = Eigen::EigenSolver<Eigen::MatrixXd>(A).eigenvalues().cwiseAbs().maxCoeff();
  return A * (radius / rho);
}

/// A random symmetric positive definite matrix with eigenvalues in [lo, hi].
inline Eigen::MatrixXd random_spd(Eigen::Index n, double lo = 0.1, double hi = 10.0) {
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(random_matrix(n, n));
  const Eigen::MatrixXd Qm = qr.householderQ();
  std::uniform_real_distribution<double> d(lo, hi);
  Eigen::VectorXd ev(n);
  for (Eigen::Index i = 0; i < n; ++i) ev(i) = d(rng());
  return Qm * ev.asDiagonal() * Qm.transpose();
}

/// Max-abs difference relative to max(1, |b|max).
inline double rel_diff(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

/// PP3's system: Φ, Γ, the output map c and the auxiliary output c_z = [1 0 0] (x1 ≤ 5).
struct Pp3 {
  Eigen::MatrixXd Phi = (Eigen::MatrixXd(3, 3) << 0, 0, 1, 0, 1, 0, -1, -2, -3).finished();
  Eigen::MatrixXd Gamma = (Eigen::MatrixXd(3, 1) << 1, 0, 1).finished();
  Eigen::MatrixXd c = (Eigen::MatrixXd(2, 3) << 0, 1, 0, 0, 0, 1).finished();
  Eigen::MatrixXd c_z = (Eigen::MatrixXd(1, 3) << 1, 0, 0).finished();
};

/// The message of the std::invalid_argument that `f` throws, or "<no exception>".
template <typename F>
std::string thrown_message(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "<no exception>";
}

/// The message of the std::invalid_argument that f throws, or "no exception".
inline std::string what_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no exception";
}

}  // namespace dmpc_test
