#include "craneguard/model/covering_radius.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "common/number_text.h"
#include "geometry/cloud_kd_tree.h"

#include "craneguard/common/error.h"
#include "craneguard/io/mesh_io.h"

namespace craneguard {
namespace {

using internal::CloudAdaptorDouble;
using internal::NumberText;
using KdTree = internal::CloudKdTreeDouble;

static_assert(kMaxCoveringCoordinate_m == kMaxMeshCoordinate, "a sampled mesh reaches as far as a mesh file");

struct SubTriangle {
  Eigen::Vector3d v[3];
  double near[3];  // each vertex's distance to its nearest sample, known from the parent
  int depth;
};

// Candidates for U(T): the samples nearest the centroid. Any subset gives a valid upper bound; the
// nearest few almost always contain the minimiser.
constexpr unsigned kCandidates = 8;
// Rounding of the distances (double, within kMaxCoveringCoordinate_m): lower bounds are trusted
// only to this.
constexpr double kRoundingSlack = 1e-6;

}  // namespace

void CheckMeshWithinReach(const TriangleMesh& mesh) {
  const Eigen::Index nv = mesh.vertices.cols();
  for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t)
    for (int k = 0; k < 3; ++k)
      if (mesh.triangles(k, t) < 0 || mesh.triangles(k, t) >= nv)
        throw ArgumentError("the mesh's triangle " + std::to_string(t) + " names vertex " + std::to_string(mesh.triangles(k, t)) +
                            "; the mesh has vertices 0 to " + std::to_string(nv - 1));
  for (Eigen::Index v = 0; v < nv; ++v) {
    const Eigen::Vector3d p = mesh.vertices.col(v);
    if (!p.allFinite()) throw ArgumentError("the mesh's vertex " + std::to_string(v) + " has a coordinate that is not finite");
    if (!(p.norm() <= kMaxCoveringCoordinate_m))
      throw ArgumentError("the mesh's vertex " + std::to_string(v) + " lies " + NumberText(p.norm()) + " m from the origin, beyond the " +
                          NumberText(kMaxCoveringCoordinate_m) + " m a sampled mesh may reach");
  }
}

CoveringRadiusBound BoundCoveringRadius(const TriangleMesh& mesh, const PointCloud& samples, double tolerance_m,
                                        double known_lower_m, int max_depth) {
  if (samples.empty()) throw ArgumentError("the covering radius needs at least one sample");
  if (!(tolerance_m > 0)) throw ArgumentError("the covering radius's tolerance must be > 0 m, got " + NumberText(tolerance_m));
  if (!std::isfinite(known_lower_m)) throw ArgumentError("the covering radius's known lower bound must be finite, got " + NumberText(known_lower_m));
  CheckMeshWithinReach(mesh);
  // Samples drawn from a mesh within the reach, rounded to float, lie within this.
  const double sample_reach = kMaxCoveringCoordinate_m * (1 + 1e-6);
  for (Eigen::Index i = 0; i < samples.points.cols(); ++i) {
    const Eigen::Vector3d p = samples.points.col(i).cast<double>();
    if (!(p.allFinite() && p.norm() <= sample_reach))
      throw ArgumentError("sample " + std::to_string(i) + " (" + NumberText(p.x()) + ", " + NumberText(p.y()) + ", " + NumberText(p.z()) +
                          ") is not finite or lies beyond the " + NumberText(kMaxCoveringCoordinate_m) + " m from the origin a sampled mesh may reach");
  }
  CloudAdaptorDouble adaptor{&samples.points};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const unsigned k = static_cast<unsigned>(std::min<std::size_t>(kCandidates, samples.size()));
  auto sample = [&](unsigned i) { return samples.points.col(static_cast<Eigen::Index>(i)).cast<double>(); };
  // Every distance within the reach is finite, so the tree always finds k samples.
  auto nearest = [&](const Eigen::Vector3d& p) {
    unsigned index = 0;
    double d_sq = 0;
    if (tree.knnSearch(p.data(), 1, &index, &d_sq) != 1) throw ArgumentError("no sample is at a finite distance");
    return (p - sample(index)).norm();
  };

  CoveringRadiusBound out;
  double lower = std::max(0.0, known_lower_m);
  std::vector<double> vertex_near(static_cast<std::size_t>(mesh.vertices.cols()));
  for (Eigen::Index v = 0; v < mesh.vertices.cols(); ++v) {
    vertex_near[static_cast<std::size_t>(v)] = nearest(mesh.vertices.col(v));
    lower = std::max(lower, vertex_near[static_cast<std::size_t>(v)]);
  }
  double upper = 0.0;
  std::array<unsigned, kCandidates> index{};
  std::array<double, kCandidates> d_sq{};
  std::vector<SubTriangle> stack;
  for (Eigen::Index t = 0; t < mesh.triangles.cols(); ++t) {
    const auto corner = [&](int k) { return static_cast<std::size_t>(mesh.triangles(k, t)); };
    stack.push_back({{mesh.vertices.col(mesh.triangles(0, t)), mesh.vertices.col(mesh.triangles(1, t)),
                      mesh.vertices.col(mesh.triangles(2, t))},
                     {vertex_near[corner(0)], vertex_near[corner(1)], vertex_near[corner(2)]},
                     0});
    while (!stack.empty()) {
      const SubTriangle s = stack.back();
      stack.pop_back();
      ++out.sub_triangles;
      const Eigen::Vector3d c = (s.v[0] + s.v[1] + s.v[2]) / 3.0;
      const std::size_t found = tree.knnSearch(c.data(), k, index.data(), d_sq.data());
      double u = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < found; ++i) {
        const Eigen::Vector3d p = sample(index[i]);
        u = std::min(u, std::max({(s.v[0] - p).norm(), (s.v[1] - p).norm(), (s.v[2] - p).norm()}));
      }
      const double l = std::max({s.near[0], s.near[1], s.near[2], nearest(c)});
      lower = std::max(lower, l);
      if (u <= lower - kRoundingSlack) continue;  // nothing in T is farther than a point already found
      if (u - l <= tolerance_m || s.depth >= max_depth) {
        upper = std::max(upper, u);
        continue;
      }
      const Eigen::Vector3d m01 = 0.5 * (s.v[0] + s.v[1]), m12 = 0.5 * (s.v[1] + s.v[2]), m20 = 0.5 * (s.v[2] + s.v[0]);
      const double n01 = nearest(m01), n12 = nearest(m12), n20 = nearest(m20);
      const int d = s.depth + 1;
      stack.push_back({{s.v[0], m01, m20}, {s.near[0], n01, n20}, d});
      stack.push_back({{m01, s.v[1], m12}, {n01, s.near[1], n12}, d});
      stack.push_back({{m20, m12, s.v[2]}, {n20, n12, s.near[2]}, d});
      stack.push_back({{m01, m12, m20}, {n01, n12, n20}, d});
    }
  }
  // Every pruned triangle had U below a distance some surface point has, so the largest leaf U or
  // that distance bounds every surface point.
  out.upper_m = std::max(upper, lower);
  out.lower_m = std::max(0.0, lower - kRoundingSlack);
  return out;
}

}  // namespace craneguard
