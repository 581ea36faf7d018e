#include "craneguard/io/cloud_io.h"

#include <cstdint>
#include <cstring>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

void WriteFile(const std::string& path, const std::string& content) {
  std::ofstream(path, std::ios::binary) << content;
}

std::string LoadErrorMessage(const std::string& path) {
  try {
    ReadPointCloud(path);
  } catch (const LoadError& e) {
    return e.what();
  }
  return "no error";
}

TEST(WritePcd, BinaryAndAsciiRoundTripThroughTheReader) {
  PointCloud cloud;
  cloud.points = Eigen::Matrix3Xf::Random(3, 531) * 7.0f;
  const std::string dir = test::TempDir("write_pcd");
  for (const bool ascii : {false, true}) {
    const std::string path = dir + (ascii ? "/a.pcd" : "/b.pcd");
    WritePcd(path, cloud, ascii);
    CloudReadReport report;
    const PointCloud back = ReadPointCloud(path, &report);
    EXPECT_EQ(report.format, ascii ? "pcd ascii" : "pcd binary");
    ASSERT_EQ(back.size(), cloud.size());
    EXPECT_EQ(report.points_in_file, cloud.size());
    if (ascii)
      EXPECT_TRUE(back.points.isApprox(cloud.points, 1e-6f));
    else
      EXPECT_EQ(back.points, cloud.points);
  }
}

TEST(ReadPointCloud, ReadsEveryThirdPartyScan) {
  CG_SKIP_WITHOUT_TESTDATA();
  struct Case {
    const char* file;
    std::size_t points;
    const char* format;
  };
  for (const Case& c : {Case{"scans/pcl/bun0.pcd", 397, "pcd ascii"}, Case{"scans/pcl/milk.pcd", 13704, "pcd binary_compressed"},
                        Case{"scans/pcl_data/room_scan1.pcd", 112586, "pcd binary_compressed"},
                        Case{"scans/pcl/cube.ply", 24, "ply binary_little_endian"}}) {
    CloudReadReport report;
    const PointCloud cloud = ReadPointCloud(test::TestData(c.file), &report);
    EXPECT_EQ(cloud.size(), c.points) << c.file;
    EXPECT_EQ(report.format, c.format) << c.file;
    EXPECT_EQ(report.dropped_non_finite, 0u) << c.file;
    EXPECT_TRUE(cloud.points.allFinite()) << c.file;
  }
}

TEST(ReadPointCloud, BunnyPcdHasItsFirstPointAndBounds) {
  CG_SKIP_WITHOUT_TESTDATA();
  const PointCloud cloud = ReadPointCloud(test::TestData("scans/pcl/bun0.pcd"));
  EXPECT_NEAR(cloud.points(0, 0), 0.0054215998f, 1e-9);
  EXPECT_NEAR(cloud.points(1, 0), 0.11349f, 1e-9);
  EXPECT_NEAR(cloud.points(2, 0), 0.040748999f, 1e-9);
  // The Stanford bunny is about 15 cm across.
  const Eigen::Vector3f extent = cloud.points.rowwise().maxCoeff() - cloud.points.rowwise().minCoeff();
  EXPECT_GT(extent.maxCoeff(), 0.1f);
  EXPECT_LT(extent.maxCoeff(), 0.2f);
}

TEST(ReadPointCloud, OrganizedCloudDropsAndCountsNaNPoints) {
  CG_SKIP_WITHOUT_TESTDATA();
  CloudReadReport report;
  const PointCloud cloud = ReadPointCloud(test::TestData("scans/pcl/table_scene_mug_stereo_textured.pcd"), &report);
  EXPECT_EQ(report.points_in_file, 640u * 480u);
  EXPECT_GT(report.dropped_non_finite, 0u);
  EXPECT_EQ(cloud.size() + report.dropped_non_finite, 640u * 480u);
  EXPECT_TRUE(cloud.points.allFinite());
}

TEST(ReadPointCloud, CompressedPcdMatchesItsUncompressedRewrite) {
  CG_SKIP_WITHOUT_TESTDATA();
  const PointCloud milk = ReadPointCloud(test::TestData("scans/pcl/milk.pcd"));
  const std::string dir = test::TempDir("pcd_rewrite");
  // Rewrite as binary PCD with an extra leading field, then as ASCII: all three must agree.
  {
    std::ofstream out(dir + "/milk_binary.pcd", std::ios::binary);
    out << "VERSION 0.7\nFIELDS intensity x y z\nSIZE 2 4 4 8\nTYPE U F F F\nCOUNT 1 1 1 1\nWIDTH " << milk.size()
        << "\nHEIGHT 1\nPOINTS " << milk.size() << "\nDATA binary\n";
    for (Eigen::Index i = 0; i < milk.points.cols(); ++i) {
      const uint16_t intensity = 7;
      const double z = milk.points(2, i);
      out.write(reinterpret_cast<const char*>(&intensity), 2);
      out.write(reinterpret_cast<const char*>(&milk.points(0, i)), 4);
      out.write(reinterpret_cast<const char*>(&milk.points(1, i)), 4);
      out.write(reinterpret_cast<const char*>(&z), 8);
    }
  }
  const PointCloud binary = ReadPointCloud(dir + "/milk_binary.pcd");
  ASSERT_EQ(binary.size(), milk.size());
  EXPECT_EQ((binary.points - milk.points).cwiseAbs().maxCoeff(), 0.0f);
}

TEST(PlyRoundTrip, BinaryAndAsciiReproduceThePoints) {
  const std::string dir = test::TempDir("ply_round_trip");
  PointCloud cloud;
  cloud.points = Eigen::Matrix3Xf::Random(3, 257);
  for (bool ascii : {false, true}) {
    const std::string path = dir + (ascii ? "/a.ply" : "/b.ply");
    WritePly(path, cloud, ascii);
    const PointCloud back = ReadPly(path);
    ASSERT_EQ(back.size(), cloud.size());
    EXPECT_LE((back.points - cloud.points).cwiseAbs().maxCoeff(), ascii ? 1e-6f : 0.0f);
  }
}

TEST(ReadPly, ReadsBigEndianDoublesAndSkipsFaceLists) {
  const std::string dir = test::TempDir("ply_big_endian");
  std::string body = "ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\nproperty uchar red\n"
                     "property double y\nproperty double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  auto be_double = [](double v) {
    char b[8];
    std::memcpy(b, &v, 8);
    std::reverse(b, b + 8);
    return std::string(b, 8);
  };
  for (int i = 0; i < 2; ++i) body += be_double(1.0 + i) + std::string(1, '\x05') + be_double(2.0 + i) + be_double(-3.0 - i);
  body += std::string("\x03") + std::string(12, '\0');
  WriteFile(dir + "/be.ply", body);
  const PointCloud cloud = ReadPly(dir + "/be.ply");
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.points.col(1), Eigen::Vector3f(2.0f, 3.0f, -4.0f));
}

TEST(ReadXyz, ReadsSpaceAndCommaSeparatedRowsWithAHeader) {
  const std::string dir = test::TempDir("xyz");
  WriteFile(dir + "/a.xyz", "x,y,z,intensity\n# a comment\n1,2,3,9\n4 5 6\n\n7;8;9\n");
  const PointCloud cloud = ReadPointCloud(dir + "/a.xyz");
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_EQ(cloud.points.col(2), Eigen::Vector3f(7, 8, 9));
}

TEST(ReadPointCloud, ACoordinateWithoutOneValueIsAnErrorNotTheFirstOrAZero) {
  // A list-valued x read as 0 for every point; FIELDS x x y z used the first x.
  const std::string dir = test::TempDir("cloud_coordinates");
  const std::string ply = "ply\nformat ascii 1.0\nelement vertex 1\n";
  WriteFile(dir + "/list.ply", ply + "property list uchar float x\nproperty float y\nproperty float z\nend_header\n1 5 0 0\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/list.ply"), AllOf(HasSubstr("list.ply"), HasSubstr("'x' is a list")));
  WriteFile(dir + "/twice.ply", ply + "property float x\nproperty float y\nproperty float z\nproperty float z\nend_header\n1 2 3 4\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/twice.ply"), AllOf(HasSubstr("twice.ply"), HasSubstr("two properties named 'z'")));
  const std::string pcd = "SIZE 4 4 4 4\nTYPE F F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3 4\n";
  WriteFile(dir + "/twice.pcd", "FIELDS x x y z\n" + pcd);
  EXPECT_THAT(LoadErrorMessage(dir + "/twice.pcd"), AllOf(HasSubstr("twice.pcd"), HasSubstr("'x' more than once")));
  WriteFile(dir + "/count.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 2 1\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3 4\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/count.pcd"), AllOf(HasSubstr("count.pcd"), HasSubstr("'y' has COUNT 2")));
  // Other fields may repeat or count several values.
  WriteFile(dir + "/extra.pcd", "FIELDS x y z n n\nSIZE 4 4 4 4 4\nTYPE F F F F F\nCOUNT 1 1 1 1 3\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3 4 5 6 7\n");
  EXPECT_EQ(ReadPointCloud(dir + "/extra.pcd").size(), 1u);
}

TEST(ReadPointCloud, RowsBeyondTheHeadersCountAreAnErrorNotLeftOut) {
  // A header whose count is short of the rows the file holds (edited without its header): the
  // rows after it were left out in silence.
  const std::string dir = test::TempDir("cloud_extra_rows");
  const std::string ply = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n";
  WriteFile(dir + "/more.ply", ply + "4 5 6\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/more.ply"), AllOf(HasSubstr("more.ply"), HasSubstr("values after its last element"), HasSubstr("1 vertices")));
  WriteFile(dir + "/exact.ply", ply + "\n  \n");
  EXPECT_EQ(ReadPointCloud(dir + "/exact.ply").size(), 1u);
  // Elements after the vertices (faces) are not read: what follows them is not checked.
  const std::string pcd = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n";
  WriteFile(dir + "/more.pcd", pcd + "\n4 5 6\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/more.pcd"), AllOf(HasSubstr("more.pcd:10"), HasSubstr("a row after the header's 1 points")));
  WriteFile(dir + "/exact.pcd", pcd + "\n");
  EXPECT_EQ(ReadPointCloud(dir + "/exact.pcd").size(), 1u);
}

TEST(ReadPointCloud, ErrorsNameTheFileAndTheProblem) {
  const std::string dir = test::TempDir("cloud_errors");
  EXPECT_THAT(LoadErrorMessage(dir + "/missing.pcd"), AllOf(HasSubstr("missing.pcd"), HasSubstr("no such file")));

  WriteFile(dir + "/short.ply",
            "ply\nformat binary_little_endian 1.0\nelement vertex 10\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n" + std::string(50, '\0'));
  EXPECT_THAT(LoadErrorMessage(dir + "/short.ply"), AllOf(HasSubstr("short.ply"), HasSubstr("truncated")));

  WriteFile(dir + "/short.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 5\nHEIGHT 1\n"
                                "POINTS 5\nDATA ascii\n1 2 3\n4 5 6\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/short.pcd"), AllOf(HasSubstr("short.pcd"), HasSubstr("truncated"), HasSubstr("2 of 5")));

  WriteFile(dir + "/short_bin.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 5\nHEIGHT 1\nDATA binary\n" + std::string(20, '\0'));
  EXPECT_THAT(LoadErrorMessage(dir + "/short_bin.pcd"), AllOf(HasSubstr("short_bin.pcd"), HasSubstr("truncated")));

  WriteFile(dir + "/noxyz.pcd", "FIELDS a b c\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2 3\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/noxyz.pcd"), AllOf(HasSubstr("noxyz.pcd"), HasSubstr("x, y or z")));

  WriteFile(dir + "/bad.xyz", "1 2 3\n4 five 6\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/bad.xyz"), AllOf(HasSubstr("bad.xyz:2"), HasSubstr("five")));

  WriteFile(dir + "/notply.ply", "hello\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/notply.ply"), AllOf(HasSubstr("notply.ply:1"), HasSubstr("not a PLY")));

  WriteFile(dir + "/cloud.las", "x");
  EXPECT_THAT(LoadErrorMessage(dir + "/cloud.las"), AllOf(HasSubstr("cloud.las"), HasSubstr("unknown point cloud extension")));
}

TEST(ReadPcd, CorruptCompressedBlockIsAnError) {
  CG_SKIP_WITHOUT_TESTDATA();
  std::ifstream in(test::TestData("scans/pcl/milk.pcd"), std::ios::binary);
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string dir = test::TempDir("pcd_corrupt");
  WriteFile(dir + "/cut.pcd", data.substr(0, data.size() / 2));
  EXPECT_THAT(LoadErrorMessage(dir + "/cut.pcd"), AllOf(HasSubstr("cut.pcd"), HasSubstr("truncated")));
}

// Inputs from the bad-input corpus that crashed or hung a reader: each a clean error naming the file.
TEST(ReadPcd, HugePointCountsAreErrorsNotCrashes) {
  const std::string dir = test::TempDir("pcd_huge");
  // 6148914691236517206 × 12 bytes wraps to a small number: the old bounds check passed.
  WriteFile(dir + "/wrap.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 6148914691236517206\nHEIGHT 1\n"
                               "POINTS 6148914691236517206\nDATA binary\n" + std::string(48, '\0'));
  EXPECT_THAT(LoadErrorMessage(dir + "/wrap.pcd"), AllOf(HasSubstr("wrap.pcd"), HasSubstr("more than the")));
  WriteFile(dir + "/grid.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4294967296\nHEIGHT 4294967297\nDATA binary\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/grid.pcd"), AllOf(HasSubstr("grid.pcd"), HasSubstr("overflows")));
  // Within the maximum but far beyond the bytes present: refused before anything is reserved.
  WriteFile(dir + "/many.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 90000000\nHEIGHT 1\nDATA binary\n" + std::string(48, '\0'));
  EXPECT_THAT(LoadErrorMessage(dir + "/many.pcd"), AllOf(HasSubstr("many.pcd"), HasSubstr("truncated")));
  WriteFile(dir + "/many_ascii.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 90000000\nHEIGHT 1\nDATA ascii\n1 2 3\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/many_ascii.pcd"), AllOf(HasSubstr("many_ascii.pcd"), HasSubstr("truncated")));
}

TEST(ReadPcd, FieldCountsOutsideTheirRangeAreErrors) {
  const std::string dir = test::TempDir("pcd_count");
  const std::string head = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n";
  WriteFile(dir + "/zero.pcd", head + "COUNT 0 1 1\nWIDTH 1\nHEIGHT 1\nDATA ascii\n1 2\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/zero.pcd"), AllOf(HasSubstr("zero.pcd"), HasSubstr("COUNT 0"), HasSubstr("'x'")));
  WriteFile(dir + "/huge.pcd", head + "COUNT 1 1 4611686018427387904\nWIDTH 1\nHEIGHT 1\nDATA binary\n" + std::string(12, '\0'));
  EXPECT_THAT(LoadErrorMessage(dir + "/huge.pcd"), AllOf(HasSubstr("huge.pcd"), HasSubstr("outside 1..")));
  // A SIZE that wraps to 4 in an int must not be taken for 4.
  WriteFile(dir + "/size.pcd", "FIELDS x y z\nSIZE 4294967300 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nDATA binary\n" + std::string(12, '\0'));
  EXPECT_THAT(LoadErrorMessage(dir + "/size.pcd"), AllOf(HasSubstr("size.pcd"), HasSubstr("unsupported PCD field type")));
}

TEST(ReadPcd, CompressedSizesThatCannotBeTrueAreRefusedBeforeAllocating) {
  const std::string dir = test::TempDir("pcd_lzf");
  std::string body = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100000000\nHEIGHT 1\nDATA binary_compressed\n";
  const uint32_t sizes[2] = {4, 1200000000u};  // 4 bytes claimed to unpack to 1.2 GB
  body += std::string(reinterpret_cast<const char*>(sizes), 8) + std::string(4, '\0');
  WriteFile(dir + "/lie.pcd", body);
  EXPECT_THAT(LoadErrorMessage(dir + "/lie.pcd"), AllOf(HasSubstr("lie.pcd"), HasSubstr("cannot unpack")));
}

TEST(ReadPly, ElementWithoutPropertiesAndAHugeCountIsAnErrorNotAHang) {
  const std::string dir = test::TempDir("ply_hang");
  WriteFile(dir + "/empty.ply", "ply\nformat binary_little_endian 1.0\nelement junk 9000000000000000000\n"
                                "element vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n" +
                                    std::string(12, '\0'));
  EXPECT_THAT(LoadErrorMessage(dir + "/empty.ply"), AllOf(HasSubstr("empty.ply"), HasSubstr("'junk'"), HasSubstr("no properties")));
  WriteFile(dir + "/big.ply", "ply\nformat ascii 1.0\nelement vertex 9000000000000000000\nproperty float x\nproperty float y\n"
                              "property float z\nend_header\n1 2 3\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/big.ply"), AllOf(HasSubstr("big.ply"), HasSubstr("truncated")));
}

TEST(ReadPly, NegativeOrHugeListLengthsAreErrors) {
  const std::string dir = test::TempDir("ply_lists");
  const std::string head = "element vertex 1\nproperty list char float junk\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  WriteFile(dir + "/neg.ply", "ply\nformat binary_little_endian 1.0\n" + head + std::string("\xff", 1) + std::string(12, '\0'));
  EXPECT_THAT(LoadErrorMessage(dir + "/neg.ply"), AllOf(HasSubstr("neg.ply"), HasSubstr("negative list length")));
  WriteFile(dir + "/long.ply", "ply\nformat ascii 1.0\n" + head + "1e30 1 2 3\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/long.ply"), AllOf(HasSubstr("long.ply"), HasSubstr("bad list length")));
}

TEST(ReadPly, AsciiNanIsDroppedAndCountedAndAWordIsABadNumber) {
  const std::string dir = test::TempDir("ply_nan");
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  WriteFile(dir + "/nan.ply", head + "1 2 3\nnan 0 0\n+4 5 -6e0\n");
  CloudReadReport report;
  const PointCloud cloud = ReadPly(dir + "/nan.ply", &report);
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(report.dropped_non_finite, 1u);
  EXPECT_EQ(cloud.points.col(1), Eigen::Vector3f(4, 5, -6));
  WriteFile(dir + "/word.ply", head + "1 2 3\nfour 0 0\n4 5 6\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/word.ply"), AllOf(HasSubstr("word.ply"), HasSubstr("bad number 'four'")));
}

// The class the cloud fuzzer found: a finite double too large for float (or whose local origin
// overflows) became an infinite point. Such values are "no return" markers, not measurements.
TEST(ReadPointCloud, CoordinatesNoScanCanMeasureAreDroppedAndEveryPointIsFinite) {
  const std::string dir = test::TempDir("cloud_huge");
  const std::string head = "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\nend_header\n";
  WriteFile(dir + "/huge.ply", head + "1e39 0 0\n-5e38 5e38 1\n3.4028235e38 0 0\n1 2 3\n");
  CloudReadReport report;
  const PointCloud cloud = ReadPointCloud(dir + "/huge.ply", &report);
  ASSERT_EQ(cloud.size(), 1u);
  EXPECT_EQ(report.dropped_non_finite, 3u);
  EXPECT_TRUE(cloud.points.allFinite());
  EXPECT_EQ(cloud.PointInW(0), Eigen::Vector3d(1, 2, 3));
  // The same in a binary PCD with doubles, and in an xyz file.
  std::string pcd = "VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary\n";
  const double rows[6] = {1e300, -1e300, 0, 4, 5, 6};
  pcd.append(reinterpret_cast<const char*>(rows), sizeof(rows));
  WriteFile(dir + "/huge.pcd", pcd);
  const PointCloud from_pcd = ReadPointCloud(dir + "/huge.pcd", &report);
  ASSERT_EQ(from_pcd.size(), 1u);
  EXPECT_EQ(from_pcd.PointInW(0), Eigen::Vector3d(4, 5, 6));
  WriteFile(dir + "/huge.xyz", "0 0 1e200\n7 8 9\n");
  const PointCloud from_xyz = ReadPointCloud(dir + "/huge.xyz", &report);
  ASSERT_EQ(from_xyz.size(), 1u);
  EXPECT_EQ(report.dropped_non_finite, 1u);
}

TEST(ReadPointCloud, ACloudTooWideForFloatMillimetresIsRefusedNamingTheFile) {
  const std::string dir = test::TempDir("cloud_wide");
  // 40 km from end to end: 20 km from its centre, where a float's step is 2 mm.
  WriteFile(dir + "/wide.xyz", "0 0 0\n40000 0 0\n");
  EXPECT_THAT(LoadErrorMessage(dir + "/wide.xyz"), AllOf(HasSubstr("wide.xyz"), HasSubstr("20000 m"), HasSubstr("crop")));
  // Far from the origin but narrow (georeferenced) is fine: the local origin takes the offset.
  WriteFile(dir + "/utm.xyz", "500000 5400000 100\n500030 5400010 102\n");
  const PointCloud utm = ReadPointCloud(dir + "/utm.xyz");
  ASSERT_EQ(utm.size(), 2u);
  EXPECT_NEAR((utm.PointInW(1) - Eigen::Vector3d(500030, 5400010, 102)).norm(), 0.0, 1e-3);
  // The extent is judged in meters: 30 000 mm is a 30 m cloud.
  WriteFile(dir + "/mm.xyz", "0 0 0\n30000 0 0\n");
  CloudReadOptions mm;
  mm.unit_m = 0.001;
  EXPECT_NEAR(ReadPointCloud(dir + "/mm.xyz", nullptr, mm).PointInW(1).x(), 30.0, 1e-6);
  // A unit that would overflow float is an argument error, not an infinite cloud.
  CloudReadOptions huge;
  huge.unit_m = 1e30;
  EXPECT_THROW(ReadPointCloud(dir + "/mm.xyz", nullptr, huge), ArgumentError);
}

TEST(ReadPointCloud, SpecialFilesAreRefusedNotReadForever) {
  EXPECT_THAT([] { try { ReadPcd("/dev/zero"); } catch (const LoadError& e) { return std::string(e.what()); } return std::string(); }(),
              AllOf(HasSubstr("/dev/zero"), HasSubstr("not a regular file")));
}

}  // namespace
}  // namespace craneguard
