// PP9 / SPP9, a numerical companion to the uniqueness proof: a strictly convex QP over a convex
// set (a polytope) has one minimiser. A random strictly convex QP (n = 6, 12 inequality rows,
// 1 equality) is solved from many different starts: the exact solver warm-started from the
// active sets of unrelated QPs, and the seed's first-order Lagrangian iteration (safe steps)
// started from random (U, μ). Every run lands on the same point.
//
// Usage: pp09 [--out DIR]   writes DIR/pp09.csv: one row per start (k = start, t = k),
//        columns k,t,x1..x6 (the Lagrangian result), dist_exact, dist_lagrangian
#include <dmpc/dmpc.hpp>

#include <random>

#include "example_support.hpp"

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp09",
      "PP9 / SPP9 (practice problem 9 and its MATLAB solution): a strictly convex QP has one "
      "minimiser; a random one (6 variables, 12 inequality rows, 1 equality) solved from 50 starts "
      "by the exact solver and by the text's first-order Lagrangian iteration.",
      {{"", "one row per start, columns k,t,x1..x6,dist_exact,dist_lagrangian"}});
  const std::string out = cli.out_dir();
  cli.finish();

  const int n = 6, m = 12, starts = 50;
  std::mt19937 gen(9);
  std::normal_distribution<double> N01(0, 1);
  auto rnd = [&](int r, int c) {
    Eigen::MatrixXd M(r, c);
    for (int j = 0; j < c; ++j)
      for (int i = 0; i < r; ++i) M(i, j) = N01(gen);
    return M;
  };
  const Eigen::MatrixXd G = rnd(n, n);
  const Eigen::MatrixXd H = G * G.transpose() + 0.5 * Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd f = 3 * rnd(n, 1);
  const Eigen::MatrixXd A = rnd(m, n);
  const Eigen::VectorXd b = rnd(m, 1).cwiseAbs() * 0.5;  // x = 0 is strictly feasible
  const Eigen::MatrixXd A_eq = rnd(1, n);
  const Eigen::VectorXd b_eq = Eigen::VectorXd::Zero(1);

  dmpc::DualActiveSetSolver<double> cold(H, A, A_eq);
  example::expect(cold.solve(f, b, b_eq) == dmpc::QpStatus::optimal, "pp09: reference solve");
  const Eigen::VectorXd x_star = cold.solution();
  const auto kkt = dmpc::kkt_residuals(H, f, A, b, A_eq, b_eq, x_star, cold.multipliers(),
                                       cold.eq_multipliers());
  std::cout << "minimiser x* = [" << x_star.transpose() << "]\n  active rows: " << cold.num_active()
            << ", KKT residual " << kkt.max() << "\n";

  using L = dmpc::LagrangianSolver<double>;
  L::Settings s = L::safe_settings(H, A, A_eq);
  s.max_iterations = 200000;
  s.tolerance = 1e-14;

  std::ofstream csv(out + "/pp09.csv");
  csv << "k,t";
  for (int i = 1; i <= n; ++i) csv << ",x" << i;
  csv << ",dist_exact,dist_lagrangian\n" << std::setprecision(17);
  double worst_exact = 0, worst_lag = 0;
  for (int k = 0; k < starts; ++k) {
    dmpc::DualActiveSetSolver<double> warm(H, A, A_eq);
    warm.solve(5 * rnd(n, 1), rnd(m, 1), b_eq);  // leaves an unrelated active set behind
    warm.solve(f, b, b_eq);
    L lag(H, A, A_eq, s);
    lag.set_start(3 * rnd(n, 1), rnd(m, 1).cwiseAbs(), rnd(1, 1));
    lag.solve(f, b, b_eq);
    const double de = (warm.solution() - x_star).cwiseAbs().maxCoeff();
    const double dl = (lag.solution() - x_star).cwiseAbs().maxCoeff();
    worst_exact = std::max(worst_exact, de);
    worst_lag = std::max(worst_lag, dl);
    csv << k << "," << k;
    for (int i = 0; i < n; ++i) csv << "," << lag.solution()(i);
    csv << "," << de << "," << dl << "\n";
  }
  std::cout << starts << " starts: max |x - x*| = " << worst_exact << " (exact, warm from other "
            << "active sets), " << worst_lag << " (seed's iteration from random (U, mu))\n"
            << "wrote " << out << "/pp09.csv\n";
  example::expect(worst_exact < 1e-10 && worst_lag < 1e-6, "pp09: all starts must agree");
  return 0;
}
