// The craneguard command line as a user runs it: exit codes, one-line errors, --json output.

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

using Result = test::CliResult;
using test::RunCli;

nlohmann::json RunJson(const std::string& args) {
  const Result r = RunCli(args, /*stdout_only=*/true);
  EXPECT_EQ(r.exit_code, 0) << args;
  return nlohmann::json::parse(r.out);
}

// The top-level help says, besides the commands, where this build finds its data and plugins.
TEST(Cli, HelpNamesTheDataAndPluginFoldersInUse) {
  const Result help = RunCli("--help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.out, AllOf(HasSubstr("simulate"), HasSubstr(test::SourcePath("scenarios/paper.yaml")),
                              HasSubstr("src/craneguard/plugins"), HasSubstr("CRANEGUARD_PLUGIN_PATH"),
                              HasSubstr("CRANEGUARD_DATA_DIR"), HasSubstr("Exit status")));
  const Result version = RunCli("--version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_THAT(version.out, HasSubstr("craneguard 0."));
  // A command's help has its own description and exit status, not the top-level folders list.
  EXPECT_THAT(RunCli("simulate --help").out, ::testing::Not(HasSubstr("CRANEGUARD_PLUGIN_PATH")));
}

TEST(ModelInfoCommand, ListsTheCranesJointsAndLinksAsJson) {
  const auto j = RunJson("model-info " + test::CraneUrdf() + " --json");
  int actuated = 0, passive = 0;
  for (const auto& joint : j["joints"]) {
    if (joint["type"] == "fixed") continue;
    (joint["passive"].get<bool>() ? passive : actuated)++;
    EXPECT_TRUE(joint["lower"].is_number()) << joint;
    EXPECT_TRUE(joint["upper"].is_number()) << joint;
    EXPECT_TRUE(joint["max_velocity"].is_number()) << joint;
  }
  EXPECT_EQ(actuated, 4);
  EXPECT_EQ(passive, 2);
  bool grabber = false;
  for (const auto& link : j["links"]) {
    if (link["name"] == "grabber") {
      grabber = true;
      EXPECT_EQ(link["mesh"], "meshes/grabber.stl");
      EXPECT_GT(link["triangles"].get<int>(), 0);
    }
  }
  EXPECT_TRUE(grabber);
}

TEST(ModelInfoCommand, ReadsTheUr5WithPackageUris) {
  CG_SKIP_WITHOUT_TESTDATA();
  const auto j = RunJson("model-info " + test::Ur5Urdf() + " --json");
  EXPECT_EQ(j["num_actuated"], 6);
  const Result text = RunCli("model-info " + test::Ur5Urdf());
  EXPECT_EQ(text.exit_code, 0);
  EXPECT_THAT(text.out, AllOf(HasSubstr("shoulder_pan_joint"), HasSubstr("upperarm.stl")));
}

// Every command's --help reads as a man page: what it does, examples, the exit status; the
// examples name this build's data folder, not a placeholder.
TEST(Help, EveryCommandHasADescriptionExamplesAndExitStatus) {
  const Result top = RunCli("--help", true);
  ASSERT_EQ(top.exit_code, 0);
  std::istringstream lines(top.out.substr(top.out.find("Subcommands:")));
  std::string line;
  std::getline(lines, line);
  int commands = 0;
  while (std::getline(lines, line) && !line.empty()) {
    std::istringstream words(line);
    std::string name;
    words >> name;
    const Result help = RunCli(name + " --help", true);
    EXPECT_EQ(help.exit_code, 0) << name;
    EXPECT_THAT(help.out, AllOf(HasSubstr("\nDescription:\n"), HasSubstr("\nExamples:\n  craneguard " + name), HasSubstr("\nExit status: ")))
        << name;
    EXPECT_THAT(help.out, Not(HasSubstr("DATA/"))) << name;
    ++commands;
  }
  EXPECT_GE(commands, 16);
}

// A leader narrowed for its mimic: the table's range is the one in force, and the listing says
// from what and by which mimic; --json carries both.
TEST(ModelInfoCommand, StatesALeaderNarrowedByItsMimicsLimits) {
  const std::string dir = test::TempDir("cli_mimic_limits");
  const std::string urdf = dir + "/lead.urdf";
  std::ofstream(urdf) << R"(<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
  <joint name="lead" type="revolute"><parent link="a"/><child link="b"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="double" type="revolute"><parent link="b"/><child link="c"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="lead" multiplier="2"/></joint></robot>)";
  const Result text = RunCli("model-info " + urdf);
  EXPECT_EQ(text.exit_code, 0) << text.out;
  EXPECT_THAT(text.out, AllOf(HasSubstr("limits narrowed so every mimic joint stays within its own"),
                              HasSubstr("lead: -28.6 deg to 28.6 deg, 28.6 deg/s (declared -57.3 deg to 57.3 deg, 57.3 deg/s), by double")));
  const auto j = RunJson("model-info " + urdf + " --json");
  EXPECT_DOUBLE_EQ(j["joints"][0]["upper"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(j["joints"][0]["declared_upper"].get<double>(), 1.0);
  EXPECT_EQ(j["joints"][0]["narrowed_by"], nlohmann::json::array({"double"}));
}

TEST(SampleCommand, WritesExactlyNPointsAndReportsTheCoveringRadius) {
  const std::string dir = test::TempDir("cli_sample");
  const auto j = RunJson("sample " + test::CraneUrdf() + " --link grabber -n 1000 -o " + dir + "/grabber.ply --json");
  EXPECT_EQ(j["points"], 1000);
  EXPECT_GT(j["covering_radius_m"].get<double>(), 0.0);
  EXPECT_LT(j["covering_radius_m"].get<double>(), 0.05);
  const auto all = RunJson("sample " + test::CraneUrdf() + " -n 200 -o " + dir + "/all --json");
  EXPECT_EQ(all["clouds"].size(), 8u);
  for (const auto& c : all["clouds"]) EXPECT_EQ(c["points"], 200);
  // The written file reads back with the same count.
  std::ifstream ply(dir + "/grabber.ply");
  std::string header((std::istreambuf_iterator<char>(ply)), std::istreambuf_iterator<char>());
  EXPECT_THAT(header, HasSubstr("element vertex 1000"));
}

TEST(SampleCommand, SamplesAMeshFileDirectly) {
  CG_SKIP_WITHOUT_TESTDATA();
  const auto j = RunJson("sample " + test::Ur5Root() + "/robots/ur_description/meshes/ur5/visual/forearm.dae -n 500 --json");
  EXPECT_EQ(j["points"], 500);
}

TEST(ScanCommand, SimulatesThePaperSceneAndWritesCloudAndMap) {
  const std::string dir = test::TempDir("cli_scan");
  // The paper's own working area (the bundled scene's maps every link's reach, a larger volume).
  const auto j = RunJson("scan " + test::SourcePath("models/scenes/paper.yaml") + " --area 2.0 -1.6 -0.04 4.6 1.2 2.2 -o " + dir +
                         "/env.ply --octomap " + dir + "/env.bt --json");
  EXPECT_GT(j["raw_points"].get<int>(), j["points"].get<int>());
  // The thinned scan is the paper's ~5500 points; the default shadow mode adds the unseen cells.
  const int shadow = j["shadow_points"].get<int>();
  EXPECT_GT(shadow, 0);
  EXPECT_GE(j["points"].get<int>() - shadow, 5000);
  EXPECT_LE(j["points"].get<int>() - shadow, 6000);
  EXPECT_EQ(j["bounds_min"].size(), 3u);
  EXPECT_EQ(j["bounds_max"].size(), 3u);
  EXPECT_GT(j["seconds"].get<double>(), 0.0);
  // The written files load back as an environment.
  const auto from_ply = RunJson("scan --input " + dir + "/env.ply --spacing 0 --json");
  EXPECT_EQ(from_ply["points"], j["points"]);
  const auto from_bt = RunJson("scan --input " + dir + "/env.bt --json");
  EXPECT_GT(from_bt["points"].get<int>(), 1000);
}

TEST(ScanCommand, SelfFilterRemovesTheCranesOwnPoints) {
  // The crane slewed so that its booms and grabber stand in the working area, in view.
  const std::string scan = "scan " + test::SourcePath("models/scenes/paper.yaml") + " --json --crane " + test::CraneUrdf() + " --q 0.3 0.9 -1.9 0.6";
  const auto j = RunJson(scan);
  EXPECT_LT(j["after_self_filter"].get<int>(), j["in_working_area"].get<int>()) << "the crane was not in view";
  const auto without = RunJson("scan " + test::SourcePath("models/scenes/paper.yaml") + " --json");
  EXPECT_LE(j["points"].get<int>(), without["points"].get<int>() + 50);
}

TEST(ScanCommand, FiltersARealScan) {
  CG_SKIP_WITHOUT_TESTDATA();
  const auto j = RunJson("scan --input " + test::TestData("scans/pcl/table_scene_mug_stereo_textured.pcd") + " --spacing 0.02 --json");
  EXPECT_LT(j["points"].get<int>(), j["raw_points"].get<int>());
  EXPECT_GT(j["points"].get<int>(), 100);
}

TEST(SimulateCommand, RunsThePaperScenarioAndWritesLogsSummaryAndPlots) {
  const std::string dir = test::TempDir("cli_simulate");
  const auto j = RunJson("simulate " + test::SourcePath("scenarios/paper.yaml") + " -o " + dir + " --json");
  ASSERT_EQ(j["goals"].size(), 2u);
  EXPECT_TRUE(j["goals"][0]["reached"].get<bool>());
  EXPECT_TRUE(j["goals"][1]["reached"].get<bool>());
  EXPECT_FALSE(j["collided"].get<bool>());
  EXPECT_GT(j["judge_min_clearance_m"].get<double>(), 0.0);
  EXPECT_EQ(j["backend"], "eobb");
  for (const char* key : {"path_length_m", "cycles"}) EXPECT_GT(j[key].get<double>(), 0.0) << key;
  for (const char* key : {"query_us", "controller_us"})
    for (const char* stat : {"median", "p99", "max"}) EXPECT_TRUE(j[key][stat].is_number()) << key << " " << stat;
  for (const char* file : {"trajectory.csv", "pairs.csv", "timing.csv", "summary.json", "environment.ply", "path.png",
                           "clearance.png", "timing.png"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + file)) << file;
}

TEST(SimulateCommand, SmallSweepHasNoCollisionWithTheSafetyLayer) {
  const auto j = RunJson("simulate " + test::SourcePath("scenarios/paper.yaml") + " --sweep 3 --json");
  ASSERT_EQ(j["variants"].size(), 2u);
  EXPECT_EQ(j["variants"][0]["name"], "paper + safety layer");
  EXPECT_EQ(j["variants"][0]["runs"], 3);
  EXPECT_EQ(j["variants"][0]["collisions"], 0);
  // Each variant's smoothness: a path never shorter than the straight line (every run moved).
  for (const auto& v : j["variants"]) {
    EXPECT_GE(v["smoothness"]["median_path_ratio"].get<double>(), 1.0) << v.dump();
    EXPECT_LE(v["smoothness"]["runs_with_approach_retreat_cycles"].get<int>(), 3) << v.dump();
    EXPECT_GT(v["smoothness"]["max_peak_swing_rad"].get<double>(), 0.0) << v.dump();
  }
}

TEST(Cli, BadInputGivesOneErrorLineNamingTheFile) {
  const std::string dir = test::TempDir("cli_errors");
  std::ofstream(dir + "/broken.urdf") << "<robot name='x'><link name='a'></robot>";
  std::ofstream(dir + "/empty.obj") << "v 0 0 0\n";
  std::ofstream(dir + "/short.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                       "property float z\nend_header\n1 2 3\n";
  struct Case {
    std::string args, must_contain;
  };
  for (const Case& c : {Case{"model-info " + dir + "/absent.urdf", "absent.urdf"},
                        Case{"model-info " + dir + "/broken.urdf", "broken.urdf:1"},
                        Case{"sample " + dir + "/empty.obj", "empty.obj"},
                        Case{"sample " + test::CraneUrdf() + " -n 0", "--points"},
                        Case{"sample " + test::CraneUrdf() + " --link nope", "nope"},
                        Case{"scan " + dir + "/absent.yaml", "absent.yaml"},
                        Case{"scan --input " + dir + "/short.ply", "short.ply"}}) {
    const Result r = RunCli(c.args);
    EXPECT_NE(r.exit_code, 0) << c.args;
    EXPECT_THAT(r.out, AllOf(HasSubstr("craneguard: error:"), HasSubstr(c.must_contain))) << c.args;
    EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
  }
}


// A street lamp 25 m away, 12 m tall, and a road: well outside the old hidden ±10 m default area.
std::string WriteStreetLamp(const std::string& dir) {
  std::ofstream out(dir + "/lamp.xyz");
  int n = 0;
  for (int i = 0; i < 120; ++i) out << 25.0 << " " << 3.0 + 0.01 * (i % 3) << " " << 0.1 * i << "\n", ++n;      // the pole
  for (int i = 0; i < 200; ++i) out << -30.0 + 0.3 * i << " " << -2.0 + 0.07 * (i % 50) << " 0\n", ++n;  // the road
  out << "nan nan nan\n";
  return dir + "/lamp.xyz";
}

TEST(ScanCommand, ARealScanKeepsEveryValidPointUnlessAnAreaIsGiven) {
  const std::string dir = test::TempDir("cli_scan_nocrop");
  const std::string lamp = WriteStreetLamp(dir);
  const auto all = RunJson("scan --input " + lamp + " --spacing 0 --json");
  EXPECT_EQ(all["points_in_file"], 321);
  EXPECT_EQ(all["raw_points"], 320);
  EXPECT_EQ(all["points"], 320);
  EXPECT_EQ(all["removed"]["non_finite"], 1);
  EXPECT_EQ(all["removed"]["outside_working_area"], 0);
  EXPECT_TRUE(all["working_area"].is_null());
  EXPECT_NEAR(all["bounds_max"][2].get<double>(), 11.9, 1e-5);
  EXPECT_NEAR(all["bounds_min"][0].get<double>(), -30.0, 1e-5);
  // A working area crops, and says how many it cropped: the pole (x = 25) and the road beyond ±10.
  const auto cropped = RunJson("scan --input " + lamp + " --spacing 0 --area -10 -10 -1 10 10 10 --json");
  int road_inside = 0;
  for (int i = 0; i < 200; ++i) road_inside += (-30.0 + 0.3 * i >= -10 && -30.0 + 0.3 * i <= 10) ? 1 : 0;
  EXPECT_EQ(cropped["points"], road_inside);
  EXPECT_EQ(cropped["removed"]["outside_working_area"], 320 - road_inside);
  // Thinning is counted too, and the text says every reason.
  const auto thinned = RunJson("scan --input " + lamp + " --spacing 0.5 --json");
  EXPECT_EQ(thinned["removed"]["thinning"].get<int>(), 320 - thinned["points"].get<int>());
  EXPECT_GT(thinned["removed"]["thinning"].get<int>(), 0);
  const Result text = RunCli("scan --input " + lamp + " --area -10 -10 -1 10 10 10");
  EXPECT_EQ(text.exit_code, 0) << text.out;
  EXPECT_THAT(text.out, AllOf(HasSubstr("1 non-finite"), HasSubstr(std::to_string(320 - road_inside) + " outside the working area"),
                              HasSubstr("thinned")));
}

TEST(ScanCommand, VoxelsWorkWithAnInputAndAMapReportsItsOwnResolution) {
  const std::string dir = test::TempDir("cli_scan_voxels");
  const std::string lamp = WriteStreetLamp(dir);
  const auto points = RunJson("scan --input " + lamp + " --spacing 0 --json");
  const auto voxels = RunJson("scan --input " + lamp + " --voxels --resolution 0.4 -o " + dir + "/v.ply --octomap " + dir + "/m.bt --json");
  EXPECT_EQ(voxels["cloud"], "occupied voxels");
  EXPECT_DOUBLE_EQ(voxels["octomap_resolution"].get<double>(), 0.4);
  EXPECT_LT(voxels["points"].get<int>(), points["points"].get<int>());
  // Loading the 0.4 m map while the option (default 0.05 m) says otherwise: the map's own.
  const auto map = RunJson("scan --input " + dir + "/m.bt --json");
  EXPECT_DOUBLE_EQ(map["octomap_resolution"].get<double>(), 0.4);
  EXPECT_EQ(map["points"], voxels["points"]);
}

TEST(ScanCommand, ReadsUtmCoordinatesAndWritesThemBackExactly) {
  const std::string dir = test::TempDir("cli_scan_utm");
  {
    std::ofstream out(dir + "/terrain.xyz");
    out.precision(12);
    for (int i = 0; i < 30; ++i) out << 512345.6789 + 0.31 * i << " " << 6712345.4321 + 0.17 * i << " " << 87.1234 + 0.01 * i << "\n";
  }
  const auto j = RunJson("scan --input " + dir + "/terrain.xyz --spacing 0 -o " + dir + "/out.ply --json");
  EXPECT_EQ(j["points"], 30);
  EXPECT_NEAR(j["bounds_min"][0].get<double>(), 512345.6789, 1e-3);
  EXPECT_NEAR(j["bounds_min"][1].get<double>(), 6712345.4321, 1e-3);
  EXPECT_NEAR(j["bounds_max"][1].get<double>(), 6712345.4321 + 0.17 * 29, 1e-3);
  const auto back = RunJson("scan --input " + dir + "/out.ply --spacing 0 --json");
  EXPECT_NEAR(back["bounds_max"][1].get<double>(), 6712345.4321 + 0.17 * 29, 1e-3);
  EXPECT_NEAR(back["bounds_min"][2].get<double>(), 87.1234, 1e-3);
}

TEST(ModelInfoCommand, AXacroFileIsRefusedWithTheCommandThatExpandsIt) {
  const std::string dir = test::TempDir("cli_xacro");
  std::ofstream(dir + "/arm.urdf.xacro") << R"(<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="l" value="0.5"/>
  <xacro:macro name="seg" params="n"><link name="${n}"/></xacro:macro>
  <xacro:seg n="base"/>
</robot>
)";
  const Result r = RunCli("model-info " + dir + "/arm.urdf.xacro");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.out, AllOf(HasSubstr("arm.urdf.xacro"), HasSubstr("xacro arm.urdf.xacro > robot.urdf")));
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << r.out;
}

TEST(Cli, DefaultPathsWorkFromAnyDirectory) {
  const std::string dir = test::TempDir("cli_elsewhere");
  // validate's defaults (the bundled crane and scene) used to be relative to the repository root.
  auto run_in_dir = [&](const std::string& args) {
    const std::string cmd = "cd '" + dir + "' && " + std::string(CRANEGUARD_CLI) + " " + args + " 2>&1";
    Result r;
    FILE* pipe = popen(cmd.c_str(), "r");
    std::array<char, 4096> buf;
    while (std::size_t n = fread(buf.data(), 1, buf.size(), pipe)) r.out.append(buf.data(), n);
    const int status = pclose(pipe);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
  };
  const Result help = run_in_dir("validate --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_THAT(help.out, HasSubstr(test::SourcePath("models/hiab_xs033/crane.urdf")));
  const Result r = run_in_dir("validate --queries 10 --mesh-queries 1 --backends brute --json");
  EXPECT_EQ(r.exit_code, 0) << r.out;
}

}  // namespace
}  // namespace craneguard
