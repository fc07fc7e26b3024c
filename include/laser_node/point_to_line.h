// Point-to-line ICP in the plane: the target's 2D line normals and the
// transformation estimate that uses them.
#pragma once

#include <pcl/registration/transformation_estimation.h>

#include <cstddef>

#include "laser_node/nanoflann_search.h"
#include "laser_node/planar_cloud.h"

namespace laser_node {

// Linearised point-to-line least squares in x, y, yaw: PCL's point-to-plane
// LLS restricted to the plane. The 6-DoF version is singular on flat clouds
// (z, roll and pitch are unobserved); this one has 3 unknowns and one
// Gauss-Newton step per ICP iteration, as PCL's LLS does.
class PointToLine2D : public pcl::registration::TransformationEstimation<Point, Point, float> {
 public:
  void estimateRigidTransformation(const Cloud& src, const Cloud& tgt, Matrix4& t) const override;
  void estimateRigidTransformation(const Cloud& src, const pcl::Indices& is, const Cloud& tgt,
                                   Matrix4& t) const override;
  void estimateRigidTransformation(const Cloud& src, const pcl::Indices& is, const Cloud& tgt,
                                   const pcl::Indices& it, Matrix4& t) const override;
  void estimateRigidTransformation(const Cloud& src, const Cloud& tgt,
                                   const pcl::Correspondences& c, Matrix4& t) const override;
};

// Normal of the line through each point's neighbours within `radius` (2D PCA),
// facing the sensor origin, and the point moved onto that line. Without the
// move, a dense noisy target has a nearest neighbour on the same side of the
// line as the noisy source point, which hides part of the offset and makes
// ICP creep (tens of iterations for 3 cm). An isolated point keeps a zero
// normal: it then constrains nothing in point-to-line.
void estimateLineNormals(Cloud& cloud, const NanoflannSearch2D& tree, double radius);

}  // namespace laser_node
