// PP5 / SPP5: min (x1 − 2)² + (x2 − 3)² + (x3 − 4)²  s.t.  g = x1² + x2² + x3² − 1 ≤ 0,
// h = 4x1 + x2 + 2x3 − 2 = 0. SPP5 only writes the KKT conditions (33); here the library's
// SqpSolver (AutoDiff derivatives, damped BFGS) solves the problem from x0 = 0, and (33) is
// evaluated at the numerical optimum from its own formulas: the stationarity vector
// 2(x − a) + 2μx + λ[4; 1; 2] (a = [2; 3; 4]), μ g, g ≤ 0, h = 0 and μ ≥ 0.
//
// Independent check: the feasible set is the disc where the plane h = 0 cuts the unit ball
// (centre c = 2n/21, n = [4; 1; 2], radius √(17/21)); the point of the disc closest to a is
// c + √(17/21) (p − c)/|p − c|, p = a's projection onto the plane, when p lies outside the
// disc (then g is active). (μ, λ) follow from the stationarity equation by least squares.
//
// Usage: pp05 [--out DIR]   writes DIR/pp05.csv: the SQP iterates, row k = the solver's state
//        after k SQP iterations (re-run with max_iterations = k; the observer callback does not
//        expose the multipliers), columns k,t,x1,x2,x3 (t = k),mu,lambda,f,g,h,kkt (largest
//        eq. (32) residual)
#include <dmpc/dmpc.hpp>
#include <dmpc/nlp.hpp>

#include <Eigen/QR>
#include <cmath>

#include "example_support.hpp"

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp05",
      "PP5 / SPP5 (practice problem 5 and its MATLAB solution): min |x - [2; 3; 4]|^2 s.t. |x|^2 "
      "<= 1, 4x1 + x2 + 2x3 = 2, solved by SqpSolver (AutoDiff, BFGS) from x = 0; the KKT "
      "conditions (33) at the optimum, compared with an independent closed form.",
      {{"", "the SQP iterates, columns k,t,x1,x2,x3,mu,lambda,f,g,h,kkt"}});
  const std::string out = cli.out_dir();
  cli.finish();

  auto f = [](const auto& x) -> typename std::decay_t<decltype(x)>::Scalar {
    return (x(0) - 2.0) * (x(0) - 2.0) + (x(1) - 3.0) * (x(1) - 3.0) + (x(2) - 4.0) * (x(2) - 4.0);
  };
  auto g = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 1, 1> v;
    v(0) = x(0) * x(0) + x(1) * x(1) + x(2) * x(2) - 1.0;
    return v;
  };
  auto h = [](const auto& x) {
    using T = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<T, 1, 1> v;
    v(0) = 4.0 * x(0) + x(1) + 2.0 * x(2) - 2.0;
    return v;
  };
  const dmpc::Nlp<double> nlp = dmpc::make_autodiff_nlp<double>(3, f, 1, g, 1, h);
  const Eigen::Vector3d x0 = Eigen::Vector3d::Zero();

  dmpc::SqpSolver<double> sqp(nlp);
  const dmpc::NlpStatus status = sqp.solve(x0);
  const Eigen::Vector3d x = sqp.solution();
  const double mu = sqp.multipliers()(0), lambda = sqp.eq_multipliers()(0);
  std::cout << std::setprecision(10) << "SQP (BFGS) from x0 = [" << x0.transpose()
            << "]: " << dmpc::to_string(status) << " after " << sqp.iterations()
            << " iterations\n  x = [" << x.transpose() << "], f = " << sqp.objective()
            << "\n  mu = " << mu << ", lambda = " << lambda << "\n";
  example::expect(status == dmpc::NlpStatus::optimal, "pp05: SQP status");

  // KKT conditions (33) at the numerical optimum, from SPP5's formulas.
  const Eigen::Vector3d a(2, 3, 4), n(4, 1, 2);
  const Eigen::Vector3d stat = 2 * (x - a) + mu * 2 * x + lambda * n;
  const double gx = x.squaredNorm() - 1, hx = n.dot(x) - 2;
  std::cout << std::setprecision(3) << "KKT conditions (33) at the SQP optimum:\n"
            << "  [2x1-4; 2x2-6; 2x3-8] + mu [2x1; 2x2; 2x3] + lambda [4; 1; 2] = ["
            << stat.transpose() << "]\n"
            << "  mu (x1^2 + x2^2 + x3^2 - 1) = " << mu * gx << "\n"
            << "  mu = " << mu << " >= 0\n"
            << "  x1^2 + x2^2 + x3^2 - 1 = " << gx << " <= 0  (active)\n"
            << "  4x1 + x2 + 2x3 - 2 = " << hx << "\n";
  const double worst = std::max({stat.cwiseAbs().maxCoeff(), std::abs(mu * gx), std::max(gx, 0.0),
                                 std::abs(hx), std::max(-mu, 0.0)});
  const dmpc::KktResiduals<double>& lib = sqp.kkt();
  std::cout << "  largest violation " << worst << "; library's residuals: stationarity "
            << lib.stationarity << ", primal " << lib.primal_infeasibility << ", dual "
            << lib.dual_infeasibility << ", complementarity " << lib.complementarity << "\n";
  example::expect(worst <= 1e-9, "pp05: (33) holds at the SQP optimum");
  example::expect(mu > 0 && std::abs(gx) <= 1e-9, "pp05: the ball constraint is active");

  // Closed form: nearest point of the disc {h = 0, |x| <= 1} to a.
  const Eigen::Vector3d c = 2 * n / n.squaredNorm();
  const double radius = std::sqrt(1 - c.squaredNorm());
  const Eigen::Vector3d p = a - (n.dot(a) - 2) / n.squaredNorm() * n;
  example::expect((p - c).norm() > radius, "pp05: a's projection lies outside the disc");
  const Eigen::Vector3d x_star = c + radius * (p - c) / (p - c).norm();
  Eigen::Matrix<double, 3, 2> M;
  M << 2 * x_star, n;
  const Eigen::Vector3d rhs = -2 * (x_star - a);
  const Eigen::Vector2d ml = M.colPivHouseholderQr().solve(rhs);
  std::cout << std::setprecision(10) << "closed form: x* = [" << x_star.transpose()
            << "], mu* = " << ml(0) << ", lambda* = " << ml(1) << std::setprecision(3)
            << "\n  stationarity residual of the closed form " << (M * ml - rhs).norm()
            << "; SQP - closed form: |x - x*|inf = " << (x - x_star).cwiseAbs().maxCoeff()
            << ", |mu - mu*| = " << std::abs(mu - ml(0))
            << ", |lambda - lambda*| = " << std::abs(lambda - ml(1)) << "\n";
  example::expect((M * ml - rhs).norm() < 1e-12 && ml(0) > 0, "pp05: closed form is a KKT point");
  example::expect((x - x_star).cwiseAbs().maxCoeff() < 1e-8, "pp05: x = closed form");
  example::expect(std::abs(mu - ml(0)) < 1e-7 && std::abs(lambda - ml(1)) < 1e-7,
                  "pp05: multipliers = closed form");

  // Iteration history.
  {
    example::Csv csv(out, "pp05", 0, 0, 3, {"mu", "lambda", "f", "g", "h", "kkt"});
    const Eigen::VectorXd none(0), zero1 = Eigen::VectorXd::Zero(1);
    const Eigen::VectorXd x0d = x0;
    csv.row(
        0, 0, none, none, x0,
        {0, 0, f(x0), g(x0)(0), h(x0)(0), dmpc::nlp_kkt_residuals(nlp, x0d, zero1, zero1).max()});
    for (int k = 1; k <= sqp.iterations(); ++k) {
      dmpc::SqpSettings<double> sk;
      sk.max_iterations = k;
      dmpc::SqpSolver<double> partial(nlp, sk);
      partial.solve(x0);
      const Eigen::VectorXd& xk = partial.solution();
      csv.row(k, k, none, none, xk,
              {partial.multipliers()(0), partial.eq_multipliers()(0), partial.objective(),
               nlp.g(xk)(0), nlp.h(xk)(0), partial.kkt().max()});
      if (k == sqp.iterations())
        example::expect((xk - x).norm() == 0, "pp05: re-run reproduces the solve");
    }
  }
  return 0;
}
