// The PCL cloud every ICP stage works on.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

namespace laser_node {

// PointNormal in both metrics: one instantiation of everything, and the
// target carries its line normals for point-to-line. Every point lies on
// z = 0 (the scans are planar).
using Point = pcl::PointNormal;
using Cloud = pcl::PointCloud<Point>;

}  // namespace laser_node
