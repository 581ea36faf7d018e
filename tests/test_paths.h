#pragma once
// Paths the tests use: the source tree, the bundled crane, and the third-party test data in
// ../shared/testdata (tests that need it skip when it is absent).

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace craneguard::test {

inline std::string SourcePath(const std::string& rel) { return std::string(CRANEGUARD_SOURCE_DIR) + "/" + rel; }
inline std::string CraneUrdf() { return SourcePath("models/hiab_xs033/crane.urdf"); }
// CRANEGUARD_TESTDATA overrides the folder (a git worktree elsewhere than beside ../shared).
inline std::string TestData(const std::string& rel) {
  const char* dir = std::getenv("CRANEGUARD_TESTDATA");
  return (dir && *dir ? std::string(dir) + "/" : SourcePath("../shared/testdata/")) + rel;
}
inline std::string Ur5Root() { return TestData("robots/ur5/example-robot-data"); }
inline std::string Ur5Urdf() { return Ur5Root() + "/robots/ur_description/urdf/ur5_robot.urdf"; }

/// A fresh empty folder for one test's files, of this process alone: two runs of one test at
/// once (two ctest runs on one machine) must not remove or replace each other's files. Removed
/// when the process ends.
inline std::string TempDir(const std::string& name) {
  struct Made {
    std::vector<std::filesystem::path> dirs;
    pid_t owner = ::getpid();
    ~Made() {
      if (::getpid() != owner) return;  // a death test's child: the folders are its parent's
      std::error_code ec;
      for (const auto& d : dirs) std::filesystem::remove_all(d, ec);
    }
  };
  static Made made;
  const auto dir = std::filesystem::temp_directory_path() / ("craneguard_test_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  made.dirs.push_back(dir);
  return dir.string();
}

}  // namespace craneguard::test

#define CG_SKIP_WITHOUT_TESTDATA()                                                              \
  do {                                                                                          \
    if (!std::filesystem::exists(::craneguard::test::TestData("")))                             \
      GTEST_SKIP() << "third-party test data not found at " << ::craneguard::test::TestData(""); \
  } while (false)
