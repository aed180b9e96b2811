#pragma once
/// \file
/// \brief The type aliases every dmpc header uses, in one place.

#include <Eigen/Core>

#include "dmpc/detail/instantiation.hpp"

namespace dmpc {

/// Index type of every dimension (Eigen's).
using Index = Eigen::Index;

/// Marks a size as known only at run time (Eigen's).
inline constexpr int Dynamic = Eigen::Dynamic;

/// Matrix whose rows and columns are both set at run time.
template <typename Scalar>
using MatrixX = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
/// Column vector whose length is set at run time.
template <typename Scalar>
using VectorX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

namespace detail {
/// Sum of two compile-time sizes: Dynamic if either is.
constexpr int add_sizes(int a, int b) {
  return (a == Eigen::Dynamic || b == Eigen::Dynamic) ? Eigen::Dynamic : a + b;
}
}  // namespace detail

}  // namespace dmpc
