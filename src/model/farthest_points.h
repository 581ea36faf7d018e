#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

namespace craneguard::internal {

/// Greedy farthest-point selection: starting with candidates[0], each next pick is the candidate
/// farthest from every pick so far (the first such candidate on ties). The result is the same,
/// bit for bit, as the plain O(count × candidates) loop; candidates are kept in spatial blocks so
/// a pick only visits the blocks it can still bring closer, which late in the selection is few.
struct FarthestPoints {
  std::vector<std::size_t> picks;      ///< indices into the candidates, in the order chosen
  double last_farthest_sq = 0.0;       ///< after the last pick: the largest squared distance left
};

/// count ≤ candidates.size() and candidates not empty (the caller checks).
FarthestPoints SelectFarthestPoints(const std::vector<Eigen::Vector3d>& candidates, std::size_t count);

}  // namespace craneguard::internal
