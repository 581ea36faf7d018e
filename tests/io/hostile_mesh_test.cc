// Mesh files that crashed assimp or the sampler after it, or that it read in silence as another
// mesh: each is an error naming the file and what is wrong, from the pre-scan before assimp
// parses it, assimp's validation, or the checks after it; the nearest legal files still load.

#include <sys/stat.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/io/mesh_io.h"
#include "error_of.h"
#include "io/mesh_file.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

std::string Write(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

template <typename T>
std::string Bytes(const std::vector<T>& values) {
  return std::string(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
}

// A binary STL of one triangle.
std::string Stl(const std::vector<float>& corners) {
  const uint32_t n = 1;
  std::vector<float> record{0, 0, 1};
  record.insert(record.end(), corners.begin(), corners.end());
  return std::string(80, '\0') + Bytes(std::vector<uint32_t>{n}) + Bytes(record) + std::string(2, '\0');
}

// A COLLADA file of one triangle under `nesting` nested nodes, the innermost scaled by `scale`.
std::string Collada(const std::string& unit_meter, const std::string& up_axis, int nesting = 1, const std::string& scale = "1 1 1",
                    const std::string& float_count = "9") {
  std::string nodes;
  for (int i = 0; i < nesting; ++i) nodes += "<node>";
  nodes += "<scale>" + scale + "</scale><instance_geometry url=\"#g\"/>";
  for (int i = 0; i < nesting; ++i) nodes += "</node>";
  return R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
<asset><unit meter=")" + unit_meter + R"("/><up_axis>)" + up_axis + R"(</up_axis></asset>
<library_geometries><geometry id="g"><mesh>
<source id="p"><float_array id="pa" count=")" + float_count + R"(">0 0 0 1 0 0 0 1 0</float_array>
<technique_common><accessor source="#pa" count="3" stride="3"><param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common></source>
<vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
<triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
</mesh></geometry></library_geometries>
<library_visual_scenes><visual_scene id="s">)" + nodes + R"(</visual_scene></library_visual_scenes>
<scene><instance_visual_scene url="#s"/></scene></COLLADA>
)";
}

// A binary PLY mesh: three vertices and one triangle with the given indices, `faces` claimed.
std::string Ply(const std::vector<int32_t>& indices, const std::string& faces = "1") {
  const std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                             "property float z\nelement face " + faces + "\nproperty list uchar int vertex_indices\nend_header\n";
  return header + Bytes(std::vector<float>{0, 0, 0, 1, 0, 0, 0, 1, 0}) + std::string(1, '\3') + Bytes(indices);
}

std::string ErrorOfLoad(const std::string& path) {
  return test::ErrorOf([&] { LoadMesh(path); });
}

TEST(HostileMesh, CoordinatesBeyondAMeshFilesReachAreRefusedBeforeTheSamplerSquaresThem) {
  // Squared distances of 3e38 overflowed the sampler's float k-d tree, which then found no
  // nearest sample and read an uninitialised index (SIGSEGV).
  const std::string dir = test::TempDir("hostile_mesh_far");
  const std::string stl = Write(dir + "/huge.stl", Stl({0, 0, 0, 3e38f, 0, 0, 0, 3e38f, 0}));
  EXPECT_THAT(ErrorOfLoad(stl), AllOf(HasSubstr(stl), HasSubstr("lies 3e+38 from the file's origin"), HasSubstr("1e+07")));
  const std::string dae = Write(dir + "/scaled.dae", Collada("1", "Z_UP", 1, "1e30 1e30 1e30"));
  EXPECT_THAT(ErrorOfLoad(dae), AllOf(HasSubstr(dae), HasSubstr("lies 1e+30")));
  // A mesh on its own must lie within a model part's reach, as a URDF mesh of its link.
  const std::string far = Write(dir + "/far.stl", Stl({0, 0, 0, 2000, 0, 0, 0, 1, 0}));
  EXPECT_EQ(LoadMesh(far).num_triangles(), 1u);
  EXPECT_THAT(test::ErrorOf([&] { LoadMeshWithin(far, 1000); }), AllOf(HasSubstr(far), HasSubstr("reaches 2000 m"), HasSubstr("1000 m")));
  const std::string near = Write(dir + "/near.stl", Stl({0, 0, 0, 999, 0, 0, 0, 1, 0}));
  EXPECT_EQ(LoadMeshWithin(near, 1000).num_triangles(), 1u);
}

TEST(HostileMesh, ColladaNestedDeeperThanAnyMeshIsRefusedBeforeAssimpRecursesThroughIt) {
  // 100 000 nested nodes overflowed assimp's stack.
  const std::string dir = test::TempDir("hostile_mesh_nested");
  const std::string deep = Write(dir + "/deep.dae", Collada("1", "Z_UP", 100'000));
  EXPECT_THAT(ErrorOfLoad(deep), AllOf(HasSubstr(deep), HasSubstr("nest deeper than 256 levels")));
  // COLLADA, library_visual_scenes and visual_scene hold the nodes: 250 nested nodes are legal.
  EXPECT_EQ(LoadMesh(Write(dir + "/nested.dae", Collada("1", "Z_UP", 250))).num_triangles(), 1u);
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/deeper.dae", Collada("1", "Z_UP", 254))), HasSubstr("nest deeper"));
}

TEST(HostileMesh, ColladaUnitsAxesAndCountsThatCannotBeRightAreRefused) {
  const std::string dir = test::TempDir("hostile_mesh_collada");
  // A negative unit mirrored the mesh; an unknown up axis was read as Y_UP.
  for (const std::string unit : {"-1", "0", "abc", "inf"})
    EXPECT_THAT(ErrorOfLoad(Write(dir + "/unit.dae", Collada(unit, "Z_UP"))),
                AllOf(HasSubstr("unit.dae"), HasSubstr("<unit meter=\"" + unit + "\">"), HasSubstr("positive number of meters")));
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/axis.dae", Collada("1", "W_UP"))),
              AllOf(HasSubstr("axis.dae"), HasSubstr("<up_axis> is 'W_UP'"), HasSubstr("X_UP, Y_UP or Z_UP")));
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/count.dae", Collada("1", "Z_UP", 1, "1 1 1", "4000000000"))),
              AllOf(HasSubstr("count.dae"), HasSubstr("<float_array> says count=\"4000000000\"")));
  // An index that is not a whole number: assimp looped over "1x" and "1.5" growing its index list
  // (gigabytes in seconds, found by mesh_fuzzer), and read "-1" as another index.
  for (const std::string index : {"1x", "1.5", "-1"}) {
    std::string text = Collada("1", "Z_UP");
    text.replace(text.find("<p>0 1 2</p>"), 12, "<p>0 " + index + " 2</p>");
    EXPECT_THAT(ErrorOfLoad(Write(dir + "/index.dae", text)), AllOf(HasSubstr("index.dae"), HasSubstr("its <p> holds '"),
                                                                   HasSubstr("whole numbers ≥ 0 only")))
        << index;
  }
  for (const std::string axis : {"X_UP", "Y_UP", "Z_UP"})
    EXPECT_EQ(LoadMesh(Write(dir + "/ok.dae", Collada("0.001", axis))).num_triangles(), 1u) << axis;
}

TEST(HostileMesh, PlyFacesNamingNoVertexAndCountsLargerThanTheFileAreRefused) {
  const std::string dir = test::TempDir("hostile_mesh_ply");
  // An index of -2^31 crashed a step after assimp's PLY reader; its validation now reports it.
  for (const int32_t bad : {INT32_MIN, 3, -1})
    EXPECT_THAT(ErrorOfLoad(Write(dir + "/index.ply", Ply({0, 1, bad}))), AllOf(HasSubstr("index.ply"), HasSubstr("out of range"))) << bad;
  // 4e9 faces in a 200-byte file: std::bad_alloc inside assimp.
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/faces.ply", Ply({0, 1, 2}, "4000000000"))),
              AllOf(HasSubstr("faces.ply"), HasSubstr("4000000000 face"), HasSubstr("can hold")));
  EXPECT_EQ(LoadMesh(Write(dir + "/ok.ply", Ply({0, 1, 2}))).num_triangles(), 1u);
  // Two vertex elements: assimp's reader freed memory twice (found by mesh_fuzzer).
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/two.ply", "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nelement vertex 6\nproperty float x\n"
                                                  "end_header\n0 0 1\n3 0 1 2\n4 0 1 3")),
              AllOf(HasSubstr("two.ply"), HasSubstr("declares the element 'vertex' twice")));
  // Faces over vertices without positions: assimp's triangulation asserted and aborted (found by mesh_fuzzer).
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/nopos.ply", "ply\nformat ascii \nelement vertex 3\nproperty char red\nelement face 2\n"
                                                    "property list char int vertex_indices\nend_header\n" + std::string(10, '\xff'))),
              AllOf(HasSubstr("nopos.ply"), HasSubstr("vertex element lacks an x, y or z property")));
  // A face of no vertices passed assimp's validation and its triangulation aborted (found by mesh_fuzzer).
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/empty_face.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                                         "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
                                                         "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n0\n")),
              AllOf(HasSubstr("empty_face.ply"), HasSubstr("mesh face 1 has no vertices")));
  // A header without its end: assimp's reader looped without end (found by mesh_fuzzer).
  for (const std::string header : {"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n",
                                   "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty$float y\nproperty float 0\n0 0 1\n3 0 1 2\n"})
    EXPECT_THAT(ErrorOfLoad(Write(dir + "/noend.ply", header)), AllOf(HasSubstr("noend.ply"), HasSubstr("no end_header line")));
}

TEST(HostileMesh, AMeshWithoutSurfaceOrOfAnotherFormatIsRefusedNamingWhy) {
  const std::string dir = test::TempDir("hostile_mesh_other");
  // Collinear corners: the sampler's precondition text reached users.
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/line.stl", Stl({0, 0, 0, 1, 0, 0, 2, 0, 0}))),
              AllOf(HasSubstr("line.stl"), HasSubstr("no surface"), Not(HasSubstr("precondition"))));
  for (const std::string name : {"part.off", "part.zae", "part.gltf"})
    EXPECT_THAT(ErrorOfLoad(Write(dir + "/" + name, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")),
                AllOf(HasSubstr(name), HasSubstr("unsupported mesh format"), HasSubstr(".stl, .obj, .dae and .ply")));
}

// A COLLADA scene graph with <instance_node>s: `library` holds the nodes they name.
std::string ColladaInstances(const std::string& library, const std::string& scene) {
  std::string text = Collada("1", "Z_UP");
  const std::string visual = "<library_visual_scenes>";
  text.insert(text.find(visual), "<library_nodes>" + library + "</library_nodes>\n");
  const std::string begin = "<visual_scene id=\"s\">", end = "</visual_scene>";
  const auto at = text.find(begin) + begin.size();
  return text.replace(at, text.find(end) - at, scene);
}

TEST(HostileMesh, ColladaInstanceCyclesAndExplosionsAreRefusedBeforeAssimpBuildsTheGraph) {
  // A node instancing itself made assimp recurse until its stack overflowed (SIGSEGV).
  const std::string dir = test::TempDir("hostile_mesh_instances");
  const std::string geometry = "<instance_geometry url=\"#g\"/>";
  const std::string self = Write(dir + "/self.dae", ColladaInstances("<node id=\"a\">" + geometry + "<instance_node url=\"#a\"/></node>",
                                                                    "<node><instance_node url=\"#a\"/></node>"));
  EXPECT_THAT(ErrorOfLoad(self), AllOf(HasSubstr(self), HasSubstr("<node id=\"a\"> is instanced (<instance_node>) within itself")));
  // Through a nested node and a second node: a and b instance each other.
  const std::string pair = Write(dir + "/pair.dae", ColladaInstances("<node id=\"a\"><node>" + geometry + "<instance_node url=\"#b\"/></node></node>"
                                                                    "<node id=\"b\"><instance_node url=\"#a\"/></node>",
                                                                    "<node><instance_node url=\"#b\"/></node>"));
  EXPECT_THAT(ErrorOfLoad(pair), AllOf(HasSubstr(pair), HasSubstr("within itself: a cycle")));
  // Each level instancing the next twice: 2^40 nodes from a file of 40 lines.
  std::string doubling = "<node id=\"n0\">" + geometry + "</node>";
  for (int i = 1; i <= 40; ++i)
    doubling += "<node id=\"n" + std::to_string(i) + "\"><instance_node url=\"#n" + std::to_string(i - 1) + "\"/><instance_node url=\"#n" +
                std::to_string(i - 1) + "\"/></node>";
  const std::string twice = Write(dir + "/twice.dae", ColladaInstances(doubling, "<node><instance_node url=\"#n40\"/></node>"));
  EXPECT_THAT(ErrorOfLoad(twice), AllOf(HasSubstr(twice), HasSubstr("expands (with the nodes it instances) to more than 1000000 nodes")));
  // A chain of 300 distinct instances nests as deep as 300 nested nodes.
  std::string chain = "<node id=\"c0\">" + geometry + "</node>";
  for (int i = 1; i <= 300; ++i) chain += "<node id=\"c" + std::to_string(i) + "\"><instance_node url=\"#c" + std::to_string(i - 1) + "\"/></node>";
  const std::string deep = Write(dir + "/chain.dae", ColladaInstances(chain, "<node><instance_node url=\"#c300\"/></node>"));
  EXPECT_THAT(ErrorOfLoad(deep), AllOf(HasSubstr(deep), HasSubstr("nested deeper than 256 levels")));
  // A node instanced twice is two copies of its mesh: legal, and both are loaded.
  const std::string two = Write(dir + "/two.dae", ColladaInstances("<node id=\"a\">" + geometry + "</node>",
                                                                  "<node><instance_node url=\"#a\"/></node><node><translate>0 0 5</translate>"
                                                                  "<instance_node url=\"#a\"/></node>"));
  EXPECT_EQ(LoadMesh(two).num_triangles(), 2u);
}

TEST(HostileMesh, APlyVertexCoordinateThatIsNotOneNumberIsRefusedNamingIt) {
  // assimp dropped the vertices ("No meshes remaining") or took the first of two x.
  const std::string dir = test::TempDir("hostile_mesh_ply_coordinates");
  const std::string tail = "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  const std::string list = Write(dir + "/list.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty list uchar float x\n" + tail +
                                                        "1 0 0 0\n1 1 0 0\n1 0 1 0\n3 0 1 2\n");
  EXPECT_THAT(ErrorOfLoad(list), AllOf(HasSubstr(list), HasSubstr("vertex property x is a list")));
  const std::string twice = Write(dir + "/twice.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float x\n" + tail +
                                                          "0 5 0 0\n1 5 0 0\n0 5 1 0\n3 0 1 2\n");
  EXPECT_THAT(ErrorOfLoad(twice), AllOf(HasSubstr(twice), HasSubstr("names the vertex property x twice")));
}

// The pre-scan and assimp read the descriptor the input gate opened, not the file's name again: a
// file renamed over the mesh after the gate opened it (one the pre-scan would refuse, or one of
// another size), a FIFO or a link to /dev/zero in its place, is never read.
TEST(HostileMesh, TheMeshParsedIsTheFileTheGateOpenedWhateverIsPutInItsPlace) {
  const std::string dir = test::TempDir("hostile_mesh_swap");
  const std::string two = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\n"
                          "facet normal 0 0 1\nouter loop\nvertex 0 0 5\nvertex 1 0 5\nvertex 0 1 5\nendloop\nendfacet\nendsolid\n";
  struct Case {
    std::string name, good, swapped_in;
  };
  const std::vector<Case> cases = {
      {"part.stl", Stl({0, 0, 0, 1, 0, 0, 0, 1, 0}), two},
      {"part.dae", Collada("1", "Z_UP"), Collada("1", "Z_UP", 100'000)},
      {"part.ply", Ply({0, 1, 2}), Ply({0, 1, 2}, "4000000000")},
      {"part.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n"},
  };
  for (const Case& c : cases) {
    const std::string path = Write(dir + "/" + c.name, c.good);
    for (const std::string swap : {"file", "fifo", "zero"}) {
      Write(path, c.good);
      const internal::InputFile file = internal::InputFile::Open(path, internal::kMaxMeshBytes, "a mesh file");
      std::filesystem::remove(path);
      if (swap == "file") Write(path, c.swapped_in);
      if (swap == "fifo") ASSERT_EQ(mkfifo(path.c_str(), 0600), 0);
      if (swap == "zero") std::filesystem::create_symlink("/dev/zero", path);
      TriangleMesh mesh;
      ASSERT_NO_THROW(mesh = internal::LoadMeshFile(file)) << c.name << " " << swap;
      EXPECT_EQ(mesh.num_triangles(), 1u) << c.name << " " << swap;
      EXPECT_NEAR(mesh.Area(), 0.5, 1e-9) << c.name << " " << swap;
      std::filesystem::remove(path);
    }
  }
}

}  // namespace
}  // namespace craneguard
