// A user's translation unit that touches most of dmpc's public API. The ctest test
// `consumer.warnings` compiles it with dmpc's headers as plain -I (not -isystem, as a vendored
// add_subdirectory/FetchContent build sees them) under
//   -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion -Werror
// with g++ and clang++ (when present), C++17 and C++20 (tests/consumer/check.cmake). It only
// has to compile cleanly; it is run once too, as a smoke test that the calls fit together.
#include <dmpc/dmpc.hpp>

#include <cmath>
#include <cstdio>

namespace {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

int textbook_layer() {
  Eigen::Matrix2d A;
  A << -0.1, -3.0, 1.0, 0.0;
  const Eigen::Vector2d B(1.0, 0.0);
  const Eigen::RowVector2d C(0.0, 10.0);
  const auto zoh = dmpc::c2d(A, B, 0.1);
  const auto model = dmpc::c2d(A, B, C, 0.1);
  const auto aug = dmpc::augment_incremental(model);
  const auto xa = dmpc::augmented_state(model, Eigen::Vector2d(1, 2), Eigen::Vector2d(0, 1));
  const auto pred = dmpc::predict_outputs(model, 10, 3);
  const auto pred_x = dmpc::predict_states(model, 10, 3);
  const auto pred_z = dmpc::predict_auxiliary(model, Eigen::RowVector2d(1.0, 0.0), 10, 3);
  const Mat Qp = dmpc::output_weight(Eigen::Matrix<double, 1, 1>::Identity(), 1, 10);
  const Mat Ru = dmpc::input_weight(Eigen::Matrix<double, 1, 1>::Constant(0.1), 1, 3);
  const auto cost = dmpc::condensed_cost(pred, Qp, Ru);
  const double lmin = dmpc::smallest_eigenvalue(cost.H);

  dmpc::UnconstrainedMpc<double, 2, 1, 1> mpc(model, 10, 3, Eigen::Matrix<double, 1, 1>::Identity(),
                                              Eigen::Matrix<double, 1, 1>::Constant(0.01));
  Eigen::Matrix<double, 1, 1> u;
  const bool ok = mpc.control(Eigen::Vector2d::Zero(), Eigen::Matrix<double, 1, 1>::Ones(), u);
  const auto rep = mpc.stability();
  Vec U(3);
  mpc.optimal_sequence(Eigen::Vector2d::Zero(), Eigen::Matrix<double, 1, 1>::Ones(), U);
  std::printf("textbook: %zu %zu %zu %zu %g %d %g %g %g %g\n",
              static_cast<std::size_t>(zoh.Phi.size()), static_cast<std::size_t>(aug.states()),
              static_cast<std::size_t>(pred_x.W.rows()), static_cast<std::size_t>(pred_z.Z.rows()),
              xa.sum(), ok ? 1 : 0, u(0), rep.spectral_radius, lmin, U.sum());
  return rep.stable() ? 0 : 1;
}

template <typename Solver>
int constrained(const typename Solver::Settings& settings) {
  Eigen::Matrix2d Phi;
  Phi << 1.0, 0.1, 0.0, 1.0;
  const dmpc::DiscreteModel<double, 2, 1, 1> model(Phi, Eigen::Vector2d(0.005, 0.1),
                                                   Eigen::RowVector2d(1.0, 0.0), 0.1);
  dmpc::ConstraintBuilder<double, 2, 1, 1> cb(model, 12, 4);
  const dmpc::Soft<double> soft{100.0, 1.0};
  cb.input_limits(-1.0, 1.0)
      .input_rate_limits(-0.5, 0.5, dmpc::Horizon::first)
      .output_limits(-10.0, 10.0)
      .soft_output_limits(-5.0, 5.0, soft)
      .auxiliary_limits(Eigen::RowVector2d(0.0, 1.0), -3.0, 3.0)
      .soft_auxiliary_limits(Eigen::RowVector2d(0.0, 1.0), -2.0, 2.0, soft)
      .state_limits(-20.0, 20.0)
      .linear(Eigen::RowVector4d::Ones(), -3.0, 3.0);
  const auto stacked = cb.build();
  dmpc::Controller<double, 2, 1, 1, Solver> mpc(cb, Eigen::Matrix<double, 1, 1>::Identity(),
                                                Eigen::Matrix<double, 1, 1>::Constant(0.1),
                                                settings);
  mpc.set_fallback_policy(dmpc::FallbackPolicy::hold_input);
  mpc.set_previous_input(Eigen::Matrix<double, 1, 1>::Zero());
  Eigen::Vector2d x(1.0, 0.0);
  dmpc::QpStatus st = dmpc::QpStatus::not_run;
  for (int k = 0; k < 5; ++k) {
    st = mpc.step(x, Eigen::Matrix<double, 1, 1>::Zero());
    x = model.next_state(x, mpc.input());
  }
  const bool updated = mpc.update_limits(0, Eigen::Matrix<double, 1, 1>::Constant(-0.8),
                                         Eigen::Matrix<double, 1, 1>::Constant(0.8));
  std::printf("%s: %s u = %g rows %zu active %zu mem %zu updated %d\n",
              dmpc::to_string(mpc.fallback_policy()), dmpc::to_string(st), mpc.input()(0),
              static_cast<std::size_t>(stacked.A.rows()),
              static_cast<std::size_t>(mpc.num_active()), mpc.memory_bytes(), updated ? 1 : 0);
  return std::isfinite(mpc.input()(0)) ? 0 : 1;
}

int increment_and_equality() {
  const Eigen::Matrix<double, 1, 1> a = Eigen::Matrix<double, 1, 1>::Constant(0.9);
  const Eigen::Matrix<double, 1, 1> b = Eigen::Matrix<double, 1, 1>::Constant(0.1);
  const dmpc::DiscreteModel<double> plant(Mat(a), Mat(b), Mat::Identity(1, 1));
  const auto aug = dmpc::augment_incremental(plant);
  dmpc::ConstraintBuilder<double> cb(aug, 8, 4, dmpc::DecisionVariable::increment);
  cb.input_limits(-2.0, 2.0).terminal_state().linear_equality(Mat::Ones(1, 4), 0.0);
  dmpc::Controller<double> mpc(cb, Mat::Identity(1, 1), Mat::Constant(1, 1, 0.1));
  const dmpc::QpStatus st = mpc.step(Vec::Zero(2), Vec::Ones(1));
  std::printf("increment: %s %g\n", dmpc::to_string(st), mpc.input()(0));
  return 0;
}

int qp_layer() {
  const Mat H = Mat::Identity(2, 2);
  Mat A(2, 2);
  A << 1, 1, -1, 0;
  const Mat Aeq = Mat::Zero(0, 2);
  const Vec f = Vec::Constant(2, -1.0), b = Vec::Constant(2, 0.5), beq(0);
  dmpc::DualActiveSetSolver<double> exact(H, A, Aeq);
  const dmpc::QpStatus s1 = exact.solve(f, b, beq);
  const auto kkt = dmpc::kkt_residuals(H, f, A, b, Aeq, beq, exact.solution(), exact.multipliers(),
                                       exact.eq_multipliers());
  dmpc::LagrangianSolver<double> seed(H, A, dmpc::LagrangianSolver<double>::safe_settings(H, A));
  const dmpc::QpStatus s2 = seed.solve(f, b);
  dmpc::DualGradientSolver<double> gpad(H, A);
  const dmpc::QpStatus s3 = gpad.solve(f, b);
  std::printf("qp: %s %s %s kkt %g obj %g\n", dmpc::to_string(s1), dmpc::to_string(s2),
              dmpc::to_string(s3), kkt.max(), exact.objective());
  const Eigen::MatrixXf Hf = Eigen::MatrixXf::Identity(2, 2), Af = Eigen::MatrixXf::Ones(1, 2);
  dmpc::DualActiveSetSolver<float> single(Hf, Af);
  return single.solve(Eigen::VectorXf::Ones(2), Eigen::VectorXf::Ones(1)) == dmpc::QpStatus::optimal
             ? 0
             : 1;
}

int nonlinear_layer() {
  // A pendulum-like plant: x = (angle, rate), u = torque.
  auto f = [](const auto& x, const auto& u) {
    using S = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<S, 2, 1> dx;
    dx << x(1), S(-9.81) * sin(x(0)) + u(0);
    return dx;
  };
  const Eigen::Vector2d x_e(0.1, 0.0);
  const Eigen::Matrix<double, 1, 1> u_e =
      dmpc::equilibrium_input(f, x_e, Eigen::Matrix<double, 1, 1>::Zero());
  const auto lin = dmpc::linearise(f, x_e, u_e);
  const auto J = dmpc::jacobian([](const auto& x) { return (x.array() * x.array()).matrix(); },
                                Eigen::Vector2d(1.0, 2.0));
  dmpc::ContinuousPlant<double, 2, 1> plant(
      [&f](const Eigen::Vector2d& x, const Eigen::Matrix<double, 1, 1>& u) { return f(x, u); }, x_e,
      1, 0.01);
  plant.step(u_e);
  const Eigen::Vector2d poles(-2.0, -3.0);
  const auto K = dmpc::place(lin.A, lin.B, poles);
  const Eigen::RowVector2d C(1.0, 0.0);
  const auto L = dmpc::observer_gain(lin.A, C, Eigen::Vector2d(-5.0, -6.0));
  dmpc::LuenbergerObserver<double, 2, 1, 1> obs(lin.A, lin.B, C, L, 0.01);
  const dmpc::ObserverStatus os = obs.update(u_e, Eigen::Matrix<double, 1, 1>::Constant(0.1));
  const auto d = dmpc::c2d(lin.A, lin.B, 0.01);
  dmpc::DiscreteLuenbergerObserver<double, 2, 1, 1> dobs(
      d.Phi, d.Gamma, C, dmpc::observer_gain(d.Phi, C, Eigen::Vector2d(0.5, 0.6)));
  dobs.update(u_e, Eigen::Matrix<double, 1, 1>::Constant(0.1));
  const bool controllable = dmpc::is_controllable(lin.A, lin.B);
  auto obj = [](const auto& x) ->
      typename std::decay_t<decltype(x)>::Scalar { return -x(0) * x(1); };
  auto con = [](const auto& x) {
    using S = typename std::decay_t<decltype(x)>::Scalar;
    Eigen::Matrix<S, 3, 1> g;
    g << x(0) * x(0) + x(1) * x(1) - S(1), -x(0), -x(1);
    return g;
  };
  dmpc::SqpSolver<double> sqp(dmpc::make_autodiff_nlp<double>(2, obj, 3, con));
  const dmpc::NlpStatus ns = sqp.solve(Eigen::Vector2d(0.1, 0.2));
  const auto fol = dmpc::first_order_lagrangian(dmpc::make_autodiff_nlp<double>(2, obj, 3, con),
                                                Eigen::Vector2d(1.0, 1.0),
                                                dmpc::FirstOrderLagrangianSettings<double>());
  std::printf("nonlinear: %g %g %g %g %d %d %s %g %d\n", u_e(0), J.J.sum(), plant.state()(0),
              K.sum(), os == dmpc::ObserverStatus::ok ? 1 : 0, controllable ? 1 : 0,
              dmpc::to_string(ns), fol.x.sum(), static_cast<int>(obs.estimate().size()));
  return 0;
}

}  // namespace

int main() {
  int rc = textbook_layer();
  rc += constrained<dmpc::DualActiveSetSolver<double>>({});
  rc += constrained<dmpc::LagrangianSolver<double>>({});
  rc += constrained<dmpc::DualGradientSolver<double>>({});
  rc += increment_and_equality();
  rc += qp_layer();
  rc += nonlinear_layer();
  std::printf("consumer: %s\n", rc == 0 ? "ok" : "FAILED");
  return rc == 0 ? 0 : 1;
}
