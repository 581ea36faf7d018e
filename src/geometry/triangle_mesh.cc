#include "craneguard/geometry/triangle_mesh.h"

#include "craneguard/common/error.h"

#include <cmath>
#include <limits>
#include <map>
#include <utility>
#include <vector>

namespace craneguard {

double TriangleMesh::Area() const {
  double area = 0.0;
  for (Eigen::Index t = 0; t < triangles.cols(); ++t) {
    const Eigen::Vector3d a = vertices.col(triangles(0, t));
    const Eigen::Vector3d b = vertices.col(triangles(1, t));
    const Eigen::Vector3d c = vertices.col(triangles(2, t));
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

void TriangleMesh::Append(const TriangleMesh& other, const Eigen::Isometry3d& X_ThisOther) {
  const Eigen::Index v0 = vertices.cols();
  const Eigen::Index t0 = triangles.cols();
  vertices.conservativeResize(3, v0 + other.vertices.cols());
  triangles.conservativeResize(3, t0 + other.triangles.cols());
  for (Eigen::Index i = 0; i < other.vertices.cols(); ++i) {
    vertices.col(v0 + i) = X_ThisOther * Eigen::Vector3d(other.vertices.col(i));
  }
  triangles.rightCols(other.triangles.cols()) = other.triangles.array() + static_cast<int>(v0);
}

Eigen::Vector3d TriangleMesh::BoundsMin() const {
  if (vertices.cols() == 0) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  return vertices.rowwise().minCoeff();
}

Eigen::Vector3d TriangleMesh::BoundsMax() const {
  if (vertices.cols() == 0) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  return vertices.rowwise().maxCoeff();
}

namespace {

TriangleMesh FromLists(const std::vector<Eigen::Vector3d>& v, const std::vector<Eigen::Vector3i>& t) {
  TriangleMesh mesh;
  mesh.vertices.resize(3, static_cast<Eigen::Index>(v.size()));
  mesh.triangles.resize(3, static_cast<Eigen::Index>(t.size()));
  for (std::size_t i = 0; i < v.size(); ++i) mesh.vertices.col(static_cast<Eigen::Index>(i)) = v[i];
  for (std::size_t i = 0; i < t.size(); ++i) mesh.triangles.col(static_cast<Eigen::Index>(i)) = t[i];
  return mesh;
}

}  // namespace

TriangleMesh MakeBoxMesh(const Eigen::Vector3d& size) {
  // A side of 0, below 0 or NaN made a box without surface, or turned inside out.
  CG_THROW_UNLESS(size.allFinite() && (size.array() > 0).all(), "size: every side of a box must be a finite length > 0 m, got ",
                  size.transpose());
  const Eigen::Vector3d h = 0.5 * size;
  std::vector<Eigen::Vector3d> v;
  for (int i = 0; i < 8; ++i) {
    v.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(), (i & 4) ? h.z() : -h.z());
  }
  // Outward counter-clockwise faces of the cube with corner index bits (x, y, z).
  const std::vector<Eigen::Vector3i> t = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                                          {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return FromLists(v, t);
}

TriangleMesh MakeCylinderMesh(double radius, double length, int segments) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> t;
  const double h = 0.5 * length;
  v.emplace_back(0, 0, -h);
  v.emplace_back(0, 0, h);
  for (int i = 0; i < segments; ++i) {
    const double a = 2.0 * M_PI * i / segments;
    v.emplace_back(radius * std::cos(a), radius * std::sin(a), -h);
    v.emplace_back(radius * std::cos(a), radius * std::sin(a), h);
  }
  for (int i = 0; i < segments; ++i) {
    const int j = (i + 1) % segments;
    const int b0 = 2 + 2 * i, t0 = b0 + 1, b1 = 2 + 2 * j, t1 = b1 + 1;
    t.emplace_back(0, b1, b0);
    t.emplace_back(1, t0, t1);
    t.emplace_back(b0, b1, t1);
    t.emplace_back(b0, t1, t0);
  }
  return FromLists(v, t);
}

TriangleMesh MakeSphereMesh(double radius, int subdivisions) {
  // Subdivided icosahedron: near-uniform triangles, so area-weighted sampling stays even.
  const double p = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, p, 0}, {1, p, 0}, {-1, -p, 0}, {1, -p, 0}, {0, -1, p}, {0, 1, p},
                                    {0, -1, -p}, {0, 1, -p}, {p, 0, -1}, {p, 0, 1}, {-p, 0, -1}, {-p, 0, 1}};
  std::vector<Eigen::Vector3i> t = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                    {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                                    {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (auto& x : v) x.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      const auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return midpoint[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& f : t) {
      const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
      next.emplace_back(f[0], ab, ca);
      next.emplace_back(f[1], bc, ab);
      next.emplace_back(f[2], ca, bc);
      next.emplace_back(ab, bc, ca);
    }
    t = std::move(next);
  }
  for (auto& x : v) x *= radius;
  return FromLists(v, t);
}

}  // namespace craneguard
