#include "bench_clouds.h"

#include <algorithm>
#include <random>
#include <vector>

#include "craneguard/common/error.h"

namespace craneguard::tools {

PointCloud Denser(const PointCloud& cloud, int k, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> g(0.0f, 0.01f);
  PointCloud out;
  out.points.resize(3, cloud.points.cols() * k);
  for (int c = 0; c < k; ++c)
    for (Eigen::Index i = 0; i < cloud.points.cols(); ++i)
      out.points.col(c * cloud.points.cols() + i) =
          cloud.points.col(i) + (c == 0 ? Eigen::Vector3f::Zero() : Eigen::Vector3f(g(rng), g(rng), g(rng)));
  return out;
}

namespace {

// One axis-aligned triangle's part in the area: its plane (axis `normal` at `at`) and the
// rectangle of its bounds within the area on the other two axes, where points are drawn and kept
// when inside the triangle.
struct FaceRect {
  int normal;
  double at;
  Eigen::Vector3d a, b, c;  // the triangle, W
  double lo[2], hi[2];      // the rectangle on axes (normal + 1) % 3 and (normal + 2) % 3
  double area;
};

bool InTriangle(const FaceRect& f, double u, double v) {
  const int i = (f.normal + 1) % 3, j = (f.normal + 2) % 3;
  const auto cross = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& q) {
    return (q[i] - p[i]) * (v - p[j]) - (q[j] - p[j]) * (u - p[i]);
  };
  const double d0 = cross(f.a, f.b), d1 = cross(f.b, f.c), d2 = cross(f.c, f.a);
  return (d0 >= 0 && d1 >= 0 && d2 >= 0) || (d0 <= 0 && d1 <= 0 && d2 <= 0);
}

}  // namespace

PointCloud SampleAxisAlignedFaces(const TriangleMesh& scene_W, const Aabb& area_W, std::size_t count, uint64_t seed) {
  std::vector<FaceRect> faces;
  double total = 0;
  for (Eigen::Index t = 0; t < scene_W.triangles.cols(); ++t) {
    FaceRect f;
    f.a = scene_W.vertices.col(scene_W.triangles(0, t));
    f.b = scene_W.vertices.col(scene_W.triangles(1, t));
    f.c = scene_W.vertices.col(scene_W.triangles(2, t));
    f.normal = -1;
    for (int k = 0; k < 3; ++k)
      if (f.a[k] == f.b[k] && f.b[k] == f.c[k]) f.normal = k;
    if (f.normal < 0) continue;
    f.at = f.a[f.normal];
    if (!(f.at >= area_W.min[f.normal] && f.at <= area_W.max[f.normal])) continue;
    f.area = 1;
    for (int s = 0; s < 2; ++s) {
      const int k = (f.normal + 1 + s) % 3;
      f.lo[s] = std::max(std::min({f.a[k], f.b[k], f.c[k]}), area_W.min[k]);
      f.hi[s] = std::min(std::max({f.a[k], f.b[k], f.c[k]}), area_W.max[k]);
      f.area *= std::max(0.0, f.hi[s] - f.lo[s]);
    }
    if (!(f.area > 0)) continue;
    faces.push_back(f);
    total += f.area;
  }
  if (faces.empty()) throw ArgumentError("the scene has no face parallel to two axes inside the working area to sample");
  std::vector<double> weights;
  for (const FaceRect& f : faces) weights.push_back(f.area / total);
  std::mt19937_64 rng(seed);
  std::discrete_distribution<std::size_t> pick(weights.begin(), weights.end());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  PointCloud out;
  out.points.resize(3, static_cast<Eigen::Index>(count));
  for (std::size_t n = 0; n < count;) {
    const FaceRect& f = faces[pick(rng)];
    const double u = f.lo[0] + unit(rng) * (f.hi[0] - f.lo[0]), v = f.lo[1] + unit(rng) * (f.hi[1] - f.lo[1]);
    // Uniform over the union of the triangles' parts: a rectangle is drawn in proportion to its
    // area and a draw outside its triangle is drawn again.
    if (!InTriangle(f, u, v)) continue;
    Eigen::Vector3d p;
    p[f.normal] = f.at;
    p[(f.normal + 1) % 3] = u;
    p[(f.normal + 2) % 3] = v;
    out.points.col(static_cast<Eigen::Index>(n++)) = p.cast<float>();
  }
  return out;
}

}  // namespace craneguard::tools
