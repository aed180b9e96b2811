// PP2 / SPP2: Φ = [1 −1; 1 1], Γ = [1; 0.5], C = I, x[0] = [10; 10], Np = 3,
// Q = I_3 ⊗ diag(1, 2), R = 0.1 I, target 0; the states for k = 0..6 (the seed's Figure 7).
//
// Usage: pp02 [--out DIR]   writes DIR/pp02.csv
#include <dmpc/dmpc.hpp>

#include "example_support.hpp"

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp02",
      "PP2 / SPP2 (practice problem 2 and its MATLAB solution): Phi = [1 -1; 1 1], Gamma = [1; "
      "0.5], C = I, x[0] = [10; 10], Np = 3, Q = I_3 (x) diag(1, 2), R = 0.1 I, target 0: prints "
      "W, Z, K_r, K_x and the closed-loop eigenvalues.",
      {{"",
        "the closed-loop states for k = 0..6 (the text's Figure 7), columns k,t,u1,y1,y2,x1,x2"}});
  const std::string out = cli.out_dir();
  cli.finish();

  Eigen::Matrix2d Phi;
  Phi << 1, -1, 1, 1;
  const Eigen::Vector2d Gamma(1, 0.5);
  const dmpc::DiscreteModel<double, 2, 1, 2> model(Phi, Gamma, Eigen::Matrix2d::Identity());
  const Eigen::Matrix2d Q0 = Eigen::Vector2d(1, 2).asDiagonal();
  const Eigen::Matrix<double, 1, 1> R0 = Eigen::Matrix<double, 1, 1>::Constant(0.1);
  dmpc::UnconstrainedMpc<double, 2, 1, 2> mpc(model, /*Np=*/3, Q0, R0);

  example::print("W", mpc.W());
  example::print("Z", mpc.Z());
  example::print("K_r", mpc.K_r());
  example::print("K_x", mpc.K_x());
  const auto st = mpc.stability();
  std::cout << "closed-loop eigenvalues: " << st.eigenvalues.transpose()
            << "\nspectral radius: " << st.spectral_radius << "\n";

  Eigen::Vector2d x(10, 10);
  const Eigen::Vector2d target = Eigen::Vector2d::Zero();
  example::Csv csv(out, "pp02", 1, 2, 2);
  Eigen::VectorXd U(3);
  for (int k = 0; k <= 6; ++k) {
    mpc.optimal_sequence(x, target, U);
    const Eigen::Matrix<double, 1, 1> u = U.head<1>();
    std::cout << "k = " << k << ": x = " << x.transpose() << ", u = " << u(0)
              << ", Y = " << mpc.prediction().predict(x, U).transpose() << "\n";
    csv.row(k, k, u, model.output(x), x);
    x = model.next_state(x, u);
  }
  return 0;
}
