#include "craneguard/control/tcp_path_search.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <sstream>
#include <tuple>
#include <unordered_map>

namespace craneguard {
namespace {

constexpr int kGridHalf = 1000;  // cells either way of the start

struct Cell {
  int i = 0, j = 0, k = 0;
};

// Cells, and the midpoints of diagonal steps on the doubled grid, each a key of their own.
int64_t Key(const Cell& c, int half = kGridHalf) {
  const int64_t span = 2 * int64_t{half} + 1;
  return ((int64_t{c.i} + half) * span + (int64_t{c.j} + half)) * span + (int64_t{c.k} + half);
}

// The clearance a position must keep: less near the ends, which may lie near things.
double RequiredClearance(const Eigen::Vector3d& p, const Eigen::Vector3d& start, const Eigen::Vector3d& goal,
                         const TcpPathSearchParams& params) {
  const bool near_end = (p - start).norm() <= params.end_radius || (p - goal).norm() <= params.end_radius;
  return near_end ? params.end_clearance : params.clearance;
}

// Every sample (cell/2 apart) of the segment a→b keeps its clearance, judged in one motion from q.
bool SegmentClear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, Eigen::VectorXd q, const Eigen::Vector3d& start,
                  const Eigen::Vector3d& goal, const TcpPathSearchParams& params, const ClearanceAt& clearance_at, int* evaluations,
                  Eigen::Vector3d* blocked_at) {
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / (0.5 * params.cell))));
  for (int s = 1; s < n; ++s) {
    const Eigen::Vector3d p = a + (b - a) * (static_cast<double>(s) / n);
    ++*evaluations;
    if (!(clearance_at(p, &q) >= RequiredClearance(p, start, goal, params))) {
      if (blocked_at) *blocked_at = p;
      return false;
    }
  }
  return true;
}

struct Node {
  Cell cell;
  double g = std::numeric_limits<double>::infinity();
  int64_t parent = -1;
  bool closed = false;
  bool clear = false;
  Eigen::VectorXd q;
};

class Search {
 public:
  Search(const Eigen::Vector3d& start, const Eigen::Vector3d& goal, const Aabb& bounds, const TcpPathSearchParams& params,
         const ClearanceAt& clearance_at)
      : start_(start), goal_(goal), bounds_(bounds), params_(params), clearance_at_(clearance_at) {}

  /// Viewpoint mode: no goal to head for (Dijkstra); the position with the best score is the end.
  void SeekView(const ViewScore* score, int enough) {
    score_ = score;
    enough_ = enough;
  }
  const Eigen::VectorXd& end_q() const { return end_q_; }
  int end_score() const { return end_score_; }

  Eigen::Vector3d Position(const Cell& c) const { return start_ + params_.cell * Eigen::Vector3d(c.i, c.j, c.k); }

  bool Judge(const Eigen::Vector3d& p, Eigen::VectorXd* q) {
    ++evaluations_;
    return clearance_at_(p, q) >= RequiredClearance(p, start_, goal_, params_);
  }

  TcpPathSearchResult Run(const Eigen::VectorXd& q_start) {
    TcpPathSearchResult result;
    std::unordered_map<int64_t, Node> nodes;
    std::unordered_map<int64_t, bool> mids;  // diagonal steps' midpoints: clear or not
    // (f, order, key): ties go to the node queued first, so the search is deterministic.
    using Entry = std::tuple<double, int64_t, int64_t>;
    std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open;
    int64_t order = 0;
    Node& s = nodes[Key(Cell{})];
    s.g = 0;
    s.clear = true;
    s.q = q_start;
    const auto heuristic = [this](const Eigen::Vector3d& p) { return score_ ? 0.0 : (p - goal_).norm(); };
    open.emplace(heuristic(start_), order++, Key(Cell{}));
    int64_t reached = -1, best = -1;
    int best_score = 0;
    while (!open.empty() && evaluations_ < params_.max_evaluations) {
      const int64_t key = std::get<2>(open.top());
      open.pop();
      Node& n = nodes.at(key);
      if (n.closed) continue;
      n.closed = true;
      const Eigen::Vector3d p = Position(n.cell);
      if (score_) {
        if (key != Key(Cell{})) {
          ++evaluations_;
          const int v = (*score_)(p, n.q);
          if (v > best_score) {
            best_score = v;
            best = key;
          }
          if (v >= enough_) break;
        }
      } else if ((p - goal_).norm() <= params_.cell) {
        reached = key;
        break;
      }
      const Cell c = n.cell;
      const double g = n.g;
      const Eigen::VectorXd q = n.q;  // the map may rehash below
      for (int di = -1; di <= 1; ++di)
        for (int dj = -1; dj <= 1; ++dj)
          for (int dk = -1; dk <= 1; ++dk) {
            if (di == 0 && dj == 0 && dk == 0) continue;
            const Cell m{c.i + di, c.j + dj, c.k + dk};
            if (std::abs(m.i) > kGridHalf || std::abs(m.j) > kGridHalf || std::abs(m.k) > kGridHalf) continue;
            const Eigen::Vector3d pm = Position(m);
            if (!bounds_.empty() && !bounds_.Contains(pm)) continue;
            const int64_t mk = Key(m);
            auto it = nodes.find(mk);
            if (it == nodes.end()) {
              Node fresh;
              fresh.cell = m;
              fresh.q = q;
              fresh.clear = Judge(pm, &fresh.q);
              it = nodes.emplace(mk, std::move(fresh)).first;
            }
            Node& nm = it->second;
            if (!nm.clear || nm.closed) continue;
            const int steps = di * di + dj * dj + dk * dk;
            const double gm = g + params_.cell * std::sqrt(static_cast<double>(steps));
            if (gm < nm.g) {
              // A diagonal step is longer than a cell: both ends clear do not keep its middle
              // clear of something thin, so the middle is judged too (once, shared by the steps
              // that cross there).
              if (steps > 1) {
                const Cell mid{2 * c.i + di, 2 * c.j + dj, 2 * c.k + dk};
                const int64_t midk = Key(mid, 2 * kGridHalf + 1);
                auto known = mids.find(midk);
                if (known == mids.end()) {
                  Eigen::VectorXd q_mid = q;
                  known = mids.emplace(midk, Judge(0.5 * (p + pm), &q_mid)).first;
                }
                if (!known->second) continue;
              }
              nm.g = gm;
              nm.parent = key;
              open.emplace(gm + heuristic(pm), order++, mk);
            }
          }
    }
    if (score_ && best >= 0) {
      reached = best;
      end_q_ = nodes.at(best).q;
      end_score_ = best_score;
    }
    if (reached < 0) {
      std::ostringstream why;
      if (score_) {
        why << "no position reachable keeping " << params_.clearance << " m clearance on a " << params_.cell << " m grid sees it ("
            << evaluations_ << " positions judged" << (open.empty() ? ", every reachable one" : ", max_evaluations reached") << ")";
        result.why = why.str();
        result.evaluations = evaluations_;
        return result;
      }
      why << (open.empty() ? "no path keeps " : "no path found within max_evaluations ")
          << (open.empty() ? "" : std::to_string(params_.max_evaluations) + " positions keeping ") << params_.clearance
          << " m clearance on a " << params_.cell << " m grid (" << evaluations_ << " positions judged)";
      result.why = why.str();
      result.evaluations = evaluations_;
      return result;
    }
    // The chain back to the start, then the goal.
    std::vector<int64_t> chain;
    for (int64_t k = reached; k >= 0; k = nodes.at(k).parent) chain.push_back(k);
    std::vector<Eigen::Vector3d> raw;
    std::vector<const Eigen::VectorXd*> raw_q;
    for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
      const Node& n = nodes.at(*it);
      raw.push_back(Position(n.cell));
      raw_q.push_back(&n.q);
    }
    if (!score_) {
      raw.push_back(goal_);
      raw_q.push_back(raw_q.back());
    }
    // Shortened: from each kept point, as far along the chain as a straight segment stays clear.
    result.path_W.push_back(raw.front());
    std::size_t i = 0;
    while (i + 1 < raw.size()) {
      std::size_t j = i + 1;
      while (j + 1 < raw.size() && SegmentClear(raw[i], raw[j + 1], *raw_q[i], start_, goal_, params_, clearance_at_, &evaluations_, nullptr)) ++j;
      result.path_W.push_back(raw[j]);
      i = j;
    }
    result.found = true;
    result.evaluations = evaluations_;
    return result;
  }

 private:
  Eigen::Vector3d start_, goal_;
  Aabb bounds_;
  TcpPathSearchParams params_;
  const ClearanceAt& clearance_at_;
  int evaluations_ = 0;
  const ViewScore* score_ = nullptr;
  int enough_ = 1;
  Eigen::VectorXd end_q_;
  int end_score_ = 0;
};

}  // namespace

bool StraightTcpPathClear(const Eigen::Vector3d& start_W, const Eigen::VectorXd& q_start, const Eigen::Vector3d& goal_W,
                          const TcpPathSearchParams& params, const ClearanceAt& clearance_at, Eigen::Vector3d* blocked_at,
                          int* evaluations) {
  int count = 0;
  if (!(params.cell > 0) || !std::isfinite(params.cell) || !start_W.allFinite() || !goal_W.allFinite()) return false;
  const bool clear = SegmentClear(start_W, goal_W, q_start, start_W, goal_W, params, clearance_at, &count, blocked_at);
  if (evaluations) *evaluations += count;
  return clear;
}

TcpPathSearchResult SearchTcpPath(const Eigen::Vector3d& start_W, const Eigen::VectorXd& q_start, const Eigen::Vector3d& goal_W,
                                  const Aabb& bounds, const TcpPathSearchParams& params, const ClearanceAt& clearance_at) {
  TcpPathSearchResult result;
  if (!(params.cell > 0) || !std::isfinite(params.cell) || params.max_evaluations < 1 || !start_W.allFinite() || !goal_W.allFinite()) {
    result.why = "bad search input (cell must be > 0, max_evaluations ≥ 1, start and goal finite)";
    return result;
  }
  return Search(start_W, goal_W, bounds, params, clearance_at).Run(q_start);
}

TcpViewpointResult SearchTcpViewpoint(const Eigen::Vector3d& start_W, const Eigen::VectorXd& q_start, const Aabb& bounds,
                                      const TcpPathSearchParams& params, const ClearanceAt& clearance_at, const ViewScore& score,
                                      int enough) {
  TcpViewpointResult result;
  if (!(params.cell > 0) || !std::isfinite(params.cell) || params.max_evaluations < 1 || !start_W.allFinite() || !score) {
    result.why = "bad search input (cell must be > 0, max_evaluations ≥ 1, the start finite, a score function)";
    return result;
  }
  // The start is both ends: near it the clearance relaxes, as a path's does near its start.
  Search search(start_W, start_W, bounds, params, clearance_at);
  search.SeekView(&score, std::max(1, enough));
  const TcpPathSearchResult path = search.Run(q_start);
  result.found = path.found;
  result.path_W = path.path_W;
  result.evaluations = path.evaluations;
  result.why = path.why;
  if (path.found) {
    result.q = search.end_q();
    result.score = search.end_score();
  }
  return result;
}

}  // namespace craneguard
