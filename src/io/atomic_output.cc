#include "craneguard/io/atomic_output.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <random>
#include <streambuf>
#include <utility>
#include <vector>

#include "craneguard/common/error.h"

namespace craneguard {
namespace {

std::string Reason(int err) { return std::strerror(err); }

// A stream buffer over a file descriptor that remembers the first write error (errno), so the
// commit can name it; std::ofstream would only say "failed".
class FdBuffer : public std::streambuf {
 public:
  explicit FdBuffer(int fd) : fd_(fd), buffer_(1 << 16) { setp(buffer_.data(), buffer_.data() + buffer_.size()); }
  int error() const { return error_; }

 protected:
  int_type overflow(int_type c) override {
    if (!Drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return Drain() ? 0 : -1; }

 private:
  bool Drain() {
    if (error_) return false;
    const char* p = pbase();
    std::size_t left = static_cast<std::size_t>(pptr() - pbase());
    while (left > 0) {
      const ssize_t n = ::write(fd_, p, left);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        error_ = n < 0 ? errno : EIO;
        return false;
      }
      p += n;
      left -= static_cast<std::size_t>(n);
    }
    setp(buffer_.data(), buffer_.data() + buffer_.size());
    return true;
  }
  int fd_;
  std::vector<char> buffer_;
  int error_ = 0;
};

}  // namespace

struct AtomicOutput::Impl {
  std::string temp;
  int fd = -1;
  FdBuffer buffer;
  std::ostream out;
  bool committed = false;
  explicit Impl(int f, std::string t) : temp(std::move(t)), fd(f), buffer(f), out(&buffer) {}
};

AtomicOutput::AtomicOutput(std::string path) : path_(std::move(path)) {
  if (path_.empty()) throw LoadError("(output)", "empty output file name");
  struct stat st {};
  if (::stat(path_.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) throw LoadError(path_, "is a folder, expected an output file name");
    if (!S_ISREG(st.st_mode)) throw LoadError(path_, "exists and is not a regular file: refusing to replace it");
    std::string input;
    if (internal::FindTrackedInput(path_, &input))
      throw LoadError(path_, "is an input this program read (" + input + "): refusing to overwrite it");
  }
  const std::filesystem::path p(path_);
  const std::filesystem::path dir = p.has_parent_path() ? p.parent_path() : std::filesystem::path(".");
  std::random_device rd;
  int fd = -1;
  std::string temp;
  for (int attempt = 0; attempt < 100 && fd < 0; ++attempt) {
    temp = (dir / ("." + p.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(rd() % 1000000)))
               .string();
    fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd < 0 && errno != EEXIST) break;
  }
  if (fd < 0) throw LoadError(path_, "cannot create a temporary file in " + dir.string() + ": " + Reason(errno));
  impl_ = std::make_unique<Impl>(fd, temp);
}

void CheckOutputsWritable(const std::vector<std::string>& paths) {
  // Two outputs of one file (by any name: ./a, a symlink, a hard link): the second would replace the first.
  struct Seen {
    std::filesystem::path canonical;
    dev_t dev = 0;
    ino_t ino = 0;
    bool exists = false;
    const std::string* path = nullptr;
  };
  std::vector<Seen> seen;
  for (const std::string& path : paths) {
    if (path.empty()) continue;
    AtomicOutput probe(path);  // its destructor removes the temporary; the destination is untouched
    Seen s;
    std::error_code ec;
    s.canonical = std::filesystem::weakly_canonical(path, ec);
    if (ec) s.canonical = std::filesystem::absolute(path, ec).lexically_normal();
    struct stat st {};
    if (::stat(path.c_str(), &st) == 0) s = {s.canonical, st.st_dev, st.st_ino, true, nullptr};
    s.path = &path;
    for (const Seen& other : seen)
      if (other.canonical == s.canonical || (s.exists && other.exists && other.dev == s.dev && other.ino == s.ino))
        throw LoadError(path, "is given as two outputs (also as " + *other.path + ")");
    seen.push_back(s);
  }
}

AtomicOutput::~AtomicOutput() {
  if (!impl_) return;
  if (impl_->fd >= 0) ::close(impl_->fd);
  if (!impl_->committed) ::unlink(impl_->temp.c_str());
}

std::ostream& AtomicOutput::stream() { return impl_->out; }

void AtomicOutput::Commit() {
  Impl& m = *impl_;
  CG_THROW_UNLESS(!m.committed, "AtomicOutput::Commit called twice for ", path_);
  m.out.flush();
  if (m.buffer.error()) throw LoadError(path_, "write failed: " + Reason(m.buffer.error()));
  if (!m.out) throw LoadError(path_, "write failed");
  if (::fsync(m.fd) != 0) throw LoadError(path_, "write failed (fsync): " + Reason(errno));
  const int fd = std::exchange(m.fd, -1);
  if (::close(fd) != 0) throw LoadError(path_, "write failed (close): " + Reason(errno));
  // Checked again at the rename: an input may have appeared under this name meanwhile.
  std::string input;
  if (internal::FindTrackedInput(path_, &input))
    throw LoadError(path_, "is an input this program read (" + input + "): refusing to overwrite it");
  if (::rename(m.temp.c_str(), path_.c_str()) != 0) throw LoadError(path_, "cannot rename the finished file into place: " + Reason(errno));
  m.committed = true;
}

void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write) {
  AtomicOutput out(path);
  write(out.stream());
  out.Commit();
}

}  // namespace craneguard
