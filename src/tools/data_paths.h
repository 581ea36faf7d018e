#pragma once
// Where the bundled data (models/, scenarios/, configs/) is found, so the commands' default
// paths work from any directory.

#include <string>

namespace craneguard::tools {

/// The folder holding models/, scenarios/ and configs/: $CRANEGUARD_DATA_DIR when set; else the
/// source tree when this executable runs from its build tree; else the install tree
/// (<prefix>/share/craneguard, found next to the executable, then at the configured prefix).
std::string DataDir();

/// A default path, given relative to the data folder (e.g. "scenarios/paper.yaml"), as an
/// absolute path under DataDir(). Paths the user types are not passed through this: they are
/// relative to the current directory, as usual.
std::string DefaultDataPath(const std::string& relative);

}  // namespace craneguard::tools
