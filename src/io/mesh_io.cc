#include "craneguard/io/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>
#include <filesystem>
#include <fstream>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Geometry>

#include "common/input_file.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "common/number_text.h"
#include "io/mesh_file.h"
#include "io/mesh_file_gate.h"
#include "io/mesh_prescan.h"

namespace craneguard {

namespace {

std::string LowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

Eigen::Matrix4d ToEigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d e;
  e << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2, m.d3, m.d4;
  return e;
}

// A mesh of the file placed by the composed transform of the node that references it.
struct MeshInstance {
  const aiMesh* mesh;
  Eigen::Affine3d X_FileMesh;
};

// Walks the node tree (iteratively: a hostile file may nest deeply) and composes each node's
// transform in double, exactly as written: assimp's aiProcess_PreTransformVertices skips any
// transform within 0.01 of identity per entry, which moves a mesh by up to 1 cm in silence.
std::vector<MeshInstance> CollectInstances(const std::string& path, const aiScene* scene, const Eigen::Affine3d& X_root) {
  std::vector<MeshInstance> out;
  std::vector<std::pair<const aiNode*, Eigen::Affine3d>> stack{{scene->mRootNode, X_root}};
  while (!stack.empty()) {
    const auto [node, X_parent] = stack.back();
    stack.pop_back();
    const Eigen::Matrix4d m = ToEigen(node->mTransformation);
    const std::string name = node->mName.length ? node->mName.C_Str() : "(unnamed)";
    if (!m.allFinite()) throw LoadError(path, "node '" + name + "' has a non-finite transform");
    if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9)
      throw LoadError(path, "node '" + name + "' has a projective transform (last row not 0 0 0 1)");
    Eigen::Affine3d X_node;
    X_node.matrix() = m;
    const Eigen::Affine3d X_FileNode = X_parent * X_node;
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
      if (node->mMeshes[i] >= scene->mNumMeshes) throw LoadError(path, "node '" + name + "' references a missing mesh");
      out.push_back({scene->mMeshes[node->mMeshes[i]], X_FileNode});
    }
    for (unsigned c = node->mNumChildren; c-- > 0;) stack.emplace_back(node->mChildren[c], X_FileNode);
  }
  return out;
}

}  // namespace

TriangleMesh LoadMesh(const std::string& path) {
  return internal::LoadMeshFile(internal::InputFile::Open(path, internal::kMaxMeshBytes, "a mesh file"));
}

// One open file for the pre-scan and assimp: the file parsed is the file checked.
TriangleMesh internal::LoadMeshFile(const InputFile& file) {
  const std::string& path = file.path();
  const std::string ext = LowerExtension(path);
  if (!internal::IsMeshFormat(ext))
    throw LoadError(path, "unsupported mesh format '" + ext + "' (craneguard reads .stl, .obj, .dae and .ply meshes)");
  internal::PrescanMeshFile(file, ext);
  Assimp::Importer importer;
  // Keep points and lines out of the triangle list; they carry no surface to sample.
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  // assimp turns every COLLADA file to Y up (rotating the root by the file's <up_axis>); the
  // rotation below takes that Y up to craneguard's Z up, so a Y_UP file and its Z_UP twin load
  // alike, and a Z_UP file comes out in its own axes (the two rotations cancel exactly).
  const bool collada = ext == ".dae";
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, false);
  // assimp's own validation runs first among its steps: a face naming a vertex the mesh does not
  // have (a PLY index of -2^31) is an error there, not a crash in the steps after it.
  // Every file assimp opens goes through the input gate (an OBJ's mtllib too), the mesh file as
  // the descriptor opened above.
  auto* const gate = new internal::MeshFileGate(file, internal::kMaxMeshBytes);
  importer.SetIOHandler(gate);  // the importer owns it
  const aiScene* scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
  if (!gate->refused().empty()) throw LoadError(gate->refused(), gate->reason() + " (" + path + " names it)");
  if (scene == nullptr || scene->mRootNode == nullptr)
    throw LoadError(path, std::string("cannot read mesh: ") + importer.GetErrorString());
  // A face without vertices passes assimp's validation, and its triangulation then asserts and
  // aborts (a PLY face list of count 0, found by mesh_fuzzer): refused before the steps run.
  for (unsigned m = 0; m < scene->mNumMeshes; ++m)
    for (unsigned f = 0; f < scene->mMeshes[m]->mNumFaces; ++f)
      if (scene->mMeshes[m]->mFaces[f].mNumIndices == 0)
        throw LoadError(path, "mesh face " + std::to_string(f) + " has no vertices");
  scene = importer.ApplyPostProcessing(aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_SortByPType | aiProcess_FindDegenerates);
  if (scene == nullptr || scene->mRootNode == nullptr)
    throw LoadError(path, std::string("cannot read mesh: ") + importer.GetErrorString());
  Eigen::Affine3d X_root = Eigen::Affine3d::Identity();
  if (collada) X_root.linear() << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // Y up → Z up: (x, y, z) ↦ (x, −z, y)

  const std::vector<MeshInstance> instances = CollectInstances(path, scene, X_root);
  TriangleMesh mesh;
  std::size_t nv = 0, nt = 0;
  for (const MeshInstance& in : instances) {
    const aiMesh* am = in.mesh;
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
  for (const MeshInstance& in : instances) {
    const aiMesh* am = in.mesh;
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    // A mirroring transform turns the faces inside out; swap two corners to keep them outward.
    const bool mirrored = in.X_FileMesh.linear().determinant() < 0;
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& p = am->mVertices[i];
      mesh.vertices.col(v0 + i) = in.X_FileMesh * Eigen::Vector3d(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (int k = 0; k < 3; ++k)
        if (face.mIndices[k] >= am->mNumVertices)
          throw LoadError(path, "mesh face " + std::to_string(f) + " names vertex " + std::to_string(face.mIndices[k]) + " of " +
                                    std::to_string(am->mNumVertices));
      const int a = static_cast<int>(v0 + face.mIndices[0]), b = static_cast<int>(v0 + face.mIndices[1]),
                c = static_cast<int>(v0 + face.mIndices[2]);
      if (mirrored) mesh.triangles.col(t++) << a, c, b;
      else mesh.triangles.col(t++) << a, b, c;
    }
    v0 += am->mNumVertices;
  }
  if (!mesh.vertices.allFinite()) throw LoadError(path, "mesh has non-finite vertex coordinates");
  Eigen::Index far = 0;
  const double reach = mesh.vertices.colwise().norm().maxCoeff(&far);
  if (!(reach <= kMaxMeshCoordinate))
    throw LoadError(path, "mesh vertex " + std::to_string(far) + " lies " + internal::NumberText(reach) + " from the file's origin, beyond the " +
                              internal::NumberText(kMaxMeshCoordinate) + " a mesh file may reach (check its unit or scale)");
  if (!(mesh.Area() > 0)) throw LoadError(path, "mesh has no surface: every triangle's corners coincide or lie on one line");
  return mesh;
}

TriangleMesh LoadMeshWithin(const std::string& path, double max_reach_m) {
  TriangleMesh mesh = LoadMesh(path);
  const double reach = mesh.vertices.colwise().norm().maxCoeff();
  if (!(reach <= max_reach_m))
    throw LoadError(path, "mesh reaches " + internal::NumberText(reach) + " m from its origin, beyond the " + internal::NumberText(max_reach_m) +
                              " m a model part may span (check the unit: a mesh in millimetres reads as meters)");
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
