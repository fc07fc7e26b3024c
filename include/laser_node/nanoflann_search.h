// The correspondence search behind the ICP: a nanoflann 2D k-d tree behind
// PCL's search interface.
#pragma once

#include <pcl/search/kdtree.h>

#include <nanoflann.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

#include "laser_node/planar_cloud.h"

namespace laser_node {

// 2D k-d tree over x, y of a cloud; immutable once built, so one target's
// index serves concurrent alignments. All points lie on z = 0, so 2D is exact.
class Index2D {
 public:
  explicit Index2D(const Cloud& cloud);
  Index2D(const Index2D&) = delete;
  Index2D& operator=(const Index2D&) = delete;

  std::size_t size() const { return xy_.size(); }

  // Up to k nearest within sqrt(max_sqr); a bound prunes the far queries
  // (walls and clutter the target does not have) early.
  std::size_t knn(const Point& p, std::size_t k, std::uint32_t* idx, float* d2, float max_sqr) const;

  void radius(const Point& p, double r, bool sorted,
              std::vector<std::pair<std::uint32_t, float>>& found) const;

 private:
  struct Adaptor {
    const std::vector<std::array<float, 2>>* xy;
    std::size_t kdtree_get_point_count() const { return xy->size(); }
    float kdtree_get_pt(std::size_t i, std::size_t d) const { return (*xy)[i][d]; }
    template <class Box>
    bool kdtree_get_bbox(Box&) const { return false; }
  };
  using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Adaptor>,
                                                   Adaptor, 2, std::uint32_t>;
  std::vector<std::array<float, 2>> xy_;
  Adaptor adaptor_;
  std::unique_ptr<Tree> tree_;
};

// PCL's search interface over an Index2D: PCL's KdTreeFLANN is several times
// slower than nanoflann per nearest-neighbour pass on these small 2D clouds. PCL 1.13's
// Registration takes a pcl::search::KdTree, not any Search, hence the base
// class; its FLANN tree is never built. Cheap to make per call around a
// shared index, so each call can set its own distance bound.
class NanoflannSearch2D : public pcl::search::KdTree<Point> {
 public:
  NanoflannSearch2D(const Cloud::ConstPtr& cloud, std::shared_ptr<const Index2D> index);

  void setInputCloud(const PointCloudConstPtr& cloud,
                     const IndicesConstPtr& indices = IndicesConstPtr()) override;

  // Neighbours farther than this are not reported: PCL's correspondence
  // estimation rejects them anyway. Must be off (the default) for
  // getFitnessScore(), which has no distance limit.
  void setMaxDistance(double d);

  int nearestKSearch(const Point& p, int k, pcl::Indices& indices,
                     std::vector<float>& sqr_distances) const override;

  int radiusSearch(const Point& p, double radius, pcl::Indices& indices,
                   std::vector<float>& sqr_distances, unsigned int max_nn = 0) const override;

 private:
  pcl::index_t map(std::uint32_t i) const {
    return indices_ ? (*indices_)[i] : static_cast<pcl::index_t>(i);
  }

  std::shared_ptr<const Index2D> index_;
  float max_sqr_ = std::numeric_limits<float>::max();
};

}  // namespace laser_node
