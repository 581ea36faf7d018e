#include "craneguard/io/atomic_output.h"

#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/io/cloud_io.h"
#include "error_of.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string Contents(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every file in `dir`: a failed write must leave no temporary behind.
std::vector<std::string> Files(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

using test::ErrorOf;

TEST(AtomicOutput, CommittedFileAppearsWholeAndNoTemporaryRemains) {
  const std::string dir = test::TempDir("atomic_ok");
  WriteFileAtomically(dir + "/a.txt", [](std::ostream& out) { out << std::string(200000, 'x'); });
  EXPECT_EQ(Contents(dir + "/a.txt"), std::string(200000, 'x'));
  EXPECT_EQ(Files(dir), std::vector<std::string>{"a.txt"});
}

TEST(AtomicOutput, AFailingWriterLeavesTheOldFileAndNoTemporary) {
  const std::string dir = test::TempDir("atomic_throw");
  std::ofstream(dir + "/a.txt") << "old";
  EXPECT_THROW(WriteFileAtomically(dir + "/a.txt",
                                   [](std::ostream& out) {
                                     out << "half";
                                     throw ArgumentError("writer failed");
                                   }),
               ArgumentError);
  EXPECT_EQ(Contents(dir + "/a.txt"), "old");
  EXPECT_EQ(Files(dir), std::vector<std::string>{"a.txt"});
}

// A full disk, made real for this process with RLIMIT_FSIZE: write() fails with EFBIG exactly as
// it fails with ENOSPC on a full file system (no root, no tmpfs needed).
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    getrlimit(RLIMIT_FSIZE, &old_);
    rlimit small = old_;
    small.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &small);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit old_{};
  void (*old_handler_)(int) = nullptr;
};

TEST(AtomicOutput, AFullDiskIsAnErrorNamingTheFileAndLeavesNoPartialFile) {
  const std::string dir = test::TempDir("atomic_full");
  std::ofstream(dir + "/cloud.ply") << "the previous cloud";
  PointCloud cloud;
  cloud.points = Eigen::Matrix3Xf::Random(3, 100000);  // 1.2 MB
  std::string message;
  {
    FileSizeLimit limit(64 * 1024);
    message = ErrorOf([&] { WritePly(dir + "/cloud.ply", cloud); });
  }
  EXPECT_THAT(message, AllOf(HasSubstr("cloud.ply"), HasSubstr("write failed"), HasSubstr("too large")));
  EXPECT_EQ(Contents(dir + "/cloud.ply"), "the previous cloud");
  EXPECT_EQ(Files(dir), std::vector<std::string>{"cloud.ply"});
  // A small write (held in the buffer until the commit) is checked as well.
  {
    FileSizeLimit limit(0);
    message = ErrorOf([&] { WriteFileAtomically(dir + "/small.json", [](std::ostream& out) { out << "{}\n"; }); });
  }
  EXPECT_THAT(message, AllOf(HasSubstr("small.json"), HasSubstr("write failed")));
  EXPECT_EQ(Files(dir), std::vector<std::string>{"cloud.ply"});
}

TEST(AtomicOutput, DevicesAndFoldersAreNeverReplaced) {
  EXPECT_THAT(ErrorOf([] { WriteFileAtomically("/dev/full", [](std::ostream& out) { out << "x"; }); }),
              AllOf(HasSubstr("/dev/full"), HasSubstr("not a regular file")));
  const std::string dir = test::TempDir("atomic_dir");
  EXPECT_THAT(ErrorOf([&] { WriteFileAtomically(dir, [](std::ostream& out) { out << "x"; }); }), HasSubstr("is a folder"));
  EXPECT_THAT(ErrorOf([&] { WriteFileAtomically(dir + "/no/such/dir/a.txt", [](std::ostream& out) { out << "x"; }); }),
              AllOf(HasSubstr("a.txt"), HasSubstr("cannot create a temporary file")));
}

TEST(CheckOutputsWritable, OneFileGivenAsTwoOutputsIsRefusedWhateverItsNames) {
  const std::string dir = test::TempDir("atomic_twice");
  std::ofstream(dir + "/a.csv") << "keep";
  std::filesystem::create_hard_link(dir + "/a.csv", dir + "/hard.csv");
  std::filesystem::create_symlink(dir + "/a.csv", dir + "/link.csv");
  EXPECT_NO_THROW(CheckOutputsWritable({dir + "/a.csv", dir + "/b.json", "", ""}));
  for (const std::string& second : {dir + "/a.csv", dir + "/./a.csv", dir + "/hard.csv", dir + "/link.csv"})
    EXPECT_THAT(ErrorOf([&] { CheckOutputsWritable({dir + "/a.csv", second}); }),
                AllOf(HasSubstr(second + ": is given as two outputs"), HasSubstr("also as " + dir + "/a.csv")))
        << second;
  // Not there yet: the same name twice.
  EXPECT_THAT(ErrorOf([&] { CheckOutputsWritable({dir + "/new.csv", dir + "/../" + std::filesystem::path(dir).filename().string() + "/new.csv"}); }),
              HasSubstr("is given as two outputs"));
  EXPECT_EQ(Contents(dir + "/a.csv"), "keep");
  EXPECT_EQ(Files(dir), (std::vector<std::string>{"a.csv", "hard.csv", "link.csv"}));
}

TEST(AtomicOutput, AnInputOfThisRunIsNeverOverwrittenWhateverItsName) {
  const std::string dir = test::TempDir("atomic_input");
  PointCloud cloud;
  cloud.points = Eigen::Matrix3Xf::Random(3, 10);
  WritePly(dir + "/in.ply", cloud);
  std::filesystem::create_hard_link(dir + "/in.ply", dir + "/alias.ply");
  const std::string before = Contents(dir + "/in.ply");
  TrackInputs(true);
  (void)ReadPointCloud(dir + "/in.ply");
  EXPECT_THAT(ErrorOf([&] { WritePly(dir + "/./in.ply", cloud, true); }), AllOf(HasSubstr("in.ply"), HasSubstr("is an input")));
  EXPECT_THAT(ErrorOf([&] { WritePly(dir + "/alias.ply", cloud, true); }), AllOf(HasSubstr("alias.ply"), HasSubstr("is an input")));
  WritePly(dir + "/out.ply", cloud, true);  // another file is fine
  TrackInputs(false);
  EXPECT_EQ(Contents(dir + "/in.ply"), before);
}

}  // namespace
}  // namespace craneguard
