#include "craneguard/distance/backend_registry.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "common/input_file.h"
#include "craneguard/common/error.h"

namespace fs = std::filesystem;

namespace craneguard {

BackendRegistry& BackendRegistry::Global() {
  static BackendRegistry registry;
  return registry;
}

void BackendRegistry::Register(const std::string& name, const std::string& description, Factory factory) {
  std::lock_guard<std::mutex> lock(mutex_);
  entries_[name] = Entry{description, std::move(factory)};
}

namespace {

// The folder of the libcraneguard this code was loaded from (dladdr on one of its own functions),
// wherever it was installed or moved; empty when it cannot be told.
fs::path LibraryFolder() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&LibraryFolder), &info) == 0 || info.dli_fname == nullptr || *info.dli_fname == '\0')
    return {};
  std::error_code ec;
  const fs::path library = fs::canonical(info.dli_fname, ec);
  return ec ? fs::path(info.dli_fname).parent_path() : library.parent_path();
}

}  // namespace

std::vector<std::string> BackendRegistry::DefaultSearchPath() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("CRANEGUARD_PLUGIN_PATH")) {
    std::stringstream ss(env);
    for (std::string d; std::getline(ss, d, ':');)
      if (!d.empty()) dirs.push_back(d);
  }
  // Beside the library: <its folder>/craneguard/plugins, in the build tree as in any install
  // prefix (never a folder compiled in, so a moved or packaged install finds its own plugins).
  if (const fs::path lib = LibraryFolder(); !lib.empty()) dirs.push_back((lib / "craneguard" / "plugins").string());
  return dirs;
}

namespace {
constexpr std::uintmax_t kMaxPluginBytes = std::uintmax_t{1} << 30;  // 1 GiB of shared module
}  // namespace

int BackendRegistry::LoadPluginsFrom(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return 0;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string f = entry.path().filename().string();
    if (f.rfind("libcraneguard_backend_", 0) == 0 && entry.path().extension() == ".so") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  int loaded = 0;
  for (const auto& path : files) {
    const std::string canonical = fs::weakly_canonical(path, ec).string();
    const std::string stem = path.filename().string();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      // One module per file name: the first folder on the search path wins.
      bool seen = false;
      for (const auto& f : loaded_files_) seen = seen || fs::path(f).filename() == stem;
      if (seen) continue;
    }
    // Plugins stay loaded for the life of the process: backends they created may outlive any
    // owner that could unload them.
    std::string error;
    void (*reg)(BackendRegistry*) = nullptr;
    // Through the input gate first: dlopen of a FIFO named like a plugin blocks every command,
    // and of /dev/zero reads without end. dlopen then opens it by name again; a plugin is code,
    // and whoever can put a file in its place can run code anyway.
    try {
      internal::InputFile::Open(canonical, kMaxPluginBytes, "a backend plugin (.so)");
    } catch (const LoadError& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      load_errors_.push_back(e.what());
      continue;
    }
    if (void* handle = dlopen(canonical.c_str(), RTLD_NOW | RTLD_LOCAL); !handle) {
      error = dlerror();
    } else {
      auto version = reinterpret_cast<int (*)()>(dlsym(handle, "craneguard_plugin_abi_version"));
      reg = reinterpret_cast<void (*)(BackendRegistry*)>(dlsym(handle, "craneguard_register_backends"));
      if (!version || !reg) error = "not a craneguard plugin (entry points missing)";
      else if (version() != kPluginAbiVersion)
        error = "plugin ABI " + std::to_string(version()) + ", expected " + std::to_string(kPluginAbiVersion);
    }
    if (!error.empty()) {
      std::lock_guard<std::mutex> lock(mutex_);
      load_errors_.push_back(canonical + ": " + error);
      continue;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      loaded_files_.push_back(canonical);
    }
    reg(this);  // calls Register, which takes the lock itself
    ++loaded;
  }
  return loaded;
}

void BackendRegistry::LoadDefaultPlugins() {
  // Held for the whole load: a second caller (another sweep thread) must wait until every default
  // plugin is registered. It used to return as soon as the first caller had started, and then
  // found a partial registry ("unknown distance backend 'eobb'; found: brute").
  std::lock_guard<std::mutex> load_lock(default_load_mutex_);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (defaults_loaded_) return;
  }
  for (const auto& dir : DefaultSearchPath()) LoadPluginsFrom(dir);
  std::lock_guard<std::mutex> lock(mutex_);
  defaults_loaded_ = true;
}

std::vector<std::string> BackendRegistry::names() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> out;
  for (const auto& [name, e] : entries_) out.push_back(name);
  return out;
}

std::string BackendRegistry::description(const std::string& name) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = entries_.find(name);
  return it == entries_.end() ? std::string() : it->second.description;
}

std::vector<std::string> BackendRegistry::load_errors() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return load_errors_;
}

std::unique_ptr<DistanceBackend> BackendRegistry::Create(const std::string& name, const std::string& where) const {
  Factory factory;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = entries_.find(name);
    if (it != entries_.end()) factory = it->second.factory;
  }
  if (!factory) {
    std::string found;
    for (const auto& n : names()) found += (found.empty() ? "" : ", ") + n;
    std::string searched;
    for (const auto& d : DefaultSearchPath()) searched += (searched.empty() ? "" : ":") + d;
    // A plugin that would not load may be the one asked for: say why each did not.
    std::string failed;
    for (const auto& e : load_errors()) failed += "; not loaded: " + e;
    throw LoadError(where, "unknown distance backend '" + name + "'; found: " + (found.empty() ? "none" : found) +
                               " (plugin path " + searched + ")" + failed);
  }
  return factory();
}

std::unique_ptr<DistanceBackend> CreateBackend(const BackendConfig& config) {
  BackendRegistry& registry = BackendRegistry::Global();
  registry.LoadDefaultPlugins();
  std::unique_ptr<DistanceBackend> backend = registry.Create(config.backend, config.source + ".backend");
  backend->Configure(config);
  return backend;
}

}  // namespace craneguard
