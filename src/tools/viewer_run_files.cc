#include "viewer_run_files.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>

#include <nlohmann/json.hpp>

#include "craneguard/common/error.h"
#include "craneguard/io/atomic_output.h"
#include "craneguard/environment/occupancy_map.h"
#include "craneguard/environment/scene.h"
#include "craneguard/io/mesh_io.h"
#include "craneguard/kinematics/kinematics.h"
#include "craneguard/model/urdf_loader.h"
#include "json_util.h"

namespace fs = std::filesystem;

namespace craneguard::tools {
namespace {

// Link names come from a URDF: keep file names to a safe alphabet so a name like "../x" cannot
// write outside the run folder.
std::string SafeFileName(const std::string& name, int index) {
  std::string out;
  for (char c : name) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return std::to_string(index) + "_" + out;
}

}  // namespace

void WriteViewerRunFiles(const Scenario& scenario, const RunResult& run, const std::string& dir) {
  const RobotModel model = LoadUrdf(scenario.model);
  std::error_code ec;
  fs::create_directories(dir + "/links", ec);
  if (ec) throw LoadError(dir + "/links", "cannot create the folder: " + ec.message());

  nlohmann::json info;
  info["format"] = "craneguard-run";
  info["version"] = 1;
  info["scenario"] = scenario.name;
  info["backend"] = run.backend;
  info["control_period_s"] = scenario.control_period;
  info["d_safe_m"] = scenario.controller.d_safe;                // the judge's measure of the filter's promise
  info["below_d_safe_s"] = run.judge.time_below_d_safe;
  // The judge's clearance is exact up to this distance and a lower bound beyond it: the Judge
  // RunScenario builds measures exactly within max(0.3 m, d_safe + 0.1 m) (sim/scenario.cc).
  info["judge_exact_within_m"] = std::max(0.3, scenario.controller.d_safe + 0.1);
  info["cycles"] = run.log.size();
  info["links"] = nlohmann::json::array();
  for (int l = 0; l < model.num_links(); ++l) {
    const Link& link = model.link(l);
    nlohmann::json j = {{"name", link.name}, {"mesh", nullptr}};
    if (!link.collision_mesh.empty()) {
      const std::string file = "links/" + SafeFileName(link.name, l) + ".stl";
      WriteStl(dir + "/" + file, link.collision_mesh);
      j["mesh"] = file;
    }
    info["links"].push_back(j);
  }
  info["pairs"] = nlohmann::json::array();
  for (const auto& p : run.pairs)
    info["pairs"].push_back({{"name", p.name},
                             {"link_a", model.link(p.link_a).name},
                             {"link_b", p.link_b < 0 ? nlohmann::json("environment") : nlohmann::json(model.link(p.link_b).name)},
                             {"margin_m", p.margin}});
  // Everything here is in the crane's frame W; a georeferenced environment file's frame has W at
  // base_pose (null: the file is in W).
  info["base_pose"] = scenario.X_FW.matrix() == Eigen::Matrix4d::Identity() ? nlohmann::json(nullptr) : PoseJson(scenario.X_FW);
  info["start_tcp"] = Vec3(scenario.start_tcp);
  info["goals"] = nlohmann::json::array();
  for (const auto& g : scenario.goals) info["goals"].push_back(Vec3(g.p_WG));
  info["files"] = {{"trajectory", "trajectory.csv"},
                   {"link_poses", "link_poses.csv"},
                   {"closest_points", "closest_points.csv"},
                   {"environment_cloud", "environment.ply"},
                   {"octomap", run.environment.octree ? nlohmann::json("environment.bt") : nlohmann::json(nullptr)},
                   {"live_map", run.map_history.empty() ? nlohmann::json(nullptr) : nlohmann::json("live_map.csv")}};
  // The lidars on the crane: where each sits on its link and what it covers.
  info["scanners"] = nlohmann::json::array();
  for (const MountedLidar& m : scenario.perception.scanners) {
    const Eigen::Quaterniond q(m.X_LS.rotation());
    info["scanners"].push_back({{"name", m.name},
                                {"link", m.link},
                                {"xyz", Vec3(m.X_LS.translation())},
                                {"quat_wxyz", {q.w(), q.x(), q.y(), q.z()}},
                                {"elevation_deg", {m.lidar.elevation_min * 180 / M_PI, m.lidar.elevation_max * 180 / M_PI}},
                                {"beams", m.lidar.beams},
                                {"max_range_m", m.lidar.max_range}});
  }
  if (!run.map_history.empty()) info["live_map_resolution_m"] = scenario.perception.resolution;
  // The scene's people, vehicles and stacks: their boxes, paths and presence, for the viewer to
  // place at each frame's time as the simulation did.
  info["moving"] = nlohmann::json::array();
  for (const MovingBody& b : LoadScene(scenario.scene).moving) {
    nlohmann::json path = nlohmann::json::array();
    for (const Waypoint& w : b.path) path.push_back({{"t", w.t}, {"p", Vec3(w.p_W)}});
    auto time_or_null = [](double t) { return std::isfinite(t) ? nlohmann::json(t) : nlohmann::json(nullptr); };
    info["moving"].push_back({{"name", b.name},
                              {"kind", ToString(b.kind)},
                              {"size", Vec3(b.size)},
                              {"yaw_rad", b.yaw},
                              {"path", path},
                              {"appear_s", time_or_null(b.appear_s)},
                              {"disappear_s", time_or_null(b.disappear_s)}});
  }

  // Speed and separation: the distance S kept from each watched link (the environment pairs'
  // links, measured from the link's box), and the protective stops, for the envelope and the
  // timeline.
  if (run.separation_kept) {
    nlohmann::json links = nlohmann::json::array(), stops = nlohmann::json::array();
    for (const auto& pair : info["pairs"])
      if (pair["link_b"] == "environment") links.push_back(pair["link_a"]);
    for (const auto& st : run.protective_stops)
      stops.push_back({{"t_s", st.t}, {"duration_s", st.duration}, {"link", st.link}, {"distance_m", st.distance},
                       {"why", st.hidden ? "hidden" : "arrived"}});
    info["people_separation"] = {{"separation_m", run.separation.separation}, {"links", links}, {"protective_stops", stops}};
  }

  // Poses from the logged joint vectors through the same forward kinematics the run used.
  const std::string poses_path = dir + "/link_poses.csv";
  AtomicOutput poses_out(poses_path);  // renamed into place when complete
  std::ostream& poses = poses_out.stream();
  poses << "t";
  for (const auto& link : model.links())
    for (const char* c : {"x", "y", "z", "qw", "qx", "qy", "qz"}) poses << "," << link.name << "." << c;
  poses << "\n" << std::setprecision(9);
  KinematicsData kin(model);
  for (const auto& c : run.log) {
    if (ComputeForwardKinematics(model, c.q, &kin) != KinematicsStatus::kOk)
      throw LoadError(poses_path, "a logged joint vector does not fit the model");
    poses << c.t;
    for (const auto& X_WL : kin.X_WL) {
      const Eigen::Quaterniond q(X_WL.rotation());
      const Eigen::Vector3d& p = X_WL.translation();
      poses << "," << p.x() << "," << p.y() << "," << p.z() << "," << q.w() << "," << q.x() << "," << q.y() << "," << q.z();
    }
    poses << "\n";
  }
  poses_out.Commit();

  const std::string closest_path = dir + "/closest_points.csv";
  AtomicOutput closest_out(closest_path);  // renamed into place when complete
  std::ostream& closest = closest_out.stream();
  closest << "t,pair,distance_m,ca_x,ca_y,ca_z,cb_x,cb_y,cb_z\n" << std::setprecision(7);
  for (const auto& c : run.log)
    for (std::size_t i = 0; i < c.pair_distance.size() && i < c.pair_p_WCa.size() && i < run.pair_names.size(); ++i) {
      if (!std::isfinite(c.pair_distance[i]) || !c.pair_p_WCa[i].allFinite() || !c.pair_p_WCb[i].allFinite()) continue;
      const Eigen::Vector3d& a = c.pair_p_WCa[i];
      const Eigen::Vector3d& b = c.pair_p_WCb[i];
      closest << std::setprecision(9) << c.t << std::setprecision(7) << "," << run.pair_names[i] << "," << c.pair_distance[i] << "," << a.x() << "," << a.y() << "," << a.z() << ","
              << b.x() << "," << b.y() << "," << b.z() << "\n";
    }
  closest_out.Commit();

  if (run.environment.octree) SaveOctoMap(*run.environment.octree, dir + "/environment.bt");

  if (!run.map_history.empty()) {
    // The live map over time: one row per cell and kind, shown from from_s until to_s (empty: to
    // the end of the run).
    AtomicOutput map_out(dir + "/live_map.csv");
    std::ostream& map = map_out.stream();
    map << "x,y,z,kind,from_s,to_s\n" << std::setprecision(7);
    for (const MapInterval& m : run.map_history) {
      const char* kind = m.kind == CellKind::kOccupied ? "occupied" : m.kind == CellKind::kFrontier ? "unobserved"
                         : m.kind == CellKind::kFree ? "free" : "declared_free";
      map << m.centre_W.x() << "," << m.centre_W.y() << "," << m.centre_W.z() << "," << kind << "," << m.from_s << ",";
      if (std::isfinite(m.to_s)) map << m.to_s;
      map << "\n";
    }
    map_out.Commit();
  }

  const std::string info_path = dir + "/run.json";
  AtomicOutput info_file_out(info_path);  // renamed into place when complete
  std::ostream& info_file = info_file_out.stream();
  info_file << info.dump(2) << "\n";
  info_file_out.Commit();
}

}  // namespace craneguard::tools
