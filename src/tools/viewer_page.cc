#include "viewer_page.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/input_file.h"
#include "craneguard/common/error.h"
#include "craneguard/environment/occupancy_map.h"
#include "craneguard/io/cloud_io.h"
#include "craneguard/io/mesh_io.h"

namespace fs = std::filesystem;

namespace craneguard::tools {

// The page's template and script (viewer/), compiled in by src/tools/CMakeLists.txt.
extern const char* const kViewerHtml;
extern const char* const kViewerJs;

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// The run folder's files and the page's scripts, through the input gate (a FIFO or /dev/zero in
// their place is refused, not read without end).
constexpr std::uintmax_t kMaxRunFileBytes = std::uintmax_t{1} << 30;
// A run's logs in W, where a float keeps 1 mm (16 km, as a scan's datagram), over at most 10⁶ s and
// the goals a scenario may have: beyond these a value is no run's.
constexpr double kMaxRunPosition_m = 16000.0;
constexpr double kMaxRunTime_s = 1e6;
constexpr double kMaxGoals = 1000;

std::string ReadWholeFile(const std::string& path, const std::string& hint) {
  if (!internal::PathExists(path)) throw LoadError(path, "cannot read the file" + hint);
  return internal::ReadInputFile(path, kMaxRunFileBytes, "a run folder's file or the viewer's script");
}

// Binary arrays travel as base64 of little-endian float32/uint32: a tenth of the size of JSON
// numbers, and the page decodes them straight into typed arrays.
std::string Base64(const void* data, std::size_t bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* p = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((bytes + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes; i += 3) {
    const uint32_t b0 = p[i], b1 = i + 1 < bytes ? p[i + 1] : 0, b2 = i + 2 < bytes ? p[i + 2] : 0;
    const uint32_t v = (b0 << 16) | (b1 << 8) | b2;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < bytes ? kAlphabet[v & 63] : '=';
  }
  return out;
}
template <typename T>
std::string Base64(const std::vector<T>& v) {
  static_assert(sizeof(T) == 4);
  return Base64(v.data(), v.size() * sizeof(T));
}

// A CSV table of numbers (the run folder's logs), with the columns found by header name.
class Csv {
 public:
  explicit Csv(const std::string& path) : path_(path), file_(Open(path)), in_(file_) {
    std::string header;
    if (!std::getline(in_, header)) throw LoadError(path, "empty file, expected a header line");
    line_ = 1;
    header_ = Split(header);
  }
  const std::string& path() const { return path_; }
  int line() const { return line_; }
  std::string where() const { return path_ + ":" + std::to_string(line_); }
  std::size_t Column(const std::string& name) const {
    const auto it = std::find(header_.begin(), header_.end(), name);
    if (it == header_.end()) throw LoadError(path_ + ":1", "no column '" + name + "'");
    return static_cast<std::size_t>(it - header_.begin());
  }
  std::size_t columns() const { return header_.size(); }
  /// The next row's fields (exactly as many as the header has), false at the end.
  bool Next(std::vector<std::string>* fields) {
    std::string line;
    while (std::getline(in_, line)) {
      ++line_;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      *fields = Split(line);
      if (fields->size() != header_.size())
        throw LoadError(where(), std::to_string(fields->size()) + " fields, the header has " + std::to_string(header_.size()));
      return true;
    }
    if (in_.bad()) throw LoadError(path_, "read error");
    return false;
  }
  double Number(const std::vector<std::string>& fields, std::size_t column) const {
    const std::string& s = fields[column];
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE)
      throw LoadError(where(), "column '" + header_[column] + "': '" + s + "' is not a number");
    return v;
  }
  /// A number that must be finite and within ±`limit` (a time, a position, a distance): NaN, inf
  /// or 1e300 there drew the crane's tool at infinity or left the page without a frame.
  double Finite(const std::vector<std::string>& fields, std::size_t column, double limit) const {
    const double v = Number(fields, column);
    if (!(std::abs(v) <= limit)) {
      std::ostringstream what;
      what << "column '" << header_[column] << "': " << fields[column] << " is not a finite number within ±" << limit;
      throw LoadError(where(), what.str());
    }
    return v;
  }

 private:
  static std::vector<std::string> Split(const std::string& line) {
    std::vector<std::string> out;
    std::string field;
    std::istringstream s(line);
    while (std::getline(s, field, ',')) out.push_back(field);
    if (!line.empty() && line.back() == ',') out.emplace_back();
    return out;
  }
  // Through the input gate: the rows are read from the descriptor it checked.
  static internal::InputFile Open(const std::string& path) {
    if (!internal::PathExists(path)) throw LoadError(path, "cannot read the file (is this a run folder written by `craneguard simulate -o`?)");
    return internal::InputFile::Open(path, kMaxRunFileBytes, "a run log (.csv)");
  }
  std::string path_;
  internal::InputFile file_;
  internal::InputStream in_;
  std::vector<std::string> header_;
  int line_ = 0;
};

nlohmann::json ReadRunInfo(const std::string& path) {
  const std::string text = ReadWholeFile(path, " (is this a run folder written by `craneguard simulate -o`?)");
  nlohmann::json info;
  try {
    info = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw LoadError(path, std::string("not valid JSON: ") + e.what());
  }
  if (!info.is_object() || info.value("format", "") != "craneguard-run") throw LoadError(path, "not a craneguard run description");
  if (info.value("version", 0) != 1) throw LoadError(path + ": version", "only version 1 is understood");
  for (const char* key : {"links", "pairs", "goals"})
    if (!info.contains(key) || !info[key].is_array()) throw LoadError(path + ": " + key, "missing or not a list");
  return info;
}

std::vector<float> Vec3Array(const nlohmann::json& list, const std::string& where) {
  std::vector<float> out;
  for (const auto& p : list) {
    if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number())
      throw LoadError(where, "expected a list of [x, y, z] points");
    for (int k = 0; k < 3; ++k) out.push_back(p[static_cast<std::size_t>(k)].get<float>());
  }
  return out;
}

// A file named inside run.json must stay inside the run folder.
std::string InsideRun(const std::string& dir, const nlohmann::json& name, const std::string& where) {
  if (!name.is_string()) throw LoadError(where, "expected a file name");
  const std::string s = name.get<std::string>();
  const fs::path p(s);
  if (s.empty() || p.is_absolute() || std::any_of(p.begin(), p.end(), [](const fs::path& c) { return c == ".."; }))
    throw LoadError(where, "'" + s + "' is not a file inside the run folder");
  return dir + "/" + s;
}

void ThinCloud(const PointCloud& cloud, std::size_t max_points, std::vector<float>* out) {
  const std::size_t n = cloud.size();
  const std::size_t stride = n > max_points ? (n + max_points - 1) / max_points : 1;
  for (std::size_t i = 0; i < n; i += stride)
    for (int k = 0; k < 3; ++k) out->push_back(cloud.points(k, static_cast<Eigen::Index>(i)));
}

void WriteAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw LoadError(tmp, "cannot write the file");
    f << text;
    f.flush();
    if (!f) throw LoadError(tmp, "writing failed (disk full?)");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw LoadError(path, "cannot replace the file: " + ec.message());
}

void ReplaceOnce(std::string* text, const std::string& marker, const std::string& with) {
  const std::size_t at = text->find(marker);
  CG_THROW_UNLESS(at != std::string::npos, "viewer template lacks ", marker);
  text->replace(at, marker.size(), with);
}

// Inline <script> text ends at the first "</script"; three.js has none (checked), JSON gets the
// legal escape "<\/".
std::string ScriptSafe(std::string s) {
  for (std::size_t at = 0; (at = s.find("</", at)) != std::string::npos; at += 3) s.replace(at, 2, "<\\/");
  return s;
}

}  // namespace

ViewerOptions ViewerOptionsFromEnvironment() {
  ViewerOptions options;
  if (const char* three = std::getenv("CRANEGUARD_THREE_DIR"); three != nullptr && *three != 0) options.three_dir = three;
  return options;
}

std::vector<std::size_t> FrameCycles(std::size_t cycles, std::size_t max_frames) {
  CG_THROW_UNLESS(max_frames >= 2, "max_frames must be at least 2, got ", max_frames);
  std::vector<std::size_t> out;
  if (cycles == 0) return out;
  const std::size_t stride = cycles > max_frames ? (cycles - 1 + max_frames - 2) / (max_frames - 1) : 1;
  for (std::size_t c = 0; c < cycles; c += stride) out.push_back(c);
  if (out.back() != cycles - 1) out.push_back(cycles - 1);
  return out;
}

void WriteViewerPage(const std::string& dir, const ViewerOptions& options) {
  const std::string info_path = dir + "/run.json";
  const nlohmann::json info = ReadRunInfo(info_path);
  nlohmann::json data;
  data["scenario"] = info.value("scenario", "");
  data["backend"] = info.value("backend", "");
  // Absent in older run folders: no d_safe line.
  const auto number_or_zero = [&](const char* key, double max) {
    const double v = info.contains(key) && info[key].is_number() ? info[key].get<double>() : 0.0;
    if (!(std::isfinite(v) && v >= 0 && v <= max))
      throw LoadError(info_path + ": " + key, "expected a number in [0, " + std::to_string(max) + "]");
    return v;
  };
  data["d_safe"] = number_or_zero("d_safe_m", 10.0);
  data["below_d_safe_s"] = number_or_zero("below_d_safe_s", 1e9);
  data["judge_exact_m"] = number_or_zero("judge_exact_within_m", 100.0);  // 0: not stated (every value a number)

  // Links with geometry, their meshes in the link frames.
  std::vector<std::string> link_names;
  std::vector<int> mesh_links;  // index into link_names of each shown link
  data["links"] = nlohmann::json::array();
  for (std::size_t l = 0; l < info["links"].size(); ++l) {
    const auto& link = info["links"][l];
    const std::string where = info_path + ": links[" + std::to_string(l) + "]";
    if (!link.is_object() || !link.contains("name") || !link["name"].is_string()) throw LoadError(where, "expected {name, mesh}");
    link_names.push_back(link["name"].get<std::string>());
    if (!link.contains("mesh") || link["mesh"].is_null()) continue;
    const TriangleMesh mesh = LoadMesh(InsideRun(dir, link["mesh"], where + ".mesh"));
    std::vector<float> positions;
    std::vector<uint32_t> indices;
    for (Eigen::Index v = 0; v < mesh.vertices.cols(); ++v)
      for (int k = 0; k < 3; ++k) positions.push_back(static_cast<float>(mesh.vertices(k, v)));
    for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t)
      for (int k = 0; k < 3; ++k) indices.push_back(static_cast<uint32_t>(mesh.triangles(k, t)));
    data["links"].push_back({{"name", link_names.back()}, {"positions", Base64(positions)}, {"indices", Base64(indices)}});
    mesh_links.push_back(static_cast<int>(l));
  }

  // Pairs, by name, for the closest-point segments.
  std::map<std::string, int> pair_index;
  data["pairs"] = nlohmann::json::array();
  for (std::size_t p = 0; p < info["pairs"].size(); ++p) {
    const auto& pair = info["pairs"][p];
    const std::string where = info_path + ": pairs[" + std::to_string(p) + "]";
    if (!pair.is_object() || !pair.contains("name") || !pair["name"].is_string() || !pair.contains("margin_m") ||
        !pair["margin_m"].is_number() || !(pair["margin_m"].get<double>() > 0))
      throw LoadError(where, "expected {name, margin_m > 0}");
    pair_index[pair["name"].get<std::string>()] = static_cast<int>(p);
    data["pairs"].push_back({{"name", pair["name"]}, {"margin", pair["margin_m"]}});
  }
  data["goals"] = Base64(Vec3Array(info["goals"], info_path + ": goals"));

  // The trajectory: time, TCP, clearances, one row per cycle.
  Csv traj(dir + "/trajectory.csv");
  const std::size_t c_t = traj.Column("t"), c_goal = traj.Column("goal"), c_x = traj.Column("tcp_x"), c_y = traj.Column("tcp_y"),
                    c_z = traj.Column("tcp_z"), c_judge = traj.Column("judge_clearance_m"), c_backend = traj.Column("backend_min_m");
  std::vector<double> t, judge, backend;
  std::vector<float> tcp_all, goal_of_cycle;
  for (std::vector<std::string> f; traj.Next(&f);) {
    t.push_back(traj.Finite(f, c_t, kMaxRunTime_s));
    if (t.size() > 1 && !(t.back() >= t[t.size() - 2])) throw LoadError(traj.where(), "time goes backwards");
    for (std::size_t c : {c_x, c_y, c_z}) tcp_all.push_back(static_cast<float>(traj.Finite(f, c, kMaxRunPosition_m)));
    const double goal = traj.Finite(f, c_goal, kMaxGoals);
    if (goal < 0 || goal != std::floor(goal)) throw LoadError(traj.where(), "column 'goal': " + f[c_goal] + " is not a goal's index");
    goal_of_cycle.push_back(static_cast<float>(goal));
    judge.push_back(traj.Number(f, c_judge));
    const double b = traj.Number(f, c_backend);
    backend.push_back(b < 0 ? std::numeric_limits<double>::infinity() : b);  // -1: no pair within its margin
  }
  const std::size_t cycles = t.size();
  const std::vector<std::size_t> frames = FrameCycles(cycles, options.max_frames);

  // Frames: poses of the shown links, time, TCP, the window's smallest clearances.
  std::vector<float> frame_t, frame_tcp, frame_goal, frame_judge, frame_backend, poses;
  {
    Csv csv(dir + "/link_poses.csv");
    if (csv.columns() != 1 + 7 * link_names.size())
      throw LoadError(csv.path() + ":1", std::to_string(csv.columns()) + " columns, expected 1 + 7 per link of run.json (" +
                                             std::to_string(1 + 7 * link_names.size()) + ")");
    std::vector<std::size_t> first_column;
    for (int l : mesh_links) first_column.push_back(csv.Column(link_names[static_cast<std::size_t>(l)] + ".x"));
    std::size_t row = 0, next = 0;
    for (std::vector<std::string> f; csv.Next(&f); ++row) {
      if (row >= cycles) throw LoadError(csv.where(), "more rows than trajectory.csv has cycles (" + std::to_string(cycles) + ")");
      if (next < frames.size() && frames[next] == row) {
        if (std::abs(csv.Number(f, 0) - t[row]) > 1e-6) throw LoadError(csv.where(), "time differs from trajectory.csv's");
        for (std::size_t c0 : first_column)
          for (std::size_t k = 0; k < 7; ++k) {
            const double v = csv.Number(f, c0 + k);
            if (!std::isfinite(v)) throw LoadError(csv.where(), "a pose is not finite");
            poses.push_back(static_cast<float>(v));
          }
        ++next;
      }
    }
    if (row != cycles) throw LoadError(csv.path(), std::to_string(row) + " rows, trajectory.csv has " + std::to_string(cycles));
  }
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::size_t c = frames[i], end = i + 1 < frames.size() ? frames[i + 1] : cycles;
    frame_t.push_back(static_cast<float>(t[c]));
    for (int k = 0; k < 3; ++k) frame_tcp.push_back(tcp_all[3 * c + static_cast<std::size_t>(k)]);
    frame_goal.push_back(goal_of_cycle[c]);
    double j = std::numeric_limits<double>::infinity(), b = j;
    for (std::size_t k = c; k < end; ++k) j = std::min(j, judge[k]), b = std::min(b, backend[k]);
    frame_judge.push_back(std::isnan(j) ? kNaN : static_cast<float>(j));  // +inf: nothing within the judge's range
    frame_backend.push_back(std::isfinite(b) ? static_cast<float>(b) : kNaN);
  }

  // Closest-point segments of the frames' cycles: per frame an offset into 8-float records
  // (pair, distance, p_WCa, p_WCb).
  std::vector<uint32_t> segment_offsets(frames.size() + 1, 0);
  std::vector<float> segments;
  {
    Csv csv(dir + "/closest_points.csv");
    const std::size_t c_time = csv.Column("t"), c_pair = csv.Column("pair"), c_d = csv.Column("distance_m"), c_ax = csv.Column("ca_x");
    std::size_t frame = 0;
    for (std::vector<std::string> f; csv.Next(&f);) {
      const double time = csv.Number(f, c_time);
      while (frame < frames.size() && t[frames[frame]] < time - 1e-6) segment_offsets[++frame] = static_cast<uint32_t>(segments.size() / 8);
      if (frame >= frames.size()) break;
      if (std::abs(t[frames[frame]] - time) > 1e-6) continue;  // a cycle between two frames
      const auto it = pair_index.find(f[c_pair]);
      if (it == pair_index.end()) throw LoadError(csv.where(), "pair '" + f[c_pair] + "' is not in run.json");
      segments.push_back(static_cast<float>(it->second));
      segments.push_back(static_cast<float>(csv.Finite(f, c_d, kMaxRunPosition_m)));
      for (std::size_t k = 0; k < 6; ++k) segments.push_back(static_cast<float>(csv.Finite(f, c_ax + k, kMaxRunPosition_m)));
    }
    while (frame < frames.size()) segment_offsets[++frame] = static_cast<uint32_t>(segments.size() / 8);
  }

  data["cycles"] = cycles;
  data["frames"] = frames.size();
  data["time"] = Base64(frame_t);
  data["tcp"] = Base64(frame_tcp);
  data["goal_index"] = Base64(frame_goal);
  data["judge_min"] = Base64(frame_judge);
  data["backend_min"] = Base64(frame_backend);
  data["poses"] = Base64(poses);
  data["segment_offsets"] = Base64(segment_offsets);
  data["segments"] = Base64(segments);

  // The environment: the cloud the backends used, and the OctoMap's voxels when there is one.
  const nlohmann::json& files = info.contains("files") && info["files"].is_object() ? info["files"] : nlohmann::json::object();
  PointCloud cloud = ReadPointCloud(InsideRun(dir, files.value("environment_cloud", nlohmann::json("environment.ply")),
                                              info_path + ": files.environment_cloud"));
  if (cloud.has_local_origin()) {  // the page draws in W (float32 on the GPU): composed in double first
    cloud.points = ((cloud.X_W_local.linear() * cloud.points.cast<double>()).colwise() + cloud.X_W_local.translation()).cast<float>();
    cloud.X_W_local = Eigen::Isometry3d::Identity();
  }
  std::vector<float> cloud_shown;
  ThinCloud(cloud, options.max_cloud_points, &cloud_shown);
  data["cloud"] = Base64(cloud_shown);
  data["cloud_points"] = cloud.size();
  data["voxel_size"] = 0;
  if (files.contains("octomap") && !files["octomap"].is_null()) {
    const auto tree = LoadOctoMap(InsideRun(dir, files["octomap"], info_path + ": files.octomap"));
    // The map's voxels near what the scanner saw: the cloud's bounds grown by half a meter.
    Aabb area;
    if (!cloud.empty()) {
      const Eigen::Vector3f lo = cloud.points.rowwise().minCoeff(), hi = cloud.points.rowwise().maxCoeff();
      area.min = lo.cast<double>() - Eigen::Vector3d::Constant(0.5);
      area.max = hi.cast<double>() + Eigen::Vector3d::Constant(0.5);
      const PointCloud occupied = OccupiedVoxelCentres(*tree, area, false);
      const PointCloud with_unknown = OccupiedVoxelCentres(*tree, area, true);
      std::vector<float> occ, unk;
      ThinCloud(occupied, options.max_voxels, &occ);
      // The conservative set lists the same occupied voxels first, then the unknown frontier
      // (OccupiedVoxelCentres' order).
      PointCloud frontier;
      frontier.points = with_unknown.points.rightCols(with_unknown.points.cols() - std::min(with_unknown.points.cols(), occupied.points.cols()));
      ThinCloud(frontier, options.max_voxels, &unk);
      data["voxel_size"] = tree->getResolution();
      data["occupied"] = Base64(occ);
      data["unknown"] = Base64(unk);
    }
  }

  // The live map over time, when the run had one: per row a cell centre, its kind and when.
  data["map_cells"] = 0;
  if (files.contains("live_map") && !files["live_map"].is_null()) {
    Csv csv(InsideRun(dir, files["live_map"], info_path + ": files.live_map"));
    const std::size_t c_x = csv.Column("x"), c_kind = csv.Column("kind"), c_from = csv.Column("from_s"), c_to = csv.Column("to_s");
    const std::map<std::string, float> kinds = {{"free", 0.f}, {"declared_free", 1.f}, {"occupied", 2.f}, {"unobserved", 3.f}};
    std::vector<float> xyz, kind, from, to;
    for (std::vector<std::string> f; csv.Next(&f);) {
      const auto k = kinds.find(f[c_kind]);
      if (k == kinds.end()) throw LoadError(csv.where(), "kind '" + f[c_kind] + "' is not free, declared_free, occupied or unobserved");
      for (std::size_t a = 0; a < 3; ++a) {
        const double v = csv.Number(f, c_x + a);
        if (!std::isfinite(v)) throw LoadError(csv.where(), "a cell centre is not finite");
        xyz.push_back(static_cast<float>(v));
      }
      kind.push_back(k->second);
      from.push_back(static_cast<float>(csv.Number(f, c_from)));
      to.push_back(f[c_to].empty() ? std::numeric_limits<float>::infinity() : static_cast<float>(csv.Number(f, c_to)));
      if (!(to.back() >= from.back())) throw LoadError(csv.where(), "to_s is before from_s");
    }
    const std::size_t rows = kind.size(), stride = rows > options.max_map_intervals ? (rows + options.max_map_intervals - 1) / options.max_map_intervals : 1;
    std::vector<float> xyz_shown, kind_shown, from_shown, to_shown;
    for (std::size_t i = 0; i < rows; i += stride) {
      xyz_shown.insert(xyz_shown.end(), xyz.begin() + static_cast<std::ptrdiff_t>(3 * i), xyz.begin() + static_cast<std::ptrdiff_t>(3 * i + 3));
      kind_shown.push_back(kind[i]);
      from_shown.push_back(from[i]);
      to_shown.push_back(to[i]);
    }
    data["map_cells"] = kind_shown.size();
    data["map_xyz"] = Base64(xyz_shown);
    data["map_kind"] = Base64(kind_shown);
    data["map_from"] = Base64(from_shown);
    data["map_to"] = Base64(to_shown);
    data["map_resolution"] = info.value("live_map_resolution_m", 0.05);
  }
  // The crane's lidars: pose on a shown link and field of view.
  data["scanners"] = nlohmann::json::array();
  if (info.contains("scanners") && info["scanners"].is_array()) {
    for (std::size_t i = 0; i < info["scanners"].size(); ++i) {
      const auto& sc = info["scanners"][i];
      const std::string where = info_path + ": scanners[" + std::to_string(i) + "]";
      if (!sc.is_object() || !sc.contains("link") || !sc["link"].is_string() || !sc.contains("xyz") || !sc.contains("quat_wxyz") ||
          !sc.contains("elevation_deg") || !sc["elevation_deg"].is_array() || sc["elevation_deg"].size() != 2 ||
          !sc.contains("max_range_m") || !sc["max_range_m"].is_number())
        throw LoadError(where, "expected {name, link, xyz, quat_wxyz, elevation_deg: [lo, hi], max_range_m}");
      const auto link = std::find(link_names.begin(), link_names.end(), sc["link"].get<std::string>());
      if (link == link_names.end()) throw LoadError(where + ".link", "'" + sc["link"].get<std::string>() + "' is not a link of run.json");
      const int l = static_cast<int>(link - link_names.begin());
      const auto shown = std::find(mesh_links.begin(), mesh_links.end(), l);
      if (shown == mesh_links.end()) continue;  // a link without geometry is not drawn, nor what it carries
      const std::vector<float> xyz = Vec3Array(nlohmann::json::array({sc["xyz"]}), where + ".xyz");
      const auto& q = sc["quat_wxyz"];
      if (!q.is_array() || q.size() != 4 || !std::all_of(q.begin(), q.end(), [](const nlohmann::json& v) { return v.is_number(); }))
        throw LoadError(where + ".quat_wxyz", "expected [w, x, y, z]");
      for (const auto& e : sc["elevation_deg"])
        if (!e.is_number() || !(std::abs(e.get<double>()) <= 90)) throw LoadError(where + ".elevation_deg", "expected degrees in [-90, 90]");
      data["scanners"].push_back({{"name", sc.value("name", "")},
                                  {"mesh", static_cast<int>(shown - mesh_links.begin())},
                                  {"xyz", {xyz[0], xyz[1], xyz[2]}},
                                  {"quat_wxyz", q},
                                  {"elevation_deg", sc["elevation_deg"]},
                                  {"max_range_m", sc["max_range_m"]}});
    }
  }
  // The scene's moving bodies: a box each, placed by its path at each frame's time.
  data["moving"] = nlohmann::json::array();
  if (info.contains("moving") && info["moving"].is_array()) {
    if (info["moving"].size() > 64) throw LoadError(info_path + ": moving", "at most 64 moving bodies");
    for (std::size_t i = 0; i < info["moving"].size(); ++i) {
      const auto& b = info["moving"][i];
      const std::string where = info_path + ": moving[" + std::to_string(i) + "]";
      if (!b.is_object() || !b.contains("size") || !b.contains("path") || !b["path"].is_array() || b["path"].empty() ||
          b["path"].size() > 10000)
        throw LoadError(where, "expected {name, kind, size, yaw_rad, path: [{t, p}, …] (1 to 10000), appear_s, disappear_s}");
      const std::vector<float> size = Vec3Array(nlohmann::json::array({b["size"]}), where + ".size");
      if (!(std::min({size[0], size[1], size[2]}) > 0 && std::max({size[0], size[1], size[2]}) <= 30))
        throw LoadError(where + ".size", "every side must be in (0, 30] m");
      nlohmann::json path = nlohmann::json::array();
      double last_t = -1;
      for (std::size_t k = 0; k < b["path"].size(); ++k) {
        const auto& w = b["path"][k];
        const std::string wk = where + ".path[" + std::to_string(k) + "]";
        if (!w.is_object() || !w.contains("t") || !w["t"].is_number() || !w.contains("p")) throw LoadError(wk, "expected {t: s, p: [x, y, z]}");
        const double t = w["t"].get<double>();
        if (!(t > last_t && t <= 1e6)) throw LoadError(wk + ".t", "times must increase strictly, within [0, 1e6] s");
        last_t = t;
        const std::vector<float> p = Vec3Array(nlohmann::json::array({w["p"]}), wk + ".p");
        path.push_back({{"t", t}, {"p", {p[0], p[1], p[2]}}});
      }
      auto time_or = [&](const char* key, double fallback) {
        if (!b.contains(key) || b[key].is_null()) return fallback;
        if (!b[key].is_number() || !std::isfinite(b[key].get<double>())) throw LoadError(where + "." + key, "expected seconds or null");
        return b[key].get<double>();
      };
      const double yaw = b.contains("yaw_rad") && b["yaw_rad"].is_number() ? b["yaw_rad"].get<double>() : 0.0;
      if (!(std::abs(yaw) <= 7)) throw LoadError(where + ".yaw_rad", "expected radians in [-7, 7]");
      data["moving"].push_back({{"name", b.value("name", "")},
                                {"kind", b.value("kind", "")},
                                {"size", {size[0], size[1], size[2]}},
                                {"yaw_rad", yaw},
                                {"path", path},
                                {"appear_s", time_or("appear_s", -1e300)},
                                {"disappear_s", time_or("disappear_s", 1e300)}});
    }
  }

  // Speed and separation: S around each watched link (drawn as its box inflated by S), and the
  // protective stops on the timeline. Absent when the run kept no separation.
  data["separation"] = nullptr;
  if (info.contains("people_separation") && !info["people_separation"].is_null()) {
    const auto& ps = info["people_separation"];
    const std::string where = info_path + ": people_separation";
    if (!ps.is_object() || !ps.contains("separation_m") || !ps["separation_m"].is_number() || !ps.contains("links") ||
        !ps["links"].is_array() || !ps.contains("protective_stops") || !ps["protective_stops"].is_array())
      throw LoadError(where, "expected {separation_m, links: [names], protective_stops: [{t_s, duration_s, link, distance_m}]}");
    const double S = ps["separation_m"].get<double>();
    if (!(S > 0 && S <= 100)) throw LoadError(where + ".separation_m", "expected meters in (0, 100]");
    nlohmann::json meshes = nlohmann::json::array(), stops = nlohmann::json::array();
    for (std::size_t k = 0; k < ps["links"].size(); ++k) {
      const auto& name = ps["links"][k];
      const auto it = name.is_string() ? std::find(link_names.begin(), link_names.end(), name.get<std::string>()) : link_names.end();
      if (it == link_names.end()) throw LoadError(where + ".links[" + std::to_string(k) + "]", "not a link of run.json's links");
      const int l = static_cast<int>(it - link_names.begin());
      const auto shown = std::find(mesh_links.begin(), mesh_links.end(), l);
      if (shown != mesh_links.end()) meshes.push_back(shown - mesh_links.begin());  // a link without a mesh has no box
    }
    if (ps["protective_stops"].size() > 100000) throw LoadError(where + ".protective_stops", "at most 100000 stops");
    for (std::size_t k = 0; k < ps["protective_stops"].size(); ++k) {
      const auto& st = ps["protective_stops"][k];
      const std::string wk = where + ".protective_stops[" + std::to_string(k) + "]";
      if (!st.is_object() || !st.contains("t_s") || !st["t_s"].is_number() || !st.contains("duration_s") || !st["duration_s"].is_number())
        throw LoadError(wk, "expected {t_s, duration_s, link, distance_m}");
      const double t = st["t_s"].get<double>(), d = st["duration_s"].get<double>();
      if (!(t >= 0 && t <= 1e6 && d >= 0 && d <= 1e6)) throw LoadError(wk, "t_s and duration_s must be seconds in [0, 1e6]");
      const double dist = st.contains("distance_m") && st["distance_m"].is_number() ? st["distance_m"].get<double>() : -1.0;
      stops.push_back({{"t", t}, {"duration", d}, {"link", st.value("link", "")}, {"distance", std::isfinite(dist) ? dist : -1.0}});
    }
    data["separation"] = {{"m", S}, {"meshes", meshes}, {"stops", stops}};
  }

  std::string page = kViewerHtml;
  const std::string three_path = options.three_dir + "/three.min.js";
  const std::string orbit_path = options.three_dir + "/examples/js/controls/OrbitControls.js";
  const std::string hint = " (three.js: install Debian's libjs-three, or set CRANEGUARD_THREE_DIR)";
  ReplaceOnce(&page, "/*CG_THREE*/", ReadWholeFile(three_path, hint));
  ReplaceOnce(&page, "/*CG_ORBIT*/", ReadWholeFile(orbit_path, hint));
  ReplaceOnce(&page, "/*CG_VIEWER*/", kViewerJs);
  ReplaceOnce(&page, "/*CG_DATA*/", ScriptSafe(data.dump()));
  WriteAtomically(dir + "/viewer.html", page);
}

}  // namespace craneguard::tools
