// craneguard validate --certify and --report: the certified clearance bound holds against the
// true mesh clearance on the paper scene and on a real scan, and the committed accuracy table is
// what the command prints.

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.h"
#include "test_paths.h"

namespace craneguard {
namespace {

using Result = test::CliResult;
Result RunCli(const std::string& args) { return test::RunCli(args, /*stdout_only=*/true); }

std::string Paths() {
  return " --model " + test::CraneUrdf() + " --scene " + test::SourcePath("models/scenes/paper.yaml");
}

void ExpectCertified(const nlohmann::json& j, std::size_t min_domain, std::size_t min_within) {
  EXPECT_EQ(j["violations"], 0) << j.dump(2);
  EXPECT_GE(j["in_domain"].get<std::size_t>(), min_domain) << j.dump(2);
  EXPECT_GE(j["within_margin"].get<std::size_t>(), min_within) << j.dump(2);
  // Tight enough to be useful: the median pose's truth is within a few bounds of the bound.
  EXPECT_GT(j["tightness_m"]["median"].get<double>(), 0.0);
  EXPECT_LT(j["tightness_m"]["median"].get<double>(), 2 * j["bound_m"].get<double>() + 0.05) << j.dump(2);
  EXPECT_GE(j["tightness_m"]["min"].get<double>(), -1e-9);
}

TEST(ValidateCertify, TheBoundHoldsOnThePaperSceneScanCloud) {
  const Result r = RunCli("validate --certify --env-cloud scan --poses 300 --json" + Paths());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["terms"], "covering_a,env_spacing,env_noise");
  EXPECT_NEAR(j["environment_terms"]["spacing_m"].get<double>(), 0.03, 1e-12);
  EXPECT_NEAR(j["environment_terms"]["noise_m"].get<double>(), 4 * 0.006 + 0.0005, 1e-12);  // the scene's scanner
  ExpectCertified(j, 50, 40);
}

TEST(ValidateCertify, TheBoundHoldsOnThePaperSceneVoxels) {
  const Result r = RunCli("validate --certify --env-cloud voxels --poses 300 --json" + Paths());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["terms"], "covering_a,env_voxel,env_noise");
  ExpectCertified(j, 50, 40);
}

// A real scan: the truth is the link mesh against every raw return, the noise the user's.
TEST(ValidateCertify, TheBoundHoldsOnARealRoomScanWithItsStatedNoise) {
  CG_SKIP_WITHOUT_TESTDATA();
  const Result r = RunCli("validate --certify --poses 200 --json --range-noise 0.01 --env " +
                       test::TestData("scans/pcl_data/room_scan1.pcd") + Paths());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["terms"], "covering_a,env_spacing,env_noise");
  EXPECT_NEAR(j["environment_terms"]["noise_m"].get<double>(), 0.04, 1e-12);
  EXPECT_EQ(j["in_domain"], 200);
  ExpectCertified(j, 200, 60);
}

TEST(ValidateCertify, RejectsANegativeRangeNoise) {
  const Result r = RunCli("validate --certify --poses 10 --range-noise -1 2>&1" + Paths());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("--range-noise"), std::string::npos) << r.out;
}

// The committed table (docs/accuracy.md) is what the command prints for the bundled scene; only
// the two time columns (the last two cells of a table row) may differ.
std::vector<std::string> WithoutTimes(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("| ", 0) == 0 && line.find(" µs |") == std::string::npos) {
      for (int k = 0; k < 2; ++k) line = line.substr(0, line.rfind(" |", line.size() - 3) + 2);
    }
    out.push_back(line);
  }
  return out;
}

TEST(ValidateReport, TheCommittedAccuracyTableIsWhatTheCommandPrints) {
  std::ifstream committed_file(test::SourcePath("docs/accuracy.md"));
  ASSERT_TRUE(committed_file) << "docs/accuracy.md is missing";
  std::stringstream committed;
  committed << committed_file.rdbuf();
  const std::string out = test::TempDir("accuracy") + "/accuracy.md";
  const Result r = RunCli("validate --report " + out + Paths());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  std::ifstream fresh_file(out);
  std::stringstream fresh;
  fresh << fresh_file.rdbuf();
  EXPECT_EQ(WithoutTimes(fresh.str()), WithoutTimes(committed.str()));
  EXPECT_NE(fresh.str().find("| cloud vs cloud |"), std::string::npos);
  EXPECT_NE(fresh.str().find("| mesh vs OctoMap |"), std::string::npos);
}

}  // namespace
}  // namespace craneguard

namespace craneguard {
namespace {

// query --json: the bound is the distance minus each side's stated radius (a mesh's proven
// covering radius; a cloud with a stated noise: 4σ + nothing else).
TEST(QueryCommand, JsonCarriesTheCertifiedLowerBoundAndItsTerms) {
  const std::string mesh = test::SourcePath("models/hiab_xs033/meshes/grabber.stl");
  const std::string dir = test::TempDir("query_bound");
  {
    std::ofstream cloud(dir + "/wall.xyz");
    for (int i = 0; i <= 20; ++i)
      for (int k = 0; k <= 20; ++k) cloud << 1.0 << ' ' << -0.5 + 0.05 * i << ' ' << -0.5 + 0.05 * k << '\n';
  }
  const Result r = RunCli("query --backend brute " + mesh + " " + dir + "/wall.xyz --pose-a 0.6 0 0 0 0 0 --margin 2 --repeat 1 --range-noise 0.005 --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["status"], "within_margin") << j.dump(2);
  EXPECT_EQ(j["clearance_terms"], "covering_a,env_noise");
  EXPECT_NEAR(j["bound_b_m"].get<double>(), 4 * 0.005, 1e-12);
  EXPECT_GT(j["bound_a_m"].get<double>(), 0.01);
  EXPECT_DOUBLE_EQ(j["clearance_lower_bound_m"].get<double>(),
                   j["distance_m"].get<double>() - (j["bound_a_m"].get<double>() + j["bound_b_m"].get<double>()));
}

}  // namespace
}  // namespace craneguard
