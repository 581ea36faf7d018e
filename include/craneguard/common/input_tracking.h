#pragma once
/// @file
/// The inputs this process read, remembered so that no output ever replaces one of them
/// (AtomicOutput in io/atomic_output.h refuses them). The input gate records each file it opens.

#include <string>
#include <vector>

namespace craneguard {

/// From now on every file the library's readers open (clouds, meshes, URDF, YAML, OctoMaps) is
/// remembered by identity (device, inode and, where the file system keeps it, the inode's birth
/// time, taken from the descriptor the reader opened), and an AtomicOutput over any of them is refused: a command never
/// overwrites its own input, whatever name either is given by (`./x.ply`, a hard link, a
/// symlink). The craneguard command and the Python module turn this on; a library user may.
/// TrackInputs(false) stops it and forgets every file remembered. Thread-safe.
void TrackInputs(bool enabled = true);

/// The files remembered since tracking was turned on, by the name each was opened by (the last
/// 65536; a process that reads more forgets the oldest).
std::vector<std::string> TrackedInputs();

namespace internal {
/// True when tracking is on and `path` names a file remembered as an input (by identity, not by
/// name); `input` then receives the name it was read by.
bool FindTrackedInput(const std::string& path, std::string* input);
/// Called by the input gate with each file it opens, by its open descriptor (a no-op unless
/// TrackInputs is on).
void RecordInput(const std::string& path, int fd);
}  // namespace internal

}  // namespace craneguard
