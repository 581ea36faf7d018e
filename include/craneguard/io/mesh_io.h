#pragma once
/// @file
/// Triangle meshes from CAD exports, through assimp (STL, OBJ, DAE, PLY and the rest it reads).

#include <string>

#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard {

/// Loads every triangle of every mesh in the file into one mesh in the file's frame. Node
/// transforms inside the file (COLLADA scene graphs) are applied, and COLLADA `<unit>` and
/// `<up_axis>` are honoured, so the result is in meters in the file's own axes. Points and
/// lines are ignored; polygons are triangulated.
/// @throws LoadError naming the file when it is missing, unreadable, or holds no triangles.
TriangleMesh LoadMesh(const std::string& path);

/// Writes a binary STL (used by tests and tools that export generated geometry).
/// @throws LoadError naming the file when it cannot be written.
void WriteStl(const std::string& path, const TriangleMesh& mesh);

}  // namespace craneguard
