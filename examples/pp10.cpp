// PP10 / SPP10: the control-horizon law u[k] = K_r r_p − K_x x[k] of eq. (36) with Nu < Np,
// the input held at u[k+Nu−1] after Nu steps. Plant: Example 2's plant (24) discretised with
// h = 0.1; Np = 10, Nu = 3, Q = I, R = 0.01 I, unit step, 100 steps.
//
// Usage: pp10 [--out DIR]   writes DIR/pp10.csv
#include <dmpc/dmpc.hpp>

#include "example_support.hpp"
#include "wang_plant.hpp"

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp10",
      "PP10 / SPP10 (practice problem 10 and its MATLAB solution): the control-horizon law (36) "
      "with Np = 10, Nu = 3 on Example 2's plant (24), h = 0.1, Q = I, R = 0.01 I, unit step.",
      {{"", "100 closed-loop steps, columns k,t,u1,y1,x1,x2"}});
  const std::string out = cli.out_dir();
  cli.finish();

  const example::WangPlant plant;
  const double h = 0.1;
  const auto model = dmpc::c2d(plant.A, plant.B, plant.C, h);
  const Eigen::Matrix<double, 1, 1> Q = Eigen::Matrix<double, 1, 1>::Identity();
  const Eigen::Matrix<double, 1, 1> R = Eigen::Matrix<double, 1, 1>::Constant(0.01);
  dmpc::UnconstrainedMpc<double, 2, 1, 1> mpc(model, /*Np=*/10, /*Nu=*/3, Q, R);

  example::print("K_r", mpc.K_r());
  example::print("K_x", mpc.K_x());
  const auto st = mpc.stability();
  std::cout << "closed-loop eigenvalues: " << st.eigenvalues.transpose()
            << "\nclosed-loop spectral radius: " << st.spectral_radius << "\n";

  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Ones();
  example::Csv csv(out, "pp10", 1, 1, 2);
  for (int k = 0; k <= 100; ++k) {
    const Eigen::Matrix<double, 1, 1> u = mpc.control(x, r);
    csv.row(k, k * h, u, model.output(x), x);
    x = model.next_state(x, u);
  }
  std::cout << "y after 10 s: " << model.output(x) << "\n";
  return 0;
}
