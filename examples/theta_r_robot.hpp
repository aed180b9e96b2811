#pragma once
// The θ-r robot manipulator of Example 4, exactly as the seed's MATLAB loop writes it:
//   θ̈ = (u1 − 2 m2 r ṙ θ̇ − g cos θ (m1 r1 + m2 r)) / (m1 r1² + m2 r²)
//   r̈ = r θ̇² − g sin θ + u2 / m2
// State x = (θ, θ̇, r, ṙ), input u = (torque u1 [N m], force u2 [N]), output y = (θ, r).
//
// Parameters: the seed does not list them. From its printed u_e = [113.1371; 21.2132] and B
// (B(4,2) = 0.3333 = 1/m2, B(2,1) = 0.0455 = 1/(m1 r1² + m2 r²), u_e2 = m2 g sin θ,
// u_e1 = g cos θ (m1 r1 + m2 r) at θ = π/4, r = 2):
//   m2 = 3 kg, g = 10 m/s², m1 r1 = 10, m1 r1² = 10  ⇒  m1 = 10 kg, r1 = 1 m.
// These reproduce u_e and B to the 4 printed decimals, but not three entries of the printed A:
// the seed's A(2,1) = 5.0449, A(2,3) = −0.9992, A(4,1) = −6.9367 are the Jacobian of the same
// model with g = 9.81, evaluated at the printed (g = 10) u_e (where that model is not at rest);
// the g = 10 model gives 5.1426, −0.9642, −7.0711. No single g fits both. See docs/errata.md.
#include <Eigen/Core>
#include <cmath>

namespace example {

struct ThetaRRobot {
  double m1 = 10, r1 = 1, m2 = 3, g = 10;

  /// ẋ = f(x, u); generic in the scalar so AutoDiff can linearise it.
  template <typename X, typename U>
  Eigen::Matrix<typename X::Scalar, 4, 1> operator()(const X& x, const U& u) const {
    using T = typename X::Scalar;
    using std::cos;
    using std::sin;
    const T numf = -2 * m2 * x(1) * x(2) * x(3) - g * cos(x(0)) * (m1 * r1 + m2 * x(2)) + u(0);
    const T denf = m1 * r1 * r1 + m2 * x(2) * x(2);
    Eigen::Matrix<T, 4, 1> xdot;
    xdot << x(1), numf / denf, x(3), x(1) * x(1) * x(2) - g * sin(x(0)) + u(1) / m2;
    return xdot;
  }
};

inline const double kPi = 3.14159265358979323846;

}  // namespace example
