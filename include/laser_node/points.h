// Point arrays as the binding hands them over from numpy, shared by the
// aligner and PCD I/O.
#pragma once

#include <Eigen/Core>

namespace laser_node {

// (N, 2) or (N, 3), row-major, as numpy holds them: read without a copy.
using RowPoints = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using PointsRef = Eigen::Ref<const RowPoints>;
using Points3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

}  // namespace laser_node
