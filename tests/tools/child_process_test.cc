// Other programs (the plotting script, the browser) are started with their arguments as they are:
// a run folder named with a quote and a ';' ran what followed it through the shell.

#include "child_process.h"

#include <filesystem>

#include <gtest/gtest.h>

#include "test_paths.h"

namespace craneguard::tools {
namespace {

TEST(ChildProcess, ArgumentsReachTheProgramAsTheyAreAndNoShellReadsThem) {
  const std::string dir = test::TempDir("child_process");
  const std::string marker = dir + "/ran";
  // Given to a shell inside quotes, as the plot and browser commands were, this ran `touch`.
  const std::string hostile = dir + "/run'; touch '" + marker + "'; '";
  EXPECT_EQ(RunProgram({"/bin/echo", hostile}, /*quiet=*/true), 0);
  EXPECT_FALSE(std::filesystem::exists(marker));
  // The argument arrives whole: test(1) compares it with itself.
  EXPECT_EQ(RunProgram({"/usr/bin/test", hostile, "=", hostile}, true), 0);
  EXPECT_EQ(RunProgram({"/bin/sh", "-c", "exit 3"}, true), 3);
  EXPECT_EQ(RunProgram({dir + "/no_such_program"}, true), -1);
  EXPECT_EQ(RunProgram({}, true), -1);
  EXPECT_TRUE(StartProgram({"/bin/true"}));
  EXPECT_FALSE(StartProgram({dir + "/no_such_program"}));
}

}  // namespace
}  // namespace craneguard::tools
