#include "bench_update.h"

#include <chrono>
#include <iomanip>
#include <iostream>

#include "craneguard/common/error.h"
#include "craneguard/distance/backend_registry.h"
#include "craneguard/environment/live_map.h"
#include "craneguard/environment/scene.h"
#include "craneguard/world/collision_world.h"
#include "progress.h"
#include "time_stats.h"

namespace craneguard::tools {
namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Returns [begin, end) of a sweep as a batch of its own: the lines' origins kept whole, so each
// return still names its line; no-return beams left out (a batch is its returns).
Scan Slice(const Scan& sweep, std::size_t begin, std::size_t end) {
  Scan s;
  s.points.points = sweep.points.points.middleCols(static_cast<Eigen::Index>(begin), static_cast<Eigen::Index>(end - begin));
  s.line.assign(sweep.line.begin() + static_cast<std::ptrdiff_t>(begin), sweep.line.begin() + static_cast<std::ptrdiff_t>(end));
  s.origins_W = sweep.origins_W;
  s.encoder_angle = sweep.encoder_angle;
  s.rays = end - begin;
  s.range_noise = sweep.range_noise;
  return s;
}

nlohmann::json Stats(const TimeStats& t) { return {{"median", t.median}, {"p99", t.p99}, {"max", t.max}, {"mean", t.mean}}; }

}  // namespace

nlohmann::json RunEnvironmentUpdates(const Scenario& scenario, const RobotModel& model, const EnvironmentModel& initial,
                                     const Eigen::VectorXd& q, const UpdateBenchOptions& o) {
  const Scene scene = LoadScene(scenario.scene);
  const TriangleMesh scene_W = scene.CombinedMesh();
  const LiveMapOptions map_options = scenario.perception.MapOptions();
  const RangeNoise noise = PerceptionRangeNoise(scenario.perception, scene);
  // A batch carries no no-return beams (see Slice), so this only matches what the map would do.
  const double no_return = map_options.no_return_as_free ? map_options.map_max_range : 0.0;
  // The batches: sweeps of the scene's scanner, a new seed each, cut into batches; made again for
  // each backend from the same seeds (the same batches), one sweep held at a time.
  struct Batches {
    const Scene& scene;
    const TriangleMesh& scene_W;
    std::size_t size;
    const std::string& where;
    uint64_t seed = 0;
    Scan sweep;
    std::size_t next = 0;
    Scan Next() {
      if (sweep.points.size() < next + size) {
        ScannerConfig config = scene.scanner;
        config.seed = scene.scanner.seed + 1 + seed++;
        sweep = SimulateScan(scene_W, config);
        next = 0;
        if (sweep.points.size() < size)
          throw LoadError(where, "its scanner's sweep has " + std::to_string(sweep.points.size()) + " returns, fewer than a batch of " +
                                     std::to_string(size) + " (--batch-points)");
      }
      next += size;
      return Slice(sweep, next - size, next);
    }
  };
  nlohmann::json rows = nlohmann::json::array();
  if (!o.json)
    std::cout << "\nper environment update: the live map of " << scene.name << " (cell " << map_options.resolution << " m), batches of "
              << o.batch_points << " raw returns of its scanner, each from raw returns to a world answering from the new "
              << "environment; one core, ms\n\n"
              << std::left << std::setw(14) << "backend" << std::right << std::setw(9) << "batches" << std::setw(10) << "env pts"
              << std::setw(14) << "ready median" << std::setw(11) << "ready p99" << std::setw(11) << "ready max" << std::setw(12)
              << "filter med" << std::setw(12) << "merge med" << std::setw(13) << "rebuild med" << std::setw(13) << "backend med"
              << std::setw(13) << "backend p99" << "\n";
  for (const auto& [name, config] : o.backends) {
    // The world starts on the scenario's own environment; the map takes the crane's link clouds
    // from it, the crane posed at q (the self-filter's crane), its surroundings declared free as
    // the server does at its first update, and one whole sweep merged untimed.
    CollisionWorld world(model, scenario.collision, EnvironmentGeometry(initial), CreateBackend(config));
    world.SetMappedVolume(initial.mapped_volume_W);
    world.Update(q);
    std::vector<const LinkCloud*> clouds;
    std::vector<int> watched;
    for (int l = 0; l < model.num_links(); ++l) clouds.push_back(world.link_cloud(l));
    for (const WatchedPair& p : world.pairs())
      if (p.link_b < 0) watched.push_back(p.link_a);
    LiveMap map(scene.processing.working_area, map_options, clouds, noise);
    for (const Aabb& box : scene.declared_free) map.space().DeclareFree(box);
    map.PoseCrane(world.kinematics().X_WL);
    map.DeclareFreeAroundCrane(watched, scenario.perception.start_free);
    Batches batches{scene, scene_W, o.batch_points, scenario.scene, 0, Scan{}, 0};
    {
      ScannerConfig config = scene.scanner;
      config.seed = scene.scanner.seed;  // the first state: the scene's own sweep, whole
      map.Merge(map.SelfFilter(SimulateScan(scene_W, config)), 0.0);
    }
    world.ReplaceEnvironment(EnvironmentGeometry(map.environment()));
    std::vector<double> ready, filter, merge, rebuild, backend;
    std::size_t env_points = 0;
    const auto started = std::chrono::steady_clock::now();
    Progress progress("bench update " + name, static_cast<std::size_t>(o.batches), o.json);
    for (int b = 1; b <= o.batches; ++b) {
      progress.Update(static_cast<std::size_t>(b - 1));
      const Scan batch = batches.Next();
      const auto t0 = std::chrono::steady_clock::now();
      map.PoseCrane(world.kinematics().X_WL);
      const Scan filtered = map.SelfFilter(batch);
      const double t_filter = Since(t0);
      const auto t1 = std::chrono::steady_clock::now();
      map.space().Insert(filtered, map_options.map_max_range, no_return, 0.1 * static_cast<double>(b));
      const double t_merge = Since(t1);
      const auto t2 = std::chrono::steady_clock::now();
      map.Rebuild();
      const double t_rebuild = Since(t2);
      const auto t3 = std::chrono::steady_clock::now();
      world.ReplaceEnvironment(EnvironmentGeometry(map.environment()));
      world.SetMappedVolume(map.environment().mapped_volume_W);
      const double t_backend = Since(t3);
      ready.push_back(Since(t0));
      filter.push_back(t_filter);
      merge.push_back(t_merge);
      rebuild.push_back(t_rebuild);
      backend.push_back(t_backend);
      env_points = map.environment().cloud.size();
      if (Since(started) > 1e3 * o.budget) break;
    }
    progress.Finish();
    // Query-ready: the world answers from the new environment (the first cycle after it).
    world.Update(q);
    const TimeStats r = Summarize(ready), f = Summarize(filter), m = Summarize(merge), rb = Summarize(rebuild), be = Summarize(backend);
    rows.push_back({{"backend", name}, {"batch_points", o.batch_points}, {"batches", ready.size()}, {"environment_points", env_points},
                    {"ready_ms", Stats(r)}, {"self_filter_ms", Stats(f)}, {"merge_ms", Stats(m)}, {"rebuild_ms", Stats(rb)},
                    {"backend_ms", Stats(be)}});
    if (!o.json)
      std::cout << std::left << std::setw(14) << name << std::right << std::setw(9) << ready.size() << std::setw(10) << env_points
                << std::fixed << std::setprecision(1) << std::setw(14) << r.median << std::setw(11) << r.p99 << std::setw(11) << r.max
                << std::setw(12) << f.median << std::setw(12) << m.median << std::setw(13) << rb.median << std::setw(13) << be.median
                << std::setw(13) << be.p99 << "\n";
  }
  if (!o.json)
    std::cout << "\n(ready: self-filter, merge into the grid, environment rebuilt, the backend's new trees; the server adds its "
                 "monitor's backend; a batch of 0.1 s of two 32-beam lidars is ~20 000 returns)\n";
  return rows;
}

}  // namespace craneguard::tools
