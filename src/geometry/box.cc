#include "craneguard/geometry/box.h"

#include <algorithm>
#include <cmath>

namespace craneguard {

Aabb Aabb::Of(const Eigen::Matrix3Xf& points) {
  if (points.cols() == 0) return {};
  return {points.rowwise().minCoeff().cast<double>(), points.rowwise().maxCoeff().cast<double>()};
}

bool ObbsIntersect(const Obb& a, const Obb& b) noexcept {
  if (a.box_F.empty() || b.box_F.empty()) return false;
  // Work in a's box frame: R = rotation of b in a, t = centre of b from a's centre.
  const Eigen::Matrix3d R_WA = a.X_WF.linear(), R_WB = b.X_WF.linear();
  const Eigen::Matrix3d R = R_WA.transpose() * R_WB;
  const Eigen::Vector3d c_WA = a.X_WF * a.box_F.center();
  const Eigen::Vector3d c_WB = b.X_WF * b.box_F.center();
  const Eigen::Vector3d t = R_WA.transpose() * (c_WB - c_WA);
  const Eigen::Vector3d ea = a.box_F.half_size(), eb = b.box_F.half_size();
  // A small epsilon keeps near-parallel edge axes from producing false separations.
  constexpr double kEps = 1e-9;
  Eigen::Matrix3d absR = R.cwiseAbs().array() + kEps;

  for (int i = 0; i < 3; ++i)  // a's face axes
    if (std::abs(t[i]) > ea[i] + eb.dot(absR.row(i))) return false;
  for (int j = 0; j < 3; ++j)  // b's face axes
    if (std::abs(t.dot(R.col(j))) > ea.dot(absR.col(j)) + eb[j]) return false;
  for (int i = 0; i < 3; ++i) {  // edge × edge axes
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
    for (int j = 0; j < 3; ++j) {
      const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
      const double ra = ea[i1] * absR(i2, j) + ea[i2] * absR(i1, j);
      const double rb = eb[j1] * absR(i, j2) + eb[j2] * absR(i, j1);
      if (std::abs(t[i2] * R(i1, j) - t[i1] * R(i2, j)) > ra + rb) return false;
    }
  }
  return true;
}

Aabb OverlapBoundsInFrameOf(const Obb& a, const Obb& b) noexcept {
  if (a.box_F.empty() || b.box_F.empty()) return {};
  // b's box in a's frame is an OBB; its AABB there has half extents |R|·e_b around its centre.
  const Eigen::Isometry3d X_AB = a.X_WF.inverse() * b.X_WF;
  const Eigen::Vector3d c_A = X_AB * b.box_F.center();
  const Eigen::Vector3d e_A = X_AB.linear().cwiseAbs() * b.box_F.half_size();
  const Aabb b_in_a{c_A - e_A, c_A + e_A};
  return a.box_F.Intersection(b_in_a);
}

bool ClipSegmentToBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Aabb& box, double* t0_out, double* t1_out) {
  double t0 = 0.0, t1 = 1.0;
  const Eigen::Vector3d d = b - a;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-12) {
      if (a[i] < box.min[i] || a[i] > box.max[i]) return false;
      continue;
    }
    double lo = (box.min[i] - a[i]) / d[i], hi = (box.max[i] - a[i]) / d[i];
    if (lo > hi) std::swap(lo, hi);
    t0 = std::max(t0, lo);
    t1 = std::min(t1, hi);
    if (t0 > t1) return false;
  }
  *t0_out = t0;
  *t1_out = t1;
  return true;
}

}  // namespace craneguard
