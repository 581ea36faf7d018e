// The Python module `craneguard`: bindings over the public headers, no logic of its own.
// Errors become craneguard.LoadError (a file or configuration, RuntimeError) and
// craneguard.ArgumentError (a caller's precondition, ValueError) with the CLI's message.

#include "bindings.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"

namespace craneguard::python {
namespace {

void BindErrors(py::module_& m) {
  static py::exception<LoadError> load_error(m, "LoadError", PyExc_RuntimeError);
  static py::exception<ArgumentError> argument_error(m, "ArgumentError", PyExc_ValueError);
  load_error.doc() =
      "A file or configuration could not be loaded. str(e) is the CLI's message after 'craneguard: error: ' "
      "(FILE[:LINE or: key]: what is wrong); e.where is the file (and line or key).";
  argument_error.doc() = "A caller's precondition was violated (a wrong shape, size or value); str(e) says which argument and why.";
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const LoadError& e) {
      py::object exc = py::reinterpret_borrow<py::object>(load_error.ptr())(e.what());
      exc.attr("where") = e.where();
      PyErr_SetObject(load_error.ptr(), exc.ptr());
    } catch (const ArgumentError& e) {
      argument_error(e.what());
    }
  });
}

// Like the command, a script never writes over a file it read: every writer of the module
// (write_ply, write_pcd, write_stl, OcTree.save, save_octomap) writes a temporary beside the
// destination and renames it into place, and refuses a destination that is a file this process
// read, by identity (a hard link or a symlink to it too). On from import; a script that means to
// rewrite a file in place turns it off.
void BindInputTracking(py::module_& m) {
  TrackInputs(true);
  m.def("track_inputs", [](bool enabled) { TrackInputs(enabled); }, py::arg("enabled") = true,
        "Whether the module's writers refuse to write over a file this process read (on from import, as the command does). "
        "track_inputs(False) allows rewriting a file in place and forgets every file read so far; track_inputs(True) "
        "remembers again from then on.");
  m.def("tracked_inputs", [] { return TrackedInputs(); },
        "The files read since input tracking was turned on, by the name each was read by: the files no writer of the module replaces.");
}

}  // namespace
}  // namespace craneguard::python

PYBIND11_MODULE(craneguard, m) {
  using namespace craneguard::python;
  m.doc() = R"doc(craneguard: real-time distance queries and collision avoidance for hydraulic knuckle-boom cranes.

Load a crane (load_robot), sample its links (sample_robot), read clouds and OctoMaps
(read_cloud, load_octomap), build an environment (environment_from_scene, load_environment),
create distance backends by name (backend_names, create_backend), query pairs
(Backend.query), run the collision world and the controller per cycle (CollisionWorld,
ApfController) and whole scenarios (simulate). Meters, radians, seconds; poses are 4×4
matrices or (xyz, rpy); point arrays are (N, 3). Files are written whole or not at all, and never
over a file this process read (track_inputs).)doc";
  BindErrors(m);
  BindInputTracking(m);
  BindGeometryIo(m);
  BindModel(m);
  BindEnvironment(m);
  BindDistance(m);
  BindWorld(m);
}
