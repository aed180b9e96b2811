// Consumer check: PP1 through the installed (or add_subdirectory'd) dmpc.
#include <dmpc/dmpc.hpp>

#include <cmath>
#include <iostream>

int main() {
  const Eigen::Matrix<double, 1, 1> one = Eigen::Matrix<double, 1, 1>::Ones();
  dmpc::UnconstrainedMpc<double, 1, 1, 1> mpc(dmpc::DiscreteModel<double, 1, 1, 1>(one, one, one),
                                              2, one, one);
  Eigen::VectorXd U(2);
  mpc.optimal_sequence(Eigen::Matrix<double, 1, 1>::Constant(10),
                       Eigen::Matrix<double, 1, 1>::Zero(), U);
  std::cout << "consumer: U* = " << U.transpose() << "\n";
  return (std::abs(U(0) + 6) < 1e-12 && std::abs(U(1) + 2) < 1e-12) ? 0 : 1;
}
