#pragma once
/// @file
/// Finds distance backends by name. Each plugin is a shared module
/// `libcraneguard_backend_<name>.so` exporting
///   extern "C" int craneguard_plugin_abi_version();          // must equal kPluginAbiVersion
///   extern "C" void craneguard_register_backends(craneguard::BackendRegistry*);
/// Modules are loaded from, in order: the folders of CRANEGUARD_PLUGIN_PATH (colon separated),
/// then `craneguard/plugins` beside the libcraneguard that is loaded (found from the library's own
/// location, so the build tree, an install prefix and a moved prefix each use their own).

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "craneguard/distance/distance_backend.h"

namespace craneguard {

inline constexpr int kPluginAbiVersion = 1;

/// Defines the ABI-version entry point; a plugin writes it once, then defines
/// craneguard_register_backends.
#define CRANEGUARD_PLUGIN_ABI() \
  extern "C" int craneguard_plugin_abi_version() { return ::craneguard::kPluginAbiVersion; }

class BackendRegistry {
 public:
  using Factory = std::function<std::unique_ptr<DistanceBackend>()>;

  /// The process-wide registry that CreateBackend uses.
  static BackendRegistry& Global();

  /// Registers (or replaces) a backend. Tests and static builds call this directly.
  void Register(const std::string& name, const std::string& description, Factory factory);

  /// Loads every plugin module in the default search path once; later calls do nothing.
  void LoadDefaultPlugins();
  /// Loads the plugin modules in `dir`; returns how many loaded. Bad modules are skipped and
  /// reported in load_errors().
  int LoadPluginsFrom(const std::string& dir);

  std::vector<std::string> names() const;
  std::string description(const std::string& name) const;
  /// Module files that failed to load, with why.
  std::vector<std::string> load_errors() const;

  /// A new, unconfigured backend.
  /// @throws LoadError naming `where` (a config key) and listing the names found when unknown.
  std::unique_ptr<DistanceBackend> Create(const std::string& name, const std::string& where = "backend") const;

  /// CRANEGUARD_PLUGIN_PATH folders, then craneguard/plugins beside the loaded library.
  static std::vector<std::string> DefaultSearchPath();

 private:
  struct Entry {
    std::string description;
    Factory factory;
  };
  mutable std::mutex mutex_;
  std::map<std::string, Entry> entries_;
  std::vector<std::string> loaded_files_;
  std::vector<std::string> load_errors_;
  bool defaults_loaded_ = false;
  std::mutex default_load_mutex_;  // serialises LoadDefaultPlugins (never taken with mutex_ held)
};

/// Creates the backend `config.backend` (loading the default plugins first) and configures it.
/// @throws LoadError for an unknown name (listing those found) or invalid options.
std::unique_ptr<DistanceBackend> CreateBackend(const BackendConfig& config);

}  // namespace craneguard
