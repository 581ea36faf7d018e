#include "craneguard/distance/closest_pair.h"

namespace craneguard {

void TransformPoints(const Eigen::Isometry3d& X_AB, const Eigen::Matrix3Xf& points, const int32_t* index, int32_t n,
                     PointsSoA* out) noexcept {
  const Eigen::Matrix3d& R = X_AB.linear();
  const Eigen::Vector3d& t = X_AB.translation();
  double* x = out->x.data();
  double* y = out->y.data();
  double* z = out->z.data();
  for (int32_t k = 0; k < n; ++k) {
    const Eigen::Index c = index ? index[k] : k;
    const double px = points(0, c), py = points(1, c), pz = points(2, c);
    x[k] = R(0, 0) * px + R(0, 1) * py + R(0, 2) * pz + t.x();
    y[k] = R(1, 0) * px + R(1, 1) * py + R(1, 2) * pz + t.y();
    z[k] = R(2, 0) * px + R(2, 1) * py + R(2, 2) * pz + t.z();
  }
}

// Built for AVX2 and for plain x86-64; the loader picks the best the CPU runs. Both clones do
// the same IEEE operations (no FMA contraction in ISO C++ mode), so results are identical.
// The squared distances are finite sums of squares, so finite-math lets GCC vectorize the min
// reduction without changing any result.
#if defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
__attribute__((target_clones("avx2", "default")))
#endif
__attribute__((optimize("finite-math-only", "no-signed-zeros")))
ClosestPair FindClosestPair(const double* ax, const double* ay, const double* az, int32_t na, const double* bx,
                            const double* by, const double* bz, int32_t nb) noexcept {
  ClosestPair best;
  for (int32_t j = 0; j < nb; ++j) {
    const double px = bx[j], py = by[j], pz = bz[j];
    // Min over A first (vectorizable), then locate it: the inner loops carry no index.
    double m = std::numeric_limits<double>::max();
    for (int32_t i = 0; i < na; ++i) {
      const double dx = ax[i] - px, dy = ay[i] - py, dz = az[i] - pz;
      const double d = dx * dx + dy * dy + dz * dz;
      m = d < m ? d : m;
    }
    if (m < best.dist_sq) {
      for (int32_t i = 0; i < na; ++i) {
        const double dx = ax[i] - px, dy = ay[i] - py, dz = az[i] - pz;
        if (dx * dx + dy * dy + dz * dz == m) {
          best = {m, i, j};
          break;
        }
      }
    }
  }
  return best;
}

}  // namespace craneguard
