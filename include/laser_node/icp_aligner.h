// Planar ICP for docking with 2D laser scans, over pcl::IterativeClosestPoint.
//
// Every cloud is flattened onto z = 0 and every transform is a rotation about z
// plus an x/y translation: the scans are planar, and PCL's 3D defaults
// misbehave on flat clouds (degenerate normals/covariances, free z/roll/pitch).
#pragma once

#include <Eigen/Core>

#include <memory>
#include <mutex>
#include <vector>

#include "laser_node/points.h"

namespace laser_node {

enum class IcpMetric { PointToPoint, PointToLine };

// No defaults here: the binding sets every field from laser_node.icp.IcpParams,
// the one place they are declared (with units and ranges).
struct IcpConfig {
  int max_iterations;                  // of the final stage (and a cap on the coarse ones)
  double transformation_epsilon;       // PCL's: squared translation step [m^2]
  double euclidean_fitness_epsilon;    // PCL's: relative change of the MSE
  double max_correspondence_distance;  // [m] of the final stage
  // [m] point-to-point stages run before the final one: long pairs pull in a
  // far start, the final short ones ignore clutter. Point-to-point because
  // its basin on the right-angle dock is wider: point-to-line pairs slide
  // along boards and walls into 45/90 deg aliases from 1 m / 30 deg.
  std::vector<double> coarse_distances;
  int coarse_max_iterations;  // per coarse stage; they need not converge
  IcpMetric metric;
  double normal_radius;  // [m] neighbourhood of the 2D line fit
  double voxel_size;     // [m] VoxelGrid leaf, 0 = no filter
  // [m] PCL's getFitnessScore(max_range): only points with a partner this
  // close count. Infinite is PCL's getFitnessScore().
  double fitness_max_range;
};

struct IcpResult {
  Eigen::Matrix4d transform;  // maps source points onto the target
  double fitness_score;       // PCL's getFitnessScore(): mean squared NN distance [m^2]
  double rms;                 // sqrt(fitness_score) [m]
  bool converged;             // a convergence criterion was met before max_iterations
  int iterations;             // summed over the stages
  double inlier_fraction;     // share of the fitness points with a partner within fitness_max_range
};

// Configure once, align many times. A config out of range, and a cloud with
// too few points after the voxel filter, throw std::invalid_argument; the rest
// of the input is taken as the binding checked it (icp_module.cpp). const
// methods may run concurrently; setReference swaps the reference atomically.
class IcpAligner {
 public:
  explicit IcpAligner(IcpConfig config);
  ~IcpAligner();

  // The fixed cloud that later clouds are aligned with (the dock reference):
  // filtered, its search tree and normals built once. It is the ICP target
  // of alignToReference and alignReferenceOnto.
  void setReference(const PointsRef& reference);
  bool hasReference() const;
  Points3 referencePoints() const;   // after the voxel filter (and, point-to-line, moved onto its lines)
  Points3 referenceNormals() const;  // zeros in point-to-point mode

  // warm_start: the guess is already close (the previous frame's result):
  // skip the coarse stages.
  IcpResult align(const PointsRef& source, const PointsRef& target,
                  const Eigen::Matrix4d& guess, bool warm_start) const;
  // Point-to-line with the caller's line model of the target: each target
  // point's unit normal (a zero row constrains nothing), used as given
  // instead of the local fits within normal_radius; the target points are
  // used as given too. Needs metric PointToLine and no voxel filter.
  IcpResult alignWithNormals(const PointsRef& source, const PointsRef& target,
                             const PointsRef& target_normals, const Eigen::Matrix4d& guess,
                             bool warm_start) const;
  // `source` onto the reference: the result maps source points onto it.
  IcpResult alignToReference(const PointsRef& source, const Eigen::Matrix4d& guess,
                             bool warm_start) const;

  // The docking pattern: aligns `live` onto the reference (cheap, its tree
  // is built) and returns the inverse, i.e. the pose of the reference in the
  // live frame. guess and result both map reference points into the live
  // frame; the fitness is measured from the reference's side (reference
  // points against the live cloud), so clutter in the live cloud outside the
  // reference does not count against it.
  IcpResult alignReferenceOnto(const PointsRef& live, const Eigen::Matrix4d& guess,
                               bool warm_start) const;

  // A cloud prepared as an ICP target (icp_aligner.cpp), opaque outside it.
  struct Target;

 private:
  // `what` names the cloud in errors.
  std::shared_ptr<const Target> makeTarget(const PointsRef& points, const char* what,
                                           const PointsRef* normals = nullptr) const;
  std::shared_ptr<const Target> currentReference() const;

  IcpConfig config_;
  mutable std::mutex mutex_;
  std::shared_ptr<const Target> reference_;
};

}  // namespace laser_node
