// PCD files of planar clouds (the calibration's reference), through pcl::io.
#pragma once

#include <stdexcept>
#include <string>

#include "laser_node/points.h"

namespace laser_node {

class PcdError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// PCD v0.7 through pcl::io, fields x y z (float32). Errors throw PcdError.
Points3 readPcd(const std::string& path);
void writePcd(const std::string& path, const PointsRef& points, bool binary);

}  // namespace laser_node
