#include "io/mesh_file_gate.h"

#include <algorithm>
#include <cstring>
#include <memory>
#include <optional>

#include <assimp/IOStream.hpp>

#include "craneguard/common/error.h"

namespace craneguard::internal {

namespace {

// An assimp stream over an InputFile, with a position of its own; it reads at most the size the
// file had when it was opened and checked.
class InputFileStream : public Assimp::IOStream {
 public:
  InputFileStream(MeshFileGate* gate, const InputFile& file) : gate_(gate), file_(file) {}
  InputFileStream(MeshFileGate* gate, InputFile&& owned) : gate_(gate), owned_(std::move(owned)), file_(*owned_) {}

  size_t Read(void* out, size_t size, size_t count) override {
    if (size == 0 || count == 0) return 0;
    const std::uintmax_t left = file_.size() > offset_ ? file_.size() - offset_ : 0;
    const std::uintmax_t items = std::min<std::uintmax_t>(count, left / size);
    auto* p = static_cast<char*>(out);
    std::uintmax_t want = items * size, got = 0;
    try {
      while (got < want) {
        const std::size_t n = file_.ReadAt(offset_ + got, p + got, static_cast<std::size_t>(want - got));
        if (n == 0) break;  // the file shrank after it was checked
        got += n;
      }
    } catch (const LoadError& e) {
      gate_->Refuse(file_.path(), e.what());
    }
    offset_ += got;
    return static_cast<size_t>(got / size);
  }
  size_t Write(const void*, size_t, size_t) override { return 0; }
  aiReturn Seek(size_t offset, aiOrigin origin) override {
    std::uintmax_t to = offset;
    if (origin == aiOrigin_CUR) to = offset_ + offset;
    else if (origin == aiOrigin_END) to = file_.size() + offset;
    if (to > file_.size()) return aiReturn_FAILURE;
    offset_ = to;
    return aiReturn_SUCCESS;
  }
  size_t Tell() const override { return static_cast<size_t>(offset_); }
  size_t FileSize() const override { return static_cast<size_t>(file_.size()); }
  void Flush() override {}

 private:
  MeshFileGate* gate_;
  std::optional<InputFile> owned_;
  const InputFile& file_;
  std::uintmax_t offset_ = 0;
};

}  // namespace

void MeshFileGate::Refuse(const std::string& path, const std::string& what) {
  if (!refused_.empty()) return;
  refused_ = path;
  // Without the "path: " a LoadError's text starts with.
  reason_ = what.rfind(path + ": ", 0) == 0 ? what.substr(path.size() + 2) : what;
}

bool MeshFileGate::Exists(const char* file) const { return file && (file == mesh_file_.path() || PathExists(file)); }

Assimp::IOStream* MeshFileGate::Open(const char* file, const char* mode) {
  const std::string path = file ? file : "";
  // Only reading goes through here; assimp writes nothing while importing.
  const std::string m = mode ? mode : "";
  if (m.find_first_of("wa+") != std::string::npos) {
    Refuse(path, path + ": assimp asked to write it");
    return nullptr;
  }
  if (path == mesh_file_.path()) return new InputFileStream(this, mesh_file_);
  // A file that is not there is assimp's to handle (an OBJ loads without its missing materials).
  if (!PathExists(path)) return nullptr;
  try {
    return new InputFileStream(this, InputFile::Open(path, max_bytes_, "a file the mesh refers to"));
  } catch (const LoadError& e) {
    Refuse(path, e.what());
    return nullptr;
  }
}

void MeshFileGate::Close(Assimp::IOStream* stream) { delete stream; }

}  // namespace craneguard::internal
