#pragma once
/// @file
/// An indexed triangle mesh in one frame; the crane's link geometry before sampling.

#include <cstddef>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace craneguard {

/// Vertices (3×V, meters) and triangles (3×T vertex indices, counter-clockwise seen from outside
/// when the source mesh is oriented; nothing here depends on the orientation).
struct TriangleMesh {
  Eigen::Matrix3Xd vertices;
  Eigen::Matrix3Xi triangles;

  std::size_t num_vertices() const { return static_cast<std::size_t>(vertices.cols()); }
  std::size_t num_triangles() const { return static_cast<std::size_t>(triangles.cols()); }
  bool empty() const { return triangles.cols() == 0; }

  /// Total surface area in m².
  double Area() const;

  /// Appends `other` after mapping its vertices by X_ThisOther.
  void Append(const TriangleMesh& other, const Eigen::Isometry3d& X_ThisOther);

  /// Axis-aligned bounds of the vertices; both NaN for an empty mesh.
  Eigen::Vector3d BoundsMin() const;
  Eigen::Vector3d BoundsMax() const;
};

/// Closed primitive meshes, centred on the origin (the URDF conventions: a cylinder's axis is z).
TriangleMesh MakeBoxMesh(const Eigen::Vector3d& size);
TriangleMesh MakeCylinderMesh(double radius, double length, int segments = 32);
TriangleMesh MakeSphereMesh(double radius, int subdivisions = 3);

}  // namespace craneguard
