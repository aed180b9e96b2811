// dmpc's benchmark suite on P1–P3 (bench_problems.hpp; ../shared/bench/README.md): the
// unconstrained step, the exact solver cold and warm over each closed-loop QP sequence, the full
// Controller::step, the seed's iteration (200 iterations), the dual gradient solver, controller
// construction, P3's horizon scaling (construction, memory, per-step time), an online model
// update (Controller::update_model, LTV / adaptive MPC) and TrackingMpc::step (estimator and
// target calculation included) against its inner Controller's step on the same QPs.
//
// Sequence benchmarks time every QP (or step) with a steady clock inside the loop and report the
// median, 99th percentile and mean per QP in µs as counters (`med_us`, `p99_us`, `mean_us`: the
// mean is a whole pass ÷ its QPs, the figure a loop's average load is made of); the benchmark's
// own time is per pass over the whole sequence. P*/exact_cold is the cold-start row (every QP
// solved from no active set). Solver timings include copying f_k, b_k in and U out,
// as the peer figures of docs/performance.md do.
//
// Run: dmpc_benchmarks --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Two revisions side by side, with ratios: tools/bench/compare.sh BASE [NEW] (docs/performance.md).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include <dmpc/qp/dual_active_set.hpp>
#include <dmpc/qp/dual_gradient.hpp>
#include <dmpc/qp/lagrangian.hpp>
#include <dmpc/tracking_mpc.hpp>

#include "benchmarks/bench_problems.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

// The problems with their closed-loop sequences, built once per process.
const dmpc_bench::P1& p1() {
  static const dmpc_bench::P1 p = [] {
    auto q = dmpc_bench::make_p1();
    q.run_closed_loop();
    return q;
  }();
  return p;
}
const dmpc_bench::P2& p2() {
  static const dmpc_bench::P2 p = [] {
    auto q = dmpc_bench::make_p2(1.2);
    q.run_closed_loop();
    return q;
  }();
  return p;
}
const dmpc_bench::P3& p3(int T = 30) {
  static std::map<int, dmpc_bench::P3> cache;
  auto it = cache.find(T);
  if (it == cache.end()) {
    auto q = dmpc_bench::make_p3(T);
    q.run_closed_loop();
    it = cache.emplace(T, std::move(q)).first;
  }
  return it->second;
}

// Cost of one Clock::now() pair measured back to back (median of many), subtracted from every
// sample so that sub-0.1 µs solves are not dominated by the clock.
double clock_overhead_us() {
  static const double overhead = [] {
    std::vector<double> d(20001);
    for (auto& v : d) {
      const auto t0 = Clock::now();
      const auto t1 = Clock::now();
      v = std::chrono::duration<double, std::micro>(t1 - t0).count();
    }
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return d[d.size() / 2];
  }();
  return overhead;
}

// Per-QP (per-step) times of the benchmark in µs, minus the clock's own cost; the most recent
// samples are kept (a ring of at least 50 passes). Counters are set by report().
class Timings {
 public:
  explicit Timings(std::size_t per_pass)
      : t_(std::max<std::size_t>(per_pass * 50, 20000)), overhead_(clock_overhead_us()) {}
  template <typename F>
  void time(F&& f) {
    const auto t0 = Clock::now();
    f();
    const auto t1 = Clock::now();
    t_[next_++ % t_.size()] =
        std::chrono::duration<double, std::micro>(t1 - t0).count() - overhead_;
  }
  struct Stats {
    double med = 0, mean = 0;
  };
  // Counters <prefix>med_us, <prefix>p99_us, <prefix>mean_us (and clock_us); returns med, mean.
  Stats report(benchmark::State& state, const std::string& prefix = "") {
    const std::size_t n = std::min(next_, t_.size());
    if (n == 0) return {};
    double sum = 0;
    for (std::size_t i = 0; i < n; ++i) sum += t_[i];
    std::sort(t_.begin(), t_.begin() + static_cast<std::ptrdiff_t>(n));
    const auto at = [&](double q) {
      return t_[std::min(n - 1, static_cast<std::size_t>(q * double(n)))];
    };
    const Stats st{at(0.5), sum / double(n)};  // the mean: a whole pass ÷ its QPs (steps)
    state.counters[prefix + "med_us"] = st.med;
    state.counters[prefix + "p99_us"] = at(0.99);
    state.counters[prefix + "mean_us"] = st.mean;
    state.counters["clock_us"] = overhead_;
    return st;
  }

 private:
  std::vector<double> t_;
  std::size_t next_ = 0;
  double overhead_;
};

// u = K_r r − K_x x (eq. (12)) at every state of the sequence.
template <typename Problem>
void unconstrained(benchmark::State& state, const Problem& p) {
  const auto mpc = p.unconstrained();
  typename Problem::Model::InputVector u;
  Timings t(p.x.size());
  for (auto _ : state)
    for (const auto& x : p.x) {
      t.time([&] { mpc.control(x, p.r, u); });
      benchmark::DoNotOptimize(u.data());
    }
  t.report(state);
}

// A QP solver over the whole sequence given (f_k, b_k); `cold` forgets the active set first.
template <typename Solver, typename Problem>
void solve_sequence(benchmark::State& state, const Problem& p, Solver& s, bool cold) {
  Vec U(p.U.front().size());
  Timings t(p.f.size());
  long long iterations = 0, solves = 0, failed = 0;
  for (auto _ : state)
    for (std::size_t k = 0; k < p.f.size(); ++k) {
      if constexpr (std::is_same_v<Solver, dmpc::DualActiveSetSolver<double>>)
        if (cold) s.reset_warm_start();
      dmpc::QpStatus st = dmpc::QpStatus::not_run;
      t.time([&] {
        st = s.solve(p.f[k], p.b[k]);
        U = s.solution();
      });
      benchmark::DoNotOptimize(U.data());
      failed += st != dmpc::QpStatus::optimal;
      iterations += s.iterations();
      ++solves;
    }
  t.report(state);
  state.counters["iter"] = double(iterations) / double(std::max(1LL, solves));
  state.counters["not_optimal"] = double(failed) / double(std::max(1LL, solves));
}

template <typename Problem>
void exact(benchmark::State& state, const Problem& p, bool cold) {
  const auto c = p.controller();
  dmpc::DualActiveSetSolver<double> s(c.qp_hessian(), c.constraints().A);
  solve_sequence(state, p, s, cold);
}

// The seed's iteration (SPP 6) with its default α, β and 200 iterations, warm started.
template <typename Problem>
void seed_iteration(benchmark::State& state, const Problem& p) {
  const auto c = p.controller();
  dmpc::LagrangianSettings<double> ls;
  ls.max_iterations = 200;
  ls.warm_start = true;
  dmpc::LagrangianSolver<double> s(c.qp_hessian(), c.constraints().A, ls);
  solve_sequence(state, p, s, false);
}

// Accelerated dual gradient projection to its default tolerances (1e-6 absolute), warm started.
template <typename Problem>
void dual_gradient(benchmark::State& state, const Problem& p) {
  const auto c = p.controller();
  dmpc::DualGradientSolver<double> s(c.qp_hessian(), c.constraints().A);
  solve_sequence(state, p, s, false);
}

// Controller::step(x_k, r): f and b update, solve, first block applied.
// With `with_solve`, each pass is followed by a copy of the Controller's solver, taken at the
// start of the pass, solving that pass's QPs (the f and b each step formed): solve_med_us,
// solve_p99_us, solve_mean_us, and per_solve_med / per_solve_mean = step ÷ solve, the step's own
// cost (issue 14's target: ≤ 1.15). The two alternate pass by pass, so a change of this shared
// machine's speed (it lasts seconds) cancels in the ratio; replay_differs counts passes whose
// last solution differs from the step's (0: the same QPs, the same warm starts).
template <typename Problem>
void full_step(benchmark::State& state, const Problem& p, bool with_solve = true) {
  auto c = p.controller();
  Timings t(p.x.size()), ts(p.x.size());
  std::vector<Vec> f(p.x.size()), b(p.x.size());
  long long differ = 0;
  for (auto _ : state) {
    std::optional<std::decay_t<decltype(c.solver())>> s;
    if (with_solve) s.emplace(c.solver());  // its warm start is the step's at this point
    for (std::size_t k = 0; k < p.x.size(); ++k) {
      t.time([&] { c.step(p.x[k], p.r); });
      benchmark::DoNotOptimize(c.input().data());
      if (with_solve) {
        f[k] = c.f();
        b[k] = c.b();
      }
    }
    if (!with_solve) continue;
    for (std::size_t k = 0; k < p.x.size(); ++k) ts.time([&] { s->solve(f[k], b[k]); });
    differ += s->solution() != c.solver().solution();
  }
  const auto step = t.report(state);
  state.counters["bytes"] = double(c.memory_bytes());
  if (!with_solve) return;
  const auto solve = ts.report(state, "solve_");
  state.counters["per_solve_med"] = solve.med > 0 ? step.med / solve.med : 0;
  state.counters["per_solve_mean"] = solve.mean > 0 ? step.mean / solve.mean : 0;
  state.counters["replay_differs"] = double(differ);
}

template <typename Problem>
void construction(benchmark::State& state, const Problem& p) {
  for (auto _ : state) {
    auto c = p.controller();
    benchmark::DoNotOptimize(&c);
  }
}

// Controller::update_model: W, Z, the predicted rows, H and the factorisation rebuilt for a new
// (Φ, Γ, C) — alternating between the problem's model and a copy with Φ, Γ scaled by 1.001 (the
// same structure), a step in between so that each update is followed by a solve.
template <typename Problem>
void model_update(benchmark::State& state, const Problem& p) {
  auto c = p.controller();
  c.enable_model_updates();
  const auto& m0 = p.constraints.model();
  const typename Problem::Model::StateMatrix Phi1 = 1.001 * m0.Phi();
  const typename Problem::Model::InputMatrix Gamma1 = 1.001 * m0.Gamma();
  Timings t(p.x.size());
  long long failed = 0, updates = 0;
  for (auto _ : state)
    for (std::size_t k = 0; k < p.x.size(); ++k) {
      bool ok = false;
      t.time([&] {
        ok = k % 2 ? c.update_model(m0.Phi(), m0.Gamma(), m0.C())
                   : c.update_model(Phi1, Gamma1, m0.C());
      });
      failed += !ok;
      ++updates;
      c.step(p.x[k], p.r);
    }
  t.report(state);
  state.counters["not_updated"] = double(failed) / double(std::max(1LL, updates));
}

// TrackingMpc::step(y, r) on a design whose QP is the problem's (same horizons, limits and an
// equivalent cost), in closed loop with the linear plant: the estimator's correction, the
// target, the Controller's step and the estimator's prediction (see tracking_step below).
struct TrackingCase {
  dmpc::TrackingDesign<double> design;
  Mat Phi, Gamma, C;
  Vec r, x0;
  int steps;
};
TrackingCase tracking_p1() {
  const example::WangPlant plant;
  const auto model = dmpc::c2d(plant.A, plant.B, plant.C, 0.1);
  dmpc::TrackingDesign<double> d(model, 3, 3);  // P1: Q = 1 on y, 0.01 on u, −0.3 ≤ u ≤ 0.5
  d.weights(Mat::Identity(1, 1), 0.01 * Mat::Identity(1, 1), Mat::Zero(1, 1));
  d.input_limits(-0.3, 0.5);
  return {d, model.Phi(), model.Gamma(), model.C(), Vec::Ones(1), Vec::Zero(2), 100};
}
TrackingCase tracking_p2() {
  const double pi = example::kPi;
  Eigen::Matrix4d A;  // as make_p2
  A << 0, 1, 0, 0, 5.0449, 0, -0.9992, 0, 0, 0, 0, 1, -6.9367, 0, 0, 0;
  Eigen::Matrix<double, 4, 2> B;
  B << 0, 0, 0.0455, 0, 0, 0, 0, 0.3333;
  Eigen::Matrix<double, 2, 4> C;
  C << 1, 0, 0, 0, 0, 0, 1, 0;
  const auto dz = dmpc::c2d(A, B, 0.05);
  dmpc::TrackingDesign<double> d(dmpc::DiscreteModel<double, 4, 2, 2>(dz.Phi, dz.Gamma, C, 0.05),
                                 25, 25);  // P2: Q = 5 I on y, 0.05 I on Δu, 1 ≤ r ≤ 2
  d.weights(5 * Mat::Identity(2, 2), Mat::Zero(2, 2), 0.05 * Mat::Identity(2, 2));
  d.output_limits(Eigen::Vector2d(-10 * pi, 1), Eigen::Vector2d(10 * pi, 2));
  Vec x0 = Vec::Zero(4);
  x0(2) = 1.2;
  return {d, dz.Phi, dz.Gamma, C, Eigen::Vector2d(pi / 4, 2), x0, 200};
}
TrackingCase tracking_p3() {
  const auto [A, B] = dmpc_bench::masses_continuous();
  const auto model = dmpc::c2d(A, B, Eigen::Matrix<double, 12, 12>::Identity(), 0.5);
  dmpc::TrackingDesign<double> d(model, 30, 30);  // P3: Q = I, R = I, |u| ≤ 0.5, |x| ≤ 4
  d.weights(Mat::Identity(12, 12), Mat::Identity(3, 3), Mat::Zero(3, 3));
  d.input_limits(-0.5, 0.5);
  d.state_limits(-4.0, 4.0);
  return {d, model.Phi(), model.Gamma(), model.C(), Vec::Zero(12), Vec::Zero(12), 100};
}
// Each pass: the closed loop of TrackingMpc::step (timed: med_us, p99_us, mean_us), then the
// inner Controller — a copy of controller() taken before the first step — stepped on the very
// QPs of that pass, the (prediction_state(), cost_reference()) of each step (timed: inner_med_us,
// inner_p99_us, inner_mean_us). per_inner_med / per_inner_mean = tracking ÷ inner: the layer's
// cost (estimator, target, z) on the same QP. The two alternate pass by pass (milliseconds), so
// a change of this shared machine's speed, which lasts seconds, cancels in the ratio.
void tracking_step(benchmark::State& state, const TrackingCase& tc) {
  const auto w = dmpc_bench::masses_disturbance(tc.steps);
  Timings t(std::size_t(tc.steps)), ti(std::size_t(tc.steps));
  Vec x(tc.x0.size()), y(tc.C.rows()), xn(tc.x0.size());
  std::vector<Vec> z(std::size_t(tc.steps)), ref(std::size_t(tc.steps));
  long long failed = 0, steps = 0, differ = 0;
  std::size_t bytes = 0;
  for (auto _ : state) {
    dmpc::TrackingMpc<double> mpc(tc.design);
    auto inner = mpc.controller();
    bytes = mpc.memory_bytes();
    x = tc.x0;
    for (int k = 0; k < tc.steps; ++k) {
      y.noalias() = tc.C * x;
      dmpc::QpStatus st = dmpc::QpStatus::not_run;
      t.time([&] { st = mpc.step(y, tc.r); });
      failed += st != dmpc::QpStatus::optimal;
      ++steps;
      z[std::size_t(k)] = mpc.prediction_state();
      ref[std::size_t(k)] = mpc.cost_reference();
      xn.noalias() = tc.Phi * x;
      xn.noalias() += tc.Gamma * mpc.input();
      if (x.size() == 12) xn += w[std::size_t(k)];  // P3's velocity disturbance
      x.swap(xn);
    }
    const Vec u_last = mpc.input();
    for (std::size_t k = 0; k < z.size(); ++k) ti.time([&] { inner.step(z[k], ref[k]); });
    // The same QPs: the same last input, to rounding (a fused step forms f by one product).
    differ +=
        (inner.input() - u_last).cwiseAbs().maxCoeff() > 1e-12 * (1 + u_last.cwiseAbs().maxCoeff());
  }
  const auto step = t.report(state), in = ti.report(state, "inner_");
  state.counters["per_inner_med"] = in.med > 0 ? step.med / in.med : 0;
  state.counters["per_inner_mean"] = in.mean > 0 ? step.mean / in.mean : 0;
  state.counters["not_optimal"] = double(failed) / double(std::max(1LL, steps));
  state.counters["replay_differs"] = double(differ);
  state.counters["bytes"] = double(bytes);
}

// P3 with horizon T = state.range(0): per-step time (counters), construction time (µs, median
// of 5 builds) and the controller's memory (bytes, reported by the library).
void p3_scaling(benchmark::State& state) {
  const auto& p = p3(int(state.range(0)));
  std::vector<double> build;
  for (int i = 0; i < 5; ++i) {
    const auto t0 = Clock::now();
    auto c = p.controller();
    benchmark::DoNotOptimize(&c);
    build.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  std::sort(build.begin(), build.end());
  full_step(state, p, false);
  state.counters["construct_us"] = build[build.size() / 2];
}

void register_all() {
  benchmark::RegisterBenchmark("P1/unconstrained",
                               [](benchmark::State& s) { unconstrained(s, p1()); });
  benchmark::RegisterBenchmark("P2/unconstrained",
                               [](benchmark::State& s) { unconstrained(s, p2()); });
  benchmark::RegisterBenchmark("P3/unconstrained",
                               [](benchmark::State& s) { unconstrained(s, p3()); });
  benchmark::RegisterBenchmark("P1/exact_warm", [](benchmark::State& s) { exact(s, p1(), false); });
  benchmark::RegisterBenchmark("P2/exact_warm", [](benchmark::State& s) { exact(s, p2(), false); });
  benchmark::RegisterBenchmark("P3/exact_warm", [](benchmark::State& s) { exact(s, p3(), false); });
  benchmark::RegisterBenchmark("P1/exact_cold", [](benchmark::State& s) { exact(s, p1(), true); });
  benchmark::RegisterBenchmark("P2/exact_cold", [](benchmark::State& s) { exact(s, p2(), true); });
  benchmark::RegisterBenchmark("P3/exact_cold", [](benchmark::State& s) { exact(s, p3(), true); });
  benchmark::RegisterBenchmark("P1/step", [](benchmark::State& s) { full_step(s, p1()); });
  benchmark::RegisterBenchmark("P2/step", [](benchmark::State& s) { full_step(s, p2()); });
  benchmark::RegisterBenchmark("P3/step", [](benchmark::State& s) { full_step(s, p3()); });
  benchmark::RegisterBenchmark("P1/seed_200", [](benchmark::State& s) { seed_iteration(s, p1()); });
  benchmark::RegisterBenchmark("P2/seed_200", [](benchmark::State& s) { seed_iteration(s, p2()); });
  benchmark::RegisterBenchmark("P3/seed_200", [](benchmark::State& s) { seed_iteration(s, p3()); });
  benchmark::RegisterBenchmark("P1/dual_gradient",
                               [](benchmark::State& s) { dual_gradient(s, p1()); });
  benchmark::RegisterBenchmark("P2/dual_gradient",
                               [](benchmark::State& s) { dual_gradient(s, p2()); });
  benchmark::RegisterBenchmark("P3/dual_gradient",
                               [](benchmark::State& s) { dual_gradient(s, p3()); });
  benchmark::RegisterBenchmark("P1/construct", [](benchmark::State& s) {
    construction(s, p1());
  })->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("P2/construct", [](benchmark::State& s) {
    construction(s, p2());
  })->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("P3/construct", [](benchmark::State& s) {
    construction(s, p3());
  })->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("P1/model_update",
                               [](benchmark::State& s) { model_update(s, p1()); });
  benchmark::RegisterBenchmark("P2/model_update",
                               [](benchmark::State& s) { model_update(s, p2()); });
  benchmark::RegisterBenchmark("P3/model_update",
                               [](benchmark::State& s) { model_update(s, p3()); });
  benchmark::RegisterBenchmark("P1/tracking_step", [](benchmark::State& s) {
    static const TrackingCase tc = tracking_p1();
    tracking_step(s, tc);
  });
  benchmark::RegisterBenchmark("P2/tracking_step", [](benchmark::State& s) {
    static const TrackingCase tc = tracking_p2();
    tracking_step(s, tc);
  });
  benchmark::RegisterBenchmark("P3/tracking_step", [](benchmark::State& s) {
    static const TrackingCase tc = tracking_p3();
    tracking_step(s, tc);
  });
  benchmark::RegisterBenchmark("P3/scaling", p3_scaling)
      ->Arg(10)
      ->Arg(20)
      ->Arg(30)
      ->Arg(60)
      ->Arg(100)
      ->Unit(benchmark::kMicrosecond);
}

}  // namespace

int main(int argc, char** argv) {
  register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
