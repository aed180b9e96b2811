// Real-time property: after construction, a control step allocates no heap memory, for fixed and
// dynamic sizes. This translation unit replaces the global operator new/delete and interposes
// glibc's malloc family (Eigen allocates with std::malloc, not operator new), so every heap
// allocation made anywhere in the process is counted.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include <dmpc/dmpc.hpp>

#include "benchmarks/bench_problems.hpp"
#include "test_helpers.hpp"

namespace {
std::atomic<long> g_allocations{0};
Eigen::VectorXd* volatile g_sink = nullptr;  // keeps the self-test's allocation observable
}  // namespace

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  ++g_allocations;
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t s) {
  ++g_allocations;
  return __libc_calloc(n, s);
}
void* realloc(void* p, std::size_t n) {
  ++g_allocations;
  return __libc_realloc(p, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) {
  ++g_allocations;
  return __libc_memalign(a, n);
}
int posix_memalign(void** p, std::size_t a, std::size_t n) {
  ++g_allocations;
  *p = __libc_memalign(a, n);
  return *p ? 0 : 12;  // ENOMEM
}
void free(void* p) {
  __libc_free(p);
}
}

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = __libc_malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void operator delete(void* p) noexcept {
  __libc_free(p);
}
void operator delete[](void* p) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  __libc_free(p);
}

namespace {

/// Counts allocations made by `f`.
template <typename F>
long allocations_in(F&& f) {
  const long before = g_allocations.load();
  f();
  return g_allocations.load() - before;
}

}  // namespace

TEST(AllocationCounter, SeesOperatorNewAndEigenStorage) {  // the counter itself works
  EXPECT_EQ(allocations_in([] {
              g_sink = new Eigen::VectorXd(Eigen::VectorXd::Zero(100));
              delete g_sink;
            }),
            2);  // the object (operator new) and its storage (Eigen's malloc)
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(30, 30);
  EXPECT_GE(allocations_in([&] { A = (A * A).eval(); }), 1);  // a temporary product
}

TEST(NoAllocation, UnconstrainedStepDynamicSizes) {
  const Eigen::MatrixXd Phi = dmpc_test::random_dynamics(6, 0.99);
  const Eigen::MatrixXd Gamma = dmpc_test::random_matrix(6, 2), C = dmpc_test::random_matrix(2, 6);
  dmpc::UnconstrainedMpc<double> mpc(dmpc::DiscreteModel<double>(Phi, Gamma, C), 25, 10,
                                     Eigen::MatrixXd::Identity(2, 2),
                                     0.05 * Eigen::MatrixXd::Identity(2, 2));
  Eigen::VectorXd x = Eigen::VectorXd::Ones(6), r = Eigen::VectorXd::Ones(2), u(2), U(20);
  const Eigen::VectorXd rp = Eigen::VectorXd::Ones(50);
  const long n = allocations_in([&] {
    for (int k = 0; k < 100; ++k) {
      mpc.control(x, r, u);
      mpc.control(x, rp, u);
      mpc.optimal_sequence(x, rp, U);
      x(0) += 1e-3 * u(0);
    }
  });
  EXPECT_EQ(n, 0);
}

TEST(NoAllocation, UnconstrainedStepFixedSizes) {
  const Eigen::Matrix<double, 4, 4> Phi = dmpc_test::random_dynamics(4, 0.99);
  const Eigen::Matrix<double, 4, 2> Gamma = dmpc_test::random_matrix(4, 2);
  const Eigen::Matrix<double, 2, 4> C = dmpc_test::random_matrix(2, 4);
  dmpc::UnconstrainedMpc<double, 4, 2, 2> mpc(dmpc::DiscreteModel<double, 4, 2, 2>(Phi, Gamma, C),
                                              10, Eigen::Matrix2d::Identity(),
                                              0.1 * Eigen::Matrix2d::Identity());
  Eigen::Vector4d x = Eigen::Vector4d::Ones();
  const Eigen::Vector2d r(1, 2);
  Eigen::Vector2d u;
  Eigen::VectorXd U(20);
  const long n = allocations_in([&] {
    for (int k = 0; k < 100; ++k) {
      mpc.control(x, r, u);
      u = mpc.control(x, r);
      mpc.optimal_sequence(x, r, U);
      x(0) += 1e-3 * u(0);
    }
  });
  EXPECT_EQ(n, 0);
}

namespace {

template <typename Ctrl, typename X, typename R>
long run_steps(Ctrl& mpc, X x, const R& r, int steps) {
  const auto& model = mpc.model();
  X next = x;
  return allocations_in([&] {
    for (int k = 0; k < steps; ++k) {
      mpc.step(x, r);
      next.noalias() = model.Phi() * x;
      next.noalias() += model.Gamma() * mpc.input();
      x = next;
    }
  });
}

}  // namespace

TEST(NoAllocation, ConstrainedControllerStepBothSolversDynamicSizes) {
  const Eigen::MatrixXd Phi = dmpc_test::random_dynamics(6, 1.02);
  const Eigen::MatrixXd Gamma = dmpc_test::random_matrix(6, 2), C = dmpc_test::random_matrix(2, 6);
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  dmpc::ConstraintBuilder<double> cb(model, 20, 8);
  cb.input_limits(-1.0, 1.0).input_rate_limits(-0.3, 0.3).soft_output_limits(-2.0, 2.0, {1e3, 1.0});
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(2, 2),
                        R = 0.1 * Eigen::MatrixXd::Identity(2, 2);
  dmpc::Controller<double> exact(cb, Q, R);
  dmpc::Controller<double, dmpc::Dynamic, dmpc::Dynamic, dmpc::Dynamic,
                   dmpc::LagrangianSolver<double>>
      seed(cb, Q, R);
  const Eigen::VectorXd x0 = Eigen::VectorXd::Ones(6), r = Eigen::VectorXd::Constant(2, 1.5);
  EXPECT_EQ(run_steps(exact, x0, r, 50), 0);
  EXPECT_EQ(run_steps(seed, x0, r, 50), 0);
  EXPECT_EQ(exact.status(), dmpc::QpStatus::optimal);
  const Eigen::VectorXd preview = Eigen::VectorXd::Constant(40, 0.5);
  EXPECT_EQ(run_steps(exact, x0, preview, 20), 0);
}

TEST(NoAllocation, ControllerStepFixedSizesAndIncrementModeAndFallback) {
  Eigen::Matrix2d A;
  A << -0.1, -3.0, 1.0, 0.0;
  const auto base = dmpc::c2d(A, Eigen::Vector2d(1, 0), Eigen::RowVector2d(0, 10), 0.1);
  const auto aug = dmpc::augment_incremental(base);
  dmpc::ConstraintBuilder<double, 3, 1, 1> cb(aug, 10, 4, dmpc::DecisionVariable::increment);
  cb.input_limits(-0.3, 0.5).input_rate_limits(-0.05, 0.05).output_limits(-2.0, 2.0);
  dmpc::Controller<double, 3, 1, 1> mpc(cb, Eigen::Matrix<double, 1, 1>::Identity(),
                                        Eigen::Matrix<double, 1, 1>::Constant(0.01));
  const Eigen::Matrix<double, 1, 1> r = Eigen::Matrix<double, 1, 1>::Ones();
  EXPECT_EQ(run_steps(mpc, Eigen::Vector3d::Zero().eval(), r, 100), 0);
  const Eigen::Vector3d bad(std::nan(""), 0, 0);
  EXPECT_EQ(allocations_in([&] { mpc.step(bad, r); }), 0);  // the fallback path too
  EXPECT_EQ(mpc.status(), dmpc::QpStatus::invalid_input);
  for (auto policy : {dmpc::FallbackPolicy::hold_input, dmpc::FallbackPolicy::zero_input}) {
    mpc.set_fallback_policy(policy);
    EXPECT_EQ(allocations_in([&] { mpc.step(bad, r); }), 0) << dmpc::to_string(policy);
  }
  // Online limit updates (per channel and per step), then a step with them.
  const Eigen::Matrix<double, 1, 1> lo = Eigen::Matrix<double, 1, 1>::Constant(-1.5);
  const Eigen::VectorXd hi = Eigen::VectorXd::Constant(10, 1.5);
  EXPECT_EQ(allocations_in([&] {
              EXPECT_TRUE(mpc.update_limits(2, lo, hi));
              mpc.step(Eigen::Vector3d::Zero().eval(), r);
            }),
            0);
  EXPECT_EQ(mpc.status(), dmpc::QpStatus::optimal);
}

namespace {

// Steps a fresh controller of `p` through the states of its closed loop, twice (the second pass
// starts from the warm start the first left); returns the allocations made by the steps.
template <typename Problem>
long bench_problem_step_allocations(Problem p) {
  EXPECT_TRUE(p.run_closed_loop()) << p.name;
  auto mpc = p.controller();
  long n = 0;
  for (int pass = 0; pass < 2; ++pass)
    for (const auto& x : p.x) {
      n += allocations_in([&] { mpc.step(x, p.r); });
      EXPECT_EQ(mpc.status(), dmpc::QpStatus::optimal) << p.name;
    }
  return n;
}

}  // namespace

TEST(NoAllocation, ControllerStepOnBenchmarkProblems) {
  EXPECT_EQ(bench_problem_step_allocations(dmpc_bench::make_p1()), 0);
  EXPECT_EQ(bench_problem_step_allocations(dmpc_bench::make_p2(1.2)), 0);
  EXPECT_EQ(bench_problem_step_allocations(dmpc_bench::make_p2(0.2)), 0);
  EXPECT_EQ(bench_problem_step_allocations(dmpc_bench::make_p3(30)), 0);
}

double benchmark_sink = 0;  // keeps the accessors' reads

// TrackingMpc: estimator correction, target calculation (linear map, and both target QPs when
// the reference is unreachable or the steady input hits a limit), the Controller's step and the
// estimator's time update, bad measurements, a measured-disturbance preview, an online limit
// change, the target accessors after fused steps and a deferred prediction made when the estimate
// is read — every step allocation-free, for each estimator, without and with scale factors (the
// QP posed in scaled units).
TEST(NoAllocation, TrackingMpcStepWithEveryEstimator) {
  const Eigen::MatrixXd Phi = dmpc_test::random_dynamics(4, 0.9);
  const Eigen::MatrixXd Gamma = dmpc_test::random_matrix(4, 2), C = dmpc_test::random_matrix(2, 4);
  const Eigen::MatrixXd Bv = dmpc_test::random_matrix(4, 1);
  const dmpc::DiscreteModel<double> model(Phi, Gamma, C);
  for (int run = 0; run < 8; ++run) {
    const int kind = run % 4;
    dmpc::TrackingDesign<double> d(model, 15, 4);
    if (run >= 4) d.scale_factors(Eigen::Vector2d(2.0, 500.0), Eigen::Vector2d(3.0, 0.1));
    d.weights(Eigen::Vector2d(1.0, 2.0), Eigen::Vector2d(0.1, 0.1), Eigen::Vector2d(0.5, 0.5));
    const dmpc::LimitHandle hu = d.input_limits(-0.5, 0.5);
    d.rate_limits(-0.2, 0.2);
    const dmpc::Soft<double> soft{100.0, 10.0};
    d.output_limits(-3.0, 3.0, dmpc::Horizon::all, &soft);
    d.measured_disturbances(Bv, kind == 3);
    if (kind == 1)
      d.time_varying_kalman(Eigen::MatrixXd::Identity(6, 6), Eigen::MatrixXd::Identity(2, 2),
                            Eigen::MatrixXd::Identity(6, 6));
    if (kind == 2) d.state_measured();  // Kalman on [x; d] from x, input disturbance
    if (kind == 3) d.terminal_cost();
    dmpc::TrackingMpc<double> mpc(d);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(4), xn(4), y(2), r(2);
    Eigen::VectorXd v = Eigen::VectorXd::Zero(kind == 3 ? 15 : 1);
    const Eigen::VectorXd lo = Eigen::VectorXd::Constant(1, -0.3),
                          hi = Eigen::VectorXd::Constant(1, 0.3);
    const Eigen::MatrixXd Q2 = 2.0 * Eigen::MatrixXd::Identity(2, 2),
                          Ru2 = 0.2 * Eigen::MatrixXd::Identity(2, 2),
                          Rdu2 = Eigen::MatrixXd::Identity(2, 2);
    const Eigen::VectorXd bad4 =
        Eigen::VectorXd::Constant(4, std::numeric_limits<double>::quiet_NaN());
    const Eigen::VectorXd bad =
        Eigen::VectorXd::Constant(2, std::numeric_limits<double>::quiet_NaN());
    const long n = allocations_in([&] {
      for (int k = 0; k < 60; ++k) {
        r << (k < 20 ? 0.5 : 40.0), -0.2;  // 40 is unreachable within the limits
        y.noalias() = C * x;
        v.setConstant(k > 30 ? 0.1 : 0.0);
        if (kind == 2) {
          mpc.step(k == 45 ? bad4 : x, r, v);
          xn.noalias() = Phi * x;
          xn.noalias() += Gamma * mpc.input();
          x.swap(xn);
          continue;
        }
        if (k == 40) mpc.update_limits(hu, lo, hi);
        if (k == 50 && kind != 3) {
          EXPECT_TRUE(mpc.update_weights(Q2, Ru2, Rdu2));
        }
        mpc.step(k == 45 ? bad : y, r, v);
        if (k % 2 == 0) {  // the target a fused step forms when first read (materialize_target)
          benchmark_sink += mpc.target_state().sum() + mpc.target_output().sum();
          benchmark_sink += mpc.cost_reference().sum();
        }
        // A read of the estimate makes a deferred prediction (GainEstimator::settle): on some
        // steps only, so that the next step composes it on the others.
        if (k % 3 == 0) benchmark_sink += mpc.estimator().estimate().sum();
        xn.noalias() = Phi * x;
        xn.noalias() += Gamma * mpc.input();
        x.swap(xn);
      }
    });
    EXPECT_EQ(n, 0) << "estimator kind " << kind << (run >= 4 ? ", scaled" : "");
    EXPECT_EQ(mpc.target_status(), dmpc::TargetStatus::unreachable) << kind;
  }
}

// Adaptive MPC on the tracking layer: TrackingMpc::update_model (model and operating point)
// between steps with the time-varying Kalman filter, allocation-free after
// enable_model_updates(), without and with scale factors.
TEST(NoAllocation, TrackingUpdateModel) {
  const Eigen::MatrixXd Phi = dmpc_test::random_dynamics(3, 0.9);
  const Eigen::MatrixXd Gamma = dmpc_test::random_matrix(3, 2), C = dmpc_test::random_matrix(2, 3);
  for (int scaled = 0; scaled < 2; ++scaled) {
    dmpc::TrackingDesign<double> d(dmpc::DiscreteModel<double>(Phi, Gamma, C), 10, 3);
    if (scaled) d.scale_factors(Eigen::Vector2d(2.0, 500.0), Eigen::Vector2d(3.0, 0.1));
    d.input_limits(-1.0, 1.0);
    d.rate_limits(-0.5, 0.5);
    d.output_limits(-3.0, 3.0);
    d.time_varying_kalman(0.01 * Eigen::MatrixXd::Identity(5, 5),
                          0.1 * Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Identity(5, 5));
    dmpc::TrackingMpc<double> mpc(d);
    mpc.enable_model_updates();
    Eigen::MatrixXd Phi_k = Phi;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(3), xn = x, y = Eigen::VectorXd::Zero(2),
                    xop = Eigen::VectorXd::Zero(3), uop = Eigen::VectorXd::Zero(2),
                    yop = Eigen::VectorXd::Zero(2), fop = Eigen::VectorXd::Zero(3);
    const Eigen::VectorXd r = Eigen::VectorXd::Constant(2, 0.5);
    int updated = 0;
    const long n = allocations_in([&] {
      for (int k = 0; k < 30; ++k) {
        Phi_k(0, 0) = Phi(0, 0) * (1.0 + 0.005 * k);
        xop(0) = 0.01 * k;
        updated += mpc.update_model(Phi_k, Gamma, C, xop, uop, yop, fop);
        y.noalias() = C * x;
        mpc.step(y, r);
        xn.noalias() = Phi * x;
        xn.noalias() += Gamma * mpc.input();
        x.swap(xn);
      }
    });
    EXPECT_EQ(n, 0) << scaled;
    EXPECT_EQ(updated, 30) << scaled;
  }
}

// Online model and weight changes (LTV / adaptive MPC): update_model and update_weights between
// steps, allocation-free once enable_model_updates() has sized the workspaces.
TEST(NoAllocation, ControllerUpdateModelAndWeights) {
  const Eigen::MatrixXd Phi = dmpc_test::random_dynamics(5, 0.95);
  const Eigen::MatrixXd Gamma = dmpc_test::random_matrix(5, 2), C = dmpc_test::random_matrix(2, 5);
  dmpc::ConstraintBuilder<double> cb(dmpc::DiscreteModel<double>(Phi, Gamma, C), 15, 5);
  cb.input_limits(-1.0, 1.0).input_rate_limits(-0.3, 0.3).output_limits(-2.0, 2.0);
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(2, 2),
                        R = 0.1 * Eigen::MatrixXd::Identity(2, 2);
  dmpc::Controller<double> mpc(cb, Q, R);
  mpc.enable_model_updates();
  Eigen::MatrixXd Phi_k = Phi, Gamma_k = Gamma;
  const Eigen::VectorXd x = Eigen::VectorXd::Ones(5), r = Eigen::VectorXd::Constant(2, 0.5);
  const Eigen::MatrixXd Q2 = 2.0 * Q, R2 = 0.5 * R;
  int updated = 0;
  const long n = allocations_in([&] {
    for (int k = 0; k < 30; ++k) {
      Phi_k(0, 0) = Phi(0, 0) * (1.0 + 0.01 * k);  // a slowly varying model
      Gamma_k(1, 1) = Gamma(1, 1) * (1.0 - 0.005 * k);
      updated += mpc.update_model(Phi_k, Gamma_k, C);
      if (k == 10) updated += mpc.update_weights(Q2, R2);
      mpc.step(x, r);
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(updated, 31);
}
