#include "conversions.h"

#include <cmath>
#include <cstring>
#include <sstream>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"

namespace craneguard::python {

std::string ShapeText(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

namespace {

// An (N, 3) C-ordered array of T, converted by numpy (one vectorized pass) when it is not one.
template <typename T>
py::array_t<T, py::array::c_style | py::array::forcecast> Rows3(const py::handle& object, const char* what) {
  py::array any = py::array::ensure(object);
  if (!any) throw ArgumentError(std::string(what) + ": expected an (N, 3) array of numbers");
  if (any.ndim() != 2 || any.shape(1) != 3)
    throw ArgumentError(std::string(what) + ": expected an (N, 3) array, got shape " + ShapeText(any));
  auto a = py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(any);
  if (!a) throw ArgumentError(std::string(what) + ": expected numbers");
  return a;
}

}  // namespace

PointCloud CloudFromPython(const py::handle& object, const char* what) {
  if (py::isinstance<PointCloud>(object)) return object.cast<PointCloud>();
  const auto a = Rows3<float>(object, what);
  PointCloud cloud;
  cloud.points.resize(3, a.shape(0));
  if (a.shape(0) > 0) std::memcpy(cloud.points.data(), a.data(), static_cast<std::size_t>(a.shape(0)) * 3 * sizeof(float));
  return cloud;
}

py::array CloudView(const PointCloud& cloud, const py::handle& owner) {
  const py::ssize_t n = cloud.points.cols();
  py::array a(py::dtype::of<float>(), {n, py::ssize_t{3}}, {py::ssize_t{3 * sizeof(float)}, py::ssize_t{sizeof(float)}},
              cloud.points.data(), owner);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

py::array MeshVerticesView(const TriangleMesh& mesh, const py::handle& owner) {
  const py::ssize_t n = mesh.vertices.cols();
  py::array a(py::dtype::of<double>(), {n, py::ssize_t{3}}, {py::ssize_t{3 * sizeof(double)}, py::ssize_t{sizeof(double)}},
              mesh.vertices.data(), owner);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

py::array MeshTrianglesView(const TriangleMesh& mesh, const py::handle& owner) {
  const py::ssize_t n = mesh.triangles.cols();
  py::array a(py::dtype::of<int>(), {n, py::ssize_t{3}}, {py::ssize_t{3 * sizeof(int)}, py::ssize_t{sizeof(int)}},
              mesh.triangles.data(), owner);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

TriangleMesh MeshFromArrays(const py::handle& vertices, const py::handle& triangles) {
  const auto v = Rows3<double>(vertices, "vertices");
  const auto t = Rows3<int>(triangles, "triangles");
  TriangleMesh mesh;
  mesh.vertices.resize(3, v.shape(0));
  mesh.triangles.resize(3, t.shape(0));
  if (v.shape(0) > 0) std::memcpy(mesh.vertices.data(), v.data(), static_cast<std::size_t>(v.shape(0)) * 3 * sizeof(double));
  if (t.shape(0) > 0) std::memcpy(mesh.triangles.data(), t.data(), static_cast<std::size_t>(t.shape(0)) * 3 * sizeof(int));
  if (!mesh.vertices.allFinite()) throw ArgumentError("vertices: every coordinate must be finite");
  if (mesh.triangles.size() > 0 && (mesh.triangles.minCoeff() < 0 || mesh.triangles.maxCoeff() >= mesh.vertices.cols()))
    throw ArgumentError("triangles: vertex indices must be in [0, " + std::to_string(mesh.vertices.cols()) + ")");
  return mesh;
}

Eigen::Isometry3d PoseFromRowMajor(const double* m16, const char* what) {
  const std::string name(what);
  const Eigen::Matrix4d M = Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(m16);
  if (M.allFinite()) {
    if (M.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) throw ArgumentError(name + ": the last row of a pose must be 0 0 0 1");
    const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
    if (!(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-6) || R.determinant() < 0)
      throw ArgumentError(name + ": the rotation block is not orthonormal with determinant +1");
  }
  Eigen::Isometry3d X;
  X.matrix() = M;
  return X;
}

Eigen::Isometry3d PoseFromPython(const py::handle& object, const char* what) {
  const std::string name(what);
  py::array a = py::array::ensure(object);
  if (a && a.ndim() == 2 && !(a.shape(0) == 2 && a.shape(1) == 3)) {
    if (a.shape(0) != 4 || a.shape(1) != 4) throw ArgumentError(name + ": expected a 4×4 matrix, got shape " + ShapeText(a));
    const auto m = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    if (!m) throw ArgumentError(name + ": expected numbers");
    return PoseFromRowMajor(m.data(), what);
  }
  if (a && a.ndim() == 1 && a.shape(0) == 6) {
    const auto v = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    if (!v) throw ArgumentError(name + ": expected numbers");
    const double* d = v.data();
    return internal::PoseFromXyzRpy({d[0], d[1], d[2]}, {d[3], d[4], d[5]});
  }
  if (py::isinstance<py::sequence>(object) && !py::isinstance<py::str>(object) && py::len(object) == 2) {
    const py::sequence s = py::reinterpret_borrow<py::sequence>(object);
    return internal::PoseFromXyzRpy(Vector3FromPython(s[0], (name + " xyz").c_str()), Vector3FromPython(s[1], (name + " rpy").c_str()));
  }
  throw ArgumentError(name + ": expected a 4×4 matrix, (xyz, rpy) or six numbers x y z roll pitch yaw (m, rad)");
}

py::array_t<double> PoseToNumpy(const Eigen::Isometry3d& X) {
  py::array_t<double> a({4, 4});
  Eigen::Map<Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(a.mutable_data()) = X.matrix();
  return a;
}

py::array_t<double> Vector3ToNumpy(const Eigen::Vector3d& v) {
  py::array_t<double> a(3);
  for (int i = 0; i < 3; ++i) a.mutable_data()[i] = v[i];
  return a;
}

Eigen::Vector3d Vector3FromPython(const py::handle& object, const char* what) {
  const auto v = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!v || v.ndim() != 1 || v.shape(0) != 3) throw ArgumentError(std::string(what) + ": expected three numbers");
  return {v.data()[0], v.data()[1], v.data()[2]};
}

Eigen::VectorXd VectorFromPython(const py::handle& object, const char* what) {
  const auto v = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(object);
  if (!v || v.ndim() != 1) throw ArgumentError(std::string(what) + ": expected a 1-D array of numbers");
  return Eigen::Map<const Eigen::VectorXd>(v.data(), v.shape(0));
}

py::array_t<double> VectorToNumpy(const Eigen::Ref<const Eigen::VectorXd>& v) {
  py::array_t<double> a(v.size());
  Eigen::Map<Eigen::VectorXd>(a.mutable_data(), v.size()) = v;
  return a;
}

double UnitFromPython(double unit_m, const char* what) {
  if (unit_m == 0 || (unit_m >= 1e-6 && unit_m <= 1000)) return unit_m;
  std::ostringstream text;
  text << what << ": '" << unit_m << "' is outside the valid range [1e-06, 1000] (meters per file unit; 0: the format's own)";
  throw ArgumentError(text.str());
}

}  // namespace craneguard::python
