// Example 5 (beyond the reference text): offset-free tracking on Example 2's plant with model
// mismatch and an unmeasured disturbance.
//
// Wang's plant (24), h = 0.1 s; only y is measured. The true plant's Γ is 1.2 × the model's
// (a 20 % gain mismatch), an unmeasured input step disturbance of −0.1 enters at t = 5 s
// (x[k+1] = Φ x + 1.2 Γ (u + d)), −0.3 ≤ u ≤ 0.5 on every step, unit-step reference,
// 0 ≤ t ≤ 30 s.
//
// Cases:
//   textbook     Example 2's constrained input-form Controller (case `all`: Np = 3, Q = I_3,
//                R = 0.01 I_3, limits on every component of U) fed by a discrete Luenberger
//                observer's estimate (poles 0.6, 0.65); no disturbance model: settles with an
//                offset.
//   offset_free  TrackingMpc: steady-state Kalman filter on the model augmented with an
//                integrating output disturbance, Np = 3, Q_y = 1, R_u = 0.01 (around the target
//                u_s), R_Δu = 0: settles at r.
// Kalman design (printed, 17 significant digits): Φ_a = [Φ 0; 0 1], C_a = [C 1], process noise
// covariance diag(1e-4, 1e-4, 1e-2) entering directly (G = I), measurement noise 1e-2, no cross
// term; M is the filter-form gain (x̂ ← x̂ + M (y − ŷ)), P the a priori covariance.
// Usage: example5_offset_free [--out DIR]   writes DIR/example5_offset_free_<case>.csv with
// columns k,t,u1,y1,x1,x2,xhat1,xhat2,dhat (dhat = 0 for textbook).
#include <cstdio>

#include <dmpc/closed_loop.hpp>
#include <dmpc/closed_loop_csv.hpp>
#include <dmpc/controller.hpp>
#include <dmpc/observer.hpp>
#include <dmpc/tracking_mpc.hpp>

#include "example_support.hpp"
#include "wang_plant.hpp"

namespace {

using Vec1 = Eigen::Matrix<double, 1, 1>;
const double h = 0.1, t_end = 30.0, t_dist = 5.0, d_step = -0.1, gain_error = 1.2;
const int steps = 300;
using Model = dmpc::DiscreteModel<double, 2, 1, 1>;

double disturbance(int k) {
  return k * h >= t_dist - 1e-12 ? d_step : 0.0;
}

// Example 2's controller fed by the observer's estimate x̂[k|k−1]; the observer then takes
// u[k] and y[k]. To the simulator the pair is one controller from y to u.
struct ObserverController {
  dmpc::Controller<double, 2, 1, 1>& mpc;
  dmpc::DiscreteLuenbergerObserver<double, 2, 1, 1>& obs;
  Eigen::Vector2d xhat = Eigen::Vector2d::Zero();  // the estimate the last step used

  template <typename DY, typename DR>
  dmpc::QpStatus step(const Eigen::MatrixBase<DY>& y, const Eigen::MatrixBase<DR>& r) {
    xhat = obs.estimate();
    const dmpc::QpStatus s = mpc.step(xhat, r);
    obs.update(mpc.input(), y);
    return s;
  }
  const Vec1& input() const { return mpc.input(); }
  bool used_fallback() const { return mpc.used_fallback(); }
};

// The closed loop of both cases: y measured, u + d applied to the true plant, three extra
// columns recorded after each step; checks every step and writes the case's CSV.
template <typename Ctrl, typename Record>
double run(Ctrl& ctrl, const Model& truth, Record record, const std::string& out,
           const std::string& name) {
  dmpc::LinearPlant<double> true_plant(truth, Eigen::Vector2d::Zero());
  dmpc::Scenario<double> scenario;
  scenario.reference(Vec1::Ones())
      .input_disturbance([](Eigen::Index k) { return Eigen::VectorXd(Vec1(disturbance(int(k)))); })
      .record({"xhat1", "xhat2", "dhat"}, record);
  const auto log = dmpc::simulate_loop(ctrl, true_plant, steps + 1, scenario);
  example::expect(log.count(dmpc::QpStatus::optimal) == log.steps(),
                  "example5 " + name + ": QP not solved");
  example::expect(log.U.minCoeff() >= -0.3 && log.U.maxCoeff() <= 0.5,
                  "example5 " + name + ": input outside -0.3 <= u <= 0.5");
  const std::string path = out + "/example5_offset_free_" + name + ".csv";
  dmpc::write_csv(log, path);
  std::cout << "wrote " << path << "\n";
  return true_plant.output()(0) - 1.0;
}

double textbook(const Model& model, const Model& truth, const std::string& out) {
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, 3, 3);
  cb.input_limits(-0.3, 0.5, dmpc::Horizon::all);
  dmpc::Controller<double, 2, 1, 1> mpc(cb, Eigen::Matrix3d::Identity(),
                                        0.01 * Eigen::Matrix3d::Identity());
  const Eigen::Vector2d poles(0.6, 0.65);
  auto obs = dmpc::DiscreteLuenbergerObserver<double, 2, 1, 1>::from_poles(
      model.Phi(), model.Gamma(), model.C(), poles);
  example::print("textbook: observer gain L (predictor form)", obs.gain(), 17);
  ObserverController ctrl{mpc, obs};
  return run(
      ctrl, truth,
      [&ctrl](Eigen::Index) {
        return Eigen::VectorXd(Eigen::Vector3d(ctrl.xhat(0), ctrl.xhat(1), 0.0));
      },
      out, "textbook");
}

double offset_free(const Model& model, const Model& truth, const std::string& out) {
  dmpc::TrackingDesign<double> design(model, 3, 3);
  design.weights(Vec1(1.0), Vec1(0.01), Vec1(0.0));
  design.input_limits(-0.3, 0.5);
  const Eigen::Vector3d W(1e-4, 1e-4, 1e-2);
  design.kalman(Eigen::Matrix3d(W.asDiagonal()), Vec1(1e-2));
  dmpc::TrackingMpc<double> mpc(design);

  // The gains of the filter inside the controller, and an independent computation: the
  // Riccati difference equation of the same augmented model iterated to its fixed point.
  const auto& kf = dynamic_cast<const dmpc::SteadyKalmanFilter<double>&>(mpc.estimator());
  const Eigen::MatrixXd& M = kf.gains().M;
  const Eigen::MatrixXd& P = kf.gains().P;
  example::print("offset_free: augmented Phi_a", mpc.estimator_model().Phi(), 17);
  example::print("offset_free: augmented C_a", mpc.estimator_model().C(), 17);
  example::print("offset_free: Kalman filter gain M (filter form)", M, 17);
  example::print("offset_free: a priori covariance P", P, 17);
  {
    const Eigen::MatrixXd A = mpc.estimator_model().Phi(), C = mpc.estimator_model().C();
    const Eigen::MatrixXd Wm = W.asDiagonal();
    Eigen::MatrixXd Pk = Eigen::MatrixXd::Identity(3, 3);
    for (int i = 0; i < 20000; ++i) {
      const Eigen::MatrixXd S = C * Pk * C.transpose() + Vec1(1e-2);
      const Eigen::MatrixXd K = Pk * C.transpose() * S.inverse();  // 1 x 1: a division
      Pk = A * (Pk - K * C * Pk) * A.transpose() + Wm;
    }
    const Eigen::MatrixXd S = C * Pk * C.transpose() + Vec1(1e-2);
    const Eigen::MatrixXd Mk = Pk * C.transpose() / S(0, 0);
    std::printf("offset_free: |M - M_iterated| = %.3g, |P - P_iterated| / |P| = %.3g\n",
                (M - Mk).cwiseAbs().maxCoeff(), (P - Pk).norm() / P.norm());
    example::expect((M - Mk).cwiseAbs().maxCoeff() < 1e-9,
                    "example5: Kalman gain differs from the Riccati iteration");
  }

  const auto record = [&mpc](Eigen::Index) {
    const Eigen::VectorXd xh = mpc.state_estimate(), dh = mpc.disturbance_estimate();
    return Eigen::VectorXd(Eigen::Vector3d(xh(0), xh(1), dh(0)));
  };
  return run(mpc, truth, record, out, "offset_free");
}

}  // namespace

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "example5_offset_free",
      "Offset-free tracking on Example 2's plant: 20 % gain mismatch (plant Gamma = "
      "1.2 x model), unmeasured input step -0.1 at t = 5 s, -0.3 <= u <= 0.5, unit "
      "step, 0 <= t <= 30 s, only y measured. Columns k,t,u1,y1,x1,x2,xhat1,xhat2,dhat.",
      {{"textbook",
        "Example 2's constrained input-form controller + Luenberger "
        "observer, no disturbance model (settles with an offset)"},
       {"offset_free",
        "TrackingMpc: Kalman filter + integrating output "
        "disturbance (settles at r)"}});
  const std::string out = cli.out_dir();
  cli.finish();

  const example::WangPlant wang;
  const auto model = dmpc::c2d(wang.A, wang.B, wang.C, h);
  const Model truth(model.Phi(), gain_error * model.Gamma(), model.C(), h);
  std::printf("model: Phi, Gamma of Example 2 (h = %g s); plant Gamma = %g x model Gamma\n", h,
              gain_error);
  const double e_text = textbook(model, truth, out);
  const double e_free = offset_free(model, truth, out);
  std::printf("steady-state error y(%g s) - r: textbook %.17g, offset_free %.17g\n", t_end, e_text,
              e_free);
  example::expect(std::abs(e_text) > 1e-3,
                  "example5: the textbook case was expected to settle "
                  "with an offset");
  example::expect(std::abs(e_free) < 1e-6, "example5: the offset-free case did not settle at r");
  return 0;
}
