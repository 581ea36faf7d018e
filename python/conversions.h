#pragma once
// Conversions between numpy arrays and craneguard's value types, shared by the binding files.
// Arrays cross in one block copy (or none): never a per-point Python loop.

#include <string>

#include <Eigen/Geometry>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "craneguard/geometry/point_cloud.h"
#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard::python {

namespace py = pybind11;

/// A cloud from an (N, 3) array (any real dtype; float32 C-order arrays are copied in one block)
/// or a PointCloud. `what` names the argument in errors. @throws ArgumentError for other shapes.
PointCloud CloudFromPython(const py::handle& object, const char* what);

/// A read-only (N, 3) float32 view of `cloud` that keeps `owner` alive: no copy, as PointCloud is
/// a 3×N column-major matrix, i.e. N rows of x y z.
py::array CloudView(const PointCloud& cloud, const py::handle& owner);

/// (V, 3) float64 and (T, 3) int32 views of a mesh, kept alive by `owner`.
py::array MeshVerticesView(const TriangleMesh& mesh, const py::handle& owner);
py::array MeshTrianglesView(const TriangleMesh& mesh, const py::handle& owner);

/// A mesh from (V, 3) vertices and (T, 3) vertex indices. @throws ArgumentError for bad shapes or
/// indices out of range.
TriangleMesh MeshFromArrays(const py::handle& vertices, const py::handle& triangles);

/// A pose from a 4×4 homogeneous matrix, an (xyz, rpy) pair or six numbers x y z roll pitch yaw
/// (m, rad; URDF convention R = Rz(yaw)·Ry(pitch)·Rx(roll)). Non-finite values pass through (the
/// backends report invalid_input for them); a 4×4 whose last row is not 0 0 0 1 or whose rotation
/// is not orthonormal (1e-6) is an error. @throws ArgumentError naming `what`.
Eigen::Isometry3d PoseFromPython(const py::handle& object, const char* what);

/// The same checks on 16 row-major numbers (one pose of a (K, 4, 4) array).
Eigen::Isometry3d PoseFromRowMajor(const double* m16, const char* what);

/// The 4×4 homogeneous matrix of a pose (a new array).
py::array_t<double> PoseToNumpy(const Eigen::Isometry3d& X);

/// A copy of a 3-vector as a numpy array.
py::array_t<double> Vector3ToNumpy(const Eigen::Vector3d& v);

/// A 3-vector from any sequence of three numbers. @throws ArgumentError naming `what`.
Eigen::Vector3d Vector3FromPython(const py::handle& object, const char* what);

/// A joint vector from a 1-D sequence of numbers. @throws ArgumentError naming `what`.
Eigen::VectorXd VectorFromPython(const py::handle& object, const char* what);

/// A copy of a vector as a 1-D numpy array.
py::array_t<double> VectorToNumpy(const Eigen::Ref<const Eigen::VectorXd>& v);

/// `unit_m` (meters per file unit; 0: the format's own) when it is 0 or in [1e-6, 1000], the range
/// `craneguard scan --units` takes. @throws ArgumentError naming `what` and the range otherwise.
double UnitFromPython(double unit_m, const char* what);

/// "(3, 4)"-style text of an array's shape, for error messages.
std::string ShapeText(const py::array& a);

}  // namespace craneguard::python
