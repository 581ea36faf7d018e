#include "craneguard/io/mesh_io.h"

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string LoadErrorMessage(const std::string& path) {
  try {
    LoadMesh(path);
  } catch (const LoadError& e) {
    return e.what();
  }
  return "no error";
}

TEST(LoadMesh, ReadsTheBundledCraneStl) {
  const TriangleMesh grabber = LoadMesh(test::SourcePath("models/hiab_xs033/meshes/grabber.stl"));
  EXPECT_GT(grabber.num_triangles(), 100u);
  // The grabber is about 0.6 m wide with its claws open and hangs below the TCP.
  const double width = grabber.BoundsMax().x() - grabber.BoundsMin().x();
  EXPECT_GT(width, 0.55);
  EXPECT_LT(width, 0.70);
  EXPECT_LT(grabber.BoundsMax().z(), -0.3);
}

TEST(LoadMesh, StlRoundTripKeepsTheGeometry) {
  const std::string dir = test::TempDir("stl_round_trip");
  const TriangleMesh box = MakeBoxMesh({0.3, 0.2, 0.1});
  WriteStl(dir + "/box.stl", box);
  const TriangleMesh back = LoadMesh(dir + "/box.stl");
  EXPECT_EQ(back.num_triangles(), 12u);
  EXPECT_NEAR(back.Area(), box.Area(), 1e-6);
  EXPECT_TRUE(back.BoundsMax().isApprox(box.BoundsMax(), 1e-6));
}

TEST(LoadMesh, ColladaNodeTransformsAndUnitsMatchTheCollisionStl) {
  CG_SKIP_WITHOUT_TESTDATA();
  // The UR5 ships each part twice, as a COLLADA visual and an STL collision mesh in the same
  // frame. If the DAE's scene graph, <unit> or <up_axis> were ignored the bounds would disagree.
  const std::string meshes = test::Ur5Root() + "/robots/ur_description/meshes/ur5/";
  for (const char* part : {"base", "shoulder", "upperarm", "forearm", "wrist1", "wrist2", "wrist3"}) {
    const TriangleMesh visual = LoadMesh(meshes + "visual/" + part + ".dae");
    const TriangleMesh collision = LoadMesh(meshes + "collision/" + part + ".stl");
    EXPECT_LT((visual.BoundsMin() - collision.BoundsMin()).cwiseAbs().maxCoeff(), 0.01) << part;
    EXPECT_LT((visual.BoundsMax() - collision.BoundsMax()).cwiseAbs().maxCoeff(), 0.01) << part;
  }
}

TEST(LoadMesh, ColladaUnitsNestedNodesAndZUpAreApplied) {
  // A triangle of 100 mm legs, in a node rotated 90° about z inside a node moved 1000 mm along x.
  const std::string dir = test::TempDir("dae_nodes");
  std::ofstream(dir + "/t.dae") << R"DAE(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="millimeter" meter="0.001"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="tri-mesh" name="tri">
      <mesh>
        <source id="tri-pos">
          <float_array id="tri-pos-array" count="9">0 0 0 100 0 0 0 100 0</float_array>
          <technique_common><accessor source="#tri-pos-array" count="3" stride="3">
            <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
          </accessor></technique_common>
        </source>
        <vertices id="tri-vtx"><input semantic="POSITION" source="#tri-pos"/></vertices>
        <triangles count="1"><input semantic="VERTEX" source="#tri-vtx" offset="0"/><p>0 1 2</p></triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene" name="Scene">
      <node id="outer" name="outer"><translate>1000 0 0</translate>
        <node id="inner" name="inner"><rotate>0 0 1 90</rotate>
          <instance_geometry url="#tri-mesh"/>
        </node>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
)DAE";
  const TriangleMesh m = LoadMesh(dir + "/t.dae");
  ASSERT_EQ(m.num_triangles(), 1u);
  EXPECT_TRUE(m.BoundsMin().isApprox(Eigen::Vector3d(0.9, 0.0, 0.0), 1e-6)) << m.BoundsMin().transpose();
  EXPECT_LT((m.BoundsMax() - Eigen::Vector3d(1.0, 0.1, 0.0)).norm(), 1e-6) << m.BoundsMax().transpose();
}

TEST(LoadMesh, ReadsObjAndPlyMeshes) {
  const std::string dir = test::TempDir("obj_ply");
  std::ofstream(dir + "/quad.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
  const TriangleMesh quad = LoadMesh(dir + "/quad.obj");
  EXPECT_EQ(quad.num_triangles(), 2u);  // the quad is triangulated
  EXPECT_NEAR(quad.Area(), 1.0, 1e-9);
  CG_SKIP_WITHOUT_TESTDATA();
  const TriangleMesh cube = LoadMesh(test::TestData("scans/pcl/cube.ply"));
  EXPECT_EQ(cube.num_triangles(), 12u);
}

TEST(LoadMesh, ErrorsNameTheFile) {
  const std::string dir = test::TempDir("mesh_errors");
  EXPECT_THAT(LoadErrorMessage(dir + "/nothere.stl"), AllOf(HasSubstr("nothere.stl"), HasSubstr("no such")));
  std::ofstream(dir + "/points.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\n";
  EXPECT_THAT(LoadErrorMessage(dir + "/points.obj"), HasSubstr("points.obj"));
  std::ofstream(dir + "/garbage.stl") << "solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 oops\n";
  EXPECT_THAT(LoadErrorMessage(dir + "/garbage.stl"), HasSubstr("garbage.stl"));
  std::ofstream(dir + "/empty.stl") << "solid empty\nendsolid empty\n";
  EXPECT_THAT(LoadErrorMessage(dir + "/empty.stl"), AllOf(HasSubstr("empty.stl")));
}

}  // namespace
}  // namespace craneguard
