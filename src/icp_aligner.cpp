#include "laser_node/icp_aligner.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/registration/default_convergence_criteria.h>
#include <pcl/registration/icp.h>
#include <pcl/registration/transformation_estimation.h>
#include <pcl/registration/transformation_estimation_2D.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "laser_node/nanoflann_search.h"
#include "laser_node/planar_cloud.h"
#include "laser_node/point_to_line.h"

namespace laser_node {
namespace {

using Criteria = pcl::registration::DefaultConvergenceCriteria<float>;

class PlanarIcp : public pcl::IterativeClosestPoint<Point, Point, float> {
 public:
  int iterations() const { return nr_iterations_; }
  // The pairs of the last iteration (source index -> target index).
  const pcl::Correspondences& pairs() const { return *correspondences_; }
  Criteria::ConvergenceState state() const { return convergence_criteria_->getConvergenceState(); }

 protected:
  void computeTransformation(PointCloudSource& output, const Matrix4& guess) override {
    // PCL keeps the previous call's last MSE in the criteria, so the next
    // alignment whose first MSE happens to be close stops after one iteration.
    convergence_criteria_.reset(new Criteria(nr_iterations_, transformation_, *correspondences_));
    pcl::IterativeClosestPoint<Point, Point, float>::computeTransformation(output, guess);
  }

  // PCL's transformCloud, planar: every transform here is a rotation about z
  // plus an x/y translation (the estimators, the guess and their products),
  // so z stays 0, and the source's normals are zero (toCloud, voxelize) and
  // read by neither estimator. x and y get PCL's own sums: t00 x + t01 y,
  // then + t03 (z = 0, w = 1 add nothing).
  void transformCloud(const PointCloudSource& input, PointCloudSource& output,
                      const Matrix4& transform) override {
    const float t00 = transform(0, 0), t01 = transform(0, 1), t03 = transform(0, 3);
    const float t10 = transform(1, 0), t11 = transform(1, 1), t13 = transform(1, 3);
    for (std::size_t i = 0; i < input.size(); ++i) {
      const float x = input[i].x, y = input[i].y;
      output[i].x = (t00 * x + t01 * y) + t03;
      output[i].y = (t10 * x + t11 * y) + t13;
    }
  }
};

// The binding has checked the arrays (shape, point count, NaN: icp_module.cpp).
// Only what would read outside the array is guarded again here, for a C++
// caller; from Python it cannot be reached.
Cloud::Ptr toCloud(const PointsRef& points, const char* what) {
  if (points.cols() != 2 && points.cols() != 3)
    throw std::invalid_argument(std::string(what) + " must have 2 or 3 columns (x, y[, z]), got " +
                                std::to_string(points.cols()));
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

// Nearest rotation about z plus x/y translation.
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

// A cloud prepared as an ICP target: filtered, with its tree (and normals).
// The reference is one, kept; align() makes one per call.
struct IcpAligner::Target {
  Cloud::Ptr cloud;
  std::shared_ptr<const Index2D> index;
  // The reference's only: its nearest points at the final stage's distance
  // (a per-call target is searched too few times to pay for it).
  std::shared_ptr<const NearestGrid2D> grid;
};

namespace {

struct Run {
  Eigen::Matrix4d transform;
  bool converged;
  int iterations;
  double source_fitness;  // PCL's getFitnessScore (source side); NaN if not asked
  pcl::Correspondences pairs;  // the final stage's last pairs, when the fitness is not asked
};

Run runIcp(const IcpConfig& cfg, const Cloud::Ptr& source, const IcpAligner::Target& target,
           const Eigen::Matrix4d& guess, bool warm_start, bool want_fitness) {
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

  auto tree = std::make_shared<NanoflannSearch2D>(target.cloud, target.index);
  PlanarIcp icp;
  icp.setSearchMethodTarget(tree, true);  // built once with the target
  icp.setCorrespondenceEstimation(std::make_shared<HintedCorrespondences>(target.index, target.grid));
  icp.setInputTarget(target.cloud);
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
  if (want_fitness)
    run.source_fitness = icp.getFitnessScore(cfg.fitness_max_range);
  else
    run.pairs = icp.pairs();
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
                                                                 const char* what,
                                                                 const PointsRef* normals) const {
  auto target = std::make_shared<Target>();
  target->cloud = voxelize(toCloud(points, what), config_.voxel_size);
  requireEnough(*target->cloud, what);
  target->index = std::make_shared<Index2D>(*target->cloud);
  if (normals) {
    if (config_.metric != IcpMetric::PointToLine)
      throw std::invalid_argument("target_normals need metric point_to_line");
    if (config_.voxel_size > 0)
      throw std::invalid_argument("target_normals need voxel_size 0: the filter would move the points");
    // The binding checked the normals (shape, unit or zero rows); the guard
    // is for a C++ caller, as the writes below index the cloud by row.
    if (normals->rows() != points.rows() || normals->cols() < 2)
      throw std::invalid_argument("target_normals must have one row (nx, ny[, nz]) per target point");
    for (Eigen::Index i = 0; i < normals->rows(); ++i) {
      const double nx = (*normals)(i, 0), ny = (*normals)(i, 1);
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

void IcpAligner::setReference(const PointsRef& reference) {
  auto made = makeTarget(reference, "reference");
  auto built = std::make_shared<Target>(*made);
  built->grid = std::make_shared<NearestGrid2D>(*built->index, config_.max_correspondence_distance);
  std::lock_guard<std::mutex> lock(mutex_);
  reference_ = std::move(built);
}

std::shared_ptr<const IcpAligner::Target> IcpAligner::currentReference() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!reference_) throw std::invalid_argument("no reference: call set_reference() first");
  return reference_;
}

bool IcpAligner::hasReference() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bool(reference_);
}

Points3 IcpAligner::referencePoints() const {
  auto t = currentReference();
  Points3 out(t->cloud->size(), 3);
  for (std::size_t i = 0; i < t->cloud->size(); ++i)
    out.row(i) << (*t->cloud)[i].x, (*t->cloud)[i].y, (*t->cloud)[i].z;
  return out;
}

Points3 IcpAligner::referenceNormals() const {
  auto t = currentReference();
  Points3 out(t->cloud->size(), 3);
  for (std::size_t i = 0; i < t->cloud->size(); ++i)
    out.row(i) << (*t->cloud)[i].normal_x, (*t->cloud)[i].normal_y, (*t->cloud)[i].normal_z;
  return out;
}

namespace {

// The source filtered, then ICP onto the target `target_of()` gives; the
// source comes first, so a source too sparse after the filter is named first.
template <typename TargetOf>
IcpResult alignSourceOnto(const IcpConfig& config, const PointsRef& source, const Eigen::Matrix4d& guess,
                          bool warm_start, TargetOf target_of) {
  const Eigen::Matrix4d g = projectToPlanar(guess);
  Cloud::Ptr src = voxelize(toCloud(source, "source"), config.voxel_size);
  requireEnough(*src, "source");
  const auto tgt = target_of();
  const Run run = runIcp(config, src, *tgt, g, warm_start, true);
  return toResult(run, run.source_fitness, std::numeric_limits<double>::quiet_NaN());
}

}  // namespace

IcpResult IcpAligner::align(const PointsRef& source, const PointsRef& target,
                            const Eigen::Matrix4d& guess, bool warm_start) const {
  return alignSourceOnto(config_, source, guess, warm_start, [&] { return makeTarget(target, "target"); });
}

IcpResult IcpAligner::alignWithNormals(const PointsRef& source, const PointsRef& target,
                                       const PointsRef& target_normals, const Eigen::Matrix4d& guess,
                                       bool warm_start) const {
  return alignSourceOnto(config_, source, guess, warm_start,
                         [&] { return makeTarget(target, "target", &target_normals); });
}

IcpResult IcpAligner::alignToReference(const PointsRef& source, const Eigen::Matrix4d& guess,
                                       bool warm_start) const {
  return alignSourceOnto(config_, source, guess, warm_start, [&] { return currentReference(); });
}

IcpResult IcpAligner::alignReferenceOnto(const PointsRef& live, const Eigen::Matrix4d& guess,
                                         bool warm_start) const {
  const Eigen::Matrix4d g = projectToPlanar(guess);
  Cloud::Ptr src = voxelize(toCloud(live, "live"), config_.voxel_size);
  requireEnough(*src, "live");
  auto ref = currentReference();
  Run run = runIcp(config_, src, *ref, planarInverse(g), warm_start, false);
  run.transform = planarInverse(run.transform);

  // getFitnessScore()'s definition with the roles swapped: as if the
  // reference had been aligned onto the live cloud.
  // The reference moved into the live frame (float, as the clouds are).
  const Eigen::Matrix2d r = run.transform.topLeftCorner<2, 2>();
  const Eigen::Vector2d t = run.transform.block<2, 1>(0, 3);
  const std::size_t m = ref->cloud->size();
  std::vector<std::array<float, 2>> moved(m);
  std::array<double, 2> lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  std::array<double, 2> hi{-lo[0], -lo[1]};
  for (std::size_t j = 0; j < m; ++j) {
    const Point& p = (*ref->cloud)[j];
    const Eigen::Vector2d x = r * Eigen::Vector2d(p.x, p.y) + t;
    moved[j] = {float(x(0)), float(x(1))};
    for (int k = 0; k < 2; ++k) {
      lo[k] = std::min(lo[k], double(moved[j][k]));
      hi[k] = std::max(hi[k], double(moved[j][k]));
    }
  }
  // The live points within reach of the moved reference in 5 cm cells,
  // searched within a hint's distance and at most 30 cm; the live k-d tree
  // is built only for a reference point with no live point that close (one
  // hidden from every scanner).
  const double grid_reach = 0.3;
  const float grid_reach_sqr = float(grid_reach * grid_reach);
  const BucketGrid2D live_grid(*src, 0.05, {lo[0] - grid_reach - 0.01, lo[1] - grid_reach - 0.01},
                               {hi[0] + grid_reach + 0.01, hi[1] + grid_reach + 0.01});
  std::unique_ptr<const Index2D> live_index;
  // With a finite fitness_max_range, parts of the reference hidden from
  // the robot (occluded, out of view) do not count as a bad fit; the share
  // of the reference that has a partner says how much of it is seen.
  const double max_sqr = config_.fitness_max_range * config_.fitness_max_range;
  // The search keeps points below this float: exactly those within max_sqr.
  float below = std::numeric_limits<float>::max();
  if (max_sqr < below) {
    below = float(max_sqr);
    if (double(below) <= max_sqr) below = std::nextafter(below, std::numeric_limits<float>::infinity());
  }
  double sum = 0;
  std::size_t seen = 0;
  // Each search is hinted with a live point close by: the one the ICP last
  // paired with this reference point, else the last partner found
  // (neighbouring reference points, the stored order follows the voxel grid).
  std::vector<std::uint32_t> paired(m, Index2D::kNone);
  for (const pcl::Correspondence& c : run.pairs) paired[c.index_match] = std::uint32_t(c.index_query);
  std::uint32_t last = Index2D::kNone;
  for (std::size_t j = 0; j < m; ++j) {
    const float qx = moved[j][0], qy = moved[j][1];
    const std::uint32_t hint = paired[j] != Index2D::kNone ? paired[j] : last;
    float bound = below;
    if (hint != Index2D::kNone) {
      const float dx = qx - (*src)[hint].x, dy = qy - (*src)[hint].y;
      const float h = dx * dx + dy * dy;
      bound = std::min(bound, h + h * 1e-4f + std::numeric_limits<float>::min());
    }
    std::uint32_t nn;
    float d2;
    // Found within the reach, it is the nearest point of all.
    bool found = live_grid.nearest(qx, qy, std::min(bound, grid_reach_sqr), nn, d2);
    if (!found && bound > grid_reach_sqr) {
      if (!live_index) live_index = std::make_unique<const Index2D>(*src);
      found = live_index->nearest(qx, qy, below, hint, nn, d2);
    }
    if (found) {
      last = nn;
      sum += d2;
      ++seen;
    }
  }
  const double fitness = seen ? sum / double(seen) : std::numeric_limits<double>::infinity();
  return toResult(run, fitness, double(seen) / double(m));
}

}  // namespace laser_node
