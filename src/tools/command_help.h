#pragma once
// What each command's --help says after its options, as a man page does: what it reads, writes
// and prints, examples with the bundled files of this installation, and the exit status.

#include <CLI/CLI.hpp>

namespace craneguard::tools {

/// Gives every subcommand of `app` its description, examples and exit status (call after the
/// commands are added). A command without an entry keeps CLI11's plain help.
void AddCommandHelp(CLI::App* app);

}  // namespace craneguard::tools
