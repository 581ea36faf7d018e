// docs/scenario.md lists every key of every scenario and scene section: each of its tables holds
// exactly the keys the section's loader accepts. The loader says which keys those are when it
// meets one it does not know ("unknown key (expected one of: …)"), so every section is given an
// unknown key here and its answer compared with the table.

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/control/actuator_model.h"
#include "craneguard/control/apf_controller.h"
#include "craneguard/control/guidance.h"
#include "craneguard/distance/backend_config.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/scene.h"
#include "craneguard/environment/spinning_lidar.h"
#include "craneguard/sim/live_perception.h"
#include "craneguard/sim/people_separation.h"
#include "craneguard/sim/scenario.h"
#include "craneguard/world/collision_world.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using Keys = std::set<std::string>;

struct DocSection {
  std::string part;     // "Scenario file" or "Scene file"
  std::string heading;  // the ### heading, e.g. "`scenario.goals[]`"
  Keys keys;            // the first column of its table
  std::vector<std::string> rows;
};

// Every ### section of the document with the keys of its table (rows "| `key` | …").
std::vector<DocSection> ReadDoc(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  std::vector<DocSection> sections;
  std::string part, line;
  while (std::getline(in, line)) {
    if (line.rfind("## ", 0) == 0) part = line.substr(3);
    if (line.rfind("### ", 0) == 0) sections.push_back({part, line.substr(4), {}, {}});
    if (line.rfind("| `", 0) == 0 && !sections.empty()) {
      const auto end = line.find('`', 3);
      sections.back().keys.insert(line.substr(3, end - 3));
      sections.back().rows.push_back(line);
    }
  }
  return sections;
}

// The list after `marker` up to the closing parenthesis of an error message, as a set.
Keys ListIn(const std::string& message, const std::string& marker) {
  const auto at = message.find(marker);
  if (at == std::string::npos) return {"(no list in: " + message + ")"};
  const auto begin = at + marker.size(), end = message.find(')', begin);
  Keys keys;
  std::stringstream ss(message.substr(begin, end - begin));
  for (std::string k; std::getline(ss, k, ',');) keys.insert(k.substr(k.find_first_not_of(' ')));
  return keys;
}

std::string ErrorOf(const std::function<void()>& load) {
  try {
    load();
  } catch (const LoadError& e) {
    return e.what();
  }
  return "no error";
}

class ScenarioReference : public ::testing::Test {
 protected:
  std::string dir_ = test::TempDir("scenario_reference");
  int files_ = 0;

  std::string Write(const std::string& text) {
    const std::string path = dir_ + "/f" + std::to_string(files_++) + ".yaml";
    std::ofstream(path) << text;
    return path;
  }
  // The keys Scenario::Load takes where `text` puts an unknown key.
  Keys ScenarioKeys(const std::string& text) {
    const std::string path = Write(text);
    return ListIn(ErrorOf([&] { Scenario::Load(path); }), "expected one of: ");
  }
  Keys SceneKeys(const std::string& text) {
    const std::string path = Write(text);
    return ListIn(ErrorOf([&] { LoadScene(path); }), "expected one of: ");
  }
};

// A scenario with the crane and the paper's scene, `scenario_extra` inside its `scenario:` map and
// `sections` after it.
std::string ScenarioText(const std::string& scenario_extra = "", const std::string& sections = "",
                     const std::string& start = "{tcp: [3, 0, 2]}", const std::string& goals = "[{tcp: [3, 1, 2]}]") {
  return "scenario:\n  model: " + test::CraneUrdf() + "\n  scene: " + test::SourcePath("models/scenes/paper.yaml") +
         "\n  start: " + start + "\n  goals: " + goals + "\n" + scenario_extra + sections;
}

const std::string kBox = "objects:\n  - {type: box, size: [1, 1, 1]}\n";

TEST_F(ScenarioReference, EveryTableListsExactlyTheKeysItsLoaderTakes) {
  const std::vector<DocSection> doc = ReadDoc(test::SourcePath("docs/scenario.md"));
  // What the loaders answer, per section of the document.
  std::map<std::pair<std::string, std::string>, std::function<Keys()>> loader = {
      {{"Scenario file", "(top level)"}, [&] { return ScenarioKeys(ScenarioText("", "zz: 1\n")); }},
      {{"Scenario file", "`scenario`"}, [&] { return ScenarioKeys(ScenarioText("  zz: 1\n")); }},
      {{"Scenario file", "`scenario.environment`"}, [&] { return ScenarioKeys(ScenarioText("  environment: {zz: 1}\n")); }},
      {{"Scenario file", "`scenario.start`"}, [&] { return ScenarioKeys(ScenarioText("", "", "{tcp: [3, 0, 2], zz: 1}")); }},
      {{"Scenario file", "`scenario.goals[]`"}, [&] { return ScenarioKeys(ScenarioText("", "", "{tcp: [3, 0, 2]}", "[{tcp: [3, 1, 2], zz: 1}]")); }},
      {{"Scenario file", "`collision`"}, [&] { return ScenarioKeys(ScenarioText("", "collision: {zz: 1}\n")); }},
      {{"Scenario file", "`controller`"}, [&] { return ScenarioKeys(ScenarioText("", "controller: {zz: 1}\n")); }},
      {{"Scenario file", "`actuators`"}, [&] { return ScenarioKeys(ScenarioText("", "actuators: {zz: 1}\n")); }},
      {{"Scenario file", "`actuator_uncertainty`"}, [&] { return ScenarioKeys(ScenarioText("", "actuator_uncertainty: {zz: [0, 1]}\n")); }},
      {{"Scenario file", "`plant`"}, [&] { return ScenarioKeys(ScenarioText("", "plant: {zz: 1}\n")); }},
      {{"Scenario file", "`guidance`"}, [&] { return ScenarioKeys(ScenarioText("", "guidance: {zz: 1}\n")); }},
      {{"Scenario file", "`perception`"}, [&] { return ScenarioKeys(ScenarioText("", "perception: {zz: 1}\n")); }},
      {{"Scenario file", "`perception.scanners[]`"}, [&] { return ScenarioKeys(ScenarioText("", "perception: {scanners: [{link: boom, zz: 1}]}\n")); }},
      {{"Scenario file", "`people`"}, [&] { return ScenarioKeys(ScenarioText("", "people: {zz: 1}\n")); }},
      {{"Scene file", "(top level)"}, [&] { return SceneKeys(kBox + "zz: 1\n"); }},
      {{"Scene file", "`objects[]` (type `box`)"}, [&] { return SceneKeys("objects:\n  - {type: box, size: [1, 1, 1], zz: 1}\n"); }},
      {{"Scene file", "`objects[]` (type `cylinder`)"}, [&] { return SceneKeys("objects:\n  - {type: cylinder, radius: 1, length: 1, zz: 1}\n"); }},
      {{"Scene file", "`objects[]` (type `plane`)"}, [&] { return SceneKeys("objects:\n  - {type: plane, size: 1, zz: 1}\n"); }},
      {{"Scene file", "`objects[]` (type `mesh`)"}, [&] { return SceneKeys("objects:\n  - {type: mesh, file: m.stl, zz: 1}\n"); }},
      {{"Scene file", "`scanner`"}, [&] { return SceneKeys(kBox + "scanner: {zz: 1}\n"); }},
      {{"Scene file", "`processing`"}, [&] { return SceneKeys(kBox + "processing: {zz: 1}\n"); }},
      {{"Scene file", "`processing.working_area`"},
       [&] { return SceneKeys(kBox + "processing: {working_area: {min: [0, 0, 0], max: [1, 1, 1], zz: 1}}\n"); }},
      {{"Scene file", "`declared_free[]`, `people_zones[]`"},
       [&] {
         const Keys free = SceneKeys(kBox + "declared_free: [{min: [0, 0, 0], max: [1, 1, 1], zz: 1}]\n");
         EXPECT_EQ(free, SceneKeys(kBox + "people_zones: [{min: [0, 0, 0], max: [1, 1, 1], zz: 1}]\n"));
         return free;
       }},
      {{"Scene file", "`moving[]`"}, [&] { return SceneKeys(kBox + "moving: [{kind: person, path: [{t: 0, p: [0, 0, 0]}], zz: 1}]\n"); }},
      {{"Scene file", "`moving[].path[]`"}, [&] { return SceneKeys(kBox + "moving: [{kind: person, path: [{t: 0, p: [0, 0, 0], zz: 1}]}]\n"); }},
  };
  std::set<std::pair<std::string, std::string>> seen;
  for (const DocSection& s : doc) {
    // Every row gives a unit, a default, a range and what the key is (the last may be empty
    // where the range says it all).
    for (const std::string& row : s.rows) {
      std::vector<std::string> cells;
      std::stringstream ss(row);
      for (std::string c; std::getline(ss, c, '|');) cells.push_back(c);
      ASSERT_GE(cells.size(), 6u) << s.heading << ": " << row;
      for (std::size_t i = 2; i <= 4; ++i) EXPECT_NE(cells[i].find_first_not_of(' '), std::string::npos) << s.heading << ": " << row;
    }
    if (s.heading.rfind("`distance`", 0) == 0) continue;  // the backends: below
    const auto it = loader.find({s.part, s.heading});
    ASSERT_NE(it, loader.end()) << "docs/scenario.md: no loader check for section '" << s.heading << "' of the " << s.part;
    EXPECT_EQ(s.keys, it->second()) << "docs/scenario.md, " << s.part << ", " << s.heading;
    seen.insert(it->first);
  }
  for (const auto& [section, load] : loader) EXPECT_TRUE(seen.count(section)) << "docs/scenario.md has no section " << section.second;
}

// `distance`: backend and margin, then each backend's own keys, as the backend lists them.
TEST_F(ScenarioReference, TheDistanceTablesListEachBackendsKeys) {
  const std::vector<DocSection> doc = ReadDoc(test::SourcePath("docs/scenario.md"));
  Keys common;
  std::set<std::string> documented;
  for (const DocSection& s : doc)
    if (s.heading == "`distance`") common = s.keys;
  EXPECT_EQ(common, (Keys{"backend", "margin"}));
  for (const DocSection& s : doc) {
    if (s.heading.rfind("`distance` (backend ", 0) != 0) continue;
    // The backends the heading names: each `name` after "backend".
    for (auto at = s.heading.find('`', 20); at != std::string::npos; at = s.heading.find('`', s.heading.find('`', at + 1) + 1)) {
      const std::string name = s.heading.substr(at + 1, s.heading.find('`', at + 1) - at - 1);
      documented.insert(name);
      const std::string message = ErrorOf([&] { CreateBackend(ParseBackendConfig("distance: {backend: " + name + ", zz: 1}", "t")); });
      Keys expected = s.keys;
      expected.insert(common.begin(), common.end());
      EXPECT_EQ(expected, ListIn(message, "it takes: ")) << "docs/scenario.md, backend " << name << ": " << message;
    }
  }
  // Every backend that ships is documented.
  BackendRegistry::Global().LoadDefaultPlugins();
  for (const std::string& name : BackendRegistry::Global().names()) EXPECT_TRUE(documented.count(name)) << name;
}

// The numeric defaults the tables give are the ones the loaders start from (the parameter
// structs' initial values; angles in the tables' degrees).
TEST_F(ScenarioReference, TheNumericDefaultsAreTheLoadersDefaults) {
  std::map<std::pair<std::string, std::string>, std::string> cell;  // (heading, key) → default
  for (const DocSection& s : ReadDoc(test::SourcePath("docs/scenario.md")))
    for (const std::string& row : s.rows) {
      std::vector<std::string> cells;
      std::stringstream ss(row);
      for (std::string c; std::getline(ss, c, '|');) cells.push_back(c);
      const std::string key = cells[1].substr(cells[1].find('`') + 1, cells[1].rfind('`') - cells[1].find('`') - 1);
      cell[{s.heading, key}] = cells[3];
    }
  const double deg = 180 / M_PI;
  const ApfParams apf;
  const ActuatorParams act;
  const GuidanceParams gui;
  const PerceptionParams per;
  const PeopleParams peo;
  const CollisionRules col;
  const Scenario sce;
  const ScenarioGoal goal;
  const ScannerConfig scan;
  const EnvironmentProcessing pro;
  const SpinningLidarConfig lid;
  const std::vector<std::tuple<std::string, std::string, double>> defaults = {
      {"`scenario`", "control_period", sce.control_period},
      {"`scenario.goals[]`", "time_limit", goal.time_limit},
      {"`collision`", "environment_margin", col.environment_margin},
      {"`collision`", "self_margin", col.self_margin},
      {"`collision`", "points_per_link", col.points_per_link},
      {"`collision`", "seed", static_cast<double>(col.seed)},
      {"`controller`", "k_v", apf.k_v},
      {"`controller`", "mu", apf.mu},
      {"`controller`", "rho_o", apf.rho_o},
      {"`controller`", "p_dot_max", apf.p_dot_max},
      {"`controller`", "damping", apf.damping},
      {"`controller`", "goal_tolerance", apf.goal_tolerance},
      {"`controller`", "d_safe", apf.d_safe},
      {"`controller`", "control_period", apf.control_period},
      {"`controller`", "p_ddot_max", apf.p_ddot_max},
      {"`controller`", "max_recovery_speed", apf.max_recovery_speed},
      {"`controller`", "stop_ramp_time", apf.stop_ramp_time},
      {"`controller`", "goal_fade", apf.goal_fade},
      {"`controller`", "joint_limit_gain", apf.joint_limit_gain},
      {"`controller`", "joint_limit_band", apf.joint_limit_band},
      {"`actuators`", "time_constant", act.time_constant},
      {"`actuators`", "deadband", act.deadband},
      {"`actuators`", "max_acceleration_factor", act.max_acceleration_factor},
      {"`actuators`", "command_delay", act.command_delay},
      {"`actuators`", "step", act.step},
      {"`actuators`", "pendulum_length", act.pendulum_length},
      {"`actuators`", "pendulum_damping", act.pendulum_damping},
      {"`guidance`", "stall_window", gui.stall_window},
      {"`guidance`", "stall_progress", gui.stall_progress},
      {"`guidance`", "cell", gui.cell},
      {"`guidance`", "clearance", gui.clearance},
      {"`guidance`", "lookahead", gui.lookahead},
      {"`guidance`", "max_evaluations", gui.max_evaluations},
      {"`guidance`", "max_plans", gui.max_plans},
      {"`guidance`", "self_clearance", gui.self_clearance},
      {"`perception`", "resolution", per.resolution},
      {"`perception`", "self_filter_padding", per.self_filter_padding},
      {"`perception`", "start_free", per.start_free},
      {"`perception`", "merge_period", per.merge_period},
      {"`perception`", "map_max_range", per.map_max_range},
      {"`perception.scanners[]`", "beams", lid.beams},
      {"`perception.scanners[]`", "rotation_rate_hz", lid.rotation_rate_hz},
      {"`perception.scanners[]`", "azimuth_step_deg", lid.azimuth_step * deg},
      {"`perception.scanners[]`", "min_range", lid.min_range},
      {"`perception.scanners[]`", "max_range", lid.max_range},
      {"`perception.scanners[]`", "range_noise_sigma", lid.range_noise_sigma},
      {"`perception.scanners[]`", "range_resolution", lid.range_resolution},
      {"`perception.scanners[]`", "dropout", lid.dropout_probability},
      {"`perception.scanners[]`", "seed", static_cast<double>(lid.seed)},
      {"`people`", "approach_speed", peo.approach_speed},
      {"`people`", "intrusion", peo.intrusion},
      {"`people`", "resume_after", peo.resume_after},
      {"`scanner`", "angular_resolution_deg", scan.angular_resolution * deg},
      {"`scanner`", "field_of_view_deg", scan.field_of_view * deg},
      {"`scanner`", "scan_rate_hz", scan.scan_rate_hz},
      {"`scanner`", "tilt_rate_deg_s", scan.tilt_rate * deg},
      {"`scanner`", "tilt_start_deg", scan.tilt_start * deg},
      {"`scanner`", "tilt_end_deg", scan.tilt_end * deg},
      {"`scanner`", "min_range", scan.min_range},
      {"`scanner`", "max_range", scan.max_range},
      {"`scanner`", "range_noise_sigma", scan.range_noise_sigma},
      {"`scanner`", "range_resolution", scan.range_resolution},
      {"`scanner`", "dropout", scan.dropout_probability},
      {"`scanner`", "outliers", scan.outlier_probability},
      {"`scanner`", "seed", static_cast<double>(scan.seed)},
      {"`processing`", "min_spacing", pro.min_spacing},
      {"`processing`", "octomap_resolution", pro.octomap_resolution},
      {"`processing`", "octomap_max_range", pro.octomap_max_range},
      {"`processing`", "self_filter_radius", pro.self_filter_radius},
      {"`processing`", "outlier_radius", pro.outlier_radius},
      {"`processing`", "outlier_min_neighbours", pro.outlier_min_neighbours},
  };
  for (const auto& [heading, key, value] : defaults) {
    const auto it = cell.find({heading, key});
    ASSERT_NE(it, cell.end()) << "docs/scenario.md: no row " << key << " in " << heading;
    char* end = nullptr;
    const double documented = std::strtod(it->second.c_str(), &end);
    ASSERT_NE(end, it->second.c_str()) << heading << " " << key << ": the default '" << it->second << "' is not a number";
    EXPECT_NEAR(documented, value, 1e-9 * std::max(1.0, std::abs(value))) << "docs/scenario.md, " << heading << ", " << key;
  }
}

}  // namespace
}  // namespace craneguard
