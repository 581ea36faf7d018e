// docs/scenario.md lists every key of every scenario and scene section: each of its tables holds
// exactly the keys the section's loader accepts. The loader says which keys those are when it
// meets one it does not know ("unknown key (expected one of: …)"), so every section is given an
// unknown key here and its answer compared with the table.

#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_config.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/scene.h"
#include "craneguard/sim/scenario.h"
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
std::string Scenario(const std::string& scenario_extra = "", const std::string& sections = "",
                     const std::string& start = "{tcp: [3, 0, 2]}", const std::string& goals = "[{tcp: [3, 1, 2]}]") {
  return "scenario:\n  model: " + test::CraneUrdf() + "\n  scene: " + test::SourcePath("models/scenes/paper.yaml") +
         "\n  start: " + start + "\n  goals: " + goals + "\n" + scenario_extra + sections;
}

const std::string kBox = "objects:\n  - {type: box, size: [1, 1, 1]}\n";

TEST_F(ScenarioReference, EveryTableListsExactlyTheKeysItsLoaderTakes) {
  const std::vector<DocSection> doc = ReadDoc(test::SourcePath("docs/scenario.md"));
  // What the loaders answer, per section of the document.
  std::map<std::pair<std::string, std::string>, std::function<Keys()>> loader = {
      {{"Scenario file", "(top level)"}, [&] { return ScenarioKeys(Scenario("", "zz: 1\n")); }},
      {{"Scenario file", "`scenario`"}, [&] { return ScenarioKeys(Scenario("  zz: 1\n")); }},
      {{"Scenario file", "`scenario.environment`"}, [&] { return ScenarioKeys(Scenario("  environment: {zz: 1}\n")); }},
      {{"Scenario file", "`scenario.start`"}, [&] { return ScenarioKeys(Scenario("", "", "{tcp: [3, 0, 2], zz: 1}")); }},
      {{"Scenario file", "`scenario.goals[]`"}, [&] { return ScenarioKeys(Scenario("", "", "{tcp: [3, 0, 2]}", "[{tcp: [3, 1, 2], zz: 1}]")); }},
      {{"Scenario file", "`collision`"}, [&] { return ScenarioKeys(Scenario("", "collision: {zz: 1}\n")); }},
      {{"Scenario file", "`controller`"}, [&] { return ScenarioKeys(Scenario("", "controller: {zz: 1}\n")); }},
      {{"Scenario file", "`actuators`"}, [&] { return ScenarioKeys(Scenario("", "actuators: {zz: 1}\n")); }},
      {{"Scenario file", "`guidance`"}, [&] { return ScenarioKeys(Scenario("", "guidance: {zz: 1}\n")); }},
      {{"Scenario file", "`perception`"}, [&] { return ScenarioKeys(Scenario("", "perception: {zz: 1}\n")); }},
      {{"Scenario file", "`perception.scanners[]`"}, [&] { return ScenarioKeys(Scenario("", "perception: {scanners: [{link: boom, zz: 1}]}\n")); }},
      {{"Scenario file", "`people`"}, [&] { return ScenarioKeys(Scenario("", "people: {zz: 1}\n")); }},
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

}  // namespace
}  // namespace craneguard
