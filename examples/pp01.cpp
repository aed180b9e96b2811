// PP1 / SPP1: the scalar MPC problem x[k+1] = x[k] + u[k], x[0] = 10, Np = 2,
// J = ½ Σ (x(k+i|k)² + u[k+i−1]²). The seed solves the first-order conditions by hand and gets
// u[0] = −6, u[1] = −2; here the same numbers come from eq. (11).
//
// Usage: pp01 [--out DIR]   writes DIR/pp01.csv (the closed loop for k = 0..10)
#include <dmpc/dmpc.hpp>

#include "example_support.hpp"

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp01",
      "PP1 / SPP1 of the reference text (practice problem 1 and its MATLAB solution): the scalar "
      "plant x[k+1] = x[k] + u[k], x[0] = 10, Np = 2, J = 1/2 sum(x(k+i|k)^2 + u[k+i-1]^2), solved "
      "by eq. (11): prints the open-loop plan U = (u[0], u[1]) = (-6, -2) at k = 0, K_r and K_x.",
      {{"", "the closed loop u[k] = -K_x x[k] for k = 0..10, columns k,t,u1,y1,x1"}});
  const std::string out = cli.out_dir();
  cli.finish();

  using Scalar1 = Eigen::Matrix<double, 1, 1>;
  const Scalar1 one = Scalar1::Ones();
  const dmpc::DiscreteModel<double, 1, 1, 1> model(one, one, one);  // Φ = Γ = C = 1
  dmpc::UnconstrainedMpc<double, 1, 1, 1> mpc(model, /*Np=*/2, /*Q=*/one, /*R=*/one);

  Scalar1 x = Scalar1::Constant(10.0);
  const Scalar1 r = Scalar1::Zero();  // regulate to 0: the cost has no reference term
  Eigen::Vector2d U;
  mpc.optimal_sequence(x, r, U);  // eq. (11)
  std::cout << "PP1 at k = 0, x[0] = 10:\n  u[0] = " << U(0) << "\n  u[1] = " << U(1) << "\n";
  example::expect(std::abs(U(0) + 6) < 1e-12 && std::abs(U(1) + 2) < 1e-12,
                  "PP1: U* must be (-6, -2) as SPP1 derives");
  example::print("K_r", mpc.K_r());
  example::print("K_x", mpc.K_x());

  example::Csv csv(out, "pp01", 1, 1, 1);
  for (int k = 0; k <= 10; ++k) {
    const Scalar1 u = mpc.control(x, r);  // eq. (12)
    csv.row(k, k, u, model.output(x), x);
    x = model.next_state(x, u);
  }
  return 0;
}
