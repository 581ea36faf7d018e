#include "viewer_page.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "craneguard/common/error.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/io/mesh_io.h"

namespace fs = std::filesystem;

namespace craneguard::tools {
namespace {

using ::testing::HasSubstr;

TEST(FrameCycles, KeepsEveryCycleOfAShortRun) {
  const auto f = FrameCycles(7, 2000);
  ASSERT_EQ(f.size(), 7u);
  for (std::size_t i = 0; i < f.size(); ++i) EXPECT_EQ(f[i], i);
  EXPECT_TRUE(FrameCycles(0, 10).empty());
  EXPECT_EQ(FrameCycles(1, 2), std::vector<std::size_t>{0});
}

TEST(FrameCycles, DecimatesEvenlyToAtMostMaxFramesWithFirstAndLast) {
  for (std::size_t cycles : {2001u, 4000u, 5999u, 123457u})
    for (std::size_t max : {2u, 3u, 50u, 2000u}) {
      const auto f = FrameCycles(cycles, max);
      ASSERT_LE(f.size(), max) << cycles << " " << max;
      ASSERT_GE(2 * f.size(), max) << "an integer stride uses at least half the frames it may";
      EXPECT_EQ(f.front(), 0u);
      EXPECT_EQ(f.back(), cycles - 1);
      for (std::size_t i = 1; i + 1 < f.size(); ++i) EXPECT_EQ(f[i] - f[i - 1], f[1] - f[0]) << "even spacing";
    }
  EXPECT_THROW(FrameCycles(10, 1), ArgumentError);
}

std::vector<uint8_t> FromBase64(const std::string& s) {
  std::vector<uint8_t> out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : s) {
    const char* alphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char* p = std::strchr(alphabet, c);
    if (c == '=' || p == nullptr) break;
    acc = (acc << 6) | static_cast<uint32_t>(p - alphabet);
    bits += 6;
    if (bits >= 8) out.push_back(static_cast<uint8_t>((acc >> (bits - 8)) & 255)), bits -= 8;
  }
  return out;
}
template <typename T>
std::vector<T> Decode(const nlohmann::json& j) {
  const auto bytes = FromBase64(j.get<std::string>());
  std::vector<T> out(bytes.size() / sizeof(T));
  std::memcpy(out.data(), bytes.data(), out.size() * sizeof(T));
  return out;
}

// A run folder as `simulate -o` writes it, by hand: one link with a mesh ("arm", a tetrahedron),
// one without ("tcp"), one pair, `cycles` cycles of 10 ms; the arm moves 0.1 m in x per cycle.
class RunFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (fs::temp_directory_path() / ("cg_viewer_page_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name()))
               .string();
    fs::remove_all(dir_);
    fs::create_directories(dir_ + "/links");
  }
  void TearDown() override { fs::remove_all(dir_); }

  void Write(int cycles, int dip_cycle = -1) {
    TriangleMesh tet;
    tet.vertices.resize(3, 4);
    tet.vertices << 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
    tet.triangles.resize(3, 4);
    tet.triangles << 0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3;
    WriteStl(dir_ + "/links/0_arm.stl", tet);
    nlohmann::json info = {{"format", "craneguard-run"},
                           {"version", 1},
                           {"scenario", "synthetic"},
                           {"backend", "brute"},
                           {"links", {{{"name", "arm"}, {"mesh", "links/0_arm.stl"}}, {{"name", "tcp"}, {"mesh", nullptr}}}},
                           {"pairs", {{{"name", "arm/environment"}, {"link_a", "arm"}, {"link_b", "environment"}, {"margin_m", 0.3}}}},
                           {"goals", {{1, 2, 3}}},
                           {"files", {{"octomap", nullptr}}}};
    std::ofstream(dir_ + "/run.json") << info.dump(2);
    std::ofstream traj(dir_ + "/trajectory.csv"), poses(dir_ + "/link_poses.csv"), closest(dir_ + "/closest_points.csv");
    traj << "t,goal,q0,tcp_x,tcp_y,tcp_z,judge_clearance_m,backend_min_m\n";
    poses << "t";
    for (const char* l : {"arm", "tcp"})
      for (const char* c : {"x", "y", "z", "qw", "qx", "qy", "qz"}) poses << "," << l << "." << c;
    poses << "\n";
    closest << "t,pair,distance_m,ca_x,ca_y,ca_z,cb_x,cb_y,cb_z\n";
    for (int i = 0; i < cycles; ++i) {
      const double t = 0.01 * i, x = 0.1 * i;
      const double judge = i == dip_cycle ? 0.01 : 0.5;
      traj << t << ",0,0," << x << ",0,1," << judge << "," << (i % 2 ? 0.2 : -1) << "\n";
      poses << t << "," << x << ",0,0,1,0,0,0," << x << ",0,1,1,0,0,0\n";
      if (i % 2) closest << t << ",arm/environment,0.2," << x << ",0,0," << x << ",0,-0.2\n";
    }
    PointCloud cloud;
    cloud.points.resize(3, 3);
    cloud.points << 0, 1, 2, 0, 0, 0, -0.2f, -0.2f, -0.2f;
    WritePly(dir_ + "/environment.ply", cloud);
  }

  nlohmann::json PageData() {
    std::ifstream f(dir_ + "/viewer.html");
    std::stringstream s;
    s << f.rdbuf();
    const std::string page = s.str();
    const std::string open = "<script type=\"application/json\" id=\"cg-data\">";
    const std::size_t a = page.find(open);
    EXPECT_NE(a, std::string::npos);
    const std::size_t b = page.find("</script>", a);
    return nlohmann::json::parse(page.substr(a + open.size(), b - a - open.size()));
  }

  void Corrupt(const std::string& file, int line, const std::string& with) {
    std::ifstream in(dir_ + "/" + file);
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    lines.at(static_cast<std::size_t>(line - 1)) = with;
    std::ofstream out(dir_ + "/" + file);
    for (const auto& l : lines) out << l << "\n";
  }

  std::string WriteError(const ViewerOptions& options = {}) {
    try {
      WriteViewerPage(dir_, options);
    } catch (const LoadError& e) {
      return e.what();
    }
    return "no error";
  }

  std::string dir_;
};

TEST_F(RunFolder, PageHoldsTheRunsMeshesPosesAndSegments) {
  Write(10);
  WriteViewerPage(dir_, {});
  EXPECT_FALSE(fs::exists(dir_ + "/viewer.html.tmp"));
  const nlohmann::json d = PageData();
  EXPECT_EQ(d["cycles"], 10);
  EXPECT_EQ(d["frames"], 10);
  ASSERT_EQ(d["links"].size(), 1u) << "only links with a mesh are drawn";
  const auto positions = Decode<float>(d["links"][0]["positions"]);
  const auto indices = Decode<uint32_t>(d["links"][0]["indices"]);
  ASSERT_EQ(indices.size(), 12u) << "4 triangles";
  ASSERT_EQ(positions.size() % 3, 0u);
  for (uint32_t i : indices) EXPECT_LT(3 * i, positions.size());
  EXPECT_FLOAT_EQ(*std::max_element(positions.begin(), positions.end()), 1.0f) << "the mesh in its link frame, unscaled";
  const auto poses = Decode<float>(d["poses"]);
  ASSERT_EQ(poses.size(), 10u * 7u);
  for (int i = 0; i < 10; ++i) {
    EXPECT_FLOAT_EQ(poses[7 * i], 0.1f * i);
    EXPECT_FLOAT_EQ(poses[7 * i + 3], 1.0f) << "qw";
  }
  const auto offsets = Decode<uint32_t>(d["segment_offsets"]);
  const auto segments = Decode<float>(d["segments"]);
  ASSERT_EQ(offsets.size(), 11u);
  ASSERT_EQ(segments.size(), 5u * 8u);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(offsets[i + 1] - offsets[i], i % 2 ? 1u : 0u) << "frame " << i;
  EXPECT_FLOAT_EQ(segments[8 * offsets[3] + 1], 0.2f);                    // distance
  EXPECT_FLOAT_EQ(segments[8 * offsets[3] + 2], 0.3f);                    // p_WCa.x of cycle 3
  const auto backend = Decode<float>(d["backend_min"]);
  EXPECT_TRUE(std::isnan(backend[0])) << "-1 in the log: no pair within its margin";
  EXPECT_FLOAT_EQ(backend[1], 0.2f);
  EXPECT_EQ(Decode<float>(d["cloud"]).size(), 9u);
  EXPECT_EQ(Decode<float>(d["goals"]), (std::vector<float>{1, 2, 3}));
}

TEST_F(RunFolder, DecimatedPageKeepsEachWindowsSmallestClearance) {
  Write(1000, 457);
  ViewerOptions options;
  options.max_frames = 100;
  WriteViewerPage(dir_, options);
  const nlohmann::json d = PageData();
  EXPECT_EQ(d["cycles"], 1000);
  const auto frames = FrameCycles(1000, 100);
  ASSERT_EQ(d["frames"], frames.size());
  EXPECT_EQ(std::count(frames.begin(), frames.end(), 457u), 0) << "the dip falls between two frames";
  const auto judge = Decode<float>(d["judge_min"]);
  EXPECT_FLOAT_EQ(*std::min_element(judge.begin(), judge.end()), 0.01f) << "yet the chart shows it";
  EXPECT_EQ(Decode<float>(d["poses"]).size(), 7u * frames.size());
  const auto time = Decode<float>(d["time"]);
  EXPECT_FLOAT_EQ(time.back(), 9.99f);
}

TEST_F(RunFolder, EmptyRunGivesAPageWithNoFrames) {
  Write(0);
  WriteViewerPage(dir_, {});
  EXPECT_EQ(PageData()["frames"], 0);
}

TEST_F(RunFolder, ErrorsNameTheFileAndLine) {
  Write(10);
  Corrupt("link_poses.csv", 4, "0.02,0.2,0,0,1,0,0");
  EXPECT_THAT(WriteError(), HasSubstr("link_poses.csv:4: 7 fields, the header has 15"));
  Write(10);
  Corrupt("trajectory.csv", 3, "0.01,0,0,abc,0,1,0.5,0.2");
  EXPECT_THAT(WriteError(), HasSubstr("trajectory.csv:3: column 'tcp_x': 'abc' is not a number"));
  Write(10);
  Corrupt("trajectory.csv", 3, "0.00001,0,0,0.1,0,1,0.5,0.2");
  EXPECT_THAT(WriteError(), HasSubstr("link_poses.csv:3: time differs from trajectory.csv's"));
  Write(10);
  Corrupt("closest_points.csv", 2, "0.01,arm/boom,0.2,0,0,0,0,0,0");
  EXPECT_THAT(WriteError(), HasSubstr("closest_points.csv:2: pair 'arm/boom' is not in run.json"));
  Write(10);
  Corrupt("link_poses.csv", 1, "t,arm.x");
  EXPECT_THAT(WriteError(), HasSubstr("link_poses.csv:1: 2 columns, expected 1 + 7 per link of run.json (15)"));
  // Numbers that are no run's: the page drew the tool at infinity (NaN, 1e300), or had no frame
  // after a time of NaN ("time goes backwards").
  Write(10);
  Corrupt("trajectory.csv", 3, "0.01,0,0,nan,0,1,0.5,0.2");
  EXPECT_THAT(WriteError(), HasSubstr("trajectory.csv:3: column 'tcp_x': nan is not a finite number within ±16000"));
  Write(10);
  Corrupt("trajectory.csv", 3, "0.01,0,0,1e300,0,1,0.5,0.2");
  EXPECT_THAT(WriteError(), HasSubstr("trajectory.csv:3: column 'tcp_x': 1e300 is not a finite number"));
  Write(10);
  Corrupt("trajectory.csv", 3, "nan,0,0,0.1,0,1,0.5,0.2");
  EXPECT_THAT(WriteError(), HasSubstr("trajectory.csv:3: column 't': nan is not a finite number"));
  Write(10);
  Corrupt("trajectory.csv", 3, "0.01,0.5,0,0.1,0,1,0.5,0.2");
  EXPECT_THAT(WriteError(), HasSubstr("trajectory.csv:3: column 'goal': 0.5 is not a goal's index"));
  Write(10);
  Corrupt("closest_points.csv", 2, "0.01,arm/environment,inf,0,0,0,0,0,0");
  EXPECT_THAT(WriteError(), HasSubstr("closest_points.csv:2: column 'distance_m': inf is not a finite number"));
  Write(10);
  fs::remove(dir_ + "/trajectory.csv");
  EXPECT_THAT(WriteError(), HasSubstr("trajectory.csv: cannot read the file"));
  Write(10);
  ViewerOptions no_three;
  no_three.three_dir = dir_ + "/nowhere";
  EXPECT_THAT(WriteError(no_three), HasSubstr("nowhere/three.min.js: cannot read the file (three.js: install Debian's libjs-three"));
  EXPECT_FALSE(fs::exists(dir_ + "/viewer.html")) << "nothing half-written";
}

TEST_F(RunFolder, RunJsonMayNotPointOutsideTheFolder) {
  Write(3);
  nlohmann::json info = nlohmann::json::parse(std::ifstream(dir_ + "/run.json"));
  info["links"][0]["mesh"] = "../../etc/passwd";
  std::ofstream(dir_ + "/run.json") << info.dump();
  EXPECT_THAT(WriteError(), HasSubstr("run.json: links[0].mesh: '../../etc/passwd' is not a file inside the run folder"));
  std::ofstream(dir_ + "/run.json") << "{\"format\": \"something else\"}";
  EXPECT_THAT(WriteError(), HasSubstr("run.json: not a craneguard run description"));
  std::ofstream(dir_ + "/run.json") << "{";
  EXPECT_THAT(WriteError(), HasSubstr("run.json: not valid JSON"));
  fs::remove(dir_ + "/run.json");
  EXPECT_THAT(WriteError(), HasSubstr("run.json: cannot read the file (is this a run folder"));
}

}  // namespace
}  // namespace craneguard::tools
