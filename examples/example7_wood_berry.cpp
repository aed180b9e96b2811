// Example 7 (beyond the reference text): the Wood–Berry distillation column (Wood & Berry,
// 1973), the classic 2 x 2 process-control benchmark, from its transfer functions with dead time.
//
//   y1 (top composition)    = 12.8 e^{−s}/(16.7 s + 1) u1 − 18.9 e^{−3s}/(21 s + 1) u2
//   y2 (bottom composition) =  6.6 e^{−7s}/(10.9 s + 1) u1 − 19.4 e^{−3s}/(14.4 s + 1) u2
//
// time in minutes, u1 reflux and u2 steam flow, all in deviation variables; Ts = 1 min. The
// controller's model is built by dmpc from these transfer functions (c2d with the dead times
// absorbed into shared shift registers: 4 lag states + 7 + 3 shift states = 14 states). The plant
// it controls is the same column with every gain 10 % higher (14.08, −20.79, 7.26, −21.34), time
// constants and dead times unchanged, sampled exactly, starting at rest, no measurement noise.
//
// Controller: TrackingMpc, Np = 30, Nu = 5, output weights 1, input weights 0, rate weights
// 0.1, |u_j| ≤ 0.15 hard, the library's default estimator and disturbance model (a steady-state
// Kalman filter on the model with an integrating disturbance on each output; no process noise
// on the shift registers, which are exact).
//
// Cases:
//   setpoint     r = (1, 0) for all k
//   disturbance  r = (1, 0) and, from k = 60 on, +0.05 added to both plant inputs (unmeasured)
// Each writes example7_wood_berry_<case>.csv, k = 0..199, columns k,t,u1,u2,y1,y2,x1..x14 (x:
// the plant's state); row k holds y[k], measured at t = k min, and u[k], computed from it and
// applied on [k, k + 1) min. Prints y at t = 150 min and the largest input-limit violation.
// Usage: example7_wood_berry [--out DIR]
#include <cstdio>

#include <dmpc/closed_loop.hpp>
#include <dmpc/closed_loop_csv.hpp>
#include <dmpc/tracking_mpc.hpp>
#include <dmpc/transfer_function.hpp>

#include "example_support.hpp"

namespace {

using TF = dmpc::TransferFunction<double>;
const double Ts = 1.0, u_max = 0.15, d_step = 0.05;
const int steps = 200, k_dist = 60, k_check = 150;

// The column with every steady-state gain multiplied by `gain` (1: Wood and Berry's model).
dmpc::TransferMatrix<double> wood_berry(double gain) {
  return {{TF({12.8 * gain}, {16.7, 1}, 1), TF({-18.9 * gain}, {21.0, 1}, 3)},
          {TF({6.6 * gain}, {10.9, 1}, 7), TF({-19.4 * gain}, {14.4, 1}, 3)}};
}

struct Result {
  Eigen::Vector2d y150;
  double worst_after = 0;  // max over k ≥ 150 of max_i |y_i − r_i|
  double violation = 0;    // largest |u_j| − 0.15 (0 if none)
  int infeasible = 0;
};

Result run(const std::string& name, bool disturbed, const std::string& out) {
  const auto model = dmpc::c2d(wood_berry(1.0), Ts);
  dmpc::TrackingDesign<double> d(model, /*Np=*/30, /*Nu=*/5);
  d.weights(Eigen::Vector2d(1, 1), Eigen::Vector2d(0, 0), Eigen::Vector2d(0.1, 0.1));
  d.input_limits(-u_max, u_max);
  dmpc::TrackingMpc<double> mpc(d);

  const auto column = dmpc::c2d(wood_berry(1.1), Ts);  // the plant, sampled exactly
  dmpc::LinearPlant<double> plant(column, Eigen::VectorXd::Zero(column.states()));
  dmpc::Scenario<double> sc;
  sc.reference(Eigen::Vector2d(1, 0));
  if (disturbed)
    sc.input_disturbance(
        [](Eigen::Index k) { return Eigen::Vector2d::Constant(k >= k_dist ? d_step : 0.0); });
  const auto log = dmpc::simulate_loop(mpc, plant, steps, sc);
  dmpc::write_csv(log, out + "/example7_wood_berry_" + name + ".csv");
  std::printf("wrote %s/example7_wood_berry_%s.csv\n", out.c_str(), name.c_str());

  Result res;
  res.y150 = log.Y.col(k_check);
  res.worst_after = log.max_abs_error_after(k_check);
  res.violation = std::max(log.U.cwiseAbs().maxCoeff() - u_max, 0.0);
  res.infeasible = int(log.count(dmpc::QpStatus::infeasible));
  std::printf(
      "%s: y(150 min) = (%.6f, %.6f), max |y - r| over k >= 150 = %.3e, largest input-limit "
      "violation = %.3e, infeasible steps = %d\n",
      name.c_str(), res.y150(0), res.y150(1), res.worst_after, res.violation, res.infeasible);
  return res;
}

}  // namespace

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "example7_wood_berry",
      "Offset-free TrackingMpc of the Wood-Berry distillation column from its transfer functions "
      "with dead time (c2d absorbs the delays: 14 states), Ts = 1 min, Np = 30, Nu = 5, |u| <= "
      "0.15, against the column with 10 % higher gains. Columns k,t,u1,u2,y1,y2,x1..x14 (x: the "
      "plant's state).",
      {{"setpoint", "r = (1, 0) from rest, 200 min"},
       {"disturbance", "r = (1, 0), +0.05 on both plant inputs from k = 60 on, 200 min"}});
  const std::string out = cli.out_dir();
  cli.finish();

  const auto model = dmpc::c2d(wood_berry(1.0), Ts);
  std::printf("Wood-Berry column: c2d with dead times absorbed, h = %g min: %ld states\n", Ts,
              long(model.states()));
  example::print("dcgain(G)", dmpc::dcgain(wood_berry(1.0)), 6);
  const Result a = run("setpoint", false, out);
  const Result b = run("disturbance", true, out);
  // The targets of the example (issue 32): |y_i(150) − r_i| ≤ 0.01, in `disturbance` for every
  // k ≥ 150; |u| ≤ 0.15; no infeasible step.
  example::expect(model.states() <= 14, "example7: the realisation has more than 14 states");
  for (const Result* r : {&a, &b}) {
    example::expect((r->y150 - Eigen::Vector2d(1, 0)).cwiseAbs().maxCoeff() <= 0.01,
                    "example7: |y(150) - r| above 0.01");
    example::expect(r->violation == 0, "example7: an input outside |u| <= 0.15");
    example::expect(r->infeasible == 0, "example7: an infeasible step");
  }
  example::expect(b.worst_after <= 0.01, "example7 disturbance: |y - r| above 0.01 after k = 150");
  return 0;
}
