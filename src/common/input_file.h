#pragma once
// The one way craneguard opens a file it reads. A file is opened first (without blocking, so a
// FIFO cannot hang the open) and every check is made on the descriptor opened: it is a regular
// file (a FIFO or /dev/zero would never end), not larger than that kind of file may be. Readers
// then read that descriptor and nothing else, so no file put in its place between a check and a
// read is ever read; there is no check by name that a later open by name could get around.

#include <cstdint>
#include <istream>
#include <memory>
#include <string>

namespace craneguard::internal {

/// Stated maxima for the files craneguard reads (a point cloud's is in cloud_io.h).
inline constexpr std::uintmax_t kMaxUrdfBytes = std::uintmax_t{64} << 20;   ///< 64 MiB of XML
inline constexpr std::uintmax_t kMaxYamlBytes = std::uintmax_t{16} << 20;   ///< 16 MiB of configuration
inline constexpr std::uintmax_t kMaxMeshBytes = std::uintmax_t{2} << 30;    ///< 2 GiB of mesh
inline constexpr std::uintmax_t kMaxOctoMapBytes = std::uintmax_t{4} << 30; ///< 4 GiB of map

/// An input file, open for reading and checked on its descriptor. Movable, not copyable; the
/// descriptor is closed with the object. Reads never move a shared position (each read names its
/// offset), so several readers of one InputFile do not disturb each other.
class InputFile {
 public:
  /// Opens `path` (O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY), checks the opened descriptor
  /// with fstat and makes it blocking again. Records it as an input of this command by its device
  /// and inode (TrackInputs), so no output replaces it.
  /// @throws LoadError naming `path` when it is missing, a folder, not a regular file, larger than
  ///         `max_bytes` or cannot be opened; `kind` says what was expected ("a URDF file").
  static InputFile Open(const std::string& path, std::uintmax_t max_bytes, const char* kind);

  InputFile(InputFile&& other) noexcept;
  InputFile& operator=(InputFile&& other) noexcept;
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;
  ~InputFile();

  const std::string& path() const { return path_; }
  const std::string& kind() const { return kind_; }
  std::uintmax_t max_bytes() const { return max_bytes_; }
  /// The size fstat gave when it was opened (a /proc file says 0 and holds more).
  std::uintmax_t size() const { return size_; }
  /// The descriptor (valid while this object lives).
  int fd() const { return fd_; }

  /// Reads up to `n` bytes at `offset` into `out`; returns how many (0 at the end).
  /// @throws LoadError naming the file when the read fails, or when the file holds more than
  ///         max_bytes() (it grew after it was checked).
  std::size_t ReadAt(std::uintmax_t offset, void* out, std::size_t n) const;

  /// The whole file, read to at most max_bytes() whatever size it reports.
  /// @throws LoadError as ReadAt.
  std::string ReadAll() const;

 private:
  InputFile(int fd, std::string path, std::string kind, std::uintmax_t max_bytes, std::uintmax_t size)
      : fd_(fd), path_(std::move(path)), kind_(std::move(kind)), max_bytes_(max_bytes), size_(size) {}
  int fd_ = -1;
  std::string path_, kind_;
  std::uintmax_t max_bytes_ = 0, size_ = 0;
};

/// A seekable std::istream over an InputFile from its start, with a position of its own. A read
/// error or a file grown past its maximum throws LoadError out of the stream's operations (its
/// exception mask has badbit), so a parser sees an error, not a short file. The InputFile must
/// outlive the stream.
class InputStream : public std::istream {
 public:
  explicit InputStream(const InputFile& file);
  ~InputStream() override;

 private:
  std::unique_ptr<std::streambuf> buffer_;
};

/// The whole file at `path`: InputFile::Open(path, max_bytes, kind).ReadAll().
std::string ReadInputFile(const std::string& path, std::uintmax_t max_bytes, const char* kind);

/// Whether something exists at `path`; false, never an exception, when it cannot be looked up
/// (a name too long, a folder without permission): std::filesystem::exists throws there, and
/// every path a reader checks came from a file or a command line.
bool PathExists(const std::string& path) noexcept;

/// Whether `path` is a folder; false when it cannot be looked up.
bool IsFolder(const std::string& path) noexcept;

}  // namespace craneguard::internal
