#include "craneguard/io/scan_formats.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <vector>

#include <Eigen/Geometry>

#include "common/input_file.h"
#include "craneguard/common/error.h"
#include "craneguard/io/cloud_io.h"
#include "io/local_origin.h"

namespace craneguard {
namespace {

std::vector<std::string> Words(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> w;
  for (std::string s; in >> s;) w.push_back(s);
  return w;
}

// A whole word as a double ("nan" and "inf" included: those points are dropped and counted).
bool ParseDouble(const std::string& word, double* v) {
  errno = 0;
  char* end = nullptr;
  *v = std::strtod(word.c_str(), &end);
  return end == word.c_str() + word.size() && !word.empty() && errno != ERANGE;
}

// Through the input gate every reader uses: a regular file (a FIFO or /dev/zero would never end),
// within the size a cloud file may have, recorded as an input so no output of this command may
// replace it; the lines are read from the descriptor it checked.
internal::InputFile OpenText(const std::string& path, const char* kind) { return internal::InputFile::Open(path, kMaxCloudFileBytes, kind); }

void CheckUnit(const std::string& path, double unit_m) {
  if (!(unit_m > 0 && unit_m <= kMaxCloudUnit_m))
    throw LoadError(path, "the unit must be > 0 m and at most " + std::to_string(kMaxCloudUnit_m) + " m, got " + std::to_string(unit_m));
}

// Reads `n` numbers from the start of `w`; false when there are fewer or one is not a number.
bool Numbers(const std::vector<std::string>& w, std::size_t n, double* out) {
  if (w.size() < n) return false;
  for (std::size_t i = 0; i < n; ++i)
    if (!ParseDouble(w[i], &out[i])) return false;
  return true;
}

// Collects points mapped to W in double; drops and counts those that are not measured coordinates.
struct Collector {
  std::vector<double> xyz_W;
  std::size_t seen = 0, dropped = 0;
  void Add(const Eigen::Vector3d& p_W) {
    ++seen;
    if (!internal::IsMeasuredPoint(p_W.x(), p_W.y(), p_W.z())) { ++dropped; return; }
    xyz_W.insert(xyz_W.end(), {p_W.x(), p_W.y(), p_W.z()});
  }
  PointCloud Finish(const std::string& path, CloudReadReport* report, std::string format) {
    PointCloud cloud = internal::CloudFromPointsInW(xyz_W);
    internal::CheckLocalExtent(path, cloud);
    if (report) {
      report->points_in_file = seen;
      report->dropped_non_finite = dropped;
      report->format = std::move(format);
    }
    return cloud;
  }
};

// 3DTK's (x right, y up, z forward, left-handed) to W (x forward, y left, z up, right-handed).
const Eigen::Matrix3d kW_From3dtk = (Eigen::Matrix3d() << 0, 0, 1, -1, 0, 0, 0, 1, 0).finished();

Eigen::Affine3d Read3dtkPose(const std::string& pose_path) {
  const internal::InputFile file = OpenText(pose_path, "a 3DTK pose file (.pose)");
  internal::InputStream in(file);
  double v[6];
  int got = 0, line_no = 0;
  for (std::string line; got < 6 && std::getline(in, line);) {
    ++line_no;
    const auto w = Words(line);
    if (w.empty()) continue;
    if (w.size() < 3 || !Numbers(w, 3, v + got))
      throw LoadError(pose_path + ":" + std::to_string(line_no),
                      std::string("expected three numbers (") + (got == 0 ? "position x y z" : "Euler angles θx θy θz, degrees") +
                          "), got '" + line + "'");
    got += 3;
  }
  if (got < 6) throw LoadError(pose_path, "a 3DTK pose needs two lines: position x y z, then Euler angles in degrees");
  for (double x : v)
    if (!std::isfinite(x)) throw LoadError(pose_path, "the pose has a non-finite number");
  const double deg = M_PI / 180;
  Eigen::Affine3d X = Eigen::Affine3d::Identity();
  X.linear() = (Eigen::AngleAxisd(v[3] * deg, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(v[4] * deg, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(v[5] * deg, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  X.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return X;
}

}  // namespace

PointCloud Read3dtkScan(const std::string& path, double unit_m, CloudReadReport* report) {
  CheckUnit(path, unit_m);
  const internal::InputFile file = OpenText(path, "a 3DTK scan (.3d)");
  internal::InputStream in(file);
  const std::string pose_path = std::filesystem::path(path).replace_extension(".pose").string();
  const bool has_pose = internal::PathExists(pose_path);
  const Eigen::Affine3d X_global_scan = has_pose ? Read3dtkPose(pose_path) : Eigen::Affine3d::Identity();
  // p_W = unit · M · (R p + t), composed once.
  const Eigen::Affine3d X_W_scan = Eigen::Scaling(unit_m) * Eigen::Affine3d(kW_From3dtk) * X_global_scan;
  Collector points;
  int line_no = 0;
  bool first = true;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    const auto w = Words(line);
    if (w.empty() || w[0][0] == '#') continue;
    double p[3];
    if (!Numbers(w, 3, p)) {
      if (first) { first = false; continue; }  // a header line (older sets give the resolution)
      throw LoadError(path + ":" + std::to_string(line_no), "expected a point 'x y z', got '" + line + "'");
    }
    first = false;
    points.Add(X_W_scan * Eigen::Vector3d(p[0], p[1], p[2]));
  }
  return points.Finish(path, report, std::string("3dtk scan") + (has_pose ? " with pose " + std::filesystem::path(pose_path).filename().string()
                                                                       : " (no .pose beside it: identity)"));
}

PointCloud ReadOctoMapScanGraph(const std::string& path, double unit_m, CloudReadReport* report) {
  CheckUnit(path, unit_m);
  const internal::InputFile file = OpenText(path, "an OctoMap scan graph (.dat)");
  internal::InputStream in(file);
  Collector points;
  int line_no = 0, nodes = 0;
  bool have_node = false;
  Eigen::Affine3d X_W_sensor = Eigen::Affine3d::Identity();
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    const auto w = Words(line);
    if (w.empty() || w[0][0] == '#') continue;
    const std::string where = path + ":" + std::to_string(line_no);
    if (w[0] == "NODE") {
      double v[6];
      if (w.size() != 7 || !Numbers({w.begin() + 1, w.end()}, 6, v))
        throw LoadError(where, "expected 'NODE x y z roll pitch yaw', got '" + line + "'");
      for (double x : v)
        if (!std::isfinite(x)) throw LoadError(where, "the node pose has a non-finite number");
      X_W_sensor.linear() = (Eigen::AngleAxisd(v[5], Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(v[4], Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(v[3], Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
      X_W_sensor.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
      have_node = true;
      ++nodes;
      continue;
    }
    double p[3];
    if (!Numbers(w, 3, p)) throw LoadError(where, "expected a point 'x y z' or a 'NODE' line, got '" + line + "'");
    if (!have_node) throw LoadError(where, "a point before the first NODE line (the scan graph gives each scan's pose first)");
    points.Add(unit_m * (X_W_sensor * Eigen::Vector3d(p[0], p[1], p[2])));
  }
  return points.Finish(path, report, "octomap scan graph, " + std::to_string(nodes) + " scans");
}

}  // namespace craneguard
