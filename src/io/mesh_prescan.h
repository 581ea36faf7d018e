#pragma once
// A mesh file read cheaply before assimp parses it, for what assimp would crash on, allocate
// without bound for, or read in silence as something else: COLLADA elements nested deeper than
// kMaxMeshXmlDepth (assimp recurses once per nested node: 100 000 overflow its stack), a count
// attribute larger than the file can hold, a <unit> that is not a positive number of meters, an
// <up_axis> other than X_UP, Y_UP or Z_UP, an <instance_node> cycle or a scene graph that expands
// beyond those bounds; PLY element counts larger than the file's body can
// hold (a face count of 4e9 in a 200-byte file).

#include <cstddef>
#include <string>

#include "common/input_file.h"

namespace craneguard::internal {

/// The deepest COLLADA element nesting a mesh file may have (CAD exports nest a few dozen), also
/// of its scene graph with every <instance_node> expanded.
inline constexpr int kMaxMeshXmlDepth = 256;
/// The most COLLADA nodes a mesh file may hold, and expand to with its <instance_node>s.
inline constexpr std::size_t kMaxMeshNodes = 1'000'000;

/// The mesh formats craneguard reads, each with its pre-scan: ".stl", ".obj", ".dae", ".ply".
bool IsMeshFormat(const std::string& lower_extension);

/// Pre-scans the mesh file the input gate opened, by its lower-case extension.
/// @throws LoadError naming the file and what is wrong.
void PrescanMeshFile(const InputFile& file, const std::string& lower_extension);

}  // namespace craneguard::internal
