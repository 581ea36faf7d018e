#include "common/yaml_reader.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>

#include "common/input_file.h"
#include "craneguard/common/error.h"

namespace craneguard::internal {

YamlReader YamlReader::LoadFile(const std::string& path) { return Load(InputFile::Open(path, kMaxYamlBytes, "a YAML file")); }

namespace {

// A key given twice in one map: yaml-cpp keeps both and a lookup finds the first, so the second
// (a value added below an old one, say) was ignored in silence. Walked without recursion, and each
// map or list once however many aliases name it (an anchor named 10 times on each of 10 levels
// would otherwise be walked 10¹⁰ times).
void RefuseRepeatedKeys(const YAML::Node& root, const std::string& path) {
  std::vector<YAML::Node> stack{root};
  std::set<int> walked;  // containers by where their text starts: an alias shares its anchor's
  while (!stack.empty()) {
    const YAML::Node n = stack.back();
    stack.pop_back();
    if (!n.IsMap() && !n.IsSequence()) continue;
    if (!walked.insert(n.Mark().pos).second) continue;
    if (n.IsSequence()) {
      for (const YAML::Node& child : n) stack.push_back(child);
      continue;
    }
    std::set<std::string> keys;
    for (const auto& kv : n) {
      if (kv.first.IsScalar() && !keys.insert(kv.first.Scalar()).second)
        throw LoadError(path + ":" + std::to_string(kv.first.Mark().line + 1),
                        "key '" + kv.first.Scalar() + "' given twice in one map (only the first would be read)");
      stack.push_back(kv.second);
    }
  }
}

}  // namespace

YamlReader YamlReader::Load(const InputFile& file) {
  const std::string& path = file.path();
  const std::string text = file.ReadAll();
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw LoadError(path + ":" + std::to_string(e.mark.line + 1), "malformed YAML: " + e.msg);
  }
  RefuseRepeatedKeys(root, path);
  return YamlReader(root, path, "");
}

std::string YamlReader::Where(const std::string& key) const {
  std::string k = key_;
  if (!key.empty()) k = k.empty() ? key : k + "." + key;
  return k.empty() ? file_ : file_ + ": " + k;
}

YamlReader YamlReader::Child(const std::string& key) const {
  if (!Has(key)) throw LoadError(Where(key), "missing (required)");
  return YamlReader(node_[key], file_, key_.empty() ? key : key_ + "." + key);
}

YamlReader YamlReader::Optional(const std::string& key) const {
  if (!Has(key)) return YamlReader(YAML::Node(YAML::NodeType::Undefined), file_, key_.empty() ? key : key_ + "." + key);
  return Child(key);
}

YamlReader YamlReader::operator[](std::size_t i) const {
  return YamlReader(node_[i], file_, key_ + "[" + std::to_string(i) + "]");
}

std::vector<std::string> YamlReader::Keys() const {
  std::vector<std::string> keys;
  if (node_.IsMap())
    for (const auto& kv : node_) {
      if (!kv.first.IsScalar()) throw LoadError(Where(), "keys must be plain names");
      keys.push_back(kv.first.as<std::string>());
    }
  return keys;
}

double YamlReader::Scalar(const YAML::Node& n, const std::string& key) const {
  if (!n.IsScalar()) throw LoadError(Where(key), "expected a number");
  const std::string text = n.as<std::string>();
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || !std::isfinite(v))
    throw LoadError(Where(key), "'" + text + "' is not a finite number");
  return v;
}

double YamlReader::Double(const std::string& key, double fallback) const {
  return Has(key) ? Scalar(node_[key], key) : fallback;
}

double YamlReader::Double(const std::string& key) const {
  if (!Has(key)) throw LoadError(Where(key), "missing (required)");
  return Scalar(node_[key], key);
}

int YamlReader::Int(const std::string& key, int fallback) const {
  return Int(key, fallback, std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
}

namespace {
std::string Number(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}
}  // namespace

double YamlReader::Double(const std::string& key, double fallback, double lo, double hi, const char* unit) const {
  const double v = Double(key, fallback);
  if (!(v >= lo && v <= hi)) {
    const std::string u = *unit ? std::string(" ") + unit : std::string();
    throw LoadError(Where(key), Number(v) + u + " is outside the valid range [" + Number(lo) + ", " + Number(hi) + "]" + u);
  }
  return v;
}

int YamlReader::Int(const std::string& key, int fallback, int lo, int hi) const {
  if (!Has(key)) return fallback;
  const double v = Scalar(node_[key], key);
  if (v != std::floor(v)) throw LoadError(Where(key), "expected a whole number");
  if (!(v >= lo && v <= hi))
    throw LoadError(Where(key), Number(v) + " is outside the valid range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<int>(v);
}

bool YamlReader::Bool(const std::string& key, bool fallback) const {
  if (!Has(key)) return fallback;
  try {
    return node_[key].as<bool>();
  } catch (const YAML::Exception&) {
    throw LoadError(Where(key), "expected true or false");
  }
}

std::string YamlReader::String(const std::string& key, const std::string& fallback) const {
  if (!Has(key)) return fallback;
  if (!node_[key].IsScalar()) throw LoadError(Where(key), "expected a string");
  return node_[key].as<std::string>();
}

std::string YamlReader::String(const std::string& key) const {
  if (!Has(key)) throw LoadError(Where(key), "missing (required)");
  return String(key, "");
}

std::vector<double> YamlReader::Doubles(const std::string& key) const {
  if (!Has(key)) throw LoadError(Where(key), "missing (required)");
  const YAML::Node n = node_[key];
  if (!n.IsSequence()) throw LoadError(Where(key), "expected a list of numbers");
  std::vector<double> out;
  for (std::size_t i = 0; i < n.size(); ++i) out.push_back(Scalar(n[i], key));
  return out;
}

Eigen::Vector3d YamlReader::Vector3(const std::string& key) const {
  const std::vector<double> v = Doubles(key);
  if (v.size() != 3) throw LoadError(Where(key), "expected 3 numbers, got " + std::to_string(v.size()));
  return {v[0], v[1], v[2]};
}

Eigen::Vector3d YamlReader::Vector3(const std::string& key, const Eigen::Vector3d& fallback) const {
  return Has(key) ? Vector3(key) : fallback;
}

Eigen::Isometry3d YamlReader::Pose(const std::string& key) const {
  if (!Has(key)) return Eigen::Isometry3d::Identity();
  const YamlReader p = Child(key);
  p.CheckKeys({"xyz", "rpy"});
  return PoseFromXyzRpy(p.Vector3("xyz", Eigen::Vector3d::Zero()), p.Vector3("rpy", Eigen::Vector3d::Zero()));
}

void YamlReader::CheckKeys(const std::vector<std::string>& known) const {
  for (const auto& k : Keys()) {
    bool ok = false;
    for (const auto& n : known) ok = ok || n == k;
    if (!ok) {
      std::string list;
      for (const auto& n : known) list += (list.empty() ? "" : ", ") + n;
      throw LoadError(Where(k), "unknown key (expected one of: " + list + ")");
    }
  }
}

std::string YamlReader::ResolvePath(const std::string& path) const {
  const std::filesystem::path p(path);
  if (p.is_absolute()) return path;
  return (std::filesystem::path(file_).parent_path() / p).string();
}

Eigen::Isometry3d PoseFromXyzRpy(const Eigen::Vector3d& xyz, const Eigen::Vector3d& rpy) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  X.translation() = xyz;
  return X;
}

}  // namespace craneguard::internal
