// The input gate's whole-file read: only regular files, read to at most the stated size whatever
// size the file reports.

#include "common/input_file.h"

#include <sys/stat.h>

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

std::string ReadError(const std::string& path, std::uintmax_t max_bytes) {
  try {
    internal::ReadInputFile(path, max_bytes, "a test file");
  } catch (const LoadError& e) {
    return e.what();
  }
  return "read";
}

TEST(ReadInputFile, ReadsARegularFileWhole) {
  const std::string dir = test::TempDir("read_input_file");
  const std::string path = dir + "/a.txt";
  std::ofstream(path, std::ios::binary) << std::string("line\n\0binary", 12);
  EXPECT_EQ(internal::ReadInputFile(path, 12, "a test file"), std::string("line\n\0binary", 12));
  EXPECT_THAT(ReadError(path, 11), AllOf(HasSubstr(path), HasSubstr("more than the 11")));
}

// procfs reports 0 bytes for a file that holds more: the read itself stops at the limit.
TEST(ReadInputFile, StopsAtTheLimitWhateverSizeTheFileReports) {
  ASSERT_EQ(std::filesystem::file_size("/proc/self/status"), 0u);
  EXPECT_THAT(internal::ReadInputFile("/proc/self/status", 1 << 20, "a test file"), HasSubstr("Name:"));
  EXPECT_THAT(ReadError("/proc/self/status", 16), AllOf(HasSubstr("/proc/self/status"), HasSubstr("holds more than the 16 bytes a test file may have")));
}

TEST(ReadInputFile, RefusesWhatIsNotARegularFile) {
  const std::string dir = test::TempDir("read_input_special");
  ASSERT_EQ(mkfifo((dir + "/fifo").c_str(), 0600), 0);
  std::filesystem::create_directory_symlink(dir, dir + "/folder_link");
  EXPECT_THAT(ReadError(dir + "/fifo", 100), HasSubstr("not a regular file, expected a test file"));
  EXPECT_THAT(ReadError("/dev/zero", 100), HasSubstr("not a regular file"));
  EXPECT_THAT(ReadError(dir + "/folder_link", 100), HasSubstr("is a folder"));
  EXPECT_THAT(ReadError(dir + "/none", 100), HasSubstr("no such file"));
}

}  // namespace
}  // namespace craneguard
