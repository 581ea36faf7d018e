// craneguard bench's monitor, update and faces modes: each reports what it timed, with the
// counts a reader checks the figures by.

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.h"

namespace craneguard {
namespace {

TEST(BenchCommand, MonitorUpdateAndFacesModesReportWhatTheyTimed) {
  const test::CliResult r = test::RunCli(
      "bench --modes query,monitor,update --layout faces --densities 1 --backends dualtree --cycle-backends dualtree "
      "--queries 20 --cycles 20 --batches 2 --json",
      /*stdout_only=*/true);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  // Queries on the scene's faces: as many points as the scan, every pose answered.
  ASSERT_EQ(j["query_results"].size(), 1u);
  const auto& q = j["query_results"][0];
  EXPECT_EQ(q["layout"], "faces");
  EXPECT_GT(q["environment_points"].get<int>(), 10000);
  EXPECT_EQ(q["queries"], 20);
  EXPECT_EQ(q["budget_exhausted"], 0);
  EXPECT_GT(q["within_margin"].get<int>(), 0);
  // The monitor's share: every 13th pair a cycle along the path.
  ASSERT_EQ(j["monitor_results"].size(), 1u);
  EXPECT_EQ(j["monitor_results"][0]["every"], 13);
  EXPECT_GT(j["monitor_results"][0]["cycles"].get<int>(), 0);
  // Environment updates: two batches of 30 000 returns, ready after the steps it names.
  ASSERT_EQ(j["update_results"].size(), 1u);
  const auto& u = j["update_results"][0];
  EXPECT_EQ(u["batches"], 2);
  EXPECT_EQ(u["batch_points"], 30000);
  EXPECT_GT(u["environment_points"].get<int>(), 1000);
  const double ready = u["ready_ms"]["median"].get<double>();
  EXPECT_TRUE(std::isfinite(ready) && ready > 0);
  double steps = 0;
  for (const char* step : {"self_filter_ms", "merge_ms", "rebuild_ms", "backend_ms"}) steps += u[step]["max"].get<double>();
  EXPECT_LE(u["ready_ms"]["max"].get<double>(), steps + 1.0) << "ready is the sum of its steps";
}

}  // namespace
}  // namespace craneguard
