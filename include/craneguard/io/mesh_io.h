#pragma once
/// @file
/// Triangle meshes from CAD exports, through assimp (STL, OBJ, DAE, PLY and the rest it reads).

#include <string>

#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard {

/// The farthest a vertex of a mesh file may lie from the file's origin, in the file's units (meters
/// after a COLLADA <unit>): a crane part in millimetres reaches a few 10^4.
inline constexpr double kMaxMeshCoordinate = 1e7;

/// Loads every triangle of every mesh in the file into one mesh in the file's frame. Node
/// transforms inside the file (COLLADA scene graphs) are applied, and COLLADA `<unit>` and
/// `<up_axis>` are honoured, so the result is in meters in the file's own axes. Points and
/// lines are ignored; polygons are triangulated. Reads STL, OBJ, COLLADA (.dae) and PLY; the file
/// is pre-scanned before assimp parses it (COLLADA nesting, counts, <unit> and <up_axis>; PLY
/// element counts against the file's size) and assimp's validation checks every face's indices.
/// @throws LoadError naming the file when it is missing, unreadable, of another format, holds no
///         triangles or no surface area, or a vertex beyond kMaxMeshCoordinate.
TriangleMesh LoadMesh(const std::string& path);

/// A mesh file used on its own as an object (sample, query): LoadMesh, and every vertex within
/// `max_reach_m` of the file's origin, as a URDF mesh must be of its link.
/// @throws LoadError naming the file.
TriangleMesh LoadMeshWithin(const std::string& path, double max_reach_m);

/// Writes a binary STL (used by tests and tools that export generated geometry).
/// @throws LoadError naming the file when it cannot be written.
void WriteStl(const std::string& path, const TriangleMesh& mesh);

}  // namespace craneguard
