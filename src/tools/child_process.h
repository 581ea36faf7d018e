#pragma once
// Starting another program (the plotting script, the desktop's browser) with its arguments as
// they are: no shell reads them, so a path with a quote or a ';' is a path, never a command.

#include <string>
#include <vector>

namespace craneguard::tools {

/// Runs argv[0] (searched on PATH unless it holds a '/') with argv, stdout to /dev/null when
/// `quiet`, and waits for it. Returns its exit status, or -1 when it could not be started or
/// ended by a signal.
int RunProgram(const std::vector<std::string>& argv, bool quiet);

/// Starts argv[0] with argv, stdout and stderr to /dev/null, and does not wait for it. Returns
/// false when it could not be started.
bool StartProgram(const std::vector<std::string>& argv);

}  // namespace craneguard::tools
