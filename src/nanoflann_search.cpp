#include "laser_node/nanoflann_search.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace laser_node {

Index2D::Index2D(const Cloud& cloud) : adaptor_{&xy_} {
  xy_.reserve(cloud.size());
  for (const Point& p : cloud) xy_.push_back({p.x, p.y});
  tree_ = std::make_unique<Tree>(2, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(8));
}

std::size_t Index2D::knn(const Point& p, std::size_t k, std::uint32_t* idx, float* d2,
                         float max_sqr) const {
  nanoflann::KNNResultSet<float, std::uint32_t> result(k);
  result.init(idx, d2);
  d2[k - 1] = max_sqr;
  const float q[2] = {p.x, p.y};
  tree_->findNeighbors(result, q, nanoflann::SearchParams());
  return result.size();
}

void Index2D::radius(const Point& p, double r, bool sorted,
                     std::vector<std::pair<std::uint32_t, float>>& found) const {
  const float q[2] = {p.x, p.y};
  nanoflann::SearchParams params;
  params.sorted = sorted;
  tree_->radiusSearch(q, static_cast<float>(r * r), found, params);
}

bool Index2D::nearest(float x, float y, float max_sqr, std::uint32_t hint, std::uint32_t& idx,
                      float& d2) const {
  float bound = max_sqr;
  if (hint < xy_.size()) {
    const float dx = x - xy_[hint][0], dy = y - xy_[hint][1];
    const float h = dx * dx + dy * dy;
    // A little above the hint's distance, so that rounding in the search's own
    // sum cannot leave the hint itself out.
    bound = std::min(bound, h + h * 1e-4f + std::numeric_limits<float>::min());
  }
  nanoflann::KNNResultSet<float, std::uint32_t> result(1);
  result.init(&idx, &d2);
  d2 = bound;
  const float q[2] = {x, y};
  tree_->findNeighbors(result, q, nanoflann::SearchParams());
  return result.size() > 0;
}

HintedCorrespondences::HintedCorrespondences(std::shared_ptr<const Index2D> target_index)
    : index_(std::move(target_index)) {
  corr_name_ = "HintedCorrespondences";
}

void HintedCorrespondences::determineCorrespondences(pcl::Correspondences& correspondences,
                                                     double max_distance) {
  const Cloud& source = *input_;
  previous_.resize(source.size(), Index2D::kNone);
  // PCL's CorrespondenceEstimation through NanoflannSearch2D::setMaxDistance:
  // the search keeps points below float(d^2), PCL then those within d^2.
  const float max_sqr = std::isfinite(max_distance) ? float(max_distance * max_distance)
                                                    : std::numeric_limits<float>::max();
  const double max_dist_sqr = max_distance * max_distance;
  correspondences.resize(source.size());
  std::size_t n = 0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    std::uint32_t j;
    float d2;
    if (!index_->nearest(source[i].x, source[i].y, max_sqr, previous_[i], j, d2) ||
        d2 > max_dist_sqr) {
      previous_[i] = Index2D::kNone;
      continue;
    }
    previous_[i] = j;
    correspondences[n++] = pcl::Correspondence(int(i), int(j), d2);
  }
  correspondences.resize(n);
}

void HintedCorrespondences::determineReciprocalCorrespondences(pcl::Correspondences&, double) {
  throw std::logic_error("HintedCorrespondences: reciprocal correspondences are not implemented");
}

pcl::registration::CorrespondenceEstimationBase<Point, Point, float>::Ptr
HintedCorrespondences::clone() const {
  return std::make_shared<HintedCorrespondences>(*this);
}

NanoflannSearch2D::NanoflannSearch2D(const Cloud::ConstPtr& cloud,
                                     std::shared_ptr<const Index2D> index)
    : pcl::search::KdTree<Point>(true), index_(std::move(index)) {
  input_ = cloud;
}

void NanoflannSearch2D::setInputCloud(const PointCloudConstPtr& cloud,
                                      const IndicesConstPtr& indices) {
  input_ = cloud;
  indices_ = indices;
  if (indices) {
    Cloud subset(*cloud, *indices);
    index_ = std::make_shared<Index2D>(subset);
  } else {
    index_ = std::make_shared<Index2D>(*cloud);
  }
}

void NanoflannSearch2D::setMaxDistance(double d) {
  max_sqr_ = std::isfinite(d) ? float(d * d) : std::numeric_limits<float>::max();
}

int NanoflannSearch2D::nearestKSearch(const Point& p, int k, pcl::Indices& indices,
                                      std::vector<float>& sqr_distances) const {
  k = std::min<int>(k, static_cast<int>(index_ ? index_->size() : 0));
  if (k <= 0) {
    indices.clear();
    sqr_distances.clear();
    return 0;
  }
  std::uint32_t one;
  std::vector<std::uint32_t> many(k > 1 ? k : 0);
  std::uint32_t* found = k > 1 ? many.data() : &one;
  indices.resize(k);
  sqr_distances.resize(k);
  const std::size_t n = index_->knn(p, k, found, sqr_distances.data(), max_sqr_);
  if (n == 0) {
    // PCL reads element 0 whatever the count: make it a rejected pair.
    indices[0] = 0;
    sqr_distances[0] = std::numeric_limits<float>::max();
    return 0;
  }
  for (std::size_t j = 0; j < n; ++j) indices[j] = map(found[j]);
  indices.resize(n);
  sqr_distances.resize(n);
  return static_cast<int>(n);
}

int NanoflannSearch2D::radiusSearch(const Point& p, double radius, pcl::Indices& indices,
                                    std::vector<float>& sqr_distances, unsigned int max_nn) const {
  std::vector<std::pair<std::uint32_t, float>> found;
  index_->radius(p, radius, sorted_results_, found);
  if (max_nn > 0 && found.size() > max_nn) found.resize(max_nn);
  indices.resize(found.size());
  sqr_distances.resize(found.size());
  for (std::size_t j = 0; j < found.size(); ++j) {
    indices[j] = map(found[j].first);
    sqr_distances[j] = found[j].second;
  }
  return static_cast<int>(found.size());
}

}  // namespace laser_node
