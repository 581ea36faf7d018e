// nanoflann_exact: exact point-cloud distance by a different method and a different library than
// dualtree, so that it can serve as the server's diverse monitor. The larger cloud T of a pair is
// a nanoflann k-d tree measuring in double; the smaller cloud Q is a small ball tree of its own
// (median splits, each node the centre and radius of its points). A query descends Q's ball tree
// from the root: one nanoflann nearest-neighbour search for a ball's centre gives a lower bound
// (that distance minus the radius) for every point in it, so a ball that cannot beat the best
// distance so far is skipped whole, and the points of the balls that remain are searched one by
// one. The previous query's closest pair, at the new poses, is the first bound (a warm start).
//
// Shared with dualtree: only the input points, the object and pair tables (PairwiseBackend) and
// FillPointResult. Not shared: the tree (nanoflann's own build and search), the bounding volumes
// (balls, not boxes), the arithmetic (double throughout, no float leaves), the traversal (single
// tree per ball, not dual tree).

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <vector>

#include <nanoflann.hpp>

#include "craneguard/distance/backend_registry.h"
#include "craneguard/distance/pairwise_backend.h"

namespace craneguard {
namespace {

struct DoubleAdaptor {
  const Eigen::Matrix3Xf* points;
  std::size_t kdtree_get_point_count() const { return static_cast<std::size_t>(points->cols()); }
  double kdtree_get_pt(std::size_t i, std::size_t d) const {
    return (*points)(static_cast<Eigen::Index>(d), static_cast<Eigen::Index>(i));
  }
  template <class Box>
  bool kdtree_get_bbox(Box&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, DoubleAdaptor>, DoubleAdaptor, 3, uint32_t>;

// The nearest point strictly inside a squared radius that shrinks as points are found.
struct BoundedNearest {
  double radius_sq;
  uint32_t index = std::numeric_limits<uint32_t>::max();
  std::size_t size() const { return index == std::numeric_limits<uint32_t>::max() ? 0 : 1; }
  bool full() const { return true; }
  bool addPoint(double dist_sq, uint32_t i) {
    if (dist_sq < radius_sq) {
      radius_sq = dist_sq;
      index = i;
    }
    return true;
  }
  double worstDist() const { return radius_sq; }
};

constexpr int32_t kBallPoints = 16;  // the most points a leaf ball holds
// Added to every ball's radius: covers the rounding of the centre's distance and of the radius
// itself (both ~1e-15 m at crane scale), so skipping a ball is never wrong.
constexpr double kRadiusSlack = 1e-9;  // m

struct Ball {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // object frame, m
  double radius = 0;            // m, ≥ the distance from the centre to every point in it
  int32_t begin = 0, end = 0;   // its points: order[begin, end)
  int32_t left = -1;            // children left and left + 1; −1 for a leaf
};

struct NanoflannObject {
  Eigen::Matrix3Xf points;
  DoubleAdaptor adaptor;  // points at `points`
  std::unique_ptr<Tree> tree;
  std::vector<Ball> balls;     // empty until the object is a pair's query side
  std::vector<int32_t> order;  // point indices grouped by leaf ball
};
struct NanoflannPair {
  bool q_is_a = true;
  int32_t warm_q = -1, warm_t = -1;
};

class NanoflannExactBackend final : public PairwiseBackend<NanoflannObject, NanoflannPair> {
 public:
  std::string name() const override { return "nanoflann_exact"; }
  void Configure(const BackendConfig& config) override { config.CheckOnlyKeys({}); }

 protected:
  using Object = NanoflannObject;

  void DoComputeDistance(PairId id, const Eigen::Isometry3d& X_WA, const Eigen::Isometry3d& X_WB, double margin,
                         PairResult* result) noexcept override {
    PairEntry& entry = this->pair(id);
    const Object& a = object(entry.a);
    const Object& b = object(entry.b);
    NanoflannPair& pair = entry.ws;
    const Object& q = pair.q_is_a ? a : b;
    const Object& t = pair.q_is_a ? b : a;
    const Eigen::Isometry3d X_TQ = pair.q_is_a ? X_WB.inverse() * X_WA : X_WA.inverse() * X_WB;
    Search s{q, t, X_TQ, std::nextafter(margin * margin, std::numeric_limits<double>::infinity()), -1, -1, 0};
    if (pair.warm_q >= 0) s.Offer(pair.warm_q, pair.warm_t);
    s.Descend(0);
    (pair.q_is_a ? result->examined_a : result->examined_b) = s.points_searched;
    if (s.best_q < 0) return;
    pair.warm_q = s.best_q;
    pair.warm_t = s.best_t;
    const int32_t ia = pair.q_is_a ? s.best_q : s.best_t, ib = pair.q_is_a ? s.best_t : s.best_q;
    FillPointResult(X_WA, X_WB, a.points.col(ia).cast<double>(), b.points.col(ib).cast<double>(), ia, ib, margin, result);
  }

  // The smaller cloud is searched against the larger one's tree; the searched one needs its balls.
  void PreparePair(Object& a, Object& b, NanoflannPair* p) override {
    p->q_is_a = a.points.cols() <= b.points.cols();
    p->warm_q = p->warm_t = -1;
    Object& q = p->q_is_a ? a : b;
    if (q.balls.empty()) BuildBalls(&q);
  }

  std::unique_ptr<Object> BuildObject(const ObjectGeometry& g) const override {
    CheckPoints(g);
    auto o = std::make_unique<Object>();
    o->points = g.points.points;
    o->adaptor.points = &o->points;
    o->tree = std::make_unique<Tree>(3, o->adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    o->tree->buildIndex();
    return o;
  }

 private:
  // One query's state: the best squared distance so far (strict bound) and its pair.
  struct Search {
    const Object& q;
    const Object& t;
    const Eigen::Isometry3d& X_TQ;
    double best_sq;
    int32_t best_q, best_t;
    int32_t points_searched = 0;  // of Q, each one nanoflann search (the query side's examined_*)

    // The nearest T point to x_T strictly within radius_sq, or none.
    BoundedNearest Nearest(const Eigen::Vector3d& x_T, double radius_sq) {
      BoundedNearest found{radius_sq};
      t.tree->findNeighbors(found, x_T.data(), nanoflann::SearchParams(0, 0.0, false));
      return found;
    }
    void Offer(int32_t iq, int32_t it) {
      const Eigen::Vector3d x = X_TQ * q.points.col(iq).cast<double>();
      const double d = (x - t.points.col(it).cast<double>()).squaredNorm();
      if (d < best_sq) {
        best_sq = d;
        best_q = iq;
        best_t = it;
      }
    }
    void Descend(int32_t node) {
      const Ball& ball = q.balls[static_cast<std::size_t>(node)];
      // Nothing in the ball beats the best unless some T point lies within best + radius of its centre.
      const double reach = std::sqrt(best_sq) + ball.radius;
      const BoundedNearest near = Nearest(X_TQ * ball.centre, reach * reach);
      if (near.size() == 0) return;
      if (ball.left < 0) {
        for (int32_t k = ball.begin; k < ball.end; ++k) {
          const int32_t iq = q.order[static_cast<std::size_t>(k)];
          ++points_searched;
          const BoundedNearest p = Nearest(X_TQ * q.points.col(iq).cast<double>(), best_sq);
          if (p.size() == 0) continue;
          best_sq = p.radius_sq;
          best_q = iq;
          best_t = static_cast<int32_t>(p.index);
        }
        return;
      }
      // The child whose centre is nearer T first: it tightens the bound for the other.
      const Ball& l = q.balls[static_cast<std::size_t>(ball.left)];
      const Ball& r = q.balls[static_cast<std::size_t>(ball.left + 1)];
      const Eigen::Vector3d p_near = t.points.col(static_cast<Eigen::Index>(near.index)).cast<double>();
      const bool left_first = (X_TQ * l.centre - p_near).squaredNorm() <= (X_TQ * r.centre - p_near).squaredNorm();
      Descend(left_first ? ball.left : ball.left + 1);
      Descend(left_first ? ball.left + 1 : ball.left);
    }
  };

  // Median splits on the widest axis down to kBallPoints a leaf; each ball centred on its points'
  // box, its radius the farthest of them (rounded up by kRadiusSlack). The recursion is about
  // log2(n / kBallPoints) deep: halving by count always terminates, whatever the layout.
  static void BuildBalls(Object* o) {
    const int32_t n = static_cast<int32_t>(o->points.cols());
    o->order.resize(static_cast<std::size_t>(n));
    std::iota(o->order.begin(), o->order.end(), 0);
    o->balls.clear();
    o->balls.reserve(static_cast<std::size_t>(4 * (n / kBallPoints + 1)));
    o->balls.push_back({});
    Split(o, 0, 0, n);
  }
  static void Split(Object* o, int32_t node, int32_t begin, int32_t end) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (int32_t k = begin; k < end; ++k) {
      const Eigen::Vector3d p = o->points.col(o->order[static_cast<std::size_t>(k)]).cast<double>();
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    Ball ball{0.5 * (lo + hi), 0.0, begin, end, -1};
    for (int32_t k = begin; k < end; ++k)
      ball.radius = std::max(ball.radius, (o->points.col(o->order[static_cast<std::size_t>(k)]).cast<double>() - ball.centre).norm());
    ball.radius += kRadiusSlack;
    if (end - begin > kBallPoints) {
      int axis = 0;
      (hi - lo).maxCoeff(&axis);
      const int32_t mid = begin + (end - begin) / 2;
      const Eigen::Matrix3Xf& pts = o->points;
      std::nth_element(o->order.begin() + begin, o->order.begin() + mid, o->order.begin() + end,
                       [&](int32_t i, int32_t j) { return pts(axis, i) < pts(axis, j); });
      ball.left = static_cast<int32_t>(o->balls.size());
      o->balls.push_back({});
      o->balls.push_back({});
      Split(o, ball.left, begin, mid);
      Split(o, ball.left + 1, mid, end);
    }
    o->balls[static_cast<std::size_t>(node)] = ball;
  }
};

}  // namespace
}  // namespace craneguard

CRANEGUARD_PLUGIN_ABI()

extern "C" void craneguard_register_backends(craneguard::BackendRegistry* registry) {
  registry->Register("nanoflann_exact",
                     "exact: nanoflann k-d tree in double, nearest point per point, the smaller cloud's balls culled "
                     "(a second method for the monitor)",
                     [] { return std::make_unique<craneguard::NanoflannExactBackend>(); });
}
