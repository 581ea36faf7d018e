#include "craneguard/model/surface_sampler.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "craneguard/common/error.h"
#include "craneguard/model/covering_radius.h"
#include "model/farthest_points.h"

namespace craneguard {
namespace {

// splitmix64: a fixed, portable generator (std distributions differ between libraries).
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

 private:
  uint64_t state_;
};

// Draws area-weighted uniform points on the surface.
class SurfaceDrawer {
 public:
  explicit SurfaceDrawer(const TriangleMesh& mesh) : mesh_(mesh) {
    cumulative_.reserve(mesh.num_triangles());
    double total = 0.0;
    for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
      total += 0.5 * (Vertex(t, 1) - Vertex(t, 0)).cross(Vertex(t, 2) - Vertex(t, 0)).norm();
      cumulative_.push_back(total);
    }
    area_ = total;
  }
  double area() const { return area_; }
  Eigen::Vector3d Draw(Rng* rng) const {
    const double r = rng->Uniform() * area_;
    const auto it = std::upper_bound(cumulative_.begin(), cumulative_.end(), r);
    const Eigen::Index t = std::min<Eigen::Index>(it - cumulative_.begin(), mesh_.triangles.cols() - 1);
    double u = rng->Uniform(), v = rng->Uniform();
    if (u + v > 1.0) { u = 1.0 - u; v = 1.0 - v; }
    return Vertex(t, 0) + u * (Vertex(t, 1) - Vertex(t, 0)) + v * (Vertex(t, 2) - Vertex(t, 0));
  }

 private:
  Eigen::Vector3d Vertex(Eigen::Index t, int k) const { return mesh_.vertices.col(mesh_.triangles(k, t)); }
  const TriangleMesh& mesh_;
  std::vector<double> cumulative_;
  double area_ = 0.0;
};

uint64_t Fnv1a(const std::string& s) {
  uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

}  // namespace

SampledSurface SampleSurface(const TriangleMesh& mesh, const SamplerOptions& options) {
  CG_THROW_UNLESS(options.num_points >= 1 && options.num_points <= kMaxSamplePoints, "the sample count (num_points) must be in [1, ",
                  kMaxSamplePoints, "], got ", options.num_points);
  CG_THROW_UNLESS(options.candidates_per_point >= 1 && options.candidates_per_point <= 1000,
                  "candidates_per_point must be in [1, 1000], got ", options.candidates_per_point);
  CG_THROW_UNLESS(options.covering_tolerance_m > 0, "covering_tolerance_m must be > 0 m, got ", options.covering_tolerance_m);
  CG_THROW_UNLESS(!mesh.empty(), "the mesh has no triangles");
  CheckMeshWithinReach(mesh);
  const SurfaceDrawer drawer(mesh);
  CG_THROW_UNLESS(drawer.area() > 0.0, "the mesh has zero surface area");
  Rng rng(options.seed);

  // Candidate pool: random surface points plus the vertices, which FPS needs to reach corners.
  const std::size_t n = static_cast<std::size_t>(options.num_points);
  const std::size_t random_count = std::max<std::size_t>(n * static_cast<std::size_t>(options.candidates_per_point), 4096);
  const std::size_t vertex_stride = std::max<std::size_t>(1, mesh.num_vertices() / random_count + 1);
  std::vector<Eigen::Vector3d> candidates;
  candidates.reserve(random_count + mesh.num_vertices() / vertex_stride + 1);
  for (std::size_t i = 0; i < random_count; ++i) candidates.push_back(drawer.Draw(&rng));
  for (std::size_t v = 0; v < mesh.num_vertices(); v += vertex_stride) candidates.push_back(mesh.vertices.col(static_cast<Eigen::Index>(v)));

  // Farthest-point selection: each new sample is the candidate farthest from those chosen.
  const internal::FarthestPoints selected = internal::SelectFarthestPoints(candidates, n);
  SampledSurface out;
  out.surface_area_m2 = drawer.area();
  out.cloud.points.resize(3, static_cast<Eigen::Index>(n));
  for (std::size_t k = 0; k < n; ++k) out.cloud.points.col(static_cast<Eigen::Index>(k)) = candidates[selected.picks[k]].cast<float>();
  const double last_farthest_sq = selected.last_farthest_sq;  // the farthest candidate from every sample

  // Covering radius: proven by subdividing every triangle (covering_radius.h). The pool's
  // farthest remaining candidate is a surface point at a known distance: a lower bound that
  // lets the subdivision prune most triangles at once.
  const double pool_lower = n < candidates.size() ? std::sqrt(std::max(0.0, last_farthest_sq)) - 1e-6 : 0.0;
  const CoveringRadiusBound bound = BoundCoveringRadius(mesh, out.cloud, options.covering_tolerance_m, pool_lower);
  out.covering_radius_m = bound.upper_m;
  out.covering_radius_lower_m = bound.lower_m;
  return out;
}

std::vector<LinkCloud> SampleRobot(const RobotModel& model, const SamplerOptions& options) {
  std::vector<LinkCloud> clouds;
  for (int l = 0; l < model.num_links(); ++l) {
    const Link& link = model.link(l);
    if (link.collision_mesh.empty()) continue;
    SamplerOptions link_options = options;
    link_options.seed = options.seed ^ Fnv1a(link.name);
    clouds.push_back({l, link.name, SampleSurface(link.collision_mesh, link_options)});
  }
  return clouds;
}

}  // namespace craneguard
