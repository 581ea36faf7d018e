// A corpus of bad inputs through every command that reads or writes: each must end
// with exactly one line `craneguard: error: ...` naming the file, key or option, exit status 1,
// no crash, no hang (a 120 s limit, far above any of these on a loaded machine under ASan), and
// no output file damaged or left half-written.

#include <sys/stat.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "cli_runner.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::HasSubstr;

using Result = test::CliResult;

// Under a 120 s limit: a hang counts as a crash.
Result Run(const std::string& args, const std::string& prefix = "") {
  Result r = test::RunShell(prefix + "timeout -s KILL 120 " + std::string(CRANEGUARD_CLI) + " " + args + " 2>&1");
  if (r.exit_code == 137 || r.exit_code == 124) r.exit_code = -1;  // timeout's own codes
  return r;
}

void Write(const std::string& path, const std::string& content) { std::ofstream(path, std::ios::binary) << content; }

std::string Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The paper's scenario with one line replaced (model and scene made absolute).
std::string Scenario(const std::string& from, const std::string& to) {
  std::string s = Read(test::SourcePath("scenarios/paper.yaml"));
  s = std::regex_replace(s, std::regex("\\.\\./models/"), test::SourcePath("models/"));
  if (!from.empty()) {
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) s.replace(at, from.size(), to);
  }
  return s;
}

void ExpectOneErrorLine(const std::string& args, const std::string& names, const std::string& prefix = "") {
  const Result r = Run(args, prefix);
  EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.out;
  EXPECT_THAT(r.out, testing::StartsWith("craneguard: error: ")) << args;
  EXPECT_THAT(r.out, HasSubstr(names)) << args;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 1) << args << "\n" << r.out;
}

TEST(BadInput, EveryCommandGivesOneErrorLineAndStatusOne) {
  const std::string d = test::TempDir("bad_input");
  const std::string crane = test::CraneUrdf();
  const std::string pcd_head = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n";
  const std::string ply_head = "ply\nformat binary_little_endian 1.0\n";
  // Clouds: wrapped sizes, zero counts, loops of 9e18, NaN, garbage, empty, special files.
  Write(d + "/wrap.pcd", pcd_head + "WIDTH 6148914691236517206\nHEIGHT 1\nPOINTS 6148914691236517206\nDATA binary\n" + std::string(64, 'x'));
  Write(d + "/count0.pcd", pcd_head + "COUNT 0 1 1\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2\n");
  Write(d + "/hugecount.pcd", pcd_head + "COUNT 1 1 99999999999\nWIDTH 1\nHEIGHT 1\nDATA binary\n" + std::string(64, 'x'));
  Write(d + "/lzf.pcd", pcd_head + "WIDTH 100000000\nHEIGHT 1\nDATA binary_compressed\n" + std::string("\x04\0\0\0\0\0\0\x40", 8) + "abcd");
  Write(d + "/loop.ply", ply_head + "element junk 9000000000000000000\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
  Write(d + "/noend.ply", ply_head + "element vertex 1\nproperty float x\n");
  Write(d + "/empty.ply", "");
  Write(d + "/garbage.xyz", "1 2 3\n\x01\x02\x03 4 5\n");
  mkfifo((d + "/fifo.ply").c_str(), 0600);
  // Every reader through the same gate: the scan formats with a pose beside them, the sweep records.
  mkfifo((d + "/fifo.3d").c_str(), 0600);
  mkfifo((d + "/fifo.dat").c_str(), 0600);
  mkfifo((d + "/fifo.json").c_str(), 0600);
  Write(d + "/posefifo.3d", "1 2 3\n");
  mkfifo((d + "/posefifo.pose").c_str(), 0600);
  std::filesystem::create_symlink("/dev/zero", d + "/zero.3d");
  std::filesystem::create_directories(d + "/folder.ply");
  // Files a mesh names, which assimp opens itself: an OBJ's material library.
  const std::string triangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  mkfifo((d + "/fifo.mtl").c_str(), 0600);
  std::filesystem::create_symlink("/dev/zero", d + "/zero.mtl");
  std::filesystem::create_directories(d + "/folder.mtl");
  for (const char* name : {"fifo", "zero", "folder"}) Write(d + "/" + name + "_mtl.obj", std::string("mtllib ") + name + ".mtl\n" + triangle);
  // A run folder whose run.json is a FIFO or /dev/zero (view reads it whole).
  std::filesystem::create_directories(d + "/fifo_run");
  mkfifo((d + "/fifo_run/run.json").c_str(), 0600);
  std::filesystem::create_directories(d + "/zero_run");
  std::filesystem::create_symlink("/dev/zero", d + "/zero_run/run.json");
  Write(d + "/fifo_mtl.urdf", "<robot name='r'><link name='a'><collision><geometry><mesh filename='fifo_mtl.obj'/></geometry></collision></link></robot>");
  // Models.
  Write(d + "/mimic.urdf", "<robot name='m'><link name='a'/><link name='b'/><joint name='j' type='revolute'><parent link='a'/>"
                           "<child link='b'/><limit lower='0' upper='1' effort='1' velocity='1'/><mimic joint='ghost'/></joint></robot>");
  Write(d + "/radius.urdf", "<robot name='r'><link name='a'><collision><geometry><sphere radius='-1'/></geometry></collision></link></robot>");
  Write(d + "/notxml.urdf", "\x89PNG\r\n");
  Write(d + "/bad.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 nan\nendloop\nendfacet\nendsolid\n");
  // Meshes that crashed assimp or the sampler: coordinates near FLT_MAX, 300 nested COLLADA
  // elements (assimp recursed through 100 000), a face index of -2^31, no surface at all.
  Write(d + "/huge.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 3e38 0 0\nvertex 0 3e38 0\nendloop\nendfacet\nendsolid\n");
  Write(d + "/line.stl", "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 2 0 0\nendloop\nendfacet\nendsolid\n");
  std::string nested = "<?xml version=\"1.0\"?><COLLADA>";
  for (int i = 0; i < 300; ++i) nested += "<node>";
  Write(d + "/nested.dae", nested);
  Write(d + "/index.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\n"
                          "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 -2147483648\n");
  // A COLLADA node instancing itself (assimp recursed until its stack overflowed), bare and through a URDF.
  Write(d + "/cycle.dae", "<?xml version=\"1.0\"?><COLLADA><library_nodes><node id=\"a\"><instance_node url=\"#a\"/></node></library_nodes>"
                          "<library_visual_scenes><visual_scene id=\"s\"><node><instance_node url=\"#a\"/></node></visual_scene>"
                          "</library_visual_scenes><scene><instance_visual_scene url=\"#s\"/></scene></COLLADA>");
  Write(d + "/cycle.urdf", "<robot name='r'><link name='a'><collision><geometry><mesh filename='cycle.dae'/></geometry></collision></link></robot>");
  // A FIFO named like a backend plugin (dlopen blocked on it, in every command).
  std::filesystem::create_directories(d + "/plugins");
  mkfifo((d + "/plugins/libcraneguard_backend_evil.so").c_str(), 0600);
  // Clouds whose coordinates have no one value, an empty cloud to send, a scene whose working area holds nothing.
  Write(d + "/list.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\nproperty float z\n"
                         "end_header\n1 5 0 0\n");
  Write(d + "/twice.pcd", "FIELDS x x y z\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3 4\n");
  {
    std::ostringstream xyz;
    for (int i = 0; i < 70000; ++i) xyz << i * 1e-4 << " 0 1\n";
    Write(d + "/70k.xyz", xyz.str());
  }
  Write(d + "/none.ply", "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n");
  Write(d + "/far_area.yaml", std::regex_replace(Read(test::SourcePath("models/scenes/paper.yaml")), std::regex("working_area: \\{[^}]*\\}"),
                                                 "working_area: {min: [100, 100, 100], max: [101, 101, 101]}"));
  Write(d + "/index.urdf", "<robot name='r'><link name='a'><collision><geometry><mesh filename='index.ply'/></geometry></collision></link></robot>");
  // Configuration values outside their ranges, and malformed YAML.
  Write(d + "/time.yaml", Scenario("time_limit: 60}", "time_limit: 1e12}"));
  Write(d + "/period.yaml", Scenario("control_period: 0.01", "control_period: 1e-12"));
  Write(d + "/points.yaml", Scenario("points_per_link: 1000", "points_per_link: 2000000000"));
  Write(d + "/margin.yaml", Scenario("environment_margin: 0.3", "environment_margin: 1e9"));
  Write(d + "/step.yaml", Scenario("step: 0.001", "step: 1e-300"));
  Write(d + "/pairs.yaml", Scenario("allowed: [[rotator, extension]]", "allowed: [[{a: 1}, extension]]"));
  Write(d + "/malformed.yaml", "scenario: [unclosed\n");
  // A key given twice: the first was read and the second ignored.
  Write(d + "/twice.yaml", Scenario("time_limit: 60}", "time_limit: 60, time_limit: 120}"));
  Write(d + "/seed.yaml", Scenario("seed: [0.6, 0.5, -1.2, 0.3]", "seed: [0.6, 0.5]"));
  Write(d + "/rows.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n4 5 6\n");
  Write(d + "/refused.yaml", Scenario("- {tcp: [4.4, -0.4, 1.6], time_limit: 60}", "- {tcp: [3.3, 0.0, 1.0], time_limit: 60}"));
  std::string scene = Read(test::SourcePath("models/scenes/paper.yaml"));
  Write(d + "/scene.yaml", scene + "\n");
  // Crane-mounted lidars: one 1e300 m off its link aborted the ray caster; 256 beams every 0.01°
  // at 50 Hz (460 million rays a second) never got past the first merge; two of one name.
  auto lidar_scenario = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::string text = std::regex_replace(Read(test::SourcePath("scenarios/paper_lidar.yaml")), std::regex("\\.\\./models/"), test::SourcePath("models/"));
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    Write(d + "/" + name, text);
  };
  lidar_scenario("lidar_far.yaml", "pose: {xyz: [1.90, 0.0, 0.25]}", "pose: {xyz: [1e300, 0.0, 0.25]}");
  lidar_scenario("lidar_dense.yaml", "beams: 32\n      elevation_deg: [-45, 45]\n      azimuth_step_deg: 0.7 ",
                 "beams: 256\n      elevation_deg: [-45, 45]\n      azimuth_step_deg: 0.01\n      rotation_rate_hz: 50");
  lidar_scenario("lidar_twice.yaml", "name: tip_lidar", "name: boom_lidar");
  const std::string server = "server:\n  scenario: " + test::SourcePath("scenarios/paper.yaml") + "\n  port: ";
  Write(d + "/port.yaml", server + "70000\n");
  Write(d + "/deadline.yaml", server + "47800\n  clients:\n    - {name: crane, roles: [controller], key_file: " +
                                  test::SourcePath("configs/demo_keys/crane.key") + "}\nlimits:\n  query_deadline: 1e9\n");

  // Sweep record files (merge-sweep): numbers read as they are written or refused, naming the key
  // (a run of 4294967296 or 0.7 was read as run 0, a record of a variant the sweep does not have
  // counted as present and showed in no row, a missing list of records named no file).
  const std::string record = "{\"run\":0,\"variant\":\"a\",\"backend\":\"eobb\",\"obstacle_dx\":0,\"obstacle_dy\":0,\"obstacle_scale\":1,"
                             "\"reached\":true,\"collided\":false,\"stalled\":false,\"judge_min_clearance_m\":0.5,\"query_median_us\":1,"
                             "\"query_p99_us\":2,\"failure\":\"\"}";
  auto sweep_file = [&](const std::string& name, const std::string& runs, const std::string& variants, const std::string& records) {
    Write(d + "/" + name, "{\"craneguard_sweep\":1,\"scenario\":\"s\",\"seed\":1,\"backends\":\"eobb\",\"redrawn_infeasible_goals\":0,"
                          "\"shard\":{\"index\":1,\"count\":1},\"runs\":" + runs + ",\"variants\":" + variants +
                              (records.empty() ? "" : ",\"records\":" + records) + "}");
  };
  auto with = [&](const std::string& from, const std::string& to) {
    std::string r = record;
    r.replace(r.find(from), from.size(), to);
    return "[" + r + "]";
  };
  sweep_file("no_records.json", "1", "[\"a\"]", "");
  sweep_file("records_object.json", "1", "[\"a\"]", "{\"x\":" + record + "}");
  sweep_file("big_run.json", "1", "[\"a\"]", with("\"run\":0", "\"run\":4294967296"));
  sweep_file("fraction_run.json", "1", "[\"a\"]", with("\"run\":0", "\"run\":0.7"));
  sweep_file("huge_stops.json", "1", "[\"a\"]", with("\"failure\"", "\"protective_stops\":1e300,\"failure\""));
  sweep_file("far_clearance.json", "1", "[\"a\"]", with("\"judge_min_clearance_m\":0.5", "\"judge_min_clearance_m\":-1e308"));
  sweep_file("other_variant.json", "1", "[\"b\"]", "[" + record + "]");
  sweep_file("twice_variant.json", "1", "[\"a\",\"a\"]", "[" + record + "]");
  sweep_file("negative_runs.json", "-1", "[\"a\"]", "[]");
  sweep_file("goals.json", "1", "[\"a\"]", with("\"failure\"", "\"goals\":1,\"goals_attempted\":1,\"goals_reached\":2,\"failure\""));

  struct Case {
    std::string args, names;
  };
  const std::vector<Case> cases = {
      {"scan --input " + d + "/wrap.pcd", "wrap.pcd"},
      {"scan --input " + d + "/count0.pcd", "count0.pcd"},
      {"scan --input " + d + "/hugecount.pcd", "hugecount.pcd"},
      {"scan --input " + d + "/lzf.pcd", "lzf.pcd"},
      {"scan --input " + d + "/loop.ply", "loop.ply"},
      {"scan --input " + d + "/noend.ply", "noend.ply"},
      {"scan --input " + d + "/empty.ply", "empty.ply"},
      {"scan --input " + d + "/garbage.xyz", "garbage.xyz"},
      {"scan --input " + d + "/fifo.ply", "fifo.ply"},
      {"scan --input " + d + "/folder.ply", "folder.ply"},
      {"scan --input " + d + "/fifo.3d", "fifo.3d"},
      {"scan --input " + d + "/fifo.dat", "fifo.dat"},
      {"scan --input " + d + "/posefifo.3d", "posefifo.pose"},
      {"scan --input " + d + "/zero.3d", "zero.3d"},
      {"merge-sweep " + d + "/fifo.json", "fifo.json"},
      // An empty --shard (a script's unset variable) ran the whole campaign in every job.
      {"campaign " + test::SourcePath("scenarios/families/boxes.yaml") + " --runs 2 --list --shard ''", "--shard: expected i/K"},
      {"simulate " + test::SourcePath("scenarios/paper_fast.yaml") + " --sweep 2 --shard ''", "--shard: expected i/K"},
      {"merge-sweep " + d + "/no_records.json", "no_records.json: records: expected the list"},
      {"merge-sweep " + d + "/records_object.json", "records_object.json: records: expected the list"},
      {"merge-sweep " + d + "/big_run.json", "big_run.json: records[0].run: expected a whole number in [0, 999999], got 4294967296"},
      {"merge-sweep " + d + "/fraction_run.json", "fraction_run.json: records[0].run: expected a whole number"},
      {"merge-sweep " + d + "/huge_stops.json", "huge_stops.json: records[0].protective_stops: expected a whole number"},
      {"merge-sweep " + d + "/far_clearance.json", "far_clearance.json: records[0].judge_min_clearance_m: expected a number in"},
      {"merge-sweep " + d + "/other_variant.json", "other_variant.json: records[0]: variant 'a' is not one of the sweep's variants"},
      {"merge-sweep " + d + "/twice_variant.json", "twice_variant.json: variants: 'a' is named twice"},
      {"merge-sweep " + d + "/negative_runs.json", "negative_runs.json: runs: expected a whole number in [1, 1000000], got -1"},
      {"merge-sweep " + d + "/goals.json", "goals.json: records[0]: goals_reached (2)"},
      {"sample " + d + "/fifo_mtl.obj", "fifo.mtl: not a regular file"},
      {"sample " + d + "/zero_mtl.obj", "zero.mtl: not a regular file"},
      {"query " + d + "/folder_mtl.obj " + test::SourcePath("models/hiab_xs033/meshes/grabber.stl"), "folder.mtl: is a folder"},
      {"model-info " + d + "/fifo_mtl.urdf", "fifo.mtl"},
      {"view " + d + "/fifo_run", "fifo_run/run.json: not a regular file"},
      {"simulate " + d + "/fifo_run/run.json", "run.json: not a regular file"},
      {"simulate /dev/zero", "/dev/zero: not a regular file"},
      {"view " + d + "/zero_run", "zero_run/run.json: not a regular file"},
      // A scenario whose run has no cycle (its first goal is refused at once) has no path to bench.
      {"bench --modes cycle --scenario " + d + "/refused.yaml", "refused.yaml"},
      {"query " + d + "/wrap.pcd " + d + "/loop.ply", "wrap.pcd"},
      {"send-scan 127.0.0.1:9 " + d + "/wrap.pcd --origin 0 0 0 --key " + test::SourcePath("configs/demo_keys/scanner.key"), "wrap.pcd"},
      {"model-info " + d + "/mimic.urdf", "ghost"},
      {"model-info " + d + "/radius.urdf", "link 'a'"},
      {"model-info " + d + "/notxml.urdf", "notxml.urdf"},
      {"model-info /dev/zero", "/dev/zero"},
      {"sample " + d + "/mimic.urdf -o " + d + "/out", "mimic.urdf"},
      {"sample " + d + "/bad.stl", "bad.stl"},
      {"sample " + d + "/huge.stl", "huge.stl"},
      {"sample " + d + "/line.stl", "line.stl"},
      {"query " + d + "/nested.dae " + d + "/huge.stl", "nested.dae"},
      {"model-info " + d + "/index.urdf", "index.ply"},
      {"sample " + d + "/cycle.dae", "cycle.dae: its <node id=\"a\"> is instanced (<instance_node>) within itself"},
      {"model-info " + d + "/cycle.urdf", "cycle.dae"},
      // A list of whole numbers: "1.5" and "1e9" were read as 1.
      {"bench --densities 1.5", "--densities: cannot read '1.5'"},
      {"bench --densities 1e9", "--densities: cannot read '1e9'"},
      {"scan --input " + d + "/list.ply", "list.ply"},
      {"scan --input " + d + "/twice.pcd", "twice.pcd"},
      {"scan --input " + d + "/none.ply --units 5000", "--units"},
      {"scan " + d + "/far_area.yaml -o " + d + "/far_env.ply", "processing.working_area"},
      {"send-scan 127.0.0.1:9 " + d + "/none.ply --origin 0 0 0 --key " + test::SourcePath("configs/demo_keys/scanner.key"), "none.ply"},
      // More chunks than an update may have: the message named neither the option nor the file.
      {"send-scan 127.0.0.1:9 " + d + "/70k.xyz --chunk 1 --origin 0 0 0 --key " + test::SourcePath("configs/demo_keys/scanner.key"),
       "--chunk: " + d + "/70k.xyz's 70000 points in chunks of 1 make 70000 datagrams, more than the 65535 one update may have: give --chunk 2 or more"},
      {"simulate " + d + "/lidar_far.yaml", "lidar_far.yaml: perception.scanners[0].pose: the scanner must sit within 1000 m of its link's origin"},
      {"simulate " + d + "/lidar_dense.yaml", "lidar_dense.yaml: perception.scanners[0]: beams × 360° / azimuth_step_deg × rotation_rate_hz is 4.608e+08 rays a second"},
      {"simulate " + d + "/lidar_twice.yaml", "lidar_twice.yaml: perception.scanners[1].name: a second scanner named 'boom_lidar'"},
      {"simulate " + d + "/time.yaml", "time_limit"},
      {"simulate " + d + "/period.yaml", "control_period"},
      {"simulate " + d + "/points.yaml", "points_per_link"},
      {"simulate " + d + "/margin.yaml", "environment_margin"},
      {"simulate " + d + "/step.yaml", "step"},
      {"simulate " + d + "/pairs.yaml", "collision.allowed"},
      {"simulate " + d + "/malformed.yaml", "malformed.yaml:"},
      {"simulate " + d + "/twice.yaml", "key 'time_limit' given twice in one map"},
      // A seed of two values for four actuated joints left the others at 0; rows beyond a header's count were left out.
      {"simulate " + d + "/seed.yaml", "scenario.start.seed: has 2 values; the crane has 4 actuated joints"},
      {"scan --input " + d + "/rows.ply", "rows.ply: holds values after its last element"},
      {"serve " + d + "/port.yaml", "server.port"},
      {"serve " + d + "/deadline.yaml", "limits.query_deadline"},
      {"validate --model " + d + "/radius.urdf --queries 1", "radius.urdf"},
      // Options: CLI11's parse errors get the same format and status.
      {"sample " + crane + " -n 10000000", "--points"},
      {"sample " + crane + " -n abc", "abc"},
      {"sample " + crane + " --no-such-option", "--no-such-option"},
      {"sample", "input"},
      {"no-such-command", "no-such-command"},
      {"query a.ply b.ply --margin nan", "--margin"},
      {"validate --queries 0", "--queries"},
      {"scan --resolution -1", "--resolution"},
      {"load 127.0.0.1:9 --requests 0", "--requests"},
      {"serve " + test::SourcePath("configs/paper_server.yaml") + " --port 99999", "--port"},
  };
  for (const Case& c : cases) ExpectOneErrorLine(c.args, c.names);
  // The plugin FIFO is not opened; the backend asked for says why it is not there.
  const std::string grabber = test::SourcePath("models/hiab_xs033/meshes/grabber.stl");
  ExpectOneErrorLine("query " + grabber + " " + grabber + " --backend evil --repeat 1",
                     "not loaded: " + d + "/plugins/libcraneguard_backend_evil.so: not a regular file", "CRANEGUARD_PLUGIN_PATH=" + d + "/plugins ");
}

TEST(BadInput, NoCommandOverwritesItsInputOrLeavesAPartialFile) {
  const std::string d = test::TempDir("bad_output");
  const std::string ply = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 1 1\n";
  Write(d + "/scan.ply", ply);
  std::filesystem::create_hard_link(d + "/scan.ply", d + "/other_name.ply");
  ExpectOneErrorLine("scan --input " + d + "/scan.ply -o " + d + "/scan.ply", "is an input");
  ExpectOneErrorLine("scan --input " + d + "/scan.ply -o " + d + "/other_name.ply", "is an input");
  EXPECT_EQ(Read(d + "/scan.ply"), ply);
  // The same for the scan formats read line by line (and a pose beside a scan is an input too).
  const std::string scan3d = "0 0 1\n1 0 1\n0 1 1\n";
  Write(d + "/scan.3d", scan3d);
  Write(d + "/scan.pose", "0 0 0\n0 0 0\n");
  Write(d + "/graph.dat", "NODE 0 0 0 0 0 0\n0 0 1\n1 0 1\n0 1 1\n");
  const std::string dat = Read(d + "/graph.dat");
  ExpectOneErrorLine("scan --input " + d + "/scan.3d -o " + d + "/scan.3d", "is an input");
  ExpectOneErrorLine("scan --input " + d + "/scan.3d -o " + d + "/scan.pose", "is an input");
  ExpectOneErrorLine("scan --input " + d + "/graph.dat -o " + d + "/graph.dat", "is an input");
  EXPECT_EQ(Read(d + "/scan.3d"), scan3d);
  EXPECT_EQ(Read(d + "/graph.dat"), dat);
  // sample X -o X: the URDF is refused as an output (a single .ply output is required for one cloud).
  std::filesystem::copy_file(test::SourcePath("models/hiab_xs033/meshes/grabber.stl"), d + "/grabber.stl");
  const std::string stl = Read(d + "/grabber.stl");
  ExpectOneErrorLine("sample " + d + "/grabber.stl -o " + d + "/grabber.stl", "grabber.stl");
  EXPECT_EQ(Read(d + "/grabber.stl"), stl);
  // hydraulics --csv and validate --report: an input (by any name) is refused before any run, untouched.
  Write(d + "/hydraulics.yaml", Scenario("", ""));
  const std::string scenario = Read(d + "/hydraulics.yaml");
  std::filesystem::create_hard_link(d + "/hydraulics.yaml", d + "/hydraulics.csv");
  ExpectOneErrorLine("hydraulics " + d + "/hydraulics.yaml --csv " + d + "/hydraulics.yaml", "is an input");
  ExpectOneErrorLine("hydraulics " + d + "/hydraulics.yaml --csv " + d + "/hydraulics.csv", "is an input");
  ExpectOneErrorLine("hydraulics " + d + "/hydraulics.yaml --csv " + d + "/no_such_folder/h.csv", "h.csv");
  EXPECT_EQ(Read(d + "/hydraulics.yaml"), scenario);
  Write(d + "/scene.yaml", Read(test::SourcePath("models/scenes/paper.yaml")));
  const std::string scene = Read(d + "/scene.yaml");
  std::filesystem::create_symlink(d + "/scene.yaml", d + "/report.md");
  ExpectOneErrorLine("validate --scene " + d + "/scene.yaml --report " + d + "/report.md --poses 5", "is an input");
  ExpectOneErrorLine("validate --scene " + d + "/scene.yaml --report " + d + "/scene.yaml --poses 5", "is an input");
  EXPECT_EQ(Read(d + "/scene.yaml"), scene);
  // sample -o FOLDER: a link's file that cannot be written (a folder of that name) leaves every
  // other link's file untouched.
  std::filesystem::create_directories(d + "/links/grabber.ply");
  const std::vector<std::string> others = {"base_link", "column", "boom", "jib", "extension", "swing_link", "rotator"};
  for (const std::string& link : others) Write(d + "/links/" + link + ".ply", "keep");
  ExpectOneErrorLine("sample " + test::CraneUrdf() + " -n 20 -o " + d + "/links", "grabber.ply");
  for (const std::string& link : others) EXPECT_EQ(Read(d + "/links/" + link + ".ply"), "keep") << link;
  // A rejected later option leaves an earlier -o untouched.
  Write(d + "/keep.ply", "keep me");
  ExpectOneErrorLine("scan --input " + d + "/scan.ply -o " + d + "/keep.ply --octomap " + d + "/map.txt", "map.txt");
  EXPECT_EQ(Read(d + "/keep.ply"), "keep me");
  // An output that cannot be written (its folder does not exist) is found before any is written.
  ExpectOneErrorLine("scan --input " + d + "/scan.ply -o " + d + "/keep.ply --octomap " + d + "/no_such_folder/map.bt", "map.bt");
  EXPECT_EQ(Read(d + "/keep.ply"), "keep me");
  // A run folder is checked before the run: a folder in the place of one of its files, or a
  // file in the place of the folder, was found after the run, with the logs already replaced.
  std::filesystem::create_directories(d + "/run/summary.json");
  Write(d + "/run/trajectory.csv", "old run");
  ExpectOneErrorLine("simulate " + test::SourcePath("scenarios/paper_fast.yaml") + " -o " + d + "/run", "run/summary.json: is a folder");
  EXPECT_EQ(Read(d + "/run/trajectory.csv"), "old run");
  ExpectOneErrorLine("simulate " + test::SourcePath("scenarios/paper_fast.yaml") + " -o " + d + "/keep.ply", "keep.ply: cannot create the run folder");
  const std::string boxes = test::SourcePath("scenarios/families/boxes.yaml");
  std::filesystem::create_directories(d + "/study/boxes/run.json");
  ExpectOneErrorLine("campaign " + boxes + " --runs 2 --only 1 -o " + d + "/study", "study/boxes/run.json: is a folder");
  ExpectOneErrorLine("campaign " + boxes + " --runs 2 -o " + d + "/study", "-o: a campaign writes run folders only of the member --only K runs");
  ExpectOneErrorLine("simulate " + test::SourcePath("scenarios/paper_fast.yaml") + " --sweep 3 --sweep-only 5", "--sweep-only: must be below --sweep (3)");
  ExpectOneErrorLine("simulate " + test::SourcePath("scenarios/paper_fast.yaml") + " --sweep-only 1", "--sweep-only and --csv: only with --sweep N");
  ExpectOneErrorLine("simulate " + test::SourcePath("scenarios/paper_fast.yaml") + " --csv " + d + "/runs.csv", "--sweep-only and --csv: only with --sweep N");
  // Devices are never replaced.
  ExpectOneErrorLine("scan --input " + d + "/scan.ply -o /dev/full", "/dev/full");
  // A full disk (file size limit: writes fail with EFBIG as they fail with ENOSPC).
  Write(d + "/big.ply", "old");
  ExpectOneErrorLine("sample " + d + "/grabber.stl -n 3000 -o " + d + "/big.ply", "big.ply", "trap '' XFSZ; ulimit -f 16; ");
  EXPECT_EQ(Read(d + "/big.ply"), "old");
  std::vector<std::string> left;
  for (const auto& e : std::filesystem::directory_iterator(d))
    if (e.path().filename().string().find(".tmp-") != std::string::npos) left.push_back(e.path().string());
  EXPECT_TRUE(left.empty()) << left.front();
}

}  // namespace
}  // namespace craneguard
