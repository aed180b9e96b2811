// Example 4: MPC of the nonlinear θ-r robot (theta_r_robot.hpp) designed on its linearisation at
// z_e = [π/4, 0, 2, 0], discretised with h = 0.05 (c2d), in the augmented Δu form
// (x_a = [Δx; y], integral action), Np = 25, Q = 5 I, R = 0.05 I, target [π/4; 2], from
// x(0) = [−45°, 0, 0.2, 0] with u = [0; 0], on the nonlinear plant.
//
// The loop follows the seed's code step for step: u = 0 is applied over the first step; then each
// step integrates the plant over h with the current u (forward Euler as the seed, or
// `--integrator rk4`), forms x_a = [x_new − x; C x_new], computes Δu from x_a and sets
// u ← u + Δu. Row k of a CSV holds the state at t_k and the input applied on [t_k, t_k + h).
//
// Design model: the seed's printed A, B, which dmpc reproduces by linearising the model with
// g = 9.81 at the printed u_e (see theta_r_robot.hpp and docs/errata.md); the simulated plant is
// the self-consistent one (g = 10), whose equilibrium input at z_e is the printed u_e.
//
// Cases (--tf seconds, default 20):
//   unconstrained      eq. (12) on the augmented model
//   constrained        1 ≤ r ≤ 2 (and |θ| ≤ 10π) on every predicted output, the seed's
//                      first-order Lagrangian iteration, α = β = 0.01, 200 iterations per step,
//                      warm-started from the previous step's (ΔU, μ)
//   constrained_exact  the same constraints, soft, with the exact solver
//   observer           the controller–observer compensator of Figure 4: a continuous Luenberger
//                      observer (poles −7 ± i, −7.5 ± i) feeds x_a = [z_new − z; y];
//                      1500 iterations per step as the seed
//   observer_exact     the same compensator with the exact solver and soft constraints, the
//                      upper limit on r backed off online by the observer's output error
// Observer CSVs add xhat1..xhat4 (= z_e + z, the estimated state).
// Usage: example4_robot [--out DIR] [--tf SECONDS] [--integrator euler|rk4]
#include <dmpc/dmpc.hpp>
#include <dmpc/linearisation.hpp>
#include <dmpc/observer.hpp>

#include <limits>
#include <optional>

#include "example_support.hpp"
#include "theta_r_robot.hpp"

namespace {

using Vec2 = Eigen::Vector2d;
using Vec4 = Eigen::Vector4d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat4 = Eigen::Matrix4d;
using Mat42 = Eigen::Matrix<double, 4, 2>;
using Mat24 = Eigen::Matrix<double, 2, 4>;
using AugModel = dmpc::DiscreteModel<double, 6, 2, 2>;
using Exact = dmpc::Controller<double, 6, 2, 2>;
using Seed = dmpc::Controller<double, 6, 2, 2, dmpc::LagrangianSolver<double>>;

const int Np = 25;
const double h = 0.05;
const Vec4 z_e(example::kPi / 4, 0, 2, 0);
const Vec2 target(example::kPi / 4, 2);
const Vec4 x0(-45 * example::kPi / 180, 0, 0.2, 0);

struct Setup {
  Mat4 A;
  Mat42 B;
  Mat24 C;
  Vec2 u_e;
  AugModel aug;
};

/// The soft 1 ≤ r ≤ 2 (and |θ| ≤ 10π) band for the exact cases. The robot starts at r = 0.2:
/// a hard limit on every predicted step asks the plant to be inside the band at k+1, i.e. to move
/// 0.8 m in 0.05 s (|ΔU| in the thousands, the P2 r02 benchmark) — a linear design then drives the
/// nonlinear plant far from where its model holds. So the band is soft, with one slack per side
/// and cost l1 ε + ½ l2 ε² each:
/// - lower side (r ≥ 1, θ ≥ −10π), l1 = 30: it is violated at the start whatever the input, so
///   it is cheap — the violation is removed over several samples instead of one, without the
///   large velocity that a fast exit builds up (the overshoot above 2 comes from the centrifugal
///   term r θ̇² and, with the observer, the estimate's lag, which the linear model lacks);
/// - upper side (r ≤ 2, θ ≤ 10π), l1 = 2000: above its multipliers once the robot is inside (the
///   slack is then 0 and the soft solution is the hard one), so the prediction keeps r ≤ 2.
/// l2 = 10 keeps the QP strictly convex and the slacks smooth. One slack for both sides with
/// l1 = 2000 gives max r = 2.000 (full state) but 2.115 with the observer; 1e4 / 5e4 overshoot to
/// 2.03 / 2.44 even with the full state (sweeps in docs/examples.md).
dmpc::ConstraintBuilder<double, 6, 2, 2> band(const AugModel& aug, bool soft) {
  dmpc::ConstraintBuilder<double, 6, 2, 2> cb(aug, Np, Np, dmpc::DecisionVariable::increment);
  const Vec2 lo(-10 * example::kPi, 1), hi(10 * example::kPi, 2);
  const double inf = std::numeric_limits<double>::infinity();
  if (soft) {
    cb.soft_output_limits(lo, Vec2::Constant(inf), dmpc::Soft<double>{30.0, 10.0});
    cb.soft_output_limits(Vec2::Constant(-inf), hi, dmpc::Soft<double>{2e3, 10.0});
  } else {
    cb.output_limits(lo, hi);
  }
  return cb;
}

struct Stats {
  double max_viol = 0, max_viol_after_1s = 0, r_max = -1e300, r_min_after_reaching_1 = 1e300;
  bool reached_1 = false;
  void add(double t, double r) {
    const double v = std::max({0.0, 1 - r, r - 2});
    max_viol = std::max(max_viol, v);
    if (t >= 1) max_viol_after_1s = std::max(max_viol_after_1s, v);
    r_max = std::max(r_max, r);
    reached_1 = reached_1 || r >= 1;
    if (reached_1) r_min_after_reaching_1 = std::min(r_min_after_reaching_1, r);
  }
};

/// One closed-loop run. `controller(xa, u)` returns Δu; with `obs` the loop is Figure 4's.
/// Returns the trajectory's statistics and every applied input (for the reproducibility check).
template <typename Control>
std::pair<Stats, std::vector<double>> run(
    const std::string& out, const std::string& name, const Setup& s, double tf,
    dmpc::Integration method, Control&& controller,
    dmpc::LuenbergerObserver<double, 4, 2, 2>* obs = nullptr) {
  const example::ThetaRRobot robot;
  dmpc::OdeIntegrator<double, 4> plant(4, method);
  Vec2 u = Vec2::Zero();
  auto rhs = [&](const Vec4& x, Vec4& xdot) { xdot = robot(x, u); };
  std::vector<std::string> extra;
  if (obs) extra = {"xhat1", "xhat2", "xhat3", "xhat4"};
  std::optional<example::Csv> csv;  // no file for an empty `out`
  if (!out.empty()) csv.emplace(out, "example4_robot_" + name, 2, 2, 4, extra);
  Vec4 x = x0;
  Stats st;
  const int steps = int(std::lround(tf / h));
  int failures = 0;
  std::vector<double> inputs;
  auto write = [&](int k) {
    inputs.push_back(u(0));
    inputs.push_back(u(1));
    std::vector<double> e;
    if (obs)
      for (int i = 0; i < 4; ++i) e.push_back(z_e(i) + obs->estimate()(i));
    if (csv) csv->row(k, k * h, u, s.C * x, x, e);
    st.add(k * h, x(2));
  };
  write(0);
  for (int k = 1; k <= steps; ++k) {
    Vec4 x_new = x;
    plant.step(rhs, x_new, h);  // the plant over [t_{k-1}, t_k] with the current u
    const Vec2 y = s.C * x_new;
    Vec6 xa;
    if (obs) {
      obs->update(u, y);
      xa << obs->increment(), y;  // x_a = [z_new − z; y]
    } else {
      xa << x_new - x, y;  // x_a = [x_new − x; C x_new]
    }
    x = x_new;
    Vec2 du = Vec2::Zero();  // a law that rejects x_a leaves it: hold u
    failures += controller(xa, du) ? 0 : 1;
    u += du;
    write(k);
  }
  std::cout << "case " << name << ": theta(" << tf << " s) = " << x(0) << " (target "
            << example::kPi / 4 << "), r = " << x(2)
            << "; max violation of 1 <= r <= 2: " << st.max_viol << " over the run, "
            << st.max_viol_after_1s << " after 1 s; max r = " << st.r_max
            << ", min r after first reaching 1 = " << st.r_min_after_reaching_1;
  if (failures) std::cout << "; " << failures << " steps without an optimal QP";
  std::cout << "\n";
  if (tf >= 20)
    example::expect(std::abs(x(0) - example::kPi / 4) < 1e-3 && std::abs(x(2) - 2) < 1e-3,
                    "example4: " + name + " must reach the final position by 20 s");
  return {st, inputs};
}

}  // namespace

int main(int argc, char** argv) {
  example::Cli cli(
      argc, argv, "example4_robot",
      "Example 4 of the reference text: MPC of the nonlinear theta-r robot, designed on its "
      "linearisation, augmented du form, h = 0.05, Np = 25, from theta = -45 deg, r = 0.2 to theta "
      "= 45 deg, r = 2. Columns k,t,u1,u2,y1,y2,x1..x4; the observer cases add xhat1..xhat4.",
      {{"unconstrained", "eq. (12) on the augmented model"},
       {"constrained", "1 <= r <= 2, the text's first-order Lagrangian iteration (200 per step)"},
       {"constrained_exact", "the same limits, soft, exact QP solver"},
       {"observer", "Figure 4's controller-observer compensator, the text's iteration"},
       {"observer_exact", "the compensator with the exact solver and an online back-off"}});
  const std::string out = cli.out_dir();
  const double tf = cli.number("--tf", 20, "SECONDS", "simulated time", 0);
  const std::string integ =
      cli.choice("--integrator", {"euler", "rk4"},
                 "the plant's integrator: euler as the text, or rk4 (accurate)");
  cli.finish();
  const auto method = integ == "rk4" ? dmpc::Integration::rk4 : dmpc::Integration::euler;

  // Equilibrium and linearisation.
  const example::ThetaRRobot plant;
  const Vec2 u_e = dmpc::equilibrium_input(plant, z_e, Vec2::Zero());
  const auto lin = dmpc::linearise(plant, z_e, u_e);
  example::ThetaRRobot seed_design = plant;
  seed_design.g = 9.81;
  const Vec2 u_e_printed(113.1371, 21.2132);
  const auto seed_lin = dmpc::linearise(seed_design, z_e, u_e_printed);
  example::print("u_e (plant, equilibrium_input; seed: [113.1371; 21.2132])", u_e, 8);
  example::print("A of the plant (g = 10) at (z_e, u_e)", lin.A, 5);
  example::print("B of the plant", lin.B, 5);
  example::print("A reproducing the seed's print (g = 9.81 at the printed u_e)", seed_lin.A, 5);
  example::print("B reproducing the seed's print", seed_lin.B, 5);
  Mat4 A_printed;
  A_printed << 0, 1, 0, 0, 5.0449, 0, -0.9992, 0, 0, 0, 0, 1, -6.9367, 0, 0, 0;
  Mat42 B_printed;
  B_printed << 0, 0, 0.0455, 0, 0, 0, 0, 0.3333;
  example::expect((seed_lin.A - A_printed).cwiseAbs().maxCoeff() < 5e-5 &&
                      (seed_lin.B - B_printed).cwiseAbs().maxCoeff() < 5e-5 &&
                      (u_e - u_e_printed).cwiseAbs().maxCoeff() < 5e-5,
                  "example4: the seed's printed A, B, u_e must be reproduced to 4 decimals");
  std::cout << "the seed's A, B and u_e are reproduced to the 4 printed decimals\n";

  Mat24 C;
  C << 1, 0, 0, 0, 0, 0, 1, 0;
  const auto d = dmpc::c2d(seed_lin.A, seed_lin.B, h);
  const dmpc::DiscreteModel<double, 4, 2, 2> model(d.Phi, d.Gamma, C, h);
  const Setup s{seed_lin.A, seed_lin.B, C, u_e, dmpc::augment_incremental(model)};
  example::print("Phi", model.Phi());
  example::print("Gamma", model.Gamma());

  const Eigen::Matrix2d Q = 5 * Eigen::Matrix2d::Identity(), R = 0.05 * Eigen::Matrix2d::Identity();

  {  // unconstrained: Δu = [I 0 … 0] (R + Z'QZ)⁻¹ Z'Q (r_p − W x_a)
    dmpc::UnconstrainedMpc<double, 6, 2, 2> mpc(s.aug, Np, Q, R);
    std::cout << "unconstrained closed-loop spectral radius (augmented linear model): "
              << mpc.stability().spectral_radius << "\n";
    auto law = [&](const Vec6& xa, Vec2& du) {
      return mpc.control(xa, target, du);  // false (du unchanged) for a NaN/Inf measurement
    };
    const auto first = run(out, "unconstrained", s, tf, method, law);
    const auto again = run("", "unconstrained (rerun)", s, tf, method, law);
    example::expect(first.second == again.second,
                    "example4: the unconstrained run must be reproducible step for step");
    std::cout << "unconstrained run repeated: identical inputs at all " << first.second.size() / 2
              << " steps\n";
  }
  auto exact_step = [](Exact& mpc) {
    return [&mpc](const Vec6& xa, Vec2& du) {
      const bool ok = mpc.step(xa, target) == dmpc::QpStatus::optimal;
      du = mpc.increment();
      return ok;
    };
  };
  auto seed_step = [](Seed& mpc) {
    return [&mpc](const Vec6& xa, Vec2& du) {
      mpc.step(xa, target);  // the seed's fixed budget: status max_iterations is expected
      du = mpc.increment();
      return true;
    };
  };
  dmpc::LagrangianSettings<double> ls;
  ls.alpha = ls.beta = 0.01;
  ls.max_iterations = 200;
  ls.warm_start = true;
  {
    Seed mpc(band(s.aug, false), Q, R, ls);
    run(out, "constrained", s, tf, method, seed_step(mpc));
  }
  {
    Exact mpc(band(s.aug, true), Q, R);
    const auto st = run(out, "constrained_exact", s, tf, method, exact_step(mpc)).first;
    example::expect(st.r_max <= 2.02 && st.r_min_after_reaching_1 >= 0.98,
                    "example4: constrained_exact must keep r <= 2.02, and r >= 0.98 once r >= 1");
  }
  Eigen::Matrix<std::complex<double>, 4, 1> poles;
  poles << std::complex<double>(-7, 1), std::complex<double>(-7, -1), std::complex<double>(-7.5, 1),
      std::complex<double>(-7.5, -1);
  auto make_observer = [&] {
    auto obs = dmpc::LuenbergerObserver<double, 4, 2, 2>::from_poles(s.A, s.B, C, poles, h, method);
    // z estimates Δx = x − z_e of the linearisation (u_e, y_e = C z_e) and starts at the known
    // initial state, as the full-state cases do. (The seed's `ye = C*x` with z = 0 before its
    // loop estimates x − x(0) instead: the linear model then misses A (x(0) − z_e), a bias that
    // makes both observer cases overshoot more; see docs/errata.md.)
    obs.set_offsets(u_e, C * z_e);
    obs.reset(x0 - z_e);
    return obs;
  };
  {
    auto obs = make_observer();
    example::print("observer gain L = place(A', C', poles)'", obs.gain());
    std::cout << "eig(A - L C) = " << obs.eigenvalues().transpose() << "\n";
    ls.max_iterations = 1500;
    Seed mpc(band(s.aug, false), Q, R, ls);
    run(out, "observer", s, tf, method, seed_step(mpc), &obs);
  }
  {
    // Output-feedback back-off: the linear observer lags the nonlinear plant during the first
    // second (its r estimate is off by up to 0.17 m and its ṙ by 1.5 m/s), so the prediction
    // from x_a = [ẑ_new − ẑ; y] underestimates the overshoot. The upper limit on r is tightened
    // each step by the observer's output error |y_r − ŷ_r| (the innovation, measured), which
    // vanishes as the estimate converges, so the target r = 2 on the band's edge stays
    // reachable. Without it (the same compensator otherwise) max r = 2.028 with forward Euler.
    auto obs = make_observer();
    Exact mpc(band(s.aug, true), Q, R);
    const double inf = std::numeric_limits<double>::infinity();
    double max_backoff = 0;
    auto law = [&](const Vec6& xa, Vec2& du) {
      const double backoff = std::abs(xa(5) - (C * (obs.estimate() + z_e))(1));
      max_backoff = std::max(max_backoff, backoff);
      mpc.update_limits(1, Vec2::Constant(-inf), Vec2(10 * example::kPi, 2 - backoff));
      const bool ok = mpc.step(xa, target) == dmpc::QpStatus::optimal;
      du = mpc.increment();
      return ok;
    };
    const auto st = run(out, "observer_exact", s, tf, method, law, &obs).first;
    std::cout << "observer_exact: largest back-off of the r <= 2 limit: " << max_backoff << "\n";
    example::expect(st.r_max <= 2.02 && st.r_min_after_reaching_1 >= 0.98,
                    "example4: observer_exact must keep r <= 2.02, and r >= 0.98 once r >= 1");
  }
  return 0;
}
