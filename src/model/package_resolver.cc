#include "craneguard/model/package_resolver.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "common/input_file.h"
#include "craneguard/common/error.h"

namespace fs = std::filesystem;

namespace craneguard {
namespace {

constexpr int kScanDepth = 4;

std::string PackageNameIn(const fs::path& package_xml) {
  // A package.xml is a few kilobytes; a FIFO or device of that name would block the search.
  const std::string text = internal::ReadInputFile(package_xml.string(), std::uintmax_t{1} << 20, "a ROS package manifest (package.xml)");
  static const std::regex kName("<name>\\s*([^<\\s]+)\\s*</name>");
  std::smatch m;
  return std::regex_search(text, m, kName) ? m[1].str() : std::string();
}

}  // namespace

PackageResolver::PackageResolver(std::vector<std::string> search_paths, bool use_ros_package_path)
    : search_paths_(std::move(search_paths)) {
  if (!use_ros_package_path) return;
  if (const char* env = std::getenv("ROS_PACKAGE_PATH")) {
    std::stringstream ss(env);
    for (std::string p; std::getline(ss, p, ':');)
      if (!p.empty()) search_paths_.push_back(p);
  }
}

void PackageResolver::Scan(const std::string& dir, int depth) {
  std::error_code ec;
  const fs::path root(dir);
  if (!fs::is_directory(root, ec)) return;
  const std::string canonical = fs::weakly_canonical(root, ec).string();
  if (std::find(scanned_.begin(), scanned_.end(), canonical) != scanned_.end()) return;
  scanned_.push_back(canonical);
  const fs::path xml = root / "package.xml";
  if (fs::exists(xml, ec)) {
    const std::string name = PackageNameIn(xml);
    if (!name.empty() && !found_.count(name)) found_[name] = root.string();
  }
  if (depth <= 0) return;
  for (fs::directory_iterator it(root, fs::directory_options::skip_permission_denied, ec), end; it != end;
       it.increment(ec)) {
    if (ec) break;
    if (it->is_directory(ec) && it->path().filename().string()[0] != '.') Scan(it->path().string(), depth - 1);
  }
}

std::string PackageResolver::FindPackage(const std::string& name, const std::string& referencing_file) {
  if (auto it = found_.find(name); it != found_.end()) return it->second;
  for (const auto& p : search_paths_) {
    Scan(p, kScanDepth);
    if (auto it = found_.find(name); it != found_.end()) return it->second;
  }
  // Folders above the description: only their own package.xml, no deep scan.
  std::error_code ec;
  for (fs::path dir = fs::absolute(referencing_file, ec).parent_path(); !dir.empty(); dir = dir.parent_path()) {
    const fs::path xml = dir / "package.xml";
    if (fs::exists(xml, ec) && PackageNameIn(xml) == name) return found_[name] = dir.string();
    if (dir == dir.parent_path()) break;
  }
  return {};
}

std::string PackageResolver::DescribeSearch(const std::string& referencing_file) const {
  std::string out = "searched";
  for (const auto& p : search_paths_) out += " " + p;
  if (search_paths_.empty()) out += " no --package-path or ROS_PACKAGE_PATH folders;";
  out += " and the folders above " + referencing_file;
  return out;
}

std::string PackageResolver::Resolve(const std::string& uri, const std::string& referencing_file) {
  static const std::string kPackage = "package://";
  static const std::string kFile = "file://";
  if (uri.rfind(kPackage, 0) == 0) {
    const std::string rest = uri.substr(kPackage.size());
    const auto slash = rest.find('/');
    const std::string name = rest.substr(0, slash);
    const std::string inner = slash == std::string::npos ? "" : rest.substr(slash + 1);
    const std::string root = FindPackage(name, referencing_file);
    if (root.empty())
      throw LoadError(referencing_file, "cannot resolve '" + uri + "': no package named '" + name + "' (" +
                                            DescribeSearch(referencing_file) +
                                            "); add its parent folder with --package-path or ROS_PACKAGE_PATH");
    return (fs::path(root) / inner).string();
  }
  if (uri.rfind(kFile, 0) == 0) return uri.substr(kFile.size());
  const fs::path p(uri);
  if (p.is_absolute()) return p.string();
  return (fs::path(referencing_file).parent_path() / p).string();
}

}  // namespace craneguard
