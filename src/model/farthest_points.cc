#include "model/farthest_points.h"

#include <algorithm>
#include <limits>
#include <numeric>

namespace craneguard::internal {
namespace {

constexpr std::size_t kBlockSize = 64;
// A block is skipped only when its box is farther than its farthest candidate's distance by more
// than rounding can explain, so skipping never hides an update the plain loop would make.
constexpr double kSkipSlack = 1e-9;

struct Block {
  std::size_t begin = 0, end = 0;  // into the blocked order
  Eigen::Vector3d lo, hi;
  double max_sq = std::numeric_limits<double>::infinity();
  std::size_t arg = 0;             // blocked position of the first (lowest original index) maximum
};

// Orders the candidates into blocks of ≤ kBlockSize by splitting the longest side at the median.
void Split(const std::vector<Eigen::Vector3d>& p, std::vector<std::size_t>* order, std::size_t begin,
           std::size_t end, std::vector<Block>* blocks) {
  Eigen::Vector3d lo = p[(*order)[begin]], hi = lo;
  for (std::size_t i = begin; i < end; ++i) {
    lo = lo.cwiseMin(p[(*order)[i]]);
    hi = hi.cwiseMax(p[(*order)[i]]);
  }
  if (end - begin <= kBlockSize) {
    Block b;
    b.begin = begin;
    b.end = end;
    b.lo = lo;
    b.hi = hi;
    b.arg = begin;
    blocks->push_back(b);
    return;
  }
  Eigen::Index axis;
  (hi - lo).maxCoeff(&axis);
  const std::size_t mid = begin + (end - begin) / 2;
  std::nth_element(order->begin() + static_cast<std::ptrdiff_t>(begin), order->begin() + static_cast<std::ptrdiff_t>(mid),
                   order->begin() + static_cast<std::ptrdiff_t>(end),
                   [&](std::size_t a, std::size_t b) { return p[a][axis] < p[b][axis]; });
  Split(p, order, begin, mid, blocks);
  Split(p, order, mid, end, blocks);
}

double BoxDistanceSq(const Block& b, const Eigen::Vector3d& q) {
  const Eigen::Vector3d d = (b.lo - q).cwiseMax(q - b.hi).cwiseMax(0.0);
  return d.squaredNorm();
}

}  // namespace

FarthestPoints SelectFarthestPoints(const std::vector<Eigen::Vector3d>& candidates, std::size_t count) {
  FarthestPoints out;
  if (candidates.empty() || count == 0) return out;
  std::vector<std::size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::vector<Block> blocks;
  Split(candidates, &order, 0, order.size(), &blocks);
  std::vector<Eigen::Vector3d> point(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) point[i] = candidates[order[i]];
  std::vector<double> dist_sq(order.size(), std::numeric_limits<double>::infinity());

  out.picks.reserve(count);
  std::size_t pick = 0;  // original index
  for (std::size_t k = 0; k < count; ++k) {
    out.picks.push_back(pick);
    const Eigen::Vector3d chosen = candidates[pick];
    double farthest = -1.0;
    std::size_t next = 0;
    for (Block& b : blocks) {
      if (BoxDistanceSq(b, chosen) * (1.0 - kSkipSlack) <= b.max_sq) {
        b.max_sq = -1.0;
        for (std::size_t i = b.begin; i < b.end; ++i) {
          const double d = (point[i] - chosen).squaredNorm();
          if (d < dist_sq[i]) dist_sq[i] = d;
          if (dist_sq[i] > b.max_sq || (dist_sq[i] == b.max_sq && order[i] < order[b.arg])) {
            b.max_sq = dist_sq[i];
            b.arg = i;
          }
        }
      }
      if (b.max_sq > farthest || (b.max_sq == farthest && order[b.arg] < next)) {
        farthest = b.max_sq;
        next = order[b.arg];
      }
    }
    pick = next;
    out.last_farthest_sq = farthest;
  }
  return out;
}

}  // namespace craneguard::internal
