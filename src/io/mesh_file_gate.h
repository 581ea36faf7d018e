#pragma once
// The files assimp opens for a mesh, through the input gate: the mesh file and whatever it
// names beside it (an OBJ's material library). assimp opens files itself, by name; this IOSystem
// hands it the descriptor the gate opened and checked instead, so the file assimp parses is the
// file the pre-scan read, and a FIFO or /dev/zero put in its place is never read.

#include <cstdint>
#include <string>

#include <assimp/DefaultIOSystem.h>

#include "common/input_file.h"

namespace craneguard::internal {

/// An assimp IOSystem whose streams read InputFiles. Opening `mesh_file`'s own path reads that
/// (already open) file; any other file is opened through the gate (a regular file of at most
/// `max_bytes`, recorded as an input of this command); one the gate refuses is not opened and
/// the first is remembered (the loader then refuses the mesh naming it). A missing file is left
/// to assimp. `mesh_file` must outlive the importer that owns this.
class MeshFileGate : public Assimp::DefaultIOSystem {
 public:
  MeshFileGate(const InputFile& mesh_file, std::uintmax_t max_bytes) : mesh_file_(mesh_file), max_bytes_(max_bytes) {}
  using DefaultIOSystem::Open;
  Assimp::IOStream* Open(const char* file, const char* mode = "rb") override;
  void Close(Assimp::IOStream* stream) override;
  /// Looks the file up without opening it (a FIFO's open could block).
  bool Exists(const char* file) const override;
  /// The first file refused or failing to read, and why ("" when none was).
  const std::string& refused() const { return refused_; }
  const std::string& reason() const { return reason_; }
  /// Remembers the first refusal (`what` is a LoadError's text, "path: reason").
  void Refuse(const std::string& path, const std::string& what);

 private:
  const InputFile& mesh_file_;
  std::uintmax_t max_bytes_;
  std::string refused_, reason_;
};

}  // namespace craneguard::internal
