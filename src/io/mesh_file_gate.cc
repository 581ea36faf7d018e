#include "io/mesh_file_gate.h"

#include <algorithm>

#include "common/input_file.h"
#include "craneguard/common/error.h"

namespace craneguard::internal {

bool MeshFileGate::Exists(const char* file) const { return file && PathExists(file); }

Assimp::IOStream* MeshFileGate::Open(const char* file, const char* mode) {
  const std::string path = file ? file : "";
  // Only reading goes through here; assimp writes nothing while importing.
  const std::string m = mode ? mode : "";
  if (m.find_first_of("wa+") != std::string::npos) {
    if (refused_.empty()) {
      refused_ = path;
      reason_ = "assimp asked to write it";
    }
    return nullptr;
  }
  // A file that is not there is assimp's to handle (an OBJ loads without its missing materials).
  if (!PathExists(path)) return nullptr;
  try {
    CheckInputFile(path, max_bytes_, "a file the mesh refers to");
  } catch (const LoadError& e) {
    if (refused_.empty()) {
      refused_ = path;
      const std::string what = e.what();
      reason_ = what.substr(std::min(what.size(), e.where().size() + 2));  // without "path: "
    }
    return nullptr;
  }
  return DefaultIOSystem::Open(file, mode);
}

}  // namespace craneguard::internal
