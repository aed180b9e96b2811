// Example 2: MPC of Wang's plant (24) discretised with h = 0.1 (MATLAB's c2dm), Np = 3,
// Q = I_3, R = 0.01 I_3, tracking the unit step from zero initial conditions for 100 steps,
// with −0.3 ≤ u ≤ 0.5.
//
// Cases:
//   unconstrained     eq. (12)
//   first             limits on the first component of U (the seed's eq. (22) form), exact QP
//   all               limits on every component (eq. (16)), exact QP
//   lagrangian_first  `first` with the seed's first-order Lagrangian iteration, α = β = 0.005
//   lagrangian_all    `all` with the seed's iteration
// The seed's iteration starts from U = 0, μ = 0 at every step (its Example 2 states no warm
// start); `--warm` warm-starts it from the previous step, `--iters N` sets its budget (200).
// Its CSVs add `uerr` = |U − U_exact|∞ at that step and `viol` = max(AU − b)+.
// Usage: example2_wang [--out DIR] [--iters N] [--warm]   writes DIR/example2_wang_<case>.csv
#include <dmpc/dmpc.hpp>

#include "example_support.hpp"
#include "wang_plant.hpp"

namespace {

using Model = dmpc::DiscreteModel<double, 2, 1, 1>;
using Vec1 = Eigen::Matrix<double, 1, 1>;
const Eigen::Matrix3d Q = Eigen::Matrix3d::Identity();
const Eigen::Matrix3d R = 0.01 * Eigen::Matrix3d::Identity();
const int Np = 3, steps = 100;
const double h = 0.1;

dmpc::ConstraintBuilder<double, 2, 1, 1> limits(const Model& model, dmpc::Horizon horizon) {
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, Np, Np);
  cb.input_limits(-0.3, 0.5, horizon);
  return cb;
}

void unconstrained(const Model& model, const std::string& out) {
  dmpc::UnconstrainedMpc<double, 2, 1, 1> mpc(model, Np, Q, R);
  example::print("K_r", mpc.K_r());
  example::print("K_x", mpc.K_x());
  std::cout << "unconstrained closed-loop spectral radius: " << mpc.stability().spectral_radius
            << "\n";
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  example::Csv csv(out, "example2_wang_unconstrained", 1, 1, 2);
  double umin = 1e300, umax = -1e300;
  for (int k = 0; k <= steps; ++k) {
    const Vec1 u = mpc.control(x, Vec1::Ones());
    umin = std::min(umin, u(0));
    umax = std::max(umax, u(0));
    csv.row(k, k * h, u, model.output(x), x);
    x = model.next_state(x, u);
  }
  std::cout << "case unconstrained: u in [" << umin << ", " << umax << "] (violates the limits)\n";
}

void exact(const Model& model, const std::string& out, const std::string& name,
           dmpc::Horizon horizon) {
  dmpc::Controller<double, 2, 1, 1> mpc(limits(model, horizon), Q, R);
  example::print("A (" + name + ")", mpc.constraints().A);
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  example::Csv csv(out, "example2_wang_" + name, 1, 1, 2);
  int saturated = 0;
  for (int k = 0; k <= steps; ++k) {
    example::expect(mpc.step(x, Vec1::Ones()) == dmpc::QpStatus::optimal,
                    "example2: QP not solved");
    const double u = mpc.input()(0);
    example::expect(u >= -0.3 && u <= 0.5, "example2: exact solver violated -0.3 <= u <= 0.5");
    saturated += (u == 0.5 || u == -0.3);
    csv.row(k, k * h, mpc.input(), model.output(x), x);
    x = model.next_state(x, mpc.input());
  }
  std::cout << "case " << name << ": " << saturated << " of " << steps + 1
            << " steps on a limit, y(10 s) = " << model.output(x) << "\n";
}

void lagrangian(const Model& model, const std::string& out, const std::string& name,
                dmpc::Horizon horizon, int iters, bool warm) {
  using Lagrangian = dmpc::LagrangianSolver<double>;
  Lagrangian::Settings s;
  s.alpha = s.beta = 0.005;
  s.max_iterations = iters;
  s.warm_start = warm;
  dmpc::Controller<double, 2, 1, 1, Lagrangian> mpc(limits(model, horizon), Q, R, s);
  dmpc::Controller<double, 2, 1, 1> reference(limits(model, horizon), Q, R);  // exact, same x
  Eigen::Vector2d x = Eigen::Vector2d::Zero();
  example::Csv csv(out, "example2_wang_" + name, 1, 1, 2, {"uerr", "viol"});
  double max_err = 0, max_viol = 0, max_u_viol = 0;
  for (int k = 0; k <= steps; ++k) {
    mpc.step(x, Vec1::Ones());
    reference.step(x, Vec1::Ones());
    const double uerr = (mpc.sequence() - reference.sequence()).cwiseAbs().maxCoeff();
    const Eigen::VectorXd g = mpc.constraints().A * mpc.sequence() - mpc.b();
    const double viol = std::max(0.0, g.maxCoeff());
    const double u = mpc.input()(0);
    max_err = std::max(max_err, uerr);
    max_viol = std::max(max_viol, viol);
    max_u_viol = std::max({max_u_viol, u - 0.5, -0.3 - u});
    csv.row(k, k * h, mpc.input(), model.output(x), x, {uerr, viol});
    x = model.next_state(x, mpc.input());
  }
  std::cout << "case " << name << " (" << iters << " iterations, " << (warm ? "warm" : "cold")
            << " start, alpha = beta = 0.005): max |U - U_exact| = " << max_err
            << ", max constraint violation = " << max_viol
            << ", max violation of -0.3 <= u <= 0.5 by the applied u = " << max_u_viol
            << ", y(10 s) = " << model.output(x) << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "example2_wang",
      "Example 2 of the reference text: Wang's plant (24), h = 0.1, Np = 3, Q = I_3, R = 0.01 I_3, "
      "unit step for 100 steps, -0.3 <= u <= 0.5. Columns k,t,u1,y1,x1,x2; the lagrangian_* cases "
      "add uerr (|U - U_exact|inf) and viol (max(AU - b)+).",
      {{"unconstrained", "eq. (12)"},
       {"first", "limits on the first component of U, exact QP solver"},
       {"all", "limits on every component of U, exact QP solver"},
       {"lagrangian_first", "first with the text's first-order Lagrangian iteration"},
       {"lagrangian_all", "all with the text's first-order Lagrangian iteration"}});
  const std::string out = cli.out_dir();
  const int iters = cli.integer(
      "--iters", 200, "N", "iterations per step of the text's first-order Lagrangian iteration", 0);
  const bool warm = cli.flag("--warm", "warm-start that iteration from the previous step");
  cli.finish();

  const example::WangPlant plant;
  const auto model = dmpc::c2d(plant.A, plant.B, plant.C, h);
  example::print("Phi", model.Phi());
  example::print("Gamma", model.Gamma());
  const auto pr = dmpc::predict_outputs(model, Np);
  example::print("W", pr.W);
  example::print("Z", pr.Z);

  unconstrained(model, out);
  exact(model, out, "first", dmpc::Horizon::first);
  exact(model, out, "all", dmpc::Horizon::all);
  lagrangian(model, out, "lagrangian_first", dmpc::Horizon::first, iters, warm);
  lagrangian(model, out, "lagrangian_all", dmpc::Horizon::all, iters, warm);
  return 0;
}
