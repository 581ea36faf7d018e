#include "common/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <system_error>

#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"

namespace craneguard::internal {

std::uintmax_t CheckInputFile(const std::string& path, std::uintmax_t max_bytes, const char* kind) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory)
    throw LoadError(path, std::string("cannot look it up (expected ") + kind + "): " + ec.message());
  if (!std::filesystem::exists(status)) throw LoadError(path, std::string("no such file (expected ") + kind + ")");
  if (std::filesystem::is_directory(status)) throw LoadError(path, std::string("is a folder, expected ") + kind);
  if (!std::filesystem::is_regular_file(status)) throw LoadError(path, std::string("not a regular file, expected ") + kind);
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw LoadError(path, "cannot read its size: " + ec.message());
  if (size > max_bytes)
    throw LoadError(path, "is " + std::to_string(size) + " bytes, more than the " + std::to_string(max_bytes) + " " + kind +
                              " may have");
  RecordInput(path);
  return size;
}

std::string ReadInputFile(const std::string& path, std::uintmax_t max_bytes, const char* kind) {
  CheckInputFile(path, max_bytes, kind);
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw LoadError(path, std::string("cannot open for reading: ") + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw LoadError(path, std::string("cannot look it up: ") + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw LoadError(path, std::string("not a regular file, expected ") + kind);
  // Blocking again for the read: a regular file's reads never wait for a writer.
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  std::string text;
  text.reserve(static_cast<std::size_t>(std::min<std::uintmax_t>(static_cast<std::uintmax_t>(st.st_size), max_bytes)));
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw LoadError(path, std::string("read failed: ") + std::strerror(errno));
    if (n == 0) break;
    if (text.size() + static_cast<std::size_t>(n) > max_bytes)
      throw LoadError(path, "holds more than the " + std::to_string(max_bytes) + " bytes " + kind + " may have");
    text.append(buffer, static_cast<std::size_t>(n));
  }
  return text;
}

bool PathExists(const std::string& path) noexcept {
  std::error_code ec;
  return std::filesystem::exists(path, ec) && !ec;
}

bool IsFolder(const std::string& path) noexcept {
  std::error_code ec;
  return std::filesystem::is_directory(path, ec) && !ec;
}

}  // namespace craneguard::internal
