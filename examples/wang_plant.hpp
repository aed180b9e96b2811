#pragma once
// The plant (24) of Examples 2 and 3 (Wang's test system): x' = A x + B u, y = C x.
#include <Eigen/Core>

namespace example {
struct WangPlant {
  Eigen::Matrix2d A = (Eigen::Matrix2d() << -0.1, -3.0, 1.0, 0.0).finished();
  Eigen::Vector2d B = Eigen::Vector2d(1.0, 0.0);
  Eigen::RowVector2d C = Eigen::RowVector2d(0.0, 10.0);
};
}  // namespace example
