#pragma once
// The cloud parsers on bytes already in memory (the readers add the file checks): what the
// fuzz targets drive. `path` only names the data in errors.

#include <string>
#include <vector>

#include "craneguard/geometry/point_cloud.h"

namespace craneguard::internal {

PointCloud ParsePly(const std::vector<char>& data, const std::string& path, CloudReadReport* report);
PointCloud ParsePcd(const std::vector<char>& data, const std::string& path, CloudReadReport* report);

}  // namespace craneguard::internal
