// libFuzzer target for mesh files (STL, OBJ, COLLADA, PLY), read by LoadMesh: the input gate, the
// pre-scan and assimp behind it, and the checks after it. The input is written to a file in the
// work folder the test gives (CRANEGUARD_FUZZ_WORKDIR), named by what it starts like (.dae for
// XML, .ply, .obj for a vertex line, .stl otherwise). A LoadError is the right answer to a bad
// file; a crash, a hang, a sanitizer report, another exception or a non-finite vertex is a finding.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "craneguard/common/error.h"
#include "craneguard/io/mesh_io.h"

namespace {
std::string g_dir;

const char* Extension(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '<') return ".dae";
  if (text.rfind("ply", 0) == 0) return ".ply";
  if (first != std::string::npos && (text.compare(first, 2, "v ") == 0 || text.compare(first, 1, "#") == 0 || text.compare(first, 7, "mtllib ") == 0))
    return ".obj";
  return ".stl";
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = std::getenv("CRANEGUARD_FUZZ_WORKDIR");
  g_dir = std::string(dir ? dir : ".") + "/fuzz/";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string path = g_dir + "input" + Extension(text);
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) {
    std::fprintf(stderr, "mesh_fuzzer: cannot write %s (is CRANEGUARD_FUZZ_WORKDIR set?)\n", path.c_str());
    std::abort();
  }
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  try {
    const craneguard::TriangleMesh mesh = craneguard::LoadMesh(path);
    if (!mesh.vertices.allFinite()) {
      std::fprintf(stderr, "mesh_fuzzer: a non-finite vertex\n");
      std::abort();
    }
  } catch (const craneguard::LoadError&) {
  }
  return 0;
}
