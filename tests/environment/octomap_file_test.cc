// OctoMap files whose nodes the octomap library would recurse through or read past: each is
// refused before the library reads it, naming the file and what is wrong; the deepest nesting
// OctoMap can hold and the maps craneguard writes still load.

#include <sys/stat.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <utility>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/environment/occupancy_map.h"
#include "environment/octomap_stream.h"
#include "error_of.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string Write(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

std::string BinaryHeader(uint64_t size) {
  return "# Octomap OcTree binary file\nid OcTree\nsize " + std::to_string(size) + "\nres 0.1\ndata\n";
}

std::string FullHeader(uint64_t size, const std::string& id = "OcTree") {
  return "# Octomap OcTree file\nid " + id + "\nsize " + std::to_string(size) + "\nres 0.1\ndata\n";
}

std::string FullRecord(float log_odds, unsigned char children) {
  std::string r(reinterpret_cast<const char*>(&log_odds), sizeof log_odds);
  return r + static_cast<char>(children);
}

// A chain of nodes, each the first child of the one before, ending in one occupied leaf at
// `leaf_depth` (OctoMap's finest cells are at depth 16). In .bt every node above the leaf is a
// two-byte record whose first child code is 11 (a node with children), the last one's is 10 (an
// occupied leaf); in .ot every node is its log-odds and a child mask.
std::string BinaryChain(int leaf_depth) {
  std::string data;
  for (int d = 0; d < leaf_depth - 1; ++d) data += std::string("\x03\x00", 2);
  data += std::string("\x02\x00", 2);
  return BinaryHeader(static_cast<uint64_t>(leaf_depth) + 1) + data;
}

std::string FullChain(int leaf_depth) {
  std::string data;
  for (int d = 0; d < leaf_depth; ++d) data += FullRecord(3.5f, 0x01);
  data += FullRecord(3.5f, 0x00);
  return FullHeader(static_cast<uint64_t>(leaf_depth) + 1) + data;
}

std::string ErrorOfLoad(const std::string& path) {
  return test::ErrorOf([&] { LoadOctoMap(path); });
}

const Aabb kEverywhere{Eigen::Vector3d::Constant(-1e6), Eigen::Vector3d::Constant(1e6)};

TEST(OctoMapFile, NodesNestedFarDeeperThanOctoMapsTreeAreRefusedBeforeTheLibraryRecursesThroughThem) {
  // 200 000 nested nodes overflowed the stack inside the library's recursive readers.
  const std::string dir = test::TempDir("deep_octomaps");
  for (const std::string& path : {Write(dir + "/deep.bt", BinaryChain(200'000)), Write(dir + "/deep.ot", FullChain(200'000))})
    EXPECT_THAT(ErrorOfLoad(path), AllOf(HasSubstr(path), HasSubstr("nest deeper than OctoMap's 16 levels"),
                                         HasSubstr("the node at depth 16")));
}

TEST(OctoMapFile, TheDeepestNestingOctoMapHoldsLoadsAndOneLevelMoreIsRefused) {
  const std::string dir = test::TempDir("depth_octomaps");
  for (const auto& [name, chain] : {std::pair{std::string("chain.bt"), &BinaryChain}, std::pair{std::string("chain.ot"), &FullChain}}) {
    const std::string path = Write(dir + "/" + name, chain(16));
    const auto tree = LoadOctoMap(path);
    EXPECT_EQ(tree->size(), 17u) << path;
    EXPECT_EQ(OccupiedVoxelCentres(*tree, kEverywhere, false).size(), 1u) << path;
    EXPECT_THAT(ErrorOfLoad(Write(dir + "/deeper_" + name, chain(17))),
                AllOf(HasSubstr("deeper_" + name), HasSubstr("nest deeper"), HasSubstr("depth 16")));
  }
}

TEST(OctoMapFile, AFileEndingInsideItsNodesIsRefusedAsTruncated) {
  // The library read on past the end, taking whatever its buffer held for the missing masks.
  const std::string dir = test::TempDir("cut_octomaps");
  // The root declares two children with records of their own; the file holds only the first.
  const std::string bt = Write(dir + "/cut.bt", BinaryHeader(4) + std::string("\x0f\x00\x02\x00", 4));
  const std::string ot = Write(dir + "/cut.ot", FullHeader(3) + FullRecord(1, 0x03) + FullRecord(1, 0x00));
  const std::string half = Write(dir + "/half.ot", FullHeader(2) + FullRecord(1, 0x01) + "\x01\x02");
  const std::string no_data = Write(dir + "/no_data.bt", BinaryHeader(1) + "");
  for (const std::string& path : {bt, ot, half, no_data})
    EXPECT_THAT(ErrorOfLoad(path), AllOf(HasSubstr(path), HasSubstr("truncated"))) << path;
  EXPECT_THAT(ErrorOfLoad(bt), HasSubstr("depth 1"));
}

TEST(OctoMapFile, ANodeCountOtherThanTheHeadersSizeIsRefused) {
  const std::string dir = test::TempDir("size_octomaps");
  const std::string ot = Write(dir + "/size.ot", FullHeader(5) + FullRecord(-2, 0x00));
  EXPECT_THAT(ErrorOfLoad(ot), AllOf(HasSubstr(ot), HasSubstr("size 5"), HasSubstr("holds 1 nodes")));
  const std::string bt = Write(dir + "/size.bt", BinaryHeader(3) + std::string("\x02\x00", 2));
  EXPECT_THAT(ErrorOfLoad(bt), AllOf(HasSubstr(bt), HasSubstr("size 3"), HasSubstr("holds 2 nodes")));
  // Size 0: the library reads no nodes, whatever follows.
  EXPECT_EQ(LoadOctoMap(Write(dir + "/empty.bt", BinaryHeader(0) + std::string("\x03\x00", 2)))->size(), 0u);
}

TEST(OctoMapFile, MalformedNodesAndHeadersNameWhatIsWrong) {
  const std::string dir = test::TempDir("malformed_octomaps");
  // Child code 11 promises a record with children; this one lists none.
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/empty_inner.bt", BinaryHeader(2) + std::string("\x03\x00\x00\x00", 4))),
              AllOf(HasSubstr("empty_inner.bt"), HasSubstr("depth 1"), HasSubstr("lists none")));
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/nan.ot", FullHeader(1) + FullRecord(std::numeric_limits<float>::quiet_NaN(), 0))),
              AllOf(HasSubstr("nan.ot"), HasSubstr("log-odds"), HasSubstr("not a finite number")));
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/color.ot", FullHeader(1, "ColorOcTree") + FullRecord(1, 0) + "\x01\x02\x03")),
              AllOf(HasSubstr("color.ot"), HasSubstr("'ColorOcTree'"), HasSubstr("only OcTree")));
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/no_id.bt", "# Octomap OcTree binary file\nsize 1\nres 0.1\ndata\n" + std::string("\0\0", 2))),
              AllOf(HasSubstr("no_id.bt"), HasSubstr("no 'id'")));
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/res.bt", "# Octomap OcTree binary file\nid OcTree\nsize 1\nres -1\ndata\n" + std::string("\0\0", 2))),
              AllOf(HasSubstr("res.bt"), HasSubstr("'res'"), HasSubstr("> 0")));
  EXPECT_THAT(ErrorOfLoad(Write(dir + "/no_data.ot", "# Octomap OcTree file\nid OcTree\nsize 1\nres 0.1\n")),
              AllOf(HasSubstr("no_data.ot"), HasSubstr("no 'data' line")));
}

TEST(OctoMapFile, MapsCraneguardWritesLoadBackWithEveryNode) {
  const std::string dir = test::TempDir("written_octomaps");
  PointCloud cloud;
  cloud.points.resize(3, 4);
  cloud.points << 0, 1, 2.5f, -3, 0, 0.5f, 1, -2, 0.2f, 0.2f, 4, 0.1f;
  const auto tree = OctoMapFromPoints(cloud, 0.05);
  for (const std::string& name : {"map.bt", "map.ot"}) {
    SaveOctoMap(*tree, dir + "/" + name);
    const auto back = LoadOctoMap(dir + "/" + name);
    EXPECT_EQ(back->size(), tree->size()) << name;
    EXPECT_EQ(OccupiedVoxelCentres(*back, kEverywhere, false).size(), 4u) << name;
  }
}

// The walk and the library's reader read the descriptor the input gate opened: a map nested far
// deeper than OctoMap's tree (which the walk refuses and the library recursed through) renamed over
// the file after the gate opened it, or a FIFO in its place, is never read.
TEST(OctoMapFile, TheMapReadIsTheFileTheGateOpenedWhateverIsPutInItsPlace) {
  const std::string dir = test::TempDir("octomap_swap");
  PointCloud cloud;
  cloud.points.resize(3, 2);
  cloud.points << 0, 1, 2.5f, -3, 0, 0.5f;
  const auto tree = OctoMapFromPoints(cloud, 0.05);
  for (const std::string& name : {"map.bt", "map.ot"}) {
    for (const std::string swap : {"file", "fifo"}) {
      const std::string path = dir + "/" + name;
      SaveOctoMap(*tree, path);
      const internal::InputFile file = internal::InputFile::Open(path, internal::kMaxOctoMapBytes, "an OctoMap file");
      std::filesystem::remove(path);
      if (swap == "file") Write(path, name == "map.bt" ? BinaryChain(200'000) : FullChain(200'000));
      else ASSERT_EQ(mkfifo(path.c_str(), 0600), 0);
      std::shared_ptr<octomap::OcTree> back;
      ASSERT_NO_THROW(back = internal::LoadOctoMapFile(file)) << name << " " << swap;
      EXPECT_EQ(back->size(), tree->size()) << name << " " << swap;
      std::filesystem::remove(path);
    }
  }
}

// The tree's keys reach 2^15 cells each way from its origin: a point beyond was dropped in silence
// (a 400 m terrain at 5 mm lost its far ends from the map).
TEST(OctoMapFromPoints, APointBeyondTheTreesReachIsAnErrorNotLeftOut) {
  const auto error = [](const std::function<void()>& f) -> std::string {
    try {
      f();
    } catch (const ArgumentError& e) {
      return e.what();
    }
    return "no error";
  };
  PointCloud cloud;
  cloud.points.resize(3, 2);
  cloud.points << 0, 170, 0, 0, 0, 0;
  EXPECT_THAT(error([&] { OctoMapFromPoints(cloud, 0.005); }),
              AllOf(HasSubstr("(170, 0, 0) m lies beyond the 163.84 m an OctoMap of resolution 0.005 m reaches"), HasSubstr("coarser")));
  EXPECT_EQ(OctoMapFromPoints(cloud, 0.01)->getNumLeafNodes(), 2u);
  EXPECT_THAT(error([&] { OctoMapFromPoints(cloud, 1e-9); }), HasSubstr("resolution must be in [0.001, 10] m"));
}

}  // namespace
}  // namespace craneguard
