#include "craneguard/distance/backend_config.h"

#include <cerrno>
#include <limits>
#include <cmath>
#include <filesystem>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "common/input_file.h"
#include "craneguard/common/error.h"

namespace craneguard {
namespace {

// strtod over the whole text; false for empty, trailing junk or non-finite values.
bool ParseFinite(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return end != text.c_str() && *end == '\0' && std::isfinite(*value);
}

BackendConfig FromNode(const YAML::Node& root, const std::string& source) {
  YAML::Node node = root;
  std::string where = source;
  if (root.IsMap() && root["distance"]) {
    node = root["distance"];
    where = source + ": distance";
  }
  if (!node.IsMap()) throw LoadError(where, "expected a map such as {backend: eobb, margin: 0.3}");
  BackendConfig config;
  config.source = where;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) throw LoadError(where, "keys must be plain names");
    const std::string key = kv.first.as<std::string>();
    if (!kv.second.IsScalar()) throw LoadError(where + "." + key, "expected a single value");
    const std::string value = kv.second.as<std::string>();
    if (key == "backend") {
      config.backend = value;
    } else if (key == "margin") {
      if (!ParseFinite(value, &config.margin))
        throw LoadError(where + ".margin", "'" + value + "' is not a finite number of meters");
    } else {
      config.options[key] = value;
    }
  }
  if (!(config.margin > 0.0 && config.margin <= 10.0))
    throw LoadError(where + ".margin", "must be in (0, 10] m, got " + std::to_string(config.margin));
  if (config.backend.empty()) throw LoadError(where + ".backend", "must name a backend");
  return config;
}

}  // namespace

double BackendConfig::GetDouble(const std::string& key, double fallback) const {
  const auto it = options.find(key);
  if (it == options.end()) return fallback;
  double v;
  if (!ParseFinite(it->second, &v)) throw LoadError(source + "." + key, "'" + it->second + "' is not a finite number");
  return v;
}

int BackendConfig::GetInt(const std::string& key, int fallback) const {
  const auto it = options.find(key);
  if (it == options.end()) return fallback;
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(it->second.c_str(), &end, 10);
  if (end == it->second.c_str() || *end != '\0') throw LoadError(source + "." + key, "'" + it->second + "' is not an integer");
  if (errno == ERANGE || v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    throw LoadError(source + "." + key, "'" + it->second + "' is out of the integer range");
  return static_cast<int>(v);
}

std::string BackendConfig::GetString(const std::string& key, const std::string& fallback) const {
  const auto it = options.find(key);
  return it == options.end() ? fallback : it->second;
}

void BackendConfig::CheckOnlyKeys(const std::vector<std::string>& known) const {
  for (const auto& [key, value] : options) {
    bool ok = false;
    for (const auto& k : known) ok = ok || k == key;
    if (!ok) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw LoadError(source + "." + key, "unknown option for backend '" + backend + "' (it takes: backend, margin" +
                                              (list.empty() ? "" : ", " + list) + ")");
    }
  }
}

BackendConfig LoadBackendConfig(const std::string& yaml_path) {
  const std::string text = internal::ReadInputFile(yaml_path, internal::kMaxYamlBytes, "a YAML configuration file");
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw LoadError(yaml_path + ":" + std::to_string(e.mark.line + 1), "malformed YAML: " + e.msg);
  }
  return FromNode(root, yaml_path);
}

BackendConfig ParseBackendConfig(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw LoadError(source + ":" + std::to_string(e.mark.line + 1), "malformed YAML: " + e.msg);
  }
  return FromNode(root, source);
}

}  // namespace craneguard
