#pragma once
// LoadMesh of a file the input gate already opened: the pre-scan and assimp read that descriptor,
// so the mesh parsed is the file checked (see io/mesh_file_gate.h).

#include "common/input_file.h"
#include "craneguard/geometry/triangle_mesh.h"

namespace craneguard::internal {

/// @throws LoadError as LoadMesh.
TriangleMesh LoadMeshFile(const InputFile& file);

}  // namespace craneguard::internal
