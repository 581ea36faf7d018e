#pragma once
// An OctoMap file walked before the octomap library reads it. The library's readers recurse once
// per nested node (a file of 200 000 nested nodes overflows the stack) and read on past the end
// of a truncated file, taking whatever its buffer held for child masks. The walk reads the header
// exactly as octomap::AbstractOcTree::readHeader does, then every node record of the data without
// recursion, so a file it passes nests at most OctoMap's 16 levels and holds every byte the
// library's reader will read.

#include <istream>
#include <memory>
#include <string>

#include <octomap/OcTree.h>

#include "common/input_file.h"

namespace craneguard::internal {

/// How a file stores its nodes: .bt (per inner node two bytes of 2-bit child codes: 00 none,
/// 01 free leaf, 10 occupied leaf, 11 a node with children, whose record follows depth first) or
/// .ot (per node its 4-byte float log-odds and one byte with a bit per existing child).
enum class OctoMapEncoding { kBinary, kFull };

/// Walks the OctoMap file in `in` from its start. Throws LoadError naming `path` when its header
/// has no data line, id or positive resolution, when a .ot file holds another tree type than
/// OcTree, when its nodes nest deeper than 16 levels, when a .bt node marked as having children
/// lists none, when a .ot node's log-odds is not finite, when the file ends inside its nodes, or
/// when the node count differs from the header's size. Leaves `in` cleared at its start.
void CheckOctoMapStream(std::istream& in, OctoMapEncoding encoding, const std::string& path);

/// LoadOctoMap of a file the gate opened: the walk above and the library's reader read `file`'s
/// descriptor. @throws LoadError as LoadOctoMap.
std::shared_ptr<octomap::OcTree> LoadOctoMapFile(const InputFile& file);

}  // namespace craneguard::internal
