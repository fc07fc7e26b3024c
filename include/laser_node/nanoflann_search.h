// The nearest-point searches behind the ICP: a nanoflann 2D k-d tree (also
// behind PCL's search interface), the reference's grid of nearest points, a
// per-frame bucket grid, and the correspondence estimation that uses them.
#pragma once

#include <pcl/registration/correspondence_estimation.h>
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

  // No point: the `hint` of a search that has none.
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

  // The nearest point (index `idx`, squared distance `d2`) closer than
  // sqrt(max_sqr); false if none. `hint` (or kNone) is a point expected
  // close, such as the query's nearest point of the last ICP iteration: the
  // search is bounded by its distance first, which prunes most of the tree.
  // The bound only prunes: the point found is the one the search without a
  // hint finds (nanoflann breaks ties by index, in the same traversal order).
  bool nearest(float x, float y, float max_sqr, std::uint32_t hint, std::uint32_t& idx,
               float& d2) const;

  const std::array<float, 2>& xy(std::size_t i) const { return xy_[i]; }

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

// The nearest point of a fixed cloud to any query within `distance` of it,
// from a grid of small square cells, each listing the points that can be
// nearest to a query in it (within `distance`): a query reads one cell's few
// candidates instead of descending the k-d tree. Built once for a cloud that
// many alignments search (the reference), at the final stage's distance; a
// query gives the point the k-d tree gives (the least squared distance, the
// same float sum; an exact tie goes to the lower index).
class NearestGrid2D {
 public:
  NearestGrid2D(const Index2D& index, double distance);

  double distance() const { return distance_; }

  // As Index2D::nearest without a hint, for max_sqr <= distance^2.
  bool nearest(float x, float y, float max_sqr, std::uint32_t& idx, float& d2) const;

 private:
  double distance_;
  double x0_, y0_, cell_;  // [m] the grid's corner and cell side
  long nx_, ny_;
  std::vector<std::uint32_t> begin_;       // cell k's candidates: [begin_[k], begin_[k + 1])
  std::vector<std::uint32_t> candidates_;  // point indices, ascending within a cell
  std::vector<std::array<float, 2>> xy_;
};

// A cloud's points in square cells, sorted in one pass: cheaper to build per
// frame than a k-d tree, and as quick to search within a short bound (the
// fitness's partners, hinted). x and y as the cloud holds them. Only the
// points within the box [lo, hi] are kept: a search finds them all if its
// query and bound lie in that box.
class BucketGrid2D {
 public:
  BucketGrid2D(const Cloud& cloud, double cell, const std::array<double, 2>& lo,
               const std::array<double, 2>& hi);

  // The least squared distance below bound_sqr from (x, y) to a point (the
  // same float sum as Index2D's), with the point's index; false if none.
  // Reads every cell within sqrt(bound_sqr): for short bounds.
  bool nearest(float x, float y, float bound_sqr, std::uint32_t& idx, float& d2) const;

 private:
  double x0_, y0_, cell_;  // [m] the grid's corner and cell side
  long nx_, ny_;
  std::vector<std::uint32_t> begin_;      // cell k's points: [begin_[k], begin_[k + 1]) of the two below
  std::vector<std::uint32_t> index_;      // their indices in the cloud
  std::vector<std::array<float, 2>> xy_;  // their x, y
};

// PCL's correspondence estimation for the ICP over an Index2D of the target:
// the nearest target point of every source point within the stage's
// distance, the pairs PCL's CorrespondenceEstimation gives through
// NanoflannSearch2D, in the same order. A stage within the target's
// NearestGrid2D distance reads the grid; any other search is hinted with the
// point's pair of the previous iteration (Index2D::nearest): the source moves
// by one ICP step between iterations, so its nearest target point is the same
// or one close by. One instance serves the stages of one alignment (the
// source's indices stay the same).
class HintedCorrespondences
    : public pcl::registration::CorrespondenceEstimationBase<Point, Point, float> {
 public:
  // `grid`, optional: the target's NearestGrid2D, for the stages whose
  // distance it covers.
  HintedCorrespondences(std::shared_ptr<const Index2D> target_index,
                        std::shared_ptr<const NearestGrid2D> grid);

  void determineCorrespondences(pcl::Correspondences& correspondences,
                                double max_distance) override;
  // Not used by the ICP here (no reciprocal correspondences).
  void determineReciprocalCorrespondences(pcl::Correspondences& correspondences,
                                          double max_distance) override;
  pcl::registration::CorrespondenceEstimationBase<Point, Point, float>::Ptr clone() const override;

 private:
  std::shared_ptr<const Index2D> index_;
  std::shared_ptr<const NearestGrid2D> grid_;
  std::vector<std::uint32_t> previous_;  // each source point's last pair, or Index2D::kNone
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
