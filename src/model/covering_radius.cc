#include "craneguard/model/covering_radius.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "geometry/cloud_kd_tree.h"

#include "craneguard/common/error.h"

namespace craneguard {
namespace {

using internal::CloudAdaptor;
using KdTree = internal::CloudKdTree;

struct SubTriangle {
  Eigen::Vector3d v[3];
  double near[3];  // each vertex's distance to its nearest sample, known from the parent
  int depth;
};

// Candidates for U(T): the samples nearest the centroid. Any subset gives a valid upper bound; the
// nearest few almost always contain the minimiser.
constexpr unsigned kCandidates = 8;
// Float rounding of the k-d tree's squared distances: lower bounds are trusted only to this.
constexpr double kFloatSlack = 1e-6;

}  // namespace

CoveringRadiusBound BoundCoveringRadius(const TriangleMesh& mesh, const PointCloud& samples, double tolerance_m,
                                        double known_lower_m, int max_depth) {
  CG_THROW_UNLESS(!samples.empty(), "no samples");
  CG_THROW_UNLESS(tolerance_m > 0, "the tolerance must be > 0 m, got ", tolerance_m);
  CloudAdaptor adaptor{&samples.points};
  KdTree tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  tree.buildIndex();
  const unsigned k = static_cast<unsigned>(std::min<std::size_t>(kCandidates, samples.size()));
  auto sample = [&](unsigned i) { return samples.points.col(static_cast<Eigen::Index>(i)).cast<double>(); };
  auto nearest = [&](const Eigen::Vector3d& p) {  // exact in double for the sample the tree returns
    const float q[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    unsigned index;
    float d_sq;
    tree.knnSearch(q, 1, &index, &d_sq);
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
  std::array<float, kCandidates> d_sq{};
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
      const float q[3] = {static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z())};
      const std::size_t found = tree.knnSearch(q, k, index.data(), d_sq.data());
      double u = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < found; ++i) {
        const Eigen::Vector3d p = sample(index[i]);
        u = std::min(u, std::max({(s.v[0] - p).norm(), (s.v[1] - p).norm(), (s.v[2] - p).norm()}));
      }
      const double l = std::max({s.near[0], s.near[1], s.near[2], nearest(c)});
      lower = std::max(lower, l);
      if (u <= lower - kFloatSlack) continue;  // nothing in T is farther than a point already found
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
  out.lower_m = std::max(0.0, lower - kFloatSlack);
  return out;
}

}  // namespace craneguard
