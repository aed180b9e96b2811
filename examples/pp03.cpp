// PP3 / SPP3: x[k+1] = [0 0 1; 0 1 0; −1 −2 −3] x + [1; 0; 1] u, y = [0 1 0; 0 0 1] x, track
// [1; 0.1], Np = 3, |u[k] + u[k+1] + u[k+2]| ≤ 10 and the state limit x1 ≤ 5 (auxiliary output
// z = c_z x, c_z = [1 0 0], eq. (29)). Q = I_6 and R = I_3 (the seed writes "Q = R = I_3"; Q
// weighs six stacked outputs, see docs/errata.md).
//
// Prints W, Z, W_z, Z_z and the stacked constraints, notes where the seed's printed matrices
// differ, solves the QP at x = 0 and x = [1; 2; 3], and runs 20 closed-loop steps from [1; 2; 3].
// Usage: pp03 [--out DIR]   writes DIR/pp03.csv
#include <dmpc/dmpc.hpp>

#include "example_support.hpp"

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "pp03",
      "PP3 / SPP3 (practice problem 3 and its MATLAB solution): constraint stacking with the state "
      "limit x1 <= 5 through an auxiliary output (eq. (29)): prints W, Z, W_z, Z_z and the stacked "
      "A U <= b0 + B_x x, solves the QP at x = 0 and x = [1; 2; 3] (hard: infeasible; soft).",
      {{"",
        "20 closed-loop steps from x = [1; 2; 3] with the soft state limit, columns "
        "k,t,u1,y1,y2,x1,x2,x3,active,slack"}});
  const std::string out = cli.out_dir();
  cli.finish();

  Eigen::Matrix3d Phi;
  Phi << 0, 0, 1, 0, 1, 0, -1, -2, -3;
  const Eigen::Vector3d Gamma(1, 0, 1);
  Eigen::Matrix<double, 2, 3> c;
  c << 0, 1, 0, 0, 0, 1;
  const Eigen::RowVector3d c_z(1, 0, 0);
  const dmpc::DiscreteModel<double, 3, 1, 2> model(Phi, Gamma, c);
  const int Np = 3;

  const auto pr = dmpc::predict_outputs(model, Np);
  const auto az = dmpc::predict_auxiliary(model, c_z, Np, Np);
  example::print("W", pr.W);
  example::print("Z", pr.Z);
  example::print("W_z", az.W);
  example::print("Z_z", az.Z);
  std::cout
      << "Seed differences (docs/errata.md):\n"
         "  the seed prints W = [c; c Phi; c Phi^2] and W_z = [c_z; c_z Phi; c_z Phi^2]: one\n"
         "  power of Phi short (y(k+1|k) = c Phi x[k] + c Gamma u[k], eq. (9));\n"
         "  its Z and the numbers of Z_z are right (the (3,3) block of Z_z is c_z Gamma);\n"
         "  the last row of its stacked constraint matrix, [-1 -2 -3], is a row of its W_z,\n"
         "  not of Z_z: the correct row is [-4 1 1].\n";

  dmpc::ConstraintBuilder<double, 3, 1, 2> cb(model, Np, Np);
  cb.linear(Eigen::RowVector3d::Ones(), -10.0, 10.0)
      .auxiliary_limits(c_z, -std::numeric_limits<double>::infinity(), 5.0);
  const Eigen::Vector2d target(1, 0.1);
  dmpc::Controller<double, 3, 1, 2> mpc(cb, Eigen::Matrix2d::Identity(),
                                        Eigen::Matrix<double, 1, 1>::Identity());
  const auto& s = mpc.constraints();
  example::print("A (stacked: -(1 1 1), (1 1 1), Z_z)", s.A);
  example::print("b0", s.b0);
  example::print("B_x (b = b0 + B_x x; B_x = [0; 0; -W_z])", s.B_x);

  // The same problem with the state limit soft (ℓ1 weight 1e4, quadratic 1): identical to the
  // hard problem where that is feasible, and solvable where it is not.
  dmpc::ConstraintBuilder<double, 3, 1, 2> soft_cb(model, Np, Np);
  soft_cb.linear(Eigen::RowVector3d::Ones(), -10.0, 10.0)
      .soft_auxiliary_limits(c_z, -std::numeric_limits<double>::infinity(), 5.0,
                             dmpc::Soft<double>{1e4, 1.0});
  for (const Eigen::Vector3d& x0 : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 2, 3)}) {
    dmpc::Controller<double, 3, 1, 2> hard(cb, Eigen::Matrix2d::Identity(),
                                           Eigen::Matrix<double, 1, 1>::Identity());
    dmpc::Controller<double, 3, 1, 2> soft(soft_cb, Eigen::Matrix2d::Identity(),
                                           Eigen::Matrix<double, 1, 1>::Identity());
    const auto st = hard.step(x0, target);
    std::cout << "x = [" << x0.transpose() << "], hard x1 <= 5: " << dmpc::to_string(st);
    if (st == dmpc::QpStatus::optimal) {
      const Eigen::Vector3d z = az.W * x0 + az.Z * hard.sequence();
      std::cout << ", U* = [" << hard.sequence().transpose()
                << "], sum U = " << hard.sequence().sum() << ", predicted x1 = [" << z.transpose()
                << "]";
      example::expect(std::abs(hard.sequence().sum()) <= 10 + 1e-9 && z.maxCoeff() <= 5 + 1e-9,
                      "pp03: solution must meet the constraints");
    }
    std::cout << "\n";
    const auto ss = soft.step(x0, target);
    const Eigen::Vector3d zs = az.W * x0 + az.Z * soft.sequence();
    std::cout << "    soft x1 <= 5: " << dmpc::to_string(ss) << ", U* = ["
              << soft.sequence().transpose() << "], predicted x1 = [" << zs.transpose()
              << "], slack = " << soft.slacks()(0) << "\n";
    example::expect(ss == dmpc::QpStatus::optimal, "pp03: the soft problem must be solvable");
    if (st == dmpc::QpStatus::optimal)
      example::expect((soft.sequence() - hard.sequence()).cwiseAbs().maxCoeff() < 1e-8,
                      "pp03: soft and hard solutions must agree where the hard one is feasible");
  }
  std::cout
      << "At x = [1; 2; 3] the hard problem is infeasible: the free response gives\n"
         "x1(k+1..k+3|k) = [3, -14, 35] + Z_z U, so the third row needs -4u0 + u1 + u2 <= -30,\n"
         "the first u0 <= 2, hence u1 + u2 <= -22, while u0 + u1 + u2 >= -10 forces\n"
         "u1 + u2 >= -12.\n";

  // Closed loop from x = [1; 2; 3] with the soft state limit.
  dmpc::Controller<double, 3, 1, 2> loop(soft_cb, Eigen::Matrix2d::Identity(),
                                         Eigen::Matrix<double, 1, 1>::Identity());
  example::Csv csv(out, "pp03", 1, 2, 3, {"active", "slack"});
  Eigen::Vector3d x(1, 2, 3);
  double worst = -1e300;
  for (int k = 0; k <= 20; ++k) {
    const auto st = loop.step(x, target);
    example::expect(st == dmpc::QpStatus::optimal, "pp03: closed-loop QP not solved");
    csv.row(k, k, loop.input(), model.output(x), x, {double(loop.num_active()), loop.slacks()(0)});
    x = model.next_state(x, loop.input());
    worst = std::max(worst, x(0));
  }
  std::cout << "closed loop from [1; 2; 3] (soft x1 <= 5): max x1 = " << worst << ", y(21) = ["
            << model.output(x).transpose()
            << "] (y1 = x2 cannot be steered: Gamma(2) = 0 and x2 is constant)\n";
  return 0;
}
