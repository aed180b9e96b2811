// PP4 / SPP4: min −x1 x2  s.t.  g1 = x1² + x2² − 1 ≤ 0, g2 = −x1 ≤ 0, g3 = −x2 ≤ 0.
// SPP4 solves the KKT conditions (30) by hand: x1 = x2 = 1/√2, μ1 = 1/2, μ2 = μ3 = 0, f = −1/2.
// Here the library's SqpSolver computes the answer numerically (from x0 = [1; 1], SPP6's start,
// with the exact Hessian of the Lagrangian ∇²L = [2μ1 −1; −1 2μ1] written by hand; pp08 uses
// BFGS instead), compares it with SPP4's analytic answer, and then evaluates every condition of
// (30) — both stationarity components, each complementarity product μi gi, each gi ≤ 0 and each
// μi ≥ 0 — from the formulas of (30) (not the library's residuals) at the analytic answer and at
// the numerical one.
//
// Usage: pp04 [--out DIR]   writes DIR/pp04.csv: the SQP iterates, row k = the solver's state
//        after k SQP iterations (obtained by re-running with max_iterations = k, because the
//        observer callback does not expose the multipliers), columns k,t,x1,x2 (t = k),
//        mu1,mu2,mu3,f,kkt (largest eq. (32) residual), step (line-search step length of
//        iteration k; 0 for the final iteration, which only certifies convergence)
#include <dmpc/dmpc.hpp>
#include <dmpc/nlp.hpp>

#include <cmath>
#include <map>

#include "example_support.hpp"

namespace {

/// Conditions (30) at (x, μ), from SPP4's formulas.
struct Kkt30 {
  double stat1, stat2;    // ∇x L components
  double comp[3];         // μi gi
  double g[3];            // gi
  double mu[3];           // μi
  double worst() const {  // largest violation of the conditions
    double w = std::max(std::abs(stat1), std::abs(stat2));
    for (int i = 0; i < 3; ++i)
      w = std::max({w, std::abs(comp[i]), std::max(g[i], 0.0), std::max(-mu[i], 0.0)});
    return w;
  }
};

Kkt30 kkt30(const Eigen::Vector2d& x, const Eigen::Vector3d& mu) {
  Kkt30 k{};
  k.stat1 = -x(1) + 2 * mu(0) * x(0) - mu(1);
  k.stat2 = -x(0) + 2 * mu(0) * x(1) - mu(2);
  k.g[0] = x(0) * x(0) + x(1) * x(1) - 1;
  k.g[1] = -x(0);
  k.g[2] = -x(1);
  for (int i = 0; i < 3; ++i) {
    k.mu[i] = mu(i);
    k.comp[i] = mu(i) * k.g[i];
  }
  return k;
}

}  // namespace

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp04",
      "PP4 / SPP4 (practice problem 4 and its MATLAB solution): min -x1 x2 s.t. x1^2 + x2^2 <= 1, "
      "x >= 0, solved by SqpSolver (exact Hessian) from [1; 1]; every KKT condition of eq. (30) is "
      "checked at the analytic and at the numerical answer.",
      {{"", "the SQP iterates, columns k,t,x1,x2,mu1,mu2,mu3,f,kkt,step"}});
  const std::string out = cli.out_dir();
  cli.finish();

  auto f = [](const auto& x) -> typename std::decay_t<decltype(x)>::Scalar { return -x(0) * x(1); };
  auto g = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 3, 1> v;
    v << x(0) * x(0) + x(1) * x(1) - 1.0, -x(0), -x(1);
    return v;
  };
  dmpc::Nlp<double> nlp = dmpc::make_autodiff_nlp<double>(2, f, 3, g);
  nlp.hessian = [](const Eigen::VectorXd&, const Eigen::VectorXd& mu, const Eigen::VectorXd&) {
    Eigen::MatrixXd H(2, 2);
    H << 2 * mu(0), -1, -1, 2 * mu(0);
    return H;
  };
  const Eigen::Vector2d x0(1, 1);

  std::map<int, double> step_length;
  dmpc::SqpSettings<double> settings;
  settings.observer = [&](const dmpc::SqpIterate<double>& it) {
    step_length[it.iteration] = it.step_length;
  };
  dmpc::SqpSolver<double> sqp(nlp, settings);
  const dmpc::NlpStatus status = sqp.solve(x0);
  const Eigen::Vector2d x = sqp.solution();
  const Eigen::Vector3d mu = sqp.multipliers();
  const double r = 1 / std::sqrt(2.0);
  const Eigen::Vector2d x_star(r, r);
  const Eigen::Vector3d mu_star(0.5, 0, 0);

  std::cout << std::setprecision(10) << "SQP (exact Hessian) from x0 = [" << x0.transpose()
            << "]: " << dmpc::to_string(status) << " after " << sqp.iterations() << " iterations\n"
            << "  x1 = " << x(0) << ", x2 = " << x(1) << "   (SPP4: 1/sqrt(2) = " << r << ")\n"
            << "  mu1 = " << mu(0) << ", mu2 = " << mu(1) << ", mu3 = " << mu(2)
            << "   (SPP4: 1/2, 0, 0)\n"
            << "  f = " << sqp.objective() << "   (SPP4: -1/2)\n"
            << std::setprecision(3) << "  |x - x*|inf = " << (x - x_star).cwiseAbs().maxCoeff()
            << ", |mu - mu*|inf = " << (mu - mu_star).cwiseAbs().maxCoeff()
            << ", |f + 1/2| = " << std::abs(sqp.objective() + 0.5) << "\n";
  example::expect(status == dmpc::NlpStatus::optimal, "pp04: SQP status");
  example::expect((x - x_star).cwiseAbs().maxCoeff() < 1e-8, "pp04: x = 1/sqrt(2)");
  example::expect((mu - mu_star).cwiseAbs().maxCoeff() < 1e-8, "pp04: mu = (1/2, 0, 0)");
  example::expect(std::abs(sqp.objective() + 0.5) < 1e-10, "pp04: f = -1/2");

  // Every condition of (30), from SPP4's formulas.
  const Kkt30 ka = kkt30(x_star, mu_star), kn = kkt30(x, mu);
  auto line = [](const char* what, double a, double n) {
    std::cout << "  " << std::left << std::setw(40) << what << std::right << std::setw(12) << a
              << std::setw(12) << n << "\n";
  };
  std::cout << "KKT conditions (30):" << std::setw(41) << "analytic" << std::setw(12) << "SQP"
            << "\n"
            << std::setprecision(3);
  line("-x2 + 2 mu1 x1 - mu2 = 0", ka.stat1, kn.stat1);
  line("-x1 + 2 mu1 x2 - mu3 = 0", ka.stat2, kn.stat2);
  line("mu1 g1 = mu1 (x1^2 + x2^2 - 1) = 0", ka.comp[0], kn.comp[0]);
  line("mu2 g2 = mu2 (-x1) = 0", ka.comp[1], kn.comp[1]);
  line("mu3 g3 = mu3 (-x2) = 0", ka.comp[2], kn.comp[2]);
  line("g1 = x1^2 + x2^2 - 1 <= 0", ka.g[0], kn.g[0]);
  line("g2 = -x1 <= 0", ka.g[1], kn.g[1]);
  line("g3 = -x2 <= 0", ka.g[2], kn.g[2]);
  line("mu1 >= 0", ka.mu[0], kn.mu[0]);
  line("mu2 >= 0", ka.mu[1], kn.mu[1]);
  line("mu3 >= 0", ka.mu[2], kn.mu[2]);
  line("largest violation", ka.worst(), kn.worst());
  const dmpc::KktResiduals<double>& lib = sqp.kkt();
  std::cout << "  library's residuals at the SQP answer: stationarity " << lib.stationarity
            << ", primal " << lib.primal_infeasibility << ", dual " << lib.dual_infeasibility
            << ", complementarity " << lib.complementarity << "\n";
  example::expect(ka.worst() < 1e-15, "pp04: (30) at the analytic answer");
  example::expect(kn.worst() <= settings.tolerance, "pp04: (30) at the SQP answer");
  example::expect(std::abs(kn.worst() - lib.max()) < 1e-13,
                  "pp04: (30) by hand = library's residuals");

  // Iteration history.
  {
    example::Csv csv(out, "pp04", 0, 0, 2, {"mu1", "mu2", "mu3", "f", "kkt", "step"});
    const Eigen::VectorXd none(0);
    const Eigen::Vector3d mu0 = Eigen::Vector3d::Zero();
    csv.row(
        0, 0, none, none, x0,
        {0, 0, 0, f(x0),
         dmpc::nlp_kkt_residuals(nlp, Eigen::VectorXd(x0), Eigen::VectorXd(mu0), none).max(), 0});
    for (int k = 1; k <= sqp.iterations(); ++k) {
      dmpc::SqpSettings<double> sk;
      sk.max_iterations = k;
      dmpc::SqpSolver<double> partial(nlp, sk);
      partial.solve(x0);
      const auto& xk = partial.solution();
      const auto& mk = partial.multipliers();
      const auto it = step_length.find(k);
      csv.row(k, k, none, none, xk,
              {mk(0), mk(1), mk(2), partial.objective(), partial.kkt().max(),
               it == step_length.end() ? 0.0 : it->second});
      if (k == sqp.iterations())
        example::expect((xk - x).norm() == 0, "pp04: re-run reproduces the solve");
    }
  }
  return 0;
}
