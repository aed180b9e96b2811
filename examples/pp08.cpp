// PP8 / SPP8: PP4 (min −x1 x2 s.t. c(x) = [x1² + x2² − 1; −x1; −x2] ≤ 0) solved like SPP8's
//     x = fmincon(@objectfun, [0.1; 0.2], [], [], [], [], [], [], @nonlconstr)
// with the library's SqpSolver as the counterpart of fmincon: the objective and the nonlinear
// constraints are given as generic callables, their derivatives come from AutoDiff
// (`make_autodiff_nlp`), the Hessian of the Lagrangian is approximated by damped BFGS (no
// second derivatives supplied, as with fmincon's defaults), the start is SPP8's [0.1; 0.2].
// SPP8 reports x1 = x2 = 0.7071; the example prints the result to 4 and to 10 digits, checks it
// to 1e-6 against 1/√2 (and μ against SPP4's 1/2, 0, 0), and prints the iteration count and the
// KKT residuals (eq. (32)). (SPP8's listing defines `objecfun` but calls `objectfun`; the name
// is immaterial here.)
//
// Usage: pp08 [--out DIR]   writes DIR/pp08.csv: the SQP iterates, row k = the solver's state
//        after k SQP iterations (re-run with max_iterations = k, because the observer callback
//        does not expose the multipliers), columns k,t,x1,x2 (t = k),mu1,mu2,mu3,f,violation
//        (Σ max(c_i, 0)),kkt (largest eq. (32) residual),step (line-search step length of
//        iteration k; 0 for the last iteration, which only certifies convergence)
#include <dmpc/dmpc.hpp>
#include <dmpc/nlp.hpp>

#include <cmath>
#include <map>

#include "example_support.hpp"

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp08",
      "PP8 / SPP8 (practice problem 8 and its MATLAB solution, fmincon): PP4 solved by SqpSolver "
      "with AutoDiff derivatives and damped BFGS from SPP8's start [0.1; 0.2].",
      {{"", "the SQP iterates, columns k,t,x1,x2,mu1,mu2,mu3,f,violation,kkt,step"}});
  const std::string out = cli.out_dir();
  cli.finish();

  // objectfun.m and nonlconstr.m.
  auto objectfun = [](const auto& x) ->
      typename std::decay_t<decltype(x)>::Scalar { return -x(0) * x(1); };
  auto nonlconstr = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 3, 1> c;
    c << x(0) * x(0) + x(1) * x(1) - 1.0, -x(0), -x(1);
    return c;
  };
  const dmpc::Nlp<double> nlp = dmpc::make_autodiff_nlp<double>(2, objectfun, 3, nonlconstr);
  const Eigen::Vector2d x0(0.1, 0.2);

  std::map<int, double> step_length;
  dmpc::SqpSettings<double> settings;
  settings.observer = [&](const dmpc::SqpIterate<double>& it) {
    step_length[it.iteration] = it.step_length;
  };
  dmpc::SqpSolver<double> sqp(nlp, settings);
  const dmpc::NlpStatus status = sqp.solve(x0);
  const Eigen::Vector2d x = sqp.solution();
  const Eigen::Vector3d mu = sqp.multipliers();
  const dmpc::KktResiduals<double>& kkt = sqp.kkt();
  const double r = 1 / std::sqrt(2.0);

  std::cout << "SqpSolver (AutoDiff derivatives, BFGS) from x0 = [" << x0.transpose()
            << "]: " << dmpc::to_string(status) << "\n"
            << std::fixed << std::setprecision(4) << "  x = [" << x.transpose()
            << "]   (SPP8: x1 = x2 = 0.7071)\n"
            << std::setprecision(10) << "  x = [" << x.transpose() << "], 1/sqrt(2) = " << r
            << "\n  mu = [" << mu.transpose() << "], f = " << sqp.objective() << "\n"
            << std::defaultfloat << std::setprecision(3)
            << "  |x - 1/sqrt(2)|inf = " << (x - Eigen::Vector2d(r, r)).cwiseAbs().maxCoeff()
            << "\n  SQP iterations " << sqp.iterations() << " (QP active-set changes "
            << sqp.qp_iterations() << ", final merit penalty " << sqp.penalty() << ")\n"
            << "  KKT residuals (eq. (32)): stationarity " << kkt.stationarity << ", primal "
            << kkt.primal_infeasibility << ", dual " << kkt.dual_infeasibility
            << ", complementarity " << kkt.complementarity << "\n";
  example::expect(status == dmpc::NlpStatus::optimal, "pp08: SQP status");
  example::expect((x - Eigen::Vector2d(r, r)).cwiseAbs().maxCoeff() < 1e-6,
                  "pp08: x1 = x2 = 1/sqrt(2) to 1e-6");
  example::expect((mu - Eigen::Vector3d(0.5, 0, 0)).cwiseAbs().maxCoeff() < 1e-6,
                  "pp08: mu = (1/2, 0, 0)");
  example::expect(kkt.max() <= settings.tolerance, "pp08: KKT residuals");
  // The residuals once more, straight from the KKT conditions (30).
  const double stat = std::max(std::abs(-x(1) + 2 * mu(0) * x(0) - mu(1)),
                               std::abs(-x(0) + 2 * mu(0) * x(1) - mu(2)));
  const Eigen::Vector3d c = nonlconstr(x);
  example::expect(
      std::abs(stat - kkt.stationarity) < 1e-14 &&
          std::abs(c.cwiseMax(0.0).maxCoeff() - kkt.primal_infeasibility) < 1e-14 &&
          std::abs(mu.cwiseProduct(c).cwiseAbs().maxCoeff() - kkt.complementarity) < 1e-14,
      "pp08: residuals = conditions (30)");

  // Iteration history.
  {
    example::Csv csv(out, "pp08", 0, 0, 2, {"mu1", "mu2", "mu3", "f", "violation", "kkt", "step"});
    const Eigen::VectorXd none(0), x0d = x0, mu0 = Eigen::VectorXd::Zero(3);
    csv.row(0, 0, none, none, x0,
            {0, 0, 0, objectfun(x0), nonlconstr(x0).cwiseMax(0.0).sum(),
             dmpc::nlp_kkt_residuals(nlp, x0d, mu0, none).max(), 0});
    for (int k = 1; k <= sqp.iterations(); ++k) {
      dmpc::SqpSettings<double> sk;
      sk.max_iterations = k;
      dmpc::SqpSolver<double> partial(nlp, sk);
      partial.solve(x0);
      const Eigen::VectorXd& xk = partial.solution();
      const Eigen::VectorXd& mk = partial.multipliers();
      const auto it = step_length.find(k);
      csv.row(k, k, none, none, xk,
              {mk(0), mk(1), mk(2), partial.objective(), partial.constraint_violation(),
               partial.kkt().max(), it == step_length.end() ? 0.0 : it->second});
      if (k == sqp.iterations())
        example::expect((xk - x).norm() == 0, "pp08: re-run reproduces the solve");
    }
  }
  return 0;
}
