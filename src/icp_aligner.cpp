#include "laser_node/icp_aligner.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/exceptions.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/default_convergence_criteria.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation.h>
#include <pcl/registration/transformation_estimation_2D.h>
#include <pcl/search/kdtree.h>

#include <Eigen/Eigenvalues>
#include <nanoflann.hpp>

#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace laser_node {
namespace {

// PointNormal in both modes: one instantiation of everything, and the target
// carries its line normals for point-to-line.
using Point = pcl::PointNormal;
using Cloud = pcl::PointCloud<Point>;
using Criteria = pcl::registration::DefaultConvergenceCriteria<float>;

// 2D k-d tree over x, y of a cloud; immutable once built, so one target's
// index serves concurrent alignments. All points lie on z = 0, so 2D is exact.
class Index2D {
 public:
  explicit Index2D(const Cloud& cloud) : adaptor_{&xy_} {
    xy_.reserve(cloud.size());
    for (const Point& p : cloud) xy_.push_back({p.x, p.y});
    tree_ = std::make_unique<Tree>(2, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(8));
  }
  Index2D(const Index2D&) = delete;
  Index2D& operator=(const Index2D&) = delete;

  std::size_t size() const { return xy_.size(); }

  // Up to k nearest within sqrt(max_sqr); a bound prunes the far queries
  // (walls and clutter the target does not have) early.
  std::size_t knn(const Point& p, std::size_t k, std::uint32_t* idx, float* d2,
                  float max_sqr) const {
    nanoflann::KNNResultSet<float, std::uint32_t> result(k);
    result.init(idx, d2);
    d2[k - 1] = max_sqr;
    const float q[2] = {p.x, p.y};
    tree_->findNeighbors(result, q, nanoflann::SearchParams());
    return result.size();
  }

  void radius(const Point& p, double r, bool sorted,
              std::vector<std::pair<std::uint32_t, float>>& found) const {
    const float q[2] = {p.x, p.y};
    nanoflann::SearchParams params;
    params.sorted = sorted;
    tree_->radiusSearch(q, static_cast<float>(r * r), found, params);
  }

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

// PCL's search interface over an Index2D: PCL's KdTreeFLANN costs ~6x
// nanoflann per nearest-neighbour pass on these clouds. PCL 1.13's
// Registration takes a pcl::search::KdTree, not any Search, hence the base
// class; its FLANN tree is never built. Cheap to make per call around a
// shared index, so each call can set its own distance bound.
class NanoflannSearch2D : public pcl::search::KdTree<Point> {
 public:
  NanoflannSearch2D() : pcl::search::KdTree<Point>(true) {}
  NanoflannSearch2D(const Cloud::ConstPtr& cloud, std::shared_ptr<const Index2D> index)
      : pcl::search::KdTree<Point>(true), index_(std::move(index)) {
    input_ = cloud;
  }

  void setInputCloud(const PointCloudConstPtr& cloud,
                     const IndicesConstPtr& indices = IndicesConstPtr()) override {
    input_ = cloud;
    indices_ = indices;
    if (indices) {
      Cloud subset(*cloud, *indices);
      index_ = std::make_shared<Index2D>(subset);
    } else {
      index_ = std::make_shared<Index2D>(*cloud);
    }
  }

  // Neighbours farther than this are not reported: PCL's correspondence
  // estimation rejects them anyway. Must be off (the default) for
  // getFitnessScore(), which has no distance limit.
  void setMaxDistance(double d) {
    max_sqr_ = std::isfinite(d) ? float(d * d) : std::numeric_limits<float>::max();
  }

  int nearestKSearch(const Point& p, int k, pcl::Indices& indices,
                     std::vector<float>& sqr_distances) const override {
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

  int radiusSearch(const Point& p, double radius, pcl::Indices& indices,
                   std::vector<float>& sqr_distances, unsigned int max_nn = 0) const override {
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

  const std::shared_ptr<const Index2D>& index() const { return index_; }

 private:
  pcl::index_t map(std::uint32_t i) const {
    return indices_ ? (*indices_)[i] : static_cast<pcl::index_t>(i);
  }

  std::shared_ptr<const Index2D> index_;
  float max_sqr_ = std::numeric_limits<float>::max();
};

// Linearised point-to-line least squares in x, y, yaw: PCL's point-to-plane
// LLS restricted to the plane. The 6-DoF version is singular on flat clouds
// (z, roll and pitch are unobserved); this one has 3 unknowns and one
// Gauss-Newton step per ICP iteration, as PCL's LLS does.
class PointToLine2D : public pcl::registration::TransformationEstimation<Point, Point, float> {
  using Pair = std::pair<std::size_t, std::size_t>;

 public:
  void estimateRigidTransformation(const Cloud& src, const Cloud& tgt,
                                   Matrix4& t) const override {
    solve(src.size(), [](std::size_t i) { return Pair(i, i); }, src, tgt, t);
  }
  void estimateRigidTransformation(const Cloud& src, const pcl::Indices& is, const Cloud& tgt,
                                   Matrix4& t) const override {
    solve(is.size(), [&](std::size_t i) { return Pair(is[i], i); },
          src, tgt, t);
  }
  void estimateRigidTransformation(const Cloud& src, const pcl::Indices& is, const Cloud& tgt,
                                   const pcl::Indices& it, Matrix4& t) const override {
    solve(is.size(),
          [&](std::size_t i) { return Pair(is[i], it[i]); },
          src, tgt, t);
  }
  void estimateRigidTransformation(const Cloud& src, const Cloud& tgt,
                                   const pcl::Correspondences& c, Matrix4& t) const override {
    solve(c.size(),
          [&](std::size_t i) {
            return Pair(c[i].index_query, c[i].index_match);
          },
          src, tgt, t);
  }

 private:
  template <typename PairAt>
  static void solve(std::size_t n, PairAt pair_at, const Cloud& src, const Cloud& tgt,
                    Matrix4& t) {
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < n; ++k) {
      const auto [i, j] = pair_at(k);
      const Point& p = src[i];
      const Point& q = tgt[j];
      const double nx = q.normal_x, ny = q.normal_y;
      const Eigen::Vector3d row(nx, ny, ny * p.x - nx * p.y);
      ata.noalias() += row * row.transpose();
      atb += row * (nx * (p.x - q.x) + ny * (p.y - q.y));
    }
    // Pseudo-inverse: a direction the geometry does not constrain (along a
    // lone straight wall) stays where the guess put it instead of blowing up.
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(ata);
    const Eigen::Vector3d ev = eig.eigenvalues();
    Eigen::Vector3d inv = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k)
      if (ev(k) > 1e-9 * std::max(ev(2), 1e-12)) inv(k) = 1.0 / ev(k);
    const Eigen::Vector3d x =
        -(eig.eigenvectors() * inv.asDiagonal() * eig.eigenvectors().transpose()) * atb;
    const double c = std::cos(x(2)), s = std::sin(x(2));
    t.setIdentity();
    t(0, 0) = float(c);
    t(0, 1) = float(-s);
    t(1, 0) = float(s);
    t(1, 1) = float(c);
    t(0, 3) = float(x(0));
    t(1, 3) = float(x(1));
  }
};

class PlanarIcp : public pcl::IterativeClosestPoint<Point, Point, float> {
 public:
  int iterations() const { return nr_iterations_; }
  Criteria::ConvergenceState state() const { return convergence_criteria_->getConvergenceState(); }

 protected:
  void computeTransformation(PointCloudSource& output, const Matrix4& guess) override {
    // PCL keeps the previous call's last MSE in the criteria, so the next
    // alignment whose first MSE happens to be close stops after one iteration.
    convergence_criteria_.reset(new Criteria(nr_iterations_, transformation_, *correspondences_));
    pcl::IterativeClosestPoint<Point, Point, float>::computeTransformation(output, guess);
  }
};

Cloud::Ptr toCloud(const PointsRef& points, const char* what) {
  if (points.cols() != 2 && points.cols() != 3)
    throw std::invalid_argument(std::string(what) + " must have 2 or 3 columns (x, y[, z]), got " +
                                std::to_string(points.cols()));
  if (points.rows() == 0) throw std::invalid_argument(std::string(what) + " is empty");
  if (!points.allFinite())
    throw std::invalid_argument(std::string(what) + " contains NaN or infinite coordinates");
  Cloud::Ptr cloud(new Cloud);
  cloud->resize(points.rows());
  for (Eigen::Index i = 0; i < points.rows(); ++i) {
    Point& p = (*cloud)[i];
    p.x = float(points(i, 0));
    p.y = float(points(i, 1));
    p.z = 0.f;  // planar: a z column is ignored
    p.normal_x = p.normal_y = p.normal_z = p.curvature = 0.f;
  }
  return cloud;
}

Cloud::Ptr voxelize(const Cloud::Ptr& cloud, double leaf) {
  if (leaf <= 0.0) return cloud;
  pcl::VoxelGrid<Point> grid;
  grid.setInputCloud(cloud);
  grid.setLeafSize(float(leaf), float(leaf), float(leaf));
  grid.setDownsampleAllData(false);
  Cloud::Ptr out(new Cloud);
  grid.filter(*out);
  for (Point& p : *out) p.normal_x = p.normal_y = p.normal_z = p.curvature = 0.f;
  return out;
}

void requireEnough(const Cloud& cloud, const char* what) {
  if (cloud.size() < 3)
    throw std::invalid_argument(std::string(what) + " has " + std::to_string(cloud.size()) +
                                " point(s) after filtering; ICP needs at least 3");
}

// Normal of the line through each point's neighbours within `radius` (2D PCA),
// facing the sensor origin, and the point moved onto that line. Without the
// move, a dense noisy target has a nearest neighbour on the same side of the
// line as the noisy source point, which hides part of the offset and makes
// ICP creep (tens of iterations for 3 cm). An isolated point keeps a zero
// normal: it then constrains nothing in point-to-line.
void estimateLineNormals(Cloud& cloud, const NanoflannSearch2D& tree, double radius) {
  const Cloud raw = cloud;
  pcl::Indices nn;
  std::vector<float> d2;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    Point& p = cloud[i];
    p.normal_x = p.normal_y = p.normal_z = p.curvature = 0.f;
    if (tree.radiusSearch(raw[i], radius, nn, d2) < 2) continue;
    double mx = 0, my = 0;
    for (pcl::index_t j : nn) {
      mx += raw[j].x;
      my += raw[j].y;
    }
    mx /= nn.size();
    my /= nn.size();
    double sxx = 0, sxy = 0, syy = 0;
    for (pcl::index_t j : nn) {
      const double dx = raw[j].x - mx, dy = raw[j].y - my;
      sxx += dx * dx;
      sxy += dx * dy;
      syy += dy * dy;
    }
    if (sxx + syy <= 1e-12) continue;
    const double along = 0.5 * std::atan2(2 * sxy, sxx - syy);  // major axis
    double nx = -std::sin(along), ny = std::cos(along);
    if (nx * p.x + ny * p.y > 0) {
      nx = -nx;
      ny = -ny;
    }
    const double half = 0.5 * (sxx + syy);
    const double dev = std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
    const double off = nx * (p.x - mx) + ny * (p.y - my);
    p.x = float(p.x - off * nx);
    p.y = float(p.y - off * ny);
    p.normal_x = float(nx);
    p.normal_y = float(ny);
    p.curvature = float((half - dev) / (sxx + syy));
  }
}

Eigen::Matrix4d checkedGuess(const Eigen::Matrix4d& guess) {
  if (!guess.allFinite()) throw std::invalid_argument("initial_guess contains NaN or inf");
  return projectToPlanar(guess);
}

Eigen::Matrix4d planarInverse(const Eigen::Matrix4d& t) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<2, 2>() = t.topLeftCorner<2, 2>().transpose();
  inv.block<2, 1>(0, 3) = -inv.topLeftCorner<2, 2>() * t.block<2, 1>(0, 3);
  return inv;
}

bool criterionMet(Criteria::ConvergenceState s) {
  return s == Criteria::CONVERGENCE_CRITERIA_TRANSFORM ||
         s == Criteria::CONVERGENCE_CRITERIA_ABS_MSE || s == Criteria::CONVERGENCE_CRITERIA_REL_MSE;
}

}  // namespace

struct IcpAligner::Target {
  Cloud::Ptr cloud;
  std::shared_ptr<const Index2D> index;
};

namespace {

struct Run {
  Eigen::Matrix4d transform;
  bool converged;
  int iterations;
  double source_fitness;  // PCL's getFitnessScore (source side); NaN if not asked
};

Run runIcp(const IcpConfig& cfg, const Cloud::Ptr& source, const Cloud::Ptr& target,
           const std::shared_ptr<const Index2D>& index, const Eigen::Matrix4d& guess,
           bool warm_start, bool want_fitness) {
  // PCL's closed-form point-to-point fit in the plane: the 3D SVD turns a
  // reflection of a flat cloud into a 180 deg roll instead.
  auto point_to_point =
      std::make_shared<pcl::registration::TransformationEstimation2D<Point, Point, float>>();
  auto fine = cfg.metric == IcpMetric::PointToLine
                  ? pcl::registration::TransformationEstimation<Point, Point, float>::Ptr(
                        std::make_shared<PointToLine2D>())
                  : point_to_point;
  struct Stage {
    double distance;
    int iterations;
    pcl::registration::TransformationEstimation<Point, Point, float>::Ptr estimation;
  };
  std::vector<Stage> stages;
  if (!warm_start)
    for (double d : cfg.coarse_distances)
      stages.push_back({d, std::min(cfg.coarse_max_iterations, cfg.max_iterations), point_to_point});
  stages.push_back({cfg.max_correspondence_distance, cfg.max_iterations, fine});

  auto tree = std::make_shared<NanoflannSearch2D>(target, index);
  PlanarIcp icp;
  icp.setSearchMethodTarget(tree, true);  // built once with the target
  icp.setInputTarget(target);
  icp.setInputSource(source);
  icp.setTransformationEpsilon(cfg.transformation_epsilon);
  icp.setEuclideanFitnessEpsilon(cfg.euclidean_fitness_epsilon);

  Eigen::Matrix4f current = guess.cast<float>();
  Cloud aligned;
  Run run{guess, false, 0, std::numeric_limits<double>::quiet_NaN()};
  for (const Stage& stage : stages) {
    icp.setTransformationEstimation(stage.estimation);
    icp.setMaximumIterations(stage.iterations);
    icp.setMaxCorrespondenceDistance(stage.distance);
    tree->setMaxDistance(stage.distance);
    icp.align(aligned, current);
    run.iterations += icp.iterations();
    const auto state = icp.state();
    if (state == Criteria::CONVERGENCE_CRITERIA_NO_CORRESPONDENCES) {
      run.converged = false;
      break;
    }
    current = projectToPlanar(icp.getFinalTransformation().cast<double>()).cast<float>();
    run.converged = criterionMet(state);
  }
  run.transform = projectToPlanar(current.cast<double>());
  tree->setMaxDistance(std::numeric_limits<double>::infinity());
  if (want_fitness) run.source_fitness = icp.getFitnessScore(cfg.fitness_max_range);
  return run;
}

IcpResult toResult(const Run& run, double fitness, double inlier_fraction) {
  return IcpResult{run.transform, fitness, std::sqrt(fitness), run.converged, run.iterations,
                   inlier_fraction};
}

}  // namespace

IcpAligner::IcpAligner(IcpConfig config) : config_(std::move(config)) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (config_.max_iterations < 1) throw std::invalid_argument("max_iterations must be >= 1");
  if (!(config_.transformation_epsilon >= 0) || !std::isfinite(config_.transformation_epsilon))
    throw std::invalid_argument("transformation_epsilon must be finite and >= 0");
  if (!(config_.fitness_max_range > 0))
    throw std::invalid_argument("fitness_max_range must be > 0 [m] (inf: no limit)");
  if (!std::isfinite(config_.euclidean_fitness_epsilon))
    throw std::invalid_argument("euclidean_fitness_epsilon must be finite");
  if (!positive(config_.max_correspondence_distance))
    throw std::invalid_argument("max_correspondence_distance must be > 0 [m]");
  for (double d : config_.coarse_distances)
    if (!positive(d)) throw std::invalid_argument("coarse_distances must all be > 0 [m]");
  if (config_.coarse_max_iterations < 1)
    throw std::invalid_argument("coarse_max_iterations must be >= 1");
  if (!positive(config_.normal_radius)) throw std::invalid_argument("normal_radius must be > 0 [m]");
  if (!(config_.voxel_size >= 0) || !std::isfinite(config_.voxel_size))
    throw std::invalid_argument("voxel_size must be >= 0 [m] (0 = no filter)");
}

IcpAligner::~IcpAligner() = default;

std::shared_ptr<const IcpAligner::Target> IcpAligner::makeTarget(const PointsRef& points,
                                                                 const PointsRef* normals) const {
  auto target = std::make_shared<Target>();
  target->cloud = voxelize(toCloud(points, "target"), config_.voxel_size);
  requireEnough(*target->cloud, "target");
  target->index = std::make_shared<Index2D>(*target->cloud);
  if (normals) {
    if (config_.metric != IcpMetric::PointToLine)
      throw std::invalid_argument("target_normals need metric point_to_line");
    if (config_.voxel_size > 0)
      throw std::invalid_argument("target_normals need voxel_size 0: the filter would move the points");
    if (normals->rows() != points.rows() || (normals->cols() != 2 && normals->cols() != 3))
      throw std::invalid_argument("target_normals must have shape (" + std::to_string(points.rows()) +
                                  ", 2) like the target, got (" + std::to_string(normals->rows()) +
                                  ", " + std::to_string(normals->cols()) + ")");
    for (Eigen::Index i = 0; i < normals->rows(); ++i) {
      const double nx = (*normals)(i, 0), ny = (*normals)(i, 1);
      const double length = std::hypot(nx, ny);
      if (!std::isfinite(length) || (length != 0.0 && std::abs(length - 1.0) > 1e-3))
        throw std::invalid_argument("target_normals row " + std::to_string(i) +
                                    " is neither a unit vector nor zero");
      Point& p = (*target->cloud)[i];
      p.normal_x = float(nx);
      p.normal_y = float(ny);
    }
    return target;
  }
  if (config_.metric == IcpMetric::PointToLine) {
    estimateLineNormals(*target->cloud, NanoflannSearch2D(target->cloud, target->index),
                        config_.normal_radius);
    target->index = std::make_shared<Index2D>(*target->cloud);  // the points moved
  }
  return target;
}

void IcpAligner::setTarget(const PointsRef& target) {
  auto built = makeTarget(target);
  std::lock_guard<std::mutex> lock(mutex_);
  target_ = std::move(built);
}

std::shared_ptr<const IcpAligner::Target> IcpAligner::currentTarget() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!target_) throw std::invalid_argument("no target: call set_target() first");
  return target_;
}

bool IcpAligner::hasTarget() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bool(target_);
}

Points3 IcpAligner::targetPoints() const {
  auto t = currentTarget();
  Points3 out(t->cloud->size(), 3);
  for (std::size_t i = 0; i < t->cloud->size(); ++i)
    out.row(i) << (*t->cloud)[i].x, (*t->cloud)[i].y, (*t->cloud)[i].z;
  return out;
}

Points3 IcpAligner::targetNormals() const {
  auto t = currentTarget();
  Points3 out(t->cloud->size(), 3);
  for (std::size_t i = 0; i < t->cloud->size(); ++i)
    out.row(i) << (*t->cloud)[i].normal_x, (*t->cloud)[i].normal_y, (*t->cloud)[i].normal_z;
  return out;
}

namespace {

// Source checks and filtering, then ICP onto the target `target_of()` gives:
// the guess and the source are checked first, so a bad one is named first.
template <typename TargetOf>
IcpResult alignSourceOnto(const IcpConfig& config, const PointsRef& source, const Eigen::Matrix4d& guess,
                          bool warm_start, TargetOf target_of) {
  const Eigen::Matrix4d g = checkedGuess(guess);
  Cloud::Ptr src = voxelize(toCloud(source, "source"), config.voxel_size);
  requireEnough(*src, "source");
  const auto tgt = target_of();
  const Run run = runIcp(config, src, tgt->cloud, tgt->index, g, warm_start, true);
  return toResult(run, run.source_fitness, std::numeric_limits<double>::quiet_NaN());
}

}  // namespace

IcpResult IcpAligner::align(const PointsRef& source, const PointsRef& target,
                            const Eigen::Matrix4d& guess, bool warm_start) const {
  return alignSourceOnto(config_, source, guess, warm_start, [&] { return makeTarget(target); });
}

IcpResult IcpAligner::alignWithNormals(const PointsRef& source, const PointsRef& target,
                                       const PointsRef& target_normals, const Eigen::Matrix4d& guess,
                                       bool warm_start) const {
  return alignSourceOnto(config_, source, guess, warm_start,
                         [&] { return makeTarget(target, &target_normals); });
}

IcpResult IcpAligner::alignToTarget(const PointsRef& source, const Eigen::Matrix4d& guess,
                                    bool warm_start) const {
  return alignSourceOnto(config_, source, guess, warm_start, [&] { return currentTarget(); });
}

IcpResult IcpAligner::alignReferenceOnto(const PointsRef& live, const Eigen::Matrix4d& guess,
                                         bool warm_start) const {
  const Eigen::Matrix4d g = checkedGuess(guess);
  Cloud::Ptr src = voxelize(toCloud(live, "live"), config_.voxel_size);
  requireEnough(*src, "live");
  auto ref = currentTarget();
  Run run = runIcp(config_, src, ref->cloud, ref->index, planarInverse(g), warm_start, false);
  run.transform = planarInverse(run.transform);

  // getFitnessScore()'s definition with the roles swapped: as if the
  // reference had been aligned onto the live cloud.
  const NanoflannSearch2D live_tree(src, std::make_shared<Index2D>(*src));
  const Eigen::Matrix2d r = run.transform.topLeftCorner<2, 2>();
  const Eigen::Vector2d t = run.transform.block<2, 1>(0, 3);
  pcl::Indices nn(1);
  std::vector<float> d2(1);
  // With a finite fitness_max_range, parts of the reference hidden from
  // the robot (occluded, out of view) do not count as a bad fit; the share
  // of the reference that has a partner says how much of it is seen.
  const double max_sqr = config_.fitness_max_range * config_.fitness_max_range;
  double sum = 0;
  std::size_t seen = 0;
  Point q;
  for (const Point& p : *ref->cloud) {
    const Eigen::Vector2d x = r * Eigen::Vector2d(p.x, p.y) + t;
    q.x = float(x(0));
    q.y = float(x(1));
    live_tree.nearestKSearch(q, 1, nn, d2);
    if (d2[0] <= max_sqr) {
      sum += d2[0];
      ++seen;
    }
  }
  const double fitness = seen ? sum / double(seen) : std::numeric_limits<double>::infinity();
  return toResult(run, fitness, double(seen) / double(ref->cloud->size()));
}

Eigen::Matrix4d projectToPlanar(const Eigen::Matrix4d& transform) {
  const double yaw = std::atan2(transform(1, 0) - transform(0, 1), transform(0, 0) + transform(1, 1));
  Eigen::Matrix4d out = Eigen::Matrix4d::Identity();
  out(0, 0) = out(1, 1) = std::cos(yaw);
  out(1, 0) = std::sin(yaw);
  out(0, 1) = -out(1, 0);
  out(0, 3) = transform(0, 3);
  out(1, 3) = transform(1, 3);
  return out;
}

// PCL sizes its buffer from the header before it looks at the file, so a
// header announcing billions of points is an out-of-memory kill, not an
// error. Check what the header announces against what the file holds first.
void checkDeclaredSize(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw PcdError("cannot be opened");
  const std::uint64_t file_size = static_cast<std::uint64_t>(in.tellg());
  in.seekg(0);
  std::uint64_t width = 0, height = 1, point_size = 0, fields = 0;
  std::vector<std::uint64_t> sizes, counts;
  std::string line, data;
  while (data.empty() && std::getline(in, line) && in.tellg() < (1 << 20)) {
    std::istringstream words(line);
    std::string key;
    words >> key;
    std::uint64_t v;
    if (key == "WIDTH") words >> width;
    else if (key == "HEIGHT") words >> height;
    else if (key == "SIZE") while (words >> v) sizes.push_back(v);
    else if (key == "COUNT") while (words >> v) counts.push_back(v);
    else if (key == "DATA") words >> data;
  }
  if (data.empty()) throw PcdError("not a PCD file (no DATA line in the header)");
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    point_size += sizes[i] * (i < counts.size() ? counts[i] : 1);
    fields += i < counts.size() ? counts[i] : 1;
  }
  const std::uint64_t limit = std::uint64_t(1) << 40;
  if (width > limit || height > limit || point_size > 4096)
    throw PcdError("the header's WIDTH/HEIGHT/SIZE are absurd");
  const std::uint64_t points = width * height, announced = points * point_size;
  const std::uint64_t left = file_size - std::min<std::uint64_t>(file_size, std::uint64_t(in.tellg()));
  // ascii: at least one digit and a separator per value; LZF expands at most ~100x
  const bool fits = data == "binary"              ? announced <= left
                    : data == "binary_compressed" ? announced <= 100 * left
                                                  : points * fields * 2 <= left + 1;
  if (!fits)
    throw PcdError("the header announces " + std::to_string(points) + " points but the file (" +
                   std::to_string(file_size) + " bytes) cannot hold them: truncated or corrupt");
}

Points3 readPcd(const std::string& path) {
  checkDeclaredSize(path);
  pcl::PCDReader reader;
  pcl::PCLPointCloud2 header;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = 0;
  unsigned int data_offset = 0;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  try {
    if (reader.readHeader(path, header, origin, orientation, version, data_type, data_offset) < 0)
      throw PcdError("not a PCD file, or its header is malformed");
    for (const char* name : {"x", "y", "z"}) {
      if (pcl::getFieldIndex(header, name) < 0) {
        std::ostringstream fields;
        for (const auto& f : header.fields) fields << ' ' << f.name;
        throw PcdError(std::string("has no field '") + name + "' (fields:" + fields.str() + ")");
      }
    }
    if (reader.read(path, cloud) < 0)
      throw PcdError("the point data is corrupt or shorter than the header says");
  } catch (const pcl::PCLException& e) {
    throw PcdError(std::string("PCL could not read it: ") + e.what());
  } catch (const std::bad_alloc&) {
    throw PcdError("the header announces more points than fit in memory");
  }
  Points3 out(cloud.size(), 3);
  for (std::size_t i = 0; i < cloud.size(); ++i) out.row(i) << cloud[i].x, cloud[i].y, cloud[i].z;
  return out;
}

void writePcd(const std::string& path, const PointsRef& points, bool binary) {
  if (points.cols() != 2 && points.cols() != 3)
    throw std::invalid_argument("points must have 2 or 3 columns, got " +
                                std::to_string(points.cols()));
  if (points.rows() == 0) throw std::invalid_argument("points is empty");
  if (!points.allFinite()) throw std::invalid_argument("points contains NaN or inf");
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.resize(points.rows());
  for (Eigen::Index i = 0; i < points.rows(); ++i)
    cloud[i] = pcl::PointXYZ(float(points(i, 0)), float(points(i, 1)),
                             points.cols() == 3 ? float(points(i, 2)) : 0.f);
  cloud.width = static_cast<std::uint32_t>(cloud.size());
  cloud.height = 1;
  cloud.is_dense = true;
  pcl::PCDWriter writer;
  int rc;
  try {
    // 9 significant digits round-trip a float exactly.
    rc = binary ? writer.writeBinary(path, cloud) : writer.writeASCII(path, cloud, 9);
  } catch (const pcl::PCLException& e) {
    throw PcdError(e.what());
  }
  if (rc < 0) throw PcdError("PCL could not write the file");
}

}  // namespace laser_node
