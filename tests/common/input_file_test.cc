// The input gate: a file is opened first and checked on the descriptor opened, and what a reader
// reads is that descriptor. A file put in its place after the gate opened it is never read, which
// the tests below check by doing exactly that between the open and the read.

#include "common/input_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "common/yaml_reader.h"
#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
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

std::string OpenError(const std::string& path, std::uintmax_t max_bytes) {
  try {
    internal::InputFile::Open(path, max_bytes, "a test file");
  } catch (const LoadError& e) {
    return e.what();
  }
  return "opened";
}

void Write(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// Puts `what` at `path` the way a hostile swap does: a rename over it, or a FIFO or a link to
// /dev/zero in its place.
void ReplaceWithFile(const std::string& path, const std::string& text) {
  Write(path + ".new", text);
  std::filesystem::rename(path + ".new", path);
}
void ReplaceWithFifo(const std::string& path) {
  std::filesystem::remove(path);
  ASSERT_EQ(mkfifo(path.c_str(), 0600), 0);
}
void ReplaceWithZero(const std::string& path) {
  std::filesystem::remove(path);
  std::filesystem::create_symlink("/dev/zero", path);
}

TEST(ReadInputFile, ReadsARegularFileWhole) {
  const std::string dir = test::TempDir("read_input_file");
  const std::string path = dir + "/a.txt";
  Write(path, std::string("line\n\0binary", 12));
  EXPECT_EQ(internal::ReadInputFile(path, 12, "a test file"), std::string("line\n\0binary", 12));
  EXPECT_THAT(ReadError(path, 11), AllOf(HasSubstr(path), HasSubstr("more than the 11")));
}

// procfs reports 0 bytes for a file that holds more: the read itself stops at the limit.
TEST(ReadInputFile, StopsAtTheLimitWhateverSizeTheFileReports) {
  ASSERT_EQ(std::filesystem::file_size("/proc/self/status"), 0u);
  EXPECT_THAT(internal::ReadInputFile("/proc/self/status", 1 << 20, "a test file"), HasSubstr("Name:"));
  EXPECT_THAT(ReadError("/proc/self/status", 16), AllOf(HasSubstr("/proc/self/status"), HasSubstr("holds more than the 16 bytes a test file may have")));
}

TEST(InputFile, RefusesWhatIsNotARegularFileOrTooLargeAtTheOpen) {
  const std::string dir = test::TempDir("input_file_special");
  ASSERT_EQ(mkfifo((dir + "/fifo").c_str(), 0600), 0);
  std::filesystem::create_directory_symlink(dir, dir + "/folder_link");
  std::filesystem::create_symlink("/dev/zero", dir + "/zero");
  // A sparse file: 3 GiB in size, no blocks on disk.
  { std::ofstream(dir + "/huge"); }
  std::filesystem::resize_file(dir + "/huge", std::uintmax_t{3} << 30);
  EXPECT_THAT(OpenError(dir + "/fifo", 100), HasSubstr(dir + "/fifo: not a regular file, expected a test file"));
  EXPECT_THAT(OpenError(dir + "/zero", 100), HasSubstr(dir + "/zero: not a regular file"));
  EXPECT_THAT(OpenError(dir + "/folder_link", 100), HasSubstr("is a folder"));
  EXPECT_THAT(OpenError(dir + "/none", 100), HasSubstr("no such file (expected a test file)"));
  EXPECT_THAT(OpenError(dir + "/huge", std::uintmax_t{2} << 30), HasSubstr("is 3221225472 bytes, more than the 2147483648 a test file may have"));
  EXPECT_THAT(ReadError(dir + "/fifo", 100), HasSubstr("not a regular file"));
}

TEST(InputFile, ReadsTheFileItOpenedWhateverIsPutInItsPlaceAfterwards) {
  const std::string dir = test::TempDir("input_file_swap");
  const std::string path = dir + "/a.txt";
  Write(path, "the file checked\nsecond line\n");
  const internal::InputFile file = internal::InputFile::Open(path, 1 << 10, "a test file");
  ReplaceWithFile(path, "another file\n");
  EXPECT_EQ(file.ReadAll(), "the file checked\nsecond line\n");
  ReplaceWithFifo(path);
  internal::InputStream in(file);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "the file checked");
  ReplaceWithZero(path);
  in.seekg(0);
  EXPECT_EQ(in.tellg(), 0);
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "the file checked");
  // Two streams over one file keep their own positions.
  internal::InputStream other(file);
  ASSERT_TRUE(std::getline(other, line));
  EXPECT_EQ(line, "the file checked");
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "second line");
}

TEST(InputFile, AFileGrownPastItsMaximumIsAnErrorInTheStreamNotAShortRead) {
  const std::string dir = test::TempDir("input_file_grown");
  const std::string path = dir + "/a.txt";
  Write(path, "0123456789");
  const internal::InputFile file = internal::InputFile::Open(path, 10, "a test file");
  std::ofstream(path, std::ios::app) << "more";
  internal::InputStream in(file);
  std::string text;
  try {
    std::getline(in, text, '\0');
    FAIL() << "read " << text;
  } catch (const LoadError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path + ": holds more than the 10 bytes a test file may have"));
  }
  EXPECT_THROW(file.ReadAll(), LoadError);
}

TEST(InputFile, ConfigurationIsParsedFromTheFileOpened) {
  const std::string dir = test::TempDir("input_file_yaml");
  const std::string path = dir + "/c.yaml";
  Write(path, "a: 1\n");
  const internal::InputFile file = internal::InputFile::Open(path, internal::kMaxYamlBytes, "a YAML file");
  ReplaceWithFifo(path);
  EXPECT_EQ(internal::YamlReader::Load(file).Double("a"), 1.0);
}

// The gate records what it opened by the descriptor's inode: an output over it is refused by any
// name, even when the name was given another file after the open.
TEST(InputFile, RecordsTheFileOpenedAsAnInput) {
  const std::string dir = test::TempDir("input_file_record");
  const std::string path = dir + "/a.txt";
  Write(path, "input");
  std::filesystem::create_hard_link(path, dir + "/b.txt");
  TrackInputs(true);
  const internal::InputFile file = internal::InputFile::Open(path, 100, "a test file");
  std::filesystem::rename(path, dir + "/moved.txt");
  try {
    AtomicOutput out(dir + "/b.txt");
    FAIL() << "an output over the input was accepted";
  } catch (const LoadError& e) {
    EXPECT_THAT(e.what(), HasSubstr("is an input this program read (" + path + ")"));
  }
  TrackInputs(false);
}

}  // namespace
}  // namespace craneguard
