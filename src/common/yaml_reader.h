#pragma once
// Reading typed values out of YAML with errors that name the file and the key path
// ("scene.yaml: scanner.pose.xyz: expected 3 numbers").

#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

#include "common/input_file.h"

namespace craneguard::internal {

/// A YAML node plus where it is ("file.yaml: scanner.pose").
class YamlReader {
 public:
  /// Loads `path`; throws LoadError naming the file (and line) when missing or malformed.
  static YamlReader LoadFile(const std::string& path);
  /// Loads the file the input gate opened (its path names it in errors).
  static YamlReader Load(const InputFile& file);

  YamlReader(YAML::Node node, std::string file, std::string key) : node_(std::move(node)), file_(std::move(file)), key_(std::move(key)) {}

  bool Has(const std::string& key) const { return node_.IsMap() && node_[key]; }
  /// The child `key`; throws naming it when absent.
  YamlReader Child(const std::string& key) const;
  /// The child `key` when present, else an undefined reader (Has() false on it).
  YamlReader Optional(const std::string& key) const;
  bool defined() const { return node_.IsDefined() && !node_.IsNull(); }
  bool IsSequence() const { return node_.IsSequence(); }
  std::size_t size() const { return node_.size(); }
  YamlReader operator[](std::size_t i) const;
  std::vector<std::string> Keys() const;

  double Double(const std::string& key, double fallback) const;
  double Double(const std::string& key) const;
  int Int(const std::string& key, int fallback) const;
  /// The value of `key` (or `fallback` when absent), which must lie in [lo, hi]; the error names
  /// the key, the value and the range, with `unit` ("m", "s") after it.
  double Double(const std::string& key, double fallback, double lo, double hi, const char* unit = "") const;
  int Int(const std::string& key, int fallback, int lo, int hi) const;
  bool Bool(const std::string& key, bool fallback) const;
  std::string String(const std::string& key, const std::string& fallback) const;
  std::string String(const std::string& key) const;
  Eigen::Vector3d Vector3(const std::string& key) const;
  Eigen::Vector3d Vector3(const std::string& key, const Eigen::Vector3d& fallback) const;
  std::vector<double> Doubles(const std::string& key) const;
  /// {xyz: [x, y, z], rpy: [roll, pitch, yaw]} (both optional, meters and radians).
  Eigen::Isometry3d Pose(const std::string& key) const;
  /// Throws naming the first key not in `known`.
  void CheckKeys(const std::vector<std::string>& known) const;

  /// "file.yaml: a.b.key" for error messages.
  std::string Where(const std::string& key = "") const;
  /// Resolves a path written in the file relative to the file's folder.
  std::string ResolvePath(const std::string& path) const;
  const YAML::Node& node() const { return node_; }
  const std::string& file() const { return file_; }

 private:
  double Scalar(const YAML::Node& n, const std::string& key) const;
  YAML::Node node_;
  std::string file_;
  std::string key_;
};

/// X from roll-pitch-yaw (URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)) and a translation.
Eigen::Isometry3d PoseFromXyzRpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy);

}  // namespace craneguard::internal
