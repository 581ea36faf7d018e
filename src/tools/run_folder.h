#pragma once
// A run folder (simulate -o DIR, simulate --sweep --sweep-only K -o DIR, campaign --only K -o DIR)
// made ready before the run: every file the run will write there checked as an output.

#include <string>

namespace craneguard::tools {

/// Creates `dir` (and its parents) and checks that each file a run writes there (its logs,
/// summary.json, the viewer's files and page, the plots) could be written now: a folder, a device
/// or an input of the command in the place of one, or a folder that cannot be created, is an error
/// naming it before the run, not after minutes of simulation with half the folder replaced.
/// @throws LoadError naming the folder or the first file that could not be written.
void PrepareRunFolder(const std::string& dir);

}  // namespace craneguard::tools
