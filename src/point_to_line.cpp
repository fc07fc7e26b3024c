#include "laser_node/point_to_line.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

namespace laser_node {
namespace {

using Matrix4 = PointToLine2D::Matrix4;
using Pair = std::pair<std::size_t, std::size_t>;

template <typename PairAt>
void solve(std::size_t n, PairAt pair_at, const Cloud& src, const Cloud& tgt, Matrix4& t) {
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

}  // namespace

void PointToLine2D::estimateRigidTransformation(const Cloud& src, const Cloud& tgt,
                                                Matrix4& t) const {
  solve(src.size(), [](std::size_t i) { return Pair(i, i); }, src, tgt, t);
}

void PointToLine2D::estimateRigidTransformation(const Cloud& src, const pcl::Indices& is,
                                                const Cloud& tgt, Matrix4& t) const {
  solve(is.size(), [&](std::size_t i) { return Pair(is[i], i); }, src, tgt, t);
}

void PointToLine2D::estimateRigidTransformation(const Cloud& src, const pcl::Indices& is,
                                                const Cloud& tgt, const pcl::Indices& it,
                                                Matrix4& t) const {
  solve(is.size(), [&](std::size_t i) { return Pair(is[i], it[i]); }, src, tgt, t);
}

void PointToLine2D::estimateRigidTransformation(const Cloud& src, const Cloud& tgt,
                                                const pcl::Correspondences& c, Matrix4& t) const {
  solve(c.size(), [&](std::size_t i) { return Pair(c[i].index_query, c[i].index_match); }, src,
        tgt, t);
}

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

}  // namespace laser_node
