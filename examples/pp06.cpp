// PP6 / SPP6: the seed's first-order Lagrangian algorithm on PP4 (min −x1 x2 s.t.
// g1 = x1² + x2² − 1 ≤ 0, g2 = −x1 ≤ 0, g3 = −x2 ≤ 0), run exactly as SPP6's MATLAB program:
// α = β = 0.01, x0 = [1; 1], μ0 = 0, `for i = 1:200`, stop when abs(next_x − x) < 1e-5 in every
// component, with
//     x ← x − α(∇f(x) + Dg(x)'μ),   μ ← max(μ + β g(x), 0)   (both at the old x).
// SPP6's expanded second row prints 2μ2x2; the correct term, 2μ1x2 (what its MATLAB code
// computes as nablag*mu), is what the library's `first_order_lagrangian` implements. The
// example re-implements the MATLAB loop independently and checks the library against it step
// for step. One difference: at the break, MATLAB keeps the previous x, the library returns the
// newest; the numbers below are the library's.
//
// It then runs the same iteration for 20000 iterations without and with the stopping test.
// Neither converges, and the example shows why:
// - Local: the Jacobian J of the primal–dual map (x, μ1) ↦ (x − α(∇f(x) + μ1∇g1(x)),
//   μ1 + β g1(x)) at the KKT point x* = (1/√2, 1/√2), μ1* = 1/2 (g1 active; g2, g3 inactive, so
//   μ2 = μ3 = 0 stay 0 near it), computed by central differences (exact for this quadratic map
//   up to rounding) and by hand, is J = [1−α, α, −√2α; α, 1−α, −√2α; √2β, √2β, 1], with
//   eigenvalues 1 − 2α and 1 ± 2i√(αβ): spectral radius √(1 + 4αβ) > 1 for every α, β > 0, so
//   the KKT point is an unstable fixed point (no local convergence, whatever the step sizes).
//   The cause: ∇²x L = [2μ1 −1; −1 2μ1] is singular at μ1 = 1/2 (eigenvalues 0 and 2; the
//   Lagrangian is not convex in x), with zero curvature exactly along the constraint normal
//   (1, 1), so nothing damps the primal–dual rotation in that direction.
// - Global: SPP6's start is on the diagonal x1 = x2 = s and the map keeps it there; with α = β
//   the iteration is then the explicit Euler discretisation (step α) of ds/dt = s(1 − 2μ1),
//   dμ1/dt = 2s² − 1, whose orbits are the closed curves H(s, μ1) = s² − ln s + μ1² − μ1 =
//   const (a Lotka–Volterra-type centre around (x*, μ1*)). Euler's step drifts outwards (raises
//   H); the clipping max(μ1, 0) removes H whenever μ1 hits 0; the two balance on a periodic orbit
//   (about 333 iterations per turn), at distance 0.47..0.55 from (x*, μ1*): the iterates
//   neither converge nor diverge.
// - The stopping test only looks at the x-step α∇x L, and on the diagonal ∇x L = s(2μ1 − 1)[1; 1]
//   vanishes whenever μ1 = 1/2, whatever s: the test fires when μ1 crosses 1/2 while x is far
//   from x* (at iteration 202 here, two past SPP6's budget) — a false stop, as the KKT
//   residuals show.
//
// Usage: pp06 [--out DIR]   writes DIR/pp06.csv with columns k,t,x1,x2 (t = k),mu1,mu2,mu3,
//        dist (|(x, μ1) − (x*, μ1*)|2), kkt (largest eq. (32) residual), run:
//        run = 1: SPP6's program (200 iterations with its stopping test), every iterate k = 0..;
//        run = 2: 20000 iterations without the stopping test, every 100th iterate k = 0, 100, ...
#include <dmpc/dmpc.hpp>
#include <dmpc/nlp.hpp>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>
#include <functional>
#include <vector>

#include "example_support.hpp"

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

/// PP4 with SPP6's derivatives: ∇f = [−x2; −x1], Dg = [2x'; −1 0; 0 −1].
dmpc::Nlp<double> pp4() {
  dmpc::Nlp<double> nlp;
  nlp.n = 2;
  nlp.p = 3;
  nlp.f = [](const VectorXd& x) { return -x(0) * x(1); };
  nlp.grad_f = [](const VectorXd& x) { return VectorXd(Eigen::Vector2d(-x(1), -x(0))); };
  nlp.g = [](const VectorXd& x) {
    return VectorXd(Eigen::Vector3d(x.squaredNorm() - 1, -x(0), -x(1)));
  };
  nlp.Dg = [](const VectorXd& x) {
    MatrixXd D(3, 2);
    D << 2 * x(0), 2 * x(1), -1, 0, 0, -1;
    return D;
  };
  return nlp;
}

struct Iterate {
  int k;
  Eigen::Vector2d x;
  Eigen::Vector3d mu;
};

}  // namespace

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp06",
      "PP6 / SPP6 (practice problem 6 and its MATLAB solution): the text's first-order Lagrangian "
      "algorithm on PP4, run exactly as SPP6's MATLAB program, then for 20000 iterations, and why "
      "it does not converge (Jacobian at the KKT point, periodic orbit, false stop).",
      {{"",
        "columns k,t,x1,x2,mu1,mu2,mu3,dist,kkt,run; run = 1: SPP6's program, every iterate; run = "
        "2: 20000 iterations, every 100th"}});
  const std::string out = cli.out_dir();
  cli.finish();

  const dmpc::Nlp<double> nlp = pp4();
  const double alpha = 0.01, beta = 0.01, r = 1 / std::sqrt(2.0);
  const Eigen::Vector2d x0(1, 1), x_star(r, r);
  const double mu1_star = 0.5;
  auto dist = [&](const Eigen::Vector2d& x, const Eigen::Vector3d& mu) {
    return std::sqrt((x - x_star).squaredNorm() + (mu(0) - mu1_star) * (mu(0) - mu1_star));
  };
  auto kkt = [&](const Eigen::Vector2d& x, const Eigen::Vector3d& mu) {
    return dmpc::nlp_kkt_residuals(nlp, VectorXd(x), VectorXd(mu), VectorXd(0)).max();
  };

  // SPP6's MATLAB loop, line by line (correct 2 mu1 x2), for an independent check.
  auto matlab = [&](int budget) {
    std::vector<Iterate> its{{0, x0, Eigen::Vector3d::Zero()}};
    Eigen::Vector2d x = x0;
    Eigen::Vector3d mu = Eigen::Vector3d::Zero();
    for (int i = 1; i <= budget; ++i) {
      const Eigen::Vector2d nablaf(-x(1), -x(0));
      Eigen::Matrix<double, 2, 3> nablag;
      nablag << 2 * x(0), -1, 0, 2 * x(1), 0, -1;
      const Eigen::Vector2d next_x = x - alpha * (nablaf + nablag * mu);
      const Eigen::Vector3d g(x.dot(x) - 1, -x(0), -x(1));
      mu = (mu + beta * g).cwiseMax(0.0);
      const bool stop = ((next_x - x).cwiseAbs().array() < 1.0e-5).all();
      x = next_x;  // (MATLAB breaks before this assignment; the library returns next_x)
      its.push_back({i, x, mu});
      if (stop) break;
    }
    return its;
  };

  // Runs the library's iteration, recording every `every`-th iterate (and the last); `watch`
  // (optional) sees every iterate.
  using Watch = std::function<void(int, const Eigen::Vector2d&, const Eigen::Vector3d&)>;
  auto run = [&](int budget, bool stop, int every, std::vector<Iterate>& rec,
                 const Watch& watch = nullptr) {
    dmpc::FirstOrderLagrangianSettings<double> s;  // SPP6's alpha, beta, mu0 = 0, 1e-5
    s.max_iterations = budget;
    s.stop_on_small_step = stop;
    rec.assign(1, {0, x0, Eigen::Vector3d::Zero()});
    s.observer = [&](int i, const VectorXd& x, const VectorXd& mu, const VectorXd&) {
      if (i % every == 0 || i == budget) rec.push_back({i, x, mu});
      if (watch) watch(i, x, mu);
    };
    auto res = dmpc::first_order_lagrangian(nlp, x0, s);
    if (rec.back().k != res.iterations) rec.push_back({res.iterations, res.x, res.mu});
    return res;
  };
  auto report = [&](const char* title, const dmpc::FirstOrderLagrangianResult<double>& res) {
    const Eigen::Vector2d x = res.x;
    const Eigen::Vector3d mu = res.mu;
    std::cout << title << ": " << dmpc::to_string(res.status) << " at iteration " << res.iterations
              << std::setprecision(8) << "\n  x = [" << x.transpose() << "], mu = ["
              << mu.transpose() << "]" << std::setprecision(3)
              << "\n  |x - x*|inf = " << (x - x_star).cwiseAbs().maxCoeff()
              << ", |(x, mu1) - (x*, mu1*)|2 = " << dist(x, mu)
              << ", KKT residual (eq. (32)) = " << res.kkt.max() << " (stationarity "
              << res.kkt.stationarity << ", primal " << res.kkt.primal_infeasibility
              << ", complementarity " << res.kkt.complementarity << ")\n";
  };

  // 1. SPP6's program as written.
  std::vector<Iterate> run1;
  const auto res1 = run(200, true, 1, run1);
  report("SPP6 (alpha = beta = 0.01, 200 iterations, stop test)", res1);
  const std::vector<Iterate> ref1 = matlab(200);
  double worst = ref1.size() == run1.size() ? 0.0 : INFINITY;
  for (std::size_t i = 0; i < std::min(ref1.size(), run1.size()); ++i)
    worst = std::max({worst, (ref1[i].x - run1[i].x).cwiseAbs().maxCoeff(),
                      (ref1[i].mu - run1[i].mu).cwiseAbs().maxCoeff()});
  std::cout << "  library vs. the MATLAB loop re-implemented here: " << ref1.size() - 1
            << " iterations each, largest difference " << worst << "\n";
  example::expect(worst < 1e-15, "pp06: library = SPP6's loop");
  example::expect(std::abs(res1.kkt.max() - kkt(res1.x, res1.mu)) == 0, "pp06: KKT residual");

  // 2. 20000 iterations without the stopping test. Every iterate is watched: the distance to
  // (x*, mu1*), the first integral H of the continuous-time flow on the diagonal (see the
  // header comment), the episodes with mu1 clipped to 0, and the asymmetry |x1 - x2|.
  struct Window {
    double dist_min = INFINITY, dist_max = 0, H_min = INFINITY, H_max = -INFINITY;
    int clip_episodes = 0;
  } early, late;  // iterations 1..2000 and 18001..20000
  double asym = 0;
  bool clipped = false;
  auto H = [](double s, double m) { return s * s - std::log(s) + m * m - m; };
  std::vector<Iterate> run2;
  const auto res2 =
      run(20000, false, 100, run2, [&](int i, const Eigen::Vector2d& x, const Eigen::Vector3d& mu) {
        asym = std::max(asym, std::abs(x(0) - x(1)));
        Window* w = i <= 2000 ? &early : i > 18000 ? &late : nullptr;
        const bool clip = mu(0) == 0;
        if (w) {
          w->dist_min = std::min(w->dist_min, dist(x, mu));
          w->dist_max = std::max(w->dist_max, dist(x, mu));
          w->H_min = std::min(w->H_min, H(x(0), mu(0)));
          w->H_max = std::max(w->H_max, H(x(0), mu(0)));
          w->clip_episodes += clip && !clipped;
        }
        clipped = clip;
      });
  report("20000 iterations, no stop test", res2);
  std::cout << "  every iterate stays on the diagonal: max |x1 - x2| = " << asym
            << ", mu2 = mu3 = 0 throughout\n"
            << "  (k: distance |(x, mu1) - (x*, mu1*)|2, KKT residual):";
  for (const Iterate& it : run2)
    if (it.k == 200 || it.k % 2500 == 0)
      std::cout << (it.k % 10000 == 5000 ? "\n   " : "") << " " << it.k << ": " << dist(it.x, it.mu)
                << ", " << kkt(it.x, it.mu) << ";";
  const double H_star = H(r, mu1_star);
  std::cout << "\n  first integral H(s, mu1) = s^2 - ln s + mu1^2 - mu1 (H(x*, mu1*) = " << H_star
            << ", H(x0, mu0) = " << H(1, 0) << "):\n";
  for (const Window* w : {&early, &late})
    std::cout << "    iterations " << (w == &early ? "    1.. 2000" : "18001..20000")
              << ": distance in [" << w->dist_min << ", " << w->dist_max << "], H in [" << w->H_min
              << ", " << w->H_max << "], mu1 clipped to 0 in " << w->clip_episodes
              << " episodes (period ~" << std::setprecision(4) << 2000.0 / w->clip_episodes
              << " iterations)\n"
              << std::setprecision(3);
  std::cout << "  => no convergence: the iterates settle on a periodic orbit around the KKT point "
               "(distance never below "
            << late.dist_min << ")\n";
  example::expect(asym == 0, "pp06: symmetric start stays symmetric");
  example::expect(late.dist_min > 0.1 && late.dist_max < 1, "pp06: bounded, non-convergent orbit");

  // 3. 20000 iterations with the stopping test.
  std::vector<Iterate> run3;
  const auto res3 = run(20000, true, 100, run3);
  report("20000 iterations, stop test", res3);
  {
    const double s1 = res3.x(0), m1 = res3.mu(0);
    std::cout << "  on the diagonal grad_x L = s (2 mu1 - 1) [1; 1] = " << s1 * (2 * m1 - 1)
              << " [1; 1]: small because mu1 = " << m1 << " is near 1/2, not because x is near x*"
              << (res3.status == dmpc::LagrangianStatus::step_tolerance && res3.kkt.max() > 1e-2
                      ? "\n  => a false stop\n"
                      : "\n");
    example::expect(res3.status != dmpc::LagrangianStatus::step_tolerance ||
                        res3.kkt.max() > 1e-2 || dist(res3.x, res3.mu) < 1e-3,
                    "pp06: a stop far from the KKT point must show a large KKT residual");
  }

  // 4. Jacobian of the primal-dual map at the KKT point.
  auto map = [&](const Eigen::Vector3d& z) {  // z = (x1, x2, mu1)
    const VectorXd x = z.head<2>();
    const VectorXd grad = nlp.grad_f(x) + z(2) * nlp.Dg(x).row(0).transpose();
    Eigen::Vector3d out;
    out.head<2>() = x - alpha * grad;
    out(2) = z(2) + beta * nlp.g(x)(0);
    return out;
  };
  const Eigen::Vector3d z_star(r, r, mu1_star);
  Eigen::Matrix3d J_num;
  const double h = 1e-4;
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d e = h * Eigen::Vector3d::Unit(j);
    J_num.col(j) = (map(z_star + e) - map(z_star - e)) / (2 * h);
  }
  const double s2 = std::sqrt(2.0);
  Eigen::Matrix3d J;
  J << 1 - alpha, alpha, -s2 * alpha, alpha, 1 - alpha, -s2 * alpha, s2 * beta, s2 * beta, 1;
  std::cout << "fixed-point residual at the KKT point: " << (map(z_star) - z_star).norm() << "\n";
  example::print("Jacobian of (x, mu1) -> (x - alpha (grad f + mu1 grad g1), mu1 + beta g1)", J_num,
                 10);
  std::cout << "  |J_numerical - J_by_hand|max = " << (J_num - J).cwiseAbs().maxCoeff() << "\n";
  example::expect((J_num - J).cwiseAbs().maxCoeff() < 1e-10, "pp06: Jacobian by hand");
  const Eigen::EigenSolver<Eigen::Matrix3d> es(J_num);
  example::expect(es.info() == Eigen::Success, "pp06: eigenvalues");
  double rho = 0;
  std::cout << std::setprecision(12) << "  eigenvalues:";
  for (int i = 0; i < 3; ++i) {
    const std::complex<double> l = es.eigenvalues()(i);
    rho = std::max(rho, std::abs(l));
    std::cout << "  " << l.real() << (l.imag() < 0 ? " - " : " + ") << std::abs(l.imag())
              << "i (|.| = " << std::abs(l) << ")";
  }
  const double rho_hand = std::sqrt(1 + 4 * alpha * beta);
  std::cout << "\n  by hand: 1 - 2 alpha = " << 1 - 2 * alpha
            << ", 1 +- 2i sqrt(alpha beta) = 1 +- " << 2 * std::sqrt(alpha * beta)
            << "i\n  spectral radius " << rho << " (by hand sqrt(1 + 4 alpha beta) = " << rho_hand
            << ")\n";
  example::expect(std::abs(rho - rho_hand) < 1e-10, "pp06: spectral radius by hand");
  Eigen::Matrix2d HL;
  HL << 2 * mu1_star, -1, -1, 2 * mu1_star;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> hs(HL);
  std::cout << "  Hessian of the Lagrangian in x at mu1 = 1/2: [1 -1; -1 1], eigenvalues "
            << hs.eigenvalues().transpose() << " (singular: not convex)\n";
  std::cout << (rho > 1 ? "=> spectral radius > 1: the KKT point repels the iteration; it cannot "
                          "converge to it (only from starts on a curve through it)\n"
                        : "=> spectral radius < 1: locally convergent\n");

  // CSV: run 1 (every iterate) and run 2 (every 100th).
  {
    example::Csv csv(out, "pp06", 0, 0, 2, {"mu1", "mu2", "mu3", "dist", "kkt", "run"});
    const VectorXd none(0);
    for (int which = 1; which <= 2; ++which)
      for (const Iterate& it : which == 1 ? run1 : run2)
        csv.row(it.k, it.k, none, none, it.x,
                {it.mu(0), it.mu(1), it.mu(2), dist(it.x, it.mu), kkt(it.x, it.mu), double(which)});
  }
  return 0;
}
