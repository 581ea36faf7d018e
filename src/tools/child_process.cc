#include "child_process.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>

extern char** environ;

namespace craneguard::tools {
namespace {

// posix_spawnp with stdout (and stderr with `errors_too`) to /dev/null when `quiet`.
bool Spawn(const std::vector<std::string>& argv, bool quiet, bool errors_too, pid_t* pid) {
  if (argv.empty()) return false;
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (quiet) posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  if (errors_too) posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, "/dev/null", O_WRONLY, 0);
  const int rc = posix_spawnp(pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  return rc == 0;
}

}  // namespace

int RunProgram(const std::vector<std::string>& argv, bool quiet) {
  pid_t pid = 0;
  if (!Spawn(argv, quiet, false, &pid)) return -1;
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

bool StartProgram(const std::vector<std::string>& argv) {
  pid_t pid = 0;
  return Spawn(argv, true, true, &pid);
}

}  // namespace craneguard::tools
