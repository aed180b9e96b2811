// Example 3: the discrete MPC of Example 2 (case `first`: −0.3 ≤ u[k] ≤ 0.5 on the first
// component of U, Np = 3, Q = I_3, R = 0.01 I_3, h = 0.1) applied through a zero-order hold to
// the continuous plant (24), integrated with RK4 (20 steps per sample).
//
// Cases:
//   first  the samples: row k holds x(kh), y(kh) and the input held on [kh, (k+1)h)
//   fine   the continuous response between samples, 20 points per sample (t in seconds,
//          k = the sample interval the point lies in)
// Usage: example3_wang_continuous [--out DIR]   writes DIR/example3_wang_continuous_<case>.csv
#include <dmpc/dmpc.hpp>

#include "example_support.hpp"
#include "wang_plant.hpp"

int main(int argc, char** argv) {
  example::Cli cli(argc, argv, "example3_wang_continuous",
                   "Example 3 of the reference text: the discrete MPC of Example 2 (case first) "
                   "driving the continuous plant (24) through a zero-order hold, integrated with "
                   "RK4 (20 steps per sample). Columns k,t,u1,y1,x1,x2.",
                   {{"first", "the samples: x(kh), y(kh) and the input held on [kh, (k+1)h)"},
                    {"fine", "the continuous response between samples, 20 points per sample"}});
  const std::string out = cli.out_dir();
  cli.finish();

  const example::WangPlant plant;
  const double h = 0.1;
  const int fine = 20, steps = 100;
  const auto model = dmpc::c2d(plant.A, plant.B, plant.C, h);
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, 3, 3);
  cb.input_limits(-0.3, 0.5, dmpc::Horizon::first);
  dmpc::Controller<double, 2, 1, 1> mpc(cb, Eigen::Matrix3d::Identity(),
                                        0.01 * Eigen::Matrix3d::Identity());

  // The continuous plant x' = A x + B u; u is captured by the right-hand side (ZOH).
  Eigen::Matrix<double, 1, 1> u = Eigen::Matrix<double, 1, 1>::Zero();
  auto rhs = [&](const Eigen::Vector2d& x, Eigen::Vector2d& xdot) {
    xdot = plant.A * x + plant.B * u;
  };
  dmpc::OdeIntegrator<double, 2> rk4(2, dmpc::Integration::rk4);

  example::Csv samples(out, "example3_wang_continuous_first", 1, 1, 2);
  example::Csv curve(out, "example3_wang_continuous_fine", 1, 1, 2);
  Eigen::Vector2d x = Eigen::Vector2d::Zero(), x_discrete = x;
  double max_gap = 0, y_max = -1e300;
  for (int k = 0; k <= steps; ++k) {
    example::expect(mpc.step(x, Eigen::Matrix<double, 1, 1>::Ones()) == dmpc::QpStatus::optimal,
                    "example3: QP not solved");
    u = mpc.input();
    samples.row(k, k * h, u, plant.C * x, x);
    max_gap = std::max(max_gap, (x - x_discrete).cwiseAbs().maxCoeff());
    x_discrete = model.next_state(x, u);  // what the discrete model predicts for the next sample
    if (k == steps) break;
    for (int j = 0; j < fine; ++j) {
      curve.row(k, k * h + j * h / fine, u, plant.C * x, x);
      y_max = std::max(y_max, (plant.C * x)(0));
      rk4.step(rhs, x, h / fine);
    }
  }
  curve.row(steps, steps * h, u, plant.C * x, x);
  std::cout << "continuous plant under ZOH: y(10 s) = " << (plant.C * x)(0)
            << ", peak y between samples = " << y_max
            << "\nlargest gap between the RK4 state at a sample and the discrete model's "
               "one-step prediction: "
            << max_gap << " (the ZOH model is exact up to the integrator's error)\n";
  example::expect(max_gap < 1e-8, "example3: RK4 and the ZOH discretisation disagree");
  return 0;
}
