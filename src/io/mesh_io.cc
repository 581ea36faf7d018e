#include "craneguard/io/mesh_io.h"

#include <cstdint>
#include <filesystem>
#include <fstream>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "common/input_file.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"

namespace craneguard {

TriangleMesh LoadMesh(const std::string& path) {
  internal::CheckInputFile(path, internal::kMaxMeshBytes, "a mesh file");
  Assimp::Importer importer;
  // Keep points and lines out of the triangle list; they carry no surface to sample.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  // assimp turns Z_UP COLLADA files to its own Y-up; robot descriptions mean the file's axes.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  const aiScene* scene = importer.ReadFile(
      path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_PreTransformVertices |
                aiProcess_SortByPType | aiProcess_FindDegenerates);
  if (scene == nullptr) throw LoadError(path, std::string("cannot read mesh: ") + importer.GetErrorString());

  TriangleMesh mesh;
  std::size_t nv = 0, nt = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    nv += am->mNumVertices;
    for (unsigned f = 0; f < am->mNumFaces; ++f) nt += am->mFaces[f].mNumIndices == 3 ? 1 : 0;
  }
  if (nt == 0) throw LoadError(path, "mesh has no triangles");
  // Indices are stored as int: more would wrap (and no crane part needs a fraction of it).
  constexpr std::size_t kMaxMeshElements = 50'000'000;
  if (nv > kMaxMeshElements || nt > kMaxMeshElements)
    throw LoadError(path, "mesh has " + std::to_string(nv) + " vertices and " + std::to_string(nt) + " triangles, more than the " +
                              std::to_string(kMaxMeshElements) + " a mesh may have");
  mesh.vertices.resize(3, static_cast<Eigen::Index>(nv));
  mesh.triangles.resize(3, static_cast<Eigen::Index>(nt));
  Eigen::Index v0 = 0, t = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& p = am->mVertices[i];
      mesh.vertices.col(v0 + i) << p.x, p.y, p.z;
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int k = 0; k < 3; ++k)
        if (face.mIndices[k] >= am->mNumVertices)
          throw LoadError(path, "mesh face " + std::to_string(f) + " names vertex " + std::to_string(face.mIndices[k]) + " of " +
                                    std::to_string(am->mNumVertices));
      mesh.triangles.col(t++) << static_cast<int>(v0 + face.mIndices[0]), static_cast<int>(v0 + face.mIndices[1]),
          static_cast<int>(v0 + face.mIndices[2]);
    }
    v0 += am->mNumVertices;
  }
  if (!mesh.vertices.allFinite()) throw LoadError(path, "mesh has non-finite vertex coordinates");
  return mesh;
}

void WriteStl(const std::string& path, const TriangleMesh& mesh) {
  AtomicOutput file(path);
  std::ostream& out = file.stream();
  char header[80] = "craneguard binary STL, meters";
  out.write(header, 80);
  const uint32_t n = static_cast<uint32_t>(mesh.num_triangles());
  out.write(reinterpret_cast<const char*>(&n), 4);
  for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.triangles(0, t));
    const Eigen::Vector3d b = mesh.vertices.col(mesh.triangles(1, t));
    const Eigen::Vector3d c = mesh.vertices.col(mesh.triangles(2, t));
    const Eigen::Vector3f normal = (b - a).cross(c - a).normalized().cast<float>();
    float rec[12];
    for (int k = 0; k < 3; ++k) {
      rec[k] = normal[k];
      rec[3 + k] = static_cast<float>(a[k]);
      rec[6 + k] = static_cast<float>(b[k]);
      rec[9 + k] = static_cast<float>(c[k]);
    }
    out.write(reinterpret_cast<const char*>(rec), sizeof(rec));
    const uint16_t attr = 0;
    out.write(reinterpret_cast<const char*>(&attr), 2);
  }
  file.Commit();
}

}  // namespace craneguard
