#pragma once
/// @file
/// Resolves mesh URIs in robot descriptions: relative paths, file://, and package://NAME/...

#include <map>
#include <string>
#include <vector>

namespace craneguard {

/// Finds ROS-style packages: a folder whose package.xml has <name>NAME</name>. Looks in, in
/// order, the explicit search paths, the folders of the ROS_PACKAGE_PATH environment variable
/// (colon separated), and the folders above the description file (a package usually contains
/// its own URDF). Each search path is scanned a few levels deep, as ROS does.
class PackageResolver {
 public:
  explicit PackageResolver(std::vector<std::string> search_paths = {}, bool use_ros_package_path = true);

  /// The resolved file path of `uri` as written in `referencing_file` (a URDF).
  /// @throws LoadError naming `referencing_file` and the URI when a package cannot be found.
  std::string Resolve(const std::string& uri, const std::string& referencing_file);

  /// The root folder of package `name`, or "" when none is found.
  std::string FindPackage(const std::string& name, const std::string& referencing_file);

  /// Where Resolve looked, for error messages.
  std::string DescribeSearch(const std::string& referencing_file) const;

 private:
  void Scan(const std::string& dir, int depth);
  std::vector<std::string> search_paths_;
  std::map<std::string, std::string> found_;  // package name -> folder
  std::vector<std::string> scanned_;
};

}  // namespace craneguard
