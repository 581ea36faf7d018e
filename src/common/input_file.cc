#include "common/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <streambuf>
#include <system_error>
#include <utility>
#include <vector>

#include "craneguard/common/error.h"
#include "craneguard/common/input_tracking.h"

namespace craneguard::internal {

namespace {

std::string Expected(const char* kind) { return std::string(" (expected ") + kind + ")"; }

// What is wrong with a file of this mode and size for a reader of `kind`; "" when nothing is.
std::string Refusal(const struct stat& st, std::uintmax_t max_bytes, const char* kind) {
  if (S_ISDIR(st.st_mode)) return std::string("is a folder, expected ") + kind;
  if (!S_ISREG(st.st_mode)) return std::string("not a regular file, expected ") + kind;
  const auto size = static_cast<std::uintmax_t>(st.st_size);
  if (size > max_bytes)
    return "is " + std::to_string(size) + " bytes, more than the " + std::to_string(max_bytes) + " " + kind + " may have";
  return "";
}

// An InputFile's bytes through a 64 KiB buffer, by pread at a position of its own.
class InputBuffer : public std::streambuf {
 public:
  explicit InputBuffer(const InputFile& file) : file_(file), buffer_(1 << 16) { setg(buffer_.data(), buffer_.data(), buffer_.data()); }

 protected:
  int_type underflow() override {
    if (gptr() < egptr()) return traits_type::to_int_type(*gptr());
    const std::size_t n = file_.ReadAt(offset_, buffer_.data(), buffer_.size());  // throws LoadError
    offset_ += n;
    setg(buffer_.data(), buffer_.data(), buffer_.data() + n);
    return n == 0 ? traits_type::eof() : traits_type::to_int_type(*gptr());
  }
  pos_type seekoff(off_type off, std::ios_base::seekdir dir, std::ios_base::openmode which) override {
    if (!(which & std::ios_base::in)) return pos_type(off_type(-1));
    const off_type here = static_cast<off_type>(offset_) - static_cast<off_type>(egptr() - gptr());
    off_type to = off;
    if (dir == std::ios_base::cur) to = here + off;
    else if (dir == std::ios_base::end) {
      struct stat st {};
      if (::fstat(file_.fd(), &st) != 0) return pos_type(off_type(-1));
      to = static_cast<off_type>(st.st_size) + off;
    }
    return Seek(to);
  }
  pos_type seekpos(pos_type pos, std::ios_base::openmode which) override {
    if (!(which & std::ios_base::in)) return pos_type(off_type(-1));
    return Seek(off_type(pos));
  }

 private:
  pos_type Seek(off_type to) {
    if (to < 0) return pos_type(off_type(-1));
    offset_ = static_cast<std::uintmax_t>(to);
    setg(buffer_.data(), buffer_.data(), buffer_.data());
    return pos_type(to);
  }
  const InputFile& file_;
  std::vector<char> buffer_;
  std::uintmax_t offset_ = 0;  // of the byte after the buffer's end
};

}  // namespace

InputFile InputFile::Open(const std::string& path, std::uintmax_t max_bytes, const char* kind) {
  // Looked up by name first only so that a device is never opened at all (opening some has
  // effects of its own); what decides is the check on the opened descriptor below.
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {
    if (const std::string refusal = Refusal(st, max_bytes, kind); !refusal.empty()) throw LoadError(path, refusal);
  }
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    const int err = errno;
    if (err == ENOENT) throw LoadError(path, "no such file" + Expected(kind));
    throw LoadError(path, std::string("cannot open for reading: ") + std::strerror(err) + Expected(kind));
  }
  InputFile file(fd, path, kind, max_bytes, 0);  // closes the descriptor if a check below throws
  if (::fstat(fd, &st) != 0) throw LoadError(path, std::string("cannot look it up: ") + std::strerror(errno));
  if (const std::string refusal = Refusal(st, max_bytes, kind); !refusal.empty()) throw LoadError(path, refusal);
  file.size_ = static_cast<std::uintmax_t>(st.st_size);
  // Blocking again for the reads: a regular file's reads never wait for a writer.
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags & ~O_NONBLOCK) != 0)
    throw LoadError(path, std::string("cannot read it: ") + std::strerror(errno));
  RecordInput(path, fd);
  return file;
}

InputFile::InputFile(InputFile&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      path_(std::move(other.path_)),
      kind_(std::move(other.kind_)),
      max_bytes_(other.max_bytes_),
      size_(other.size_) {}

InputFile& InputFile::operator=(InputFile&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    path_ = std::move(other.path_);
    kind_ = std::move(other.kind_);
    max_bytes_ = other.max_bytes_;
    size_ = other.size_;
  }
  return *this;
}

InputFile::~InputFile() {
  if (fd_ >= 0) ::close(fd_);
}

std::size_t InputFile::ReadAt(std::uintmax_t offset, void* out, std::size_t n) const {
  // Never past max_bytes + 1: one byte beyond is enough to know the file holds more.
  if (offset > max_bytes_) throw LoadError(path_, "holds more than the " + std::to_string(max_bytes_) + " bytes " + kind_ + " may have");
  n = static_cast<std::size_t>(std::min<std::uintmax_t>(n, max_bytes_ + 1 - offset));
  for (;;) {
    const ssize_t got = ::pread(fd_, out, n, static_cast<off_t>(offset));
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) throw LoadError(path_, std::string("read failed: ") + std::strerror(errno));
    if (offset + static_cast<std::uintmax_t>(got) > max_bytes_)
      throw LoadError(path_, "holds more than the " + std::to_string(max_bytes_) + " bytes " + kind_ + " may have");
    return static_cast<std::size_t>(got);
  }
}

std::string InputFile::ReadAll() const {
  std::string text;
  text.reserve(static_cast<std::size_t>(std::min(size_, max_bytes_)));
  char buffer[1 << 16];
  for (;;) {
    const std::size_t n = ReadAt(text.size(), buffer, sizeof buffer);
    if (n == 0) break;
    text.append(buffer, n);
  }
  return text;
}

InputStream::InputStream(const InputFile& file) : std::istream(nullptr), buffer_(std::make_unique<InputBuffer>(file)) {
  rdbuf(buffer_.get());
  exceptions(std::ios_base::badbit);
}

InputStream::~InputStream() = default;

std::string ReadInputFile(const std::string& path, std::uintmax_t max_bytes, const char* kind) {
  return InputFile::Open(path, max_bytes, kind).ReadAll();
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
