#pragma once
// Runs the craneguard command line as a user's shell does, for the CLI tests.

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace craneguard::test {

struct CliResult {
  int exit_code = -1;  ///< -1: killed by a signal (a crash, or a time limit)
  std::string out;     ///< what the command printed (stderr too when the command line redirects it)
};

/// Runs `command` through /bin/sh and collects its standard output.
inline CliResult RunShell(const std::string& command) {
  CliResult r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf;
  while (std::size_t n = fread(buf.data(), 1, buf.size(), pipe)) r.out.append(buf.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// `craneguard ARGS`, standard error merged into `out` unless `stdout_only`.
inline CliResult RunCli(const std::string& args, bool stdout_only = false) {
  return RunShell(std::string(CRANEGUARD_CLI) + " " + args + (stdout_only ? "" : " 2>&1"));
}

}  // namespace craneguard::test
