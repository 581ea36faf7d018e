#include "craneguard/io/mesh_io.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <vector>

#include <Eigen/Geometry>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/model/surface_sampler.h"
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

// A COLLADA file holding one irregular tetrahedron (no symmetry a wrong transform could hide
// behind) in one node with the given transform elements, unit and up axis.
std::string WriteTetraDae(const std::string& dir, const std::string& name, const std::string& node_transform,
                          const std::string& unit_meter, const std::string& up_axis) {
  const std::string path = dir + "/" + name + ".dae";
  std::ofstream(path) << R"(<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="u" meter=")" << unit_meter << R"("/><up_axis>)" << up_axis << R"(</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="p"><float_array id="pa" count="12">0.1 0.2 0.3  0.6 0.25 0.35  0.2 0.9 0.3  0.25 0.3 1.1</float_array>
      <technique_common><accessor source="#pa" count="4" stride="3">
        <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
      </accessor></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#p"/></vertices>
    <triangles count="4"><input semantic="VERTEX" source="#v" offset="0"/><p>0 2 1 0 1 3 1 2 3 0 3 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="S"><node id="n" name="n">)"
                      << node_transform << R"(<instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#S"/></scene>
</COLLADA>
)";
  return path;
}

// Largest distance from a point of `a` to its nearest point of `b`, both ways.
double Hausdorff(const Eigen::Matrix3Xf& a, const Eigen::Matrix3Xf& b) {
  auto one_way = [](const Eigen::Matrix3Xf& p, const Eigen::Matrix3Xf& q) {
    double worst = 0;
    for (Eigen::Index i = 0; i < p.cols(); ++i)
      worst = std::max(worst, static_cast<double>((q.colwise() - p.col(i)).colwise().norm().minCoeff()));
    return worst;
  };
  return std::max(one_way(a, b), one_way(b, a));
}

TEST(LoadMesh, ColladaTransformsUnitsAndUpAxisEqualAnIndependentTransform) {
  const std::string dir = test::TempDir("dae_exact");
  // The reference: the same tetrahedron with an identity node, meters, Z up.
  const TriangleMesh plain = LoadMesh(WriteTetraDae(dir, "plain", "", "1", "Z_UP"));
  ASSERT_EQ(plain.num_triangles(), 4u);
  SamplerOptions sampling;
  sampling.num_points = 300;
  const PointCloud plain_cloud = SampleSurface(plain, sampling).cloud;

  struct Case {
    const char* name;
    std::string node, unit, up;
    Eigen::Affine3d X;  // what the file means: file → craneguard (meters, Z up)
  };
  const double deg = M_PI / 180;
  Eigen::Affine3d y_up = Eigen::Affine3d::Identity();
  y_up.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, 0.5).normalized();
  const std::vector<Case> cases = {
      // 3 mm and 0.3°: within assimp's 0.01 "identity" epsilon, so PreTransformVertices dropped them.
      {"offset_3mm", "<translate>0.003 0 0</translate>", "1", "Z_UP", Eigen::Affine3d(Eigen::Translation3d(0.003, 0, 0))},
      {"rotation_0.3deg", "<rotate>0 0 1 0.3</rotate>", "1", "Z_UP",
       Eigen::Affine3d(Eigen::AngleAxisd(0.3 * deg, Eigen::Vector3d::UnitZ()))},
      // (assimp does not normalise a <rotate> axis, so the file gives a unit one, as exporters do.)
      {"rotation_37deg", "<translate>0.5 -0.2 1.5</translate><rotate>0.4364357804719848 0.8728715609439696 0.2182178902359924 37</rotate>",
       "1", "Z_UP",
       Eigen::Translation3d(0.5, -0.2, 1.5) * Eigen::AngleAxisd(37 * deg, axis)},
      {"y_up", "", "1", "Y_UP", y_up},
      {"inches", "<translate>10 0 0</translate>", "0.0254", "Z_UP",
       Eigen::Scaling(0.0254) * Eigen::Translation3d(10, 0, 0)},
      {"y_up_mm_matrix", "<matrix>1 0 0 2 0 1 0 3 0 0 1 4 0 0 0 1</matrix>", "0.001", "Y_UP",
       y_up * Eigen::Scaling(0.001) * Eigen::Translation3d(2, 3, 4)},
  };
  for (const Case& c : cases) {
    const TriangleMesh got = LoadMesh(WriteTetraDae(dir, c.name, c.node, c.unit, c.up));
    ASSERT_EQ(got.num_vertices(), plain.num_vertices()) << c.name;
    // Vertex by vertex, against the transform computed here in double.
    const Eigen::Matrix3Xd want = c.X * plain.vertices;
    EXPECT_LT((got.vertices - want).cwiseAbs().maxCoeff(), 1e-6) << c.name << "\n" << got.vertices << "\n" << want;
    // The sampled clouds: sampling commutes with a rigid motion and a uniform scale.
    const PointCloud cloud = SampleSurface(got, sampling).cloud;
    const Eigen::Matrix3Xf want_cloud = (c.X * plain_cloud.points.cast<double>()).cast<float>();
    EXPECT_LT(Hausdorff(cloud.points, want_cloud), 1e-5) << c.name;
  }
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
