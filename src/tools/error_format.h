#pragma once
// The command line's one error format: `craneguard: error: WHERE: what is wrong`, one line.

#include <string>

#include <CLI/CLI.hpp>

namespace craneguard::tools {

/// `text` with every line break (CLI11 and some libraries use several lines) turned into "; ".
std::string OneLine(const std::string& text);
/// "NAME: " for the subcommand that was given, or "" before one was parsed.
std::string SubcommandName(const CLI::App& app);

}  // namespace craneguard::tools
