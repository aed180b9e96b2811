// Compile-cost probe (issue 11): one translation unit that builds one fixed-size
// Controller<double, 2, 1, 1> with input limits and calls step once — what a typical user TU costs.
// Measured by tools/compile_cost/measure.sh (CPU seconds and peak compiler memory at -O2).
#include <dmpc/controller.hpp>

#include <cstdio>

int main() {
  Eigen::Matrix2d Phi;
  Phi << 1.0, 0.1, 0.0, 1.0;
  const Eigen::Vector2d Gamma(0.005, 0.1);
  const Eigen::RowVector2d C(1.0, 0.0);
  const dmpc::DiscreteModel<double, 2, 1, 1> model(Phi, Gamma, C, 0.1);
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, 10, 10);
  cb.input_limits(-1.0, 1.0);
  dmpc::Controller<double, 2, 1, 1> mpc(cb, Eigen::Matrix<double, 1, 1>::Identity(),
                                        Eigen::Matrix<double, 1, 1>::Constant(0.1));
  const dmpc::QpStatus s = mpc.step(Eigen::Vector2d(1.0, 0.0), Eigen::Matrix<double, 1, 1>::Zero());
  std::printf("%s u = %g\n", dmpc::to_string(s), mpc.input()(0));
  return s == dmpc::QpStatus::optimal ? 0 : 1;
}
