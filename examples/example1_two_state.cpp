// Example 1: the 2-state plant x[k+1] = [1 −1; 1 −1] x[k] + [2; 1] u[k], y = [1 0] x, Np = 2,
// Q = R = I_2, tracking the unit step, with −3 ≤ u[k] ≤ 5 and −2 ≤ Δu[k] ≤ 1.
//
// Cases (20 closed-loop steps each, x[0] = 0, u[−1] = 0):
//   first     limits on the first components of U and ΔU, as the seed (eqs. (22) and §2.1)
//   all       limits on every component (eqs. (16) and (21))
//   first_r10 as `first` with the reference r = 10, so that the limits become active
//   all_r10   as `all` with r = 10
// Usage: example1_two_state [--out DIR]   writes DIR/example1_two_state_<case>.csv
//        (columns k,t,u1,y1,x1,x2,active: the number of active constraint rows at step k)
#include <dmpc/dmpc.hpp>

#include "example_support.hpp"

namespace {

dmpc::DiscreteModel<double, 2, 1, 1> plant() {
  Eigen::Matrix2d Phi;
  Phi << 1, -1, 1, -1;
  return {Phi, Eigen::Vector2d(2, 1), Eigen::RowVector2d(1, 0)};
}

void run(const std::string& out, const std::string& name, dmpc::Horizon steps, double r) {
  const auto model = plant();
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, /*Np=*/2, /*Nu=*/2);
  cb.input_limits(-3.0, 5.0, steps).input_rate_limits(-2.0, 1.0, steps);
  dmpc::Controller<double, 2, 1, 1> mpc(cb, Eigen::Matrix2d::Identity(),
                                        Eigen::Matrix2d::Identity());
  example::Csv csv(out, "example1_two_state_" + name, 1, 1, 2, {"active"});
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  const Eigen::Matrix<double, 1, 1> ref = Eigen::Matrix<double, 1, 1>::Constant(r);
  std::cout << "case " << name << " (r = " << r << "): active constraints per step:";
  int total = 0;
  for (int k = 0; k < 20; ++k) {
    const auto status = mpc.step(x, ref);
    example::expect(status == dmpc::QpStatus::optimal,
                    "example1: step " + std::to_string(k) + " " + dmpc::to_string(status));
    const double u = mpc.input()(0), du = mpc.increment()(0);
    example::expect(u >= -3 - 1e-12 && u <= 5 + 1e-12 && du >= -2 - 1e-12 && du <= 1 + 1e-12,
                    "example1: applied input or its change outside the limits");
    std::cout << " " << mpc.num_active();
    total += int(mpc.num_active());
    csv.row(k, k, mpc.input(), model.output(x), x, {double(mpc.num_active())});
    x = model.next_state(x, mpc.input());
  }
  std::cout << "  (total " << total << ")\n";
}

}  // namespace

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "example1_two_state",
      "Example 1 of the reference text: x[k+1] = [1 -1; 1 -1] x + [2; 1] u, y = [1 0] x, Np = 2, Q "
      "= R = I_2, -3 <= u <= 5, -2 <= du <= 1; prints W, Z and the stacked A, b, then 20 "
      "closed-loop steps per case. Columns k,t,u1,y1,x1,x2,active (active constraint rows).",
      {{"first", "limits on the first components of U and dU (eq. (22)), unit step"},
       {"all", "limits on every component (eqs. (16), (21)), unit step"},
       {"first_r10", "as first, reference r = 10 (the limits become active)"},
       {"all_r10", "as all, reference r = 10"}});
  const std::string out = cli.out_dir();
  cli.finish();

  const auto model = plant();
  const auto pr = dmpc::predict_outputs(model, 2);
  example::print("W", pr.W);
  example::print("Z", pr.Z);
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, 2, 2);
  cb.input_limits(-3.0, 5.0, dmpc::Horizon::first)
      .input_rate_limits(-2.0, 1.0, dmpc::Horizon::first);
  const auto stacked = cb.build();
  Eigen::Vector4d b;
  stacked.rhs(Eigen::Vector2d::Zero(), Eigen::Matrix<double, 1, 1>::Zero(), b);
  example::print("A (seed: [-1 0; 1 0; -1 0; 1 0])", stacked.A);
  example::print("b at k = 0, u[k-1] = 0 (seed: [3; 5; 2 - u[k-1]; 1 + u[k-1]])", b);
  std::cout << "b depends on u[k-1] through B_u = " << stacked.B_u.transpose() << "\n";
  example::expect(
      stacked.A == (Eigen::Matrix<double, 4, 2>() << -1, 0, 1, 0, -1, 0, 1, 0).finished() &&
          b == Eigen::Vector4d(3, 5, 2, 1),
      "example1: A, b must be the seed's");

  run(out, "first", dmpc::Horizon::first, 1.0);
  run(out, "all", dmpc::Horizon::all, 1.0);
  run(out, "first_r10", dmpc::Horizon::first, 10.0);
  run(out, "all_r10", dmpc::Horizon::all, 10.0);
  return 0;
}
