#pragma once
// The files assimp opens for a mesh, through the input gate: the mesh file and whatever it
// names beside it (an OBJ's material library). assimp opens those itself, so a FIFO named by
// `mtllib` would block it and /dev/zero would be read without end.

#include <string>

#include <assimp/DefaultIOSystem.h>

namespace craneguard::internal {

/// An assimp IOSystem that opens only regular files of at most `max_bytes`, recording each as an
/// input of this command (TrackInputs); any other that exists is not opened, and the first is
/// remembered (the loader then refuses the mesh naming it). A missing file is left to assimp.
class MeshFileGate : public Assimp::DefaultIOSystem {
 public:
  explicit MeshFileGate(std::uintmax_t max_bytes) : max_bytes_(max_bytes) {}
  using DefaultIOSystem::Open;
  Assimp::IOStream* Open(const char* file, const char* mode = "rb") override;
  /// Looks the file up without opening it (assimp's own opens it, and a FIFO blocks there).
  bool Exists(const char* file) const override;
  /// The first file refused and why ("" when none was).
  const std::string& refused() const { return refused_; }
  const std::string& reason() const { return reason_; }

 private:
  std::uintmax_t max_bytes_;
  std::string refused_, reason_;
};

}  // namespace craneguard::internal
