#pragma once
// The checks every reader makes before it opens a file: it exists, it is a regular file (a FIFO
// or /dev/zero would never end), and it is not larger than that kind of file may be.

#include <cstdint>
#include <string>

namespace craneguard::internal {

/// Stated maxima for the files craneguard reads (a point cloud's is in cloud_io.h).
inline constexpr std::uintmax_t kMaxUrdfBytes = std::uintmax_t{64} << 20;   ///< 64 MiB of XML
inline constexpr std::uintmax_t kMaxYamlBytes = std::uintmax_t{16} << 20;   ///< 16 MiB of configuration
inline constexpr std::uintmax_t kMaxMeshBytes = std::uintmax_t{2} << 30;    ///< 2 GiB of mesh
inline constexpr std::uintmax_t kMaxOctoMapBytes = std::uintmax_t{4} << 30; ///< 4 GiB of map

/// Throws LoadError naming `path` when it is missing, a folder, not a regular file, or larger
/// than `max_bytes`; `kind` says what was expected ("URDF file"). Records it as an input of this
/// command (see TrackInputs). Returns its size in bytes.
std::uintmax_t CheckInputFile(const std::string& path, std::uintmax_t max_bytes, const char* kind);

/// The whole file, through the gate above and without a window between the check and the read:
/// the file is opened without blocking (a FIFO put in its place does not hang the open), checked
/// again on the open descriptor, and read to at most `max_bytes` whatever size it reports (a
/// file that grows while read, or a /proc file that reports 0, is refused beyond it).
/// @throws LoadError naming `path` as CheckInputFile does, or when it cannot be read.
std::string ReadInputFile(const std::string& path, std::uintmax_t max_bytes, const char* kind);

/// Whether something exists at `path`; false, never an exception, when it cannot be looked up
/// (a name too long, a folder without permission): std::filesystem::exists throws there, and
/// every path a reader checks came from a file or a command line.
bool PathExists(const std::string& path) noexcept;

/// Whether `path` is a folder; false when it cannot be looked up.
bool IsFolder(const std::string& path) noexcept;

}  // namespace craneguard::internal
