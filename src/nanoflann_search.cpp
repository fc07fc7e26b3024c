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

NearestGrid2D::NearestGrid2D(const Index2D& index, double distance) : distance_(distance) {
  const std::size_t n = index.size();
  xy_.resize(n);
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  for (std::size_t i = 0; i < n; ++i) {
    xy_[i] = index.xy(i);
    for (int k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], double(xy_[i][k]));
      hi[k] = std::max(hi[k], double(xy_[i][k]));
    }
  }
  // Cells of an eighth of the distance hold a few candidates each; at most
  // 4 million cells (16 MB of offsets), coarser on a wide cloud.
  cell_ = std::max(distance / 8, 0.005);
  for (;;) {
    x0_ = lo[0] - distance - cell_;
    y0_ = lo[1] - distance - cell_;
    nx_ = long((hi[0] + distance + cell_ - x0_) / cell_) + 1;
    ny_ = long((hi[1] + distance + cell_ - y0_) / cell_) + 1;
    if (double(nx_) * double(ny_) <= 4e6) break;
    cell_ *= 2;
  }
  // Only cells within `distance` of a point can hold a pair.
  std::vector<char> near(std::size_t(nx_ * ny_), 0);
  for (const auto& p : xy_) {
    const long ix0 = long((p[0] - distance - x0_) / cell_), ix1 = long((p[0] + distance - x0_) / cell_);
    const long iy0 = long((p[1] - distance - y0_) / cell_), iy1 = long((p[1] + distance - y0_) / cell_);
    for (long iy = std::max(iy0, 0L); iy <= std::min(iy1, ny_ - 1); ++iy)
      for (long ix = std::max(ix0, 0L); ix <= std::min(ix1, nx_ - 1); ++ix) near[iy * nx_ + ix] = 1;
  }
  // Cell rectangle R around centre c, half side s, half diagonal h. Any
  // point's farthest distance from R bounds every query's nearest distance
  // (U); the nearest point of a query in R then lies within min(U, distance)
  // of R, and within that + h of c. The margin covers float rounding.
  const double s = cell_ / 2, h = cell_ * std::sqrt(0.5), margin = 1e-5;
  begin_.assign(std::size_t(nx_ * ny_) + 1, 0);
  std::uint32_t hint = Index2D::kNone;
  std::vector<std::pair<std::uint32_t, float>> found;
  Point centre;
  for (long k = 0; k < nx_ * ny_; ++k) {
    begin_[k] = std::uint32_t(candidates_.size());
    if (!near[k]) continue;
    const double cx = x0_ + (double(k % nx_) + 0.5) * cell_, cy = y0_ + (double(k / nx_) + 0.5) * cell_;
    std::uint32_t p0;
    float d2;
    index.nearest(float(cx), float(cy), std::numeric_limits<float>::max(), hint, p0, d2);
    hint = p0;
    const double r0 = std::sqrt(double(d2));
    if (r0 - h > distance + margin) continue;
    centre.x = float(cx);
    centre.y = float(cy);
    index.radius(centre, std::min(r0 + h, distance) + h + margin, false, found);
    double bound = r0 + h;
    for (const auto& f : found) {
      const double ax = std::abs(xy_[f.first][0] - cx) + s, ay = std::abs(xy_[f.first][1] - cy) + s;
      bound = std::min(bound, std::sqrt(ax * ax + ay * ay));
    }
    const double limit = std::min(bound, distance) + margin;
    const std::size_t first = candidates_.size();
    for (const auto& f : found) {
      const double ax = std::max(std::abs(xy_[f.first][0] - cx) - s, 0.0);
      const double ay = std::max(std::abs(xy_[f.first][1] - cy) - s, 0.0);
      if (ax * ax + ay * ay <= limit * limit) candidates_.push_back(f.first);
    }
    std::sort(candidates_.begin() + first, candidates_.end());
  }
  begin_[std::size_t(nx_ * ny_)] = std::uint32_t(candidates_.size());
}

bool NearestGrid2D::nearest(float x, float y, float max_sqr, std::uint32_t& idx, float& d2) const {
  const double fx = (double(x) - x0_) / cell_, fy = (double(y) - y0_) / cell_;
  if (!(fx >= 0 && fy >= 0 && fx < double(nx_) && fy < double(ny_))) return false;
  const std::size_t k = std::size_t(long(fy) * nx_ + long(fx));
  float best = max_sqr;
  bool any = false;
  for (std::uint32_t c = begin_[k]; c < begin_[k + 1]; ++c) {
    const std::uint32_t j = candidates_[c];
    const float dx = x - xy_[j][0], dy = y - xy_[j][1];
    const float e = dx * dx + dy * dy;
    if (e < best) {
      best = e;
      idx = j;
      any = true;
    }
  }
  if (any) d2 = best;
  return any;
}

BucketGrid2D::BucketGrid2D(const Cloud& cloud, double cell, const std::array<double, 2>& lo,
                           const std::array<double, 2>& hi)
    : cell_(cell) {
  for (;;) {  // at most a million cells, coarser on a wide cloud
    x0_ = lo[0];
    y0_ = lo[1];
    nx_ = long((hi[0] - x0_) / cell_) + 1;
    ny_ = long((hi[1] - y0_) / cell_) + 1;
    if (double(nx_) * double(ny_) <= 1e6) break;
    cell_ *= 2;
  }
  const std::size_t cells = std::size_t(nx_ * ny_);
  constexpr std::uint32_t kOutside = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> cell_of(cloud.size(), kOutside);
  begin_.assign(cells + 1, 0);
  std::size_t kept = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double x = cloud[i].x, y = cloud[i].y;
    if (!(x >= lo[0] && x <= hi[0] && y >= lo[1] && y <= hi[1])) continue;
    const long ix = std::min(long((x - x0_) / cell_), nx_ - 1);
    const long iy = std::min(long((y - y0_) / cell_), ny_ - 1);
    cell_of[i] = std::uint32_t(iy * nx_ + ix);
    ++begin_[cell_of[i] + 1];
    ++kept;
  }
  for (std::size_t k = 0; k < cells; ++k) begin_[k + 1] += begin_[k];
  index_.resize(kept);
  xy_.resize(kept);
  std::vector<std::uint32_t> next(begin_.begin(), begin_.end() - 1);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cell_of[i] == kOutside) continue;
    const std::uint32_t slot = next[cell_of[i]]++;
    index_[slot] = std::uint32_t(i);
    xy_[slot] = {cloud[i].x, cloud[i].y};
  }
}

bool BucketGrid2D::nearest(float x, float y, float bound_sqr, std::uint32_t& idx, float& d2) const {
  const double r = std::sqrt(double(bound_sqr)) + 1e-5;  // the margin covers float rounding
  const long ix0 = std::max(long(std::floor((double(x) - r - x0_) / cell_)), 0L);
  const long ix1 = std::min(long(std::floor((double(x) + r - x0_) / cell_)), nx_ - 1);
  const long iy0 = std::max(long(std::floor((double(y) - r - y0_) / cell_)), 0L);
  const long iy1 = std::min(long(std::floor((double(y) + r - y0_) / cell_)), ny_ - 1);
  float best = bound_sqr;
  bool any = false;
  for (long iy = iy0; iy <= iy1; ++iy)
    for (long ix = ix0; ix <= ix1; ++ix) {
      const std::size_t k = std::size_t(iy * nx_ + ix);
      for (std::uint32_t c = begin_[k]; c < begin_[k + 1]; ++c) {
        const float dx = x - xy_[c][0], dy = y - xy_[c][1];
        const float e = dx * dx + dy * dy;
        if (e < best) {
          best = e;
          idx = index_[c];
          any = true;
        }
      }
    }
  if (any) d2 = best;
  return any;
}

HintedCorrespondences::HintedCorrespondences(std::shared_ptr<const Index2D> target_index,
                                             std::shared_ptr<const NearestGrid2D> grid)
    : index_(std::move(target_index)), grid_(std::move(grid)) {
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
  const NearestGrid2D* grid = grid_ && max_distance <= grid_->distance() ? grid_.get() : nullptr;
  correspondences.resize(source.size());
  std::size_t n = 0;
  for (std::size_t i = 0; i < source.size(); ++i) {
    std::uint32_t j;
    float d2;
    const bool found = grid ? grid->nearest(source[i].x, source[i].y, max_sqr, j, d2)
                            : index_->nearest(source[i].x, source[i].y, max_sqr, previous_[i], j, d2);
    if (!found || d2 > max_dist_sqr) {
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
