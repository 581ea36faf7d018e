#pragma once
// The parts of the `craneguard` Python module, one per area of the library; module.cc calls them
// in dependency order (a part may use the classes an earlier part bound).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

namespace craneguard::python {

namespace py = pybind11;

void BindGeometryIo(py::module_& m);   // PointCloud, TriangleMesh, files, OcTree, ObjectGeometry
void BindModel(py::module_& m);        // RobotModel, kinematics, sampling
void BindEnvironment(py::module_& m);  // Scene, scans, environments
void BindDistance(py::module_& m);     // backends, PairResult
void BindWorld(py::module_& m);        // CollisionWorld, controller, simulator, scenarios, simulate()

}  // namespace craneguard::python
