// PP7 / SPP7: min ½ x'Hx + f'x  s.t.  x1 + x2 = 1, x ≥ 0, H = [4 1; 1 2] — MATLAB's
// `quadprog(H, f, A, b, Aeq, beq)`. SPP7 transcribes the objective with f = [1; 1] and gets
// (0.25, 0.75); PP7's own objective 2x1² + x1x2 + x2² + x1 + 2x2 has f = [1; 2] (optimum
// (0.5, 0.5)). Both are solved with the exact solver and with the seed's first-order Lagrangian
// iteration (safe step rule), and checked against their KKT conditions.
//
// Usage: pp07 [--out DIR]   writes DIR/pp07.csv: the Lagrangian iterates for SPP7's problem
//        (columns k,t,x1,x2,mu1,mu2,lambda; t = k, no input or output columns)
#include <dmpc/dmpc.hpp>

#include "example_support.hpp"

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp07",
      "PP7 / SPP7 (practice problem 7 and its MATLAB solution, quadprog): min 1/2 x'Hx + f'x s.t. "
      "x1 + x2 = 1, x >= 0, H = [4 1; 1 2], for f = [1; 1] (SPP7) and f = [1; 2] (PP7), with the "
      "exact solver and the text's first-order Lagrangian iteration.",
      {{"", "the Lagrangian iterates for SPP7's problem, columns k,t,x1,x2,mu1,mu2,lambda"}});
  const std::string out = cli.out_dir();
  cli.finish();

  Eigen::Matrix2d H;
  H << 4, 1, 1, 2;
  const Eigen::Matrix2d A = -Eigen::Matrix2d::Identity();  // -x <= 0
  const Eigen::Vector2d b = Eigen::Vector2d::Zero();
  const Eigen::RowVector2d A_eq(1, 1);
  const Eigen::VectorXd b_eq = Eigen::VectorXd::Ones(1);

  struct Case {
    const char* name;
    Eigen::Vector2d f, expected;
  };
  const Case cases[] = {
      {"SPP7 (f = [1; 1])", Eigen::Vector2d(1, 1), Eigen::Vector2d(0.25, 0.75)},
      {"PP7 as stated (f = [1; 2])", Eigen::Vector2d(1, 2), Eigen::Vector2d(0.5, 0.5)}};
  for (const auto& c : cases) {
    dmpc::DualActiveSetSolver<double> exact(H, A, A_eq);
    const auto st = exact.solve(c.f, b, b_eq);
    const auto kkt = dmpc::kkt_residuals(H, c.f, A, b, A_eq, b_eq, exact.solution(),
                                         exact.multipliers(), exact.eq_multipliers());
    using L = dmpc::LagrangianSolver<double>;
    L::Settings s = L::safe_settings(H, A, A_eq);
    s.max_iterations = 20000;
    s.tolerance = 1e-13;
    L lag(H, A, A_eq, s);
    lag.solve(c.f, b, b_eq);
    std::cout << c.name << ":\n  exact solver: " << dmpc::to_string(st) << ", x = ["
              << exact.solution().transpose() << "], mu = [" << exact.multipliers().transpose()
              << "], lambda = " << exact.eq_multipliers()(0)
              << ", objective = " << exact.objective() << ", KKT residual = " << kkt.max()
              << "\n  seed's iteration (safe steps alpha = " << s.alpha << ", beta = " << s.beta
              << "): x = [" << lag.solution().transpose() << "] after " << lag.iterations()
              << " iterations\n";
    example::expect(st == dmpc::QpStatus::optimal &&
                        (exact.solution() - c.expected).cwiseAbs().maxCoeff() < 1e-12 &&
                        kkt.max() < 1e-12,
                    "pp07: exact solution");
    example::expect((lag.solution() - c.expected).cwiseAbs().maxCoeff() < 1e-6, "pp07: iteration");
  }

  // The iterates of the seed's loop on SPP7's problem (one iteration per call, warm-started).
  using L = dmpc::LagrangianSolver<double>;
  L::Settings s = L::safe_settings(H, A, A_eq);
  s.max_iterations = 1;
  L lag(H, A, A_eq, s);
  std::ofstream csv(out + "/pp07.csv");
  csv << "k,t,x1,x2,mu1,mu2,lambda\n" << std::setprecision(17);
  for (int k = 0; k <= 400; ++k) {
    const auto& x = lag.solution();
    const auto& mu = lag.multipliers();
    csv << k << "," << k << "," << x(0) << "," << x(1) << "," << mu(0) << "," << mu(1) << ","
        << lag.eq_multipliers()(0) << "\n";
    lag.solve(cases[0].f, b, b_eq);
  }
  std::cout << "wrote " << out << "/pp07.csv\n";
  return 0;
}
