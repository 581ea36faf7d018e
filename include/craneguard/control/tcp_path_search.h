#pragma once
/// @file
/// A search for a TCP path that keeps the whole crane clear of what it knows of its surroundings:
/// A* over a grid of TCP positions anchored at the start, each position judged by the crane's
/// own clearance there (every link, the load hanging plumb, against the environment, its unknown
/// space and the mapped volume's wall). Because every link is judged, not only the load, the
/// search finds what an operator would do: lift the load over a low obstacle, or swing the booms
/// around or inside a tall one. Deterministic: the same inputs give the same path. Not
/// real-time (it evaluates up to max_evaluations positions); guidance calls it on events.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "craneguard/geometry/box.h"

namespace craneguard {

/// The crane's clearance with its TCP at p_WG, m: the smallest distance of any link to what the
/// crane knows (+inf when nothing is within the pairs' margins; -inf when the TCP cannot be put
/// there). `q` is the seed configuration in, and the configuration that puts the TCP there out,
/// so a path's positions are judged in one continuous motion.
using ClearanceAt = std::function<double(const Eigen::Vector3d& p_WG, Eigen::VectorXd* q)>;

struct TcpPathSearchParams {
  double cell = 0.3;             ///< m, grid spacing, > 0
  double clearance = 0.25;       ///< m every position of the path keeps, except near its ends
  double end_clearance = 0.05;   ///< m within end_radius of the start and the goal, which may be near things
  double end_radius = 0.6;       ///< m
  int max_evaluations = 6000;    ///< positions judged before the search gives up, ≥ 1
};

struct TcpPathSearchResult {
  bool found = false;
  /// From the start to the goal (both included), shortened: each point sees the next along a
  /// straight segment whose samples (every cell/2) keep the clearance.
  std::vector<Eigen::Vector3d> path_W;
  int evaluations = 0;  ///< positions judged, the search's and the shortening's
  std::string why;      ///< when not found
};

/// Whether every sample (every cell/2) of the straight segment start→goal keeps the clearance the
/// search would ask there; the first sample that does not is `blocked_at`. Counts its judgements
/// in `evaluations` when not null.
bool StraightTcpPathClear(const Eigen::Vector3d& start_W, const Eigen::VectorXd& q_start, const Eigen::Vector3d& goal_W,
                          const TcpPathSearchParams& params, const ClearanceAt& clearance_at, Eigen::Vector3d* blocked_at = nullptr,
                          int* evaluations = nullptr);

/// `bounds`: the volume the TCP stays in (empty: unbounded, the grid's ±1000 cells).
TcpPathSearchResult SearchTcpPath(const Eigen::Vector3d& start_W, const Eigen::VectorXd& q_start, const Eigen::Vector3d& goal_W,
                                  const Aabb& bounds, const TcpPathSearchParams& params, const ClearanceAt& clearance_at);

/// How much of what is to be seen the crane would see with its TCP at p_WG in configuration q
/// (a count, ≥ 0).
using ViewScore = std::function<int(const Eigen::Vector3d& p_WG, const Eigen::VectorXd& q)>;

struct TcpViewpointResult {
  bool found = false;                 ///< a position with a score ≥ 1 was reached
  std::vector<Eigen::Vector3d> path_W;  ///< from the start to the viewpoint, shortened as SearchTcpPath's
  Eigen::VectorXd q;                  ///< the configuration at the viewpoint
  int score = 0;                      ///< its score
  int evaluations = 0;                ///< positions judged (clearance and score each count once)
  std::string why;                    ///< when not found
};

/// A viewpoint: over the same grid, every position reachable from the start through positions
/// that keep the clearance, nearest first (Dijkstra, travel along the grid), the one with the
/// highest score; ties go to the nearer. Stops at the first position scoring `enough`, or when
/// max_evaluations are used. The start itself is not a viewpoint (the crane is already there).
/// Near the start the clearance relaxes to end_clearance, as a path's.
TcpViewpointResult SearchTcpViewpoint(const Eigen::Vector3d& start_W, const Eigen::VectorXd& q_start, const Aabb& bounds,
                                      const TcpPathSearchParams& params, const ClearanceAt& clearance_at, const ViewScore& score,
                                      int enough);

}  // namespace craneguard
