// Real-time property: after construction, a control step allocates no heap memory, for fixed and
// dynamic sizes. This translation unit replaces the global operator new/delete and interposes
// glibc's malloc family (Eigen allocates with std::malloc, not operator new), so every heap
// allocation made anywhere in the process is counted.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include <dmpc/dmpc.hpp>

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
