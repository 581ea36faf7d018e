#include "data_paths.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace craneguard::tools {
namespace {

namespace fs = std::filesystem;

// The running executable (Linux: /proc/self/exe); empty when it cannot be found.
fs::path Executable() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe;
}

bool IsUnder(const fs::path& p, const fs::path& dir) {
  const fs::path a = p.lexically_normal(), b = dir.lexically_normal();
  auto it = a.begin();
  for (auto jt = b.begin(); jt != b.end(); ++jt, ++it) {
    if (jt->empty()) continue;  // a trailing separator
    if (it == a.end() || *it != *jt) return false;
  }
  return true;
}

bool HasData(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir / "models", ec);
}

}  // namespace

std::string DataDir() {
  if (const char* env = std::getenv("CRANEGUARD_DATA_DIR"); env != nullptr && *env != '\0') return env;
  const fs::path exe = Executable();
  const fs::path source = CRANEGUARD_SOURCE_DIR, build = CRANEGUARD_BUILD_DIR;
  if (!exe.empty() && IsUnder(exe, build) && HasData(source)) return source.string();
  // Installed: <prefix>/bin/craneguard and <prefix>/share/craneguard (relocatable), then the
  // prefix the build was configured with.
  if (!exe.empty()) {
    const fs::path relocated = exe.parent_path().parent_path() / "share" / "craneguard";
    if (HasData(relocated)) return relocated.string();
  }
  // The prefix it was configured with; never the source tree it was built from.
  return fs::path(CRANEGUARD_DATA_INSTALL_DIR).string();
}

std::string DefaultDataPath(const std::string& relative) { return (fs::path(DataDir()) / relative).string(); }

}  // namespace craneguard::tools
