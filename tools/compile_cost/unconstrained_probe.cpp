// Compile-cost probe (issue 11): the README's original 15-line UnconstrainedMpc snippet, as a user
// would paste it (includes the umbrella header). Measured by tools/compile_cost/measure.sh.
#include <dmpc/dmpc.hpp>
#include <iostream>

int main() {
  Eigen::Matrix2d A;  // Wang's plant, eq. (24)
  A << -0.1, -3.0, 1.0, 0.0;
  const Eigen::Vector2d B(1.0, 0.0);
  const Eigen::RowVector2d C(0.0, 10.0);
  const auto model = dmpc::c2d(A, B, C, 0.1);  // zero-order hold, h = 0.1 s
  dmpc::UnconstrainedMpc<double, 2, 1, 1> mpc(model, /*Np=*/10, /*Nu=*/3,
                                              Eigen::Matrix<double, 1, 1>::Identity(),
                                              Eigen::Matrix<double, 1, 1>::Constant(0.01));
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  for (int k = 0; k < 50; ++k)
    x = model.next_state(x, mpc.control(x, Eigen::Matrix<double, 1, 1>::Ones()));
  std::cout << "y(5 s) = " << model.output(x) << ", rho = " << mpc.stability().spectral_radius
            << "\n";
}
