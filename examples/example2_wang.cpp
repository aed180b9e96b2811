// Example 2: MPC of Wang's plant (24) discretised with h = 0.1 (MATLAB's c2dm), Np = 3,
// Q = I_3, R = 0.01 I_3, tracking the unit step from zero initial conditions for 100 steps.
//
// Cases: unconstrained (eq. (12)).
// Usage: example2_wang [--out DIR]   writes DIR/example2_wang_<case>.csv
#include <dmpc/dmpc.hpp>

#include "example_support.hpp"
#include "wang_plant.hpp"

int main(int argc, char** argv) {
  example::Cli cli(argc, argv);
  const std::string out = cli.value("--out", ".");
  cli.finish();

  const example::WangPlant plant;
  const double h = 0.1;
  const auto model = dmpc::c2d(plant.A, plant.B, plant.C, h);
  example::print("Phi", model.Phi());
  example::print("Gamma", model.Gamma());

  const int Np = 3;
  dmpc::UnconstrainedMpc<double, 2, 1, 1> mpc(model, Np, Eigen::Matrix3d::Identity(),
                                              0.01 * Eigen::Matrix3d::Identity());
  example::print("W", mpc.W());
  example::print("Z", mpc.Z());
  example::print("K_r", mpc.K_r());
  example::print("K_x", mpc.K_x());
  std::cout << "unconstrained closed-loop spectral radius: " << mpc.stability().spectral_radius
            << "\n";

  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Ones();
  example::Csv csv(out, "example2_wang_unconstrained", 1, 1, 2);
  double umin = 1e300, umax = -1e300;
  for (int k = 0; k <= 100; ++k) {
    const Eigen::Matrix<double, 1, 1> u = mpc.control(x, r);
    umin = std::min(umin, u(0));
    umax = std::max(umax, u(0));
    csv.row(k, k * h, u, model.output(x), x);
    x = model.next_state(x, u);
  }
  std::cout << "unconstrained: u in [" << umin << ", " << umax << "], y(10 s) = " << model.output(x)
            << "\n";
  return 0;
}
