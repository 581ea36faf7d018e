#pragma once
/// @file
/// The `distance:` section of a configuration file: which backend, the margin, and the
/// backend's own options.

#include <map>
#include <string>
#include <vector>

namespace craneguard {

/// Parsed from YAML such as `distance: {backend: eobb, margin: 0.3, delta_x: 0.35}`.
struct BackendConfig {
  std::string backend = "eobb";
  /// Default margin of every pair, meters: beyond it a pair reports kBeyondMargin.
  double margin = 0.3;
  /// Every other key of the section, as written; a backend reads and checks its own.
  std::map<std::string, std::string> options;
  /// Where the section came from ("file.yaml: distance"), for error messages.
  std::string source = "distance";

  /// The option as a number, or `fallback` when absent.
  /// @throws LoadError naming source and key when present but not a finite number.
  double GetDouble(const std::string& key, double fallback) const;
  int GetInt(const std::string& key, int fallback) const;
  std::string GetString(const std::string& key, const std::string& fallback) const;
  /// @throws LoadError naming the first option that is not in `known` (catches typos).
  void CheckOnlyKeys(const std::vector<std::string>& known) const;
};

/// Reads the `distance:` map of a YAML file (the whole file if it has no such key).
/// @throws LoadError naming the file and key when missing, malformed, or the margin is not > 0.
BackendConfig LoadBackendConfig(const std::string& yaml_path);

/// Same, from YAML text (for tests and embedded configs); `source` names it in errors.
BackendConfig ParseBackendConfig(const std::string& yaml_text, const std::string& source);

}  // namespace craneguard
