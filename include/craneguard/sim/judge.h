#pragma once
/// @file
/// The strict judge of a simulated run: the signed clearance of the crane's true link meshes
/// against every true scene object, every moving body present (people, vehicles, stacks, where
/// their paths have them at that time) and each other (link–link, non-adjacent pairs, the
/// scenario's designed contacts excepted), at every simulation step. Positive: the surface
/// distance (FCL, mesh against mesh). Negative: minus the penetration depth, when the surfaces
/// cross or one mesh lies wholly inside the other (which a surface distance alone reads as
/// clear). Independent of the distance pipeline the controller uses: its own FCL objects from
/// the scene's meshes, never the scan.

#include <memory>
#include <string>
#include <vector>

#include "craneguard/distance/distance_backend.h"
#include "craneguard/environment/scene.h"
#include "craneguard/sim/crane_sim.h"
#include "craneguard/world/collision_world.h"

namespace craneguard {

struct JudgeStats {
  double min_clearance = std::numeric_limits<double>::infinity();  ///< m, signed (< 0: penetration)
  double min_clearance_time = 0;  ///< s
  std::string min_clearance_pair;
  double deepest_penetration = 0;  ///< m, ≥ 0
  double deepest_penetration_time = 0;
  std::string deepest_penetration_pair;
  int steps = 0;             ///< simulation steps judged
  int steps_in_contact = 0;  ///< steps with a clearance ≤ 0
  double peak_tcp_acceleration = 0;  ///< m/s², of the simulated crane
  double peak_swing = 0;             ///< rad, the grabber's tilt from plumb

  /// The safety filter's promise, measured: true clearance below d_safe (m) is a breach.
  double d_safe = 0;
  int steps_below_d_safe = 0;        ///< simulation steps with some pair's clearance < d_safe
  double time_below_d_safe = 0;      ///< s, those steps' total duration
  int cycles_below_d_safe = 0;       ///< control cycles with a step below d_safe (the run loop counts them)
  struct PairBreach {
    std::string pair;
    int steps = 0;
    double time_s = 0;
    double min_clearance = 0;        ///< m, its deepest value below d_safe (signed)
    double min_clearance_time = 0;   ///< s
  };
  std::vector<PairBreach> below_d_safe;  ///< every pair that went below d_safe, in the judge's pair order
  bool BelowDSafe() const { return steps_below_d_safe > 0; }

  /// Separation from people: the smallest clearance of any link (the base included) to any
  /// person present, exact below Judge::kPersonExactWithin (beyond, a lower bound).
  double min_person_separation = std::numeric_limits<double>::infinity();  ///< m
  double min_person_separation_time = 0;  ///< s
  std::string min_person_separation_pair;
  double separation = 0;                  ///< m, the separation measured against (MeasureSeparation)
  /// Steps with some link closer to a person than `separation` while the crane moves (an
  /// actuated joint faster than kMovingSpeed): a breach. A person may walk up to a crane that
  /// has stopped; a moving crane must never be that close.
  int steps_within_separation = 0;
  double time_within_separation = 0;      ///< s
  bool WithinSeparation() const { return steps_within_separation > 0; }
};

class Judge : public SimStepObserver {
 public:
  /// Exact clearances below `exact_within` (m); farther pairs are bounded below by their boxes.
  Judge(const RobotModel& model, const Scene& scene, const CollisionRules& rules, double exact_within = 0.3);
  /// Measures every pair against d_safe from now on (m, in [0, exact_within)): the steps, time
  /// and depth below it, per pair (JudgeStats::below_d_safe).
  void MeasureBelow(double d_safe);
  /// Counts, from now on, the steps and time some link is closer than `separation` (m, ≥ 0) to a
  /// person.
  void MeasureSeparation(double separation);
  ~Judge() override;

  /// Link–person pairs are judged exactly up to this clearance (m), so the separation is measured.
  static constexpr double kPersonExactWithin = 4.0;
  /// rad/s or m/s: an actuated joint slower than this is standing (the grabber may still swing).
  static constexpr double kMovingSpeed = 1e-3;

  /// Judges the crane at q (all joints) at time t; returns the smallest signed clearance.
  double Evaluate(const Eigen::Ref<const Eigen::VectorXd>& q, double t);
  void OnStep(const CraneSim& sim) override;

  const JudgeStats& stats() const { return stats_; }
  /// Smallest signed clearance since the last call (per control cycle, for the log).
  double TakeCycleMin() {
    const double m = cycle_min_;
    cycle_min_ = std::numeric_limits<double>::infinity();
    return m;
  }
  int num_pairs() const { return static_cast<int>(pairs_.size()); }
  const std::string& pair_name(int i) const { return pairs_[static_cast<std::size_t>(i)].name; }

  /// Signed distance of a point to a closed mesh (negative inside), brute force over triangles;
  /// exposed for tests.
  static double SignedPointDistance(const TriangleMesh& mesh, const Eigen::Vector3d& p);
  /// True when p lies inside the closed mesh (winding number).
  static bool Inside(const TriangleMesh& mesh, const Eigen::Vector3d& p);

 private:
  struct Body {
    std::string name;
    int link = -1;                      // -1: a static scene object or a moving body
    int mover = -1;                     // the scene's moving body, or -1
    bool person = false;
    std::shared_ptr<TriangleMesh> mesh;  // in the body's frame (W for scene objects)
    mutable Eigen::Matrix3Xd samples;   // surface points (vertices and area samples), body frame; EnsureSamples
    Aabb box;                           // of the mesh, body frame
    double radius = 0;                  // largest vertex distance from the body frame's origin, m
    ObjectId object = -1;
  };
  struct Pair {
    std::string name;
    int a = -1, b = -1;  // bodies
    PairId id = -1;
    // The last clearance computed and the poses it was computed at: a lower bound of the
    // clearance now, less how far either body has moved since (MovedSince).
    double last = -std::numeric_limits<double>::infinity();
    int breach = -1;  // index in JudgeStats::below_d_safe, once it went below d_safe
    int mover = -1;   // the pair's moving body, or -1
    bool person = false;  // a link against a person: never skipped, exact to kPersonExactWithin
    Eigen::Isometry3d X_WA_last = Eigen::Isometry3d::Identity(), X_WB_last = Eigen::Isometry3d::Identity();
  };
  // How far any point of a body of this radius can have moved from pose X0 to pose X1, m.
  static double MovedSince(const Eigen::Isometry3d& X0, const Eigen::Isometry3d& X1, double radius);
  double PairClearance(const Pair& pair, const KinematicsData& kin) const;
  static void EnsureSamples(const Body& b);
  Eigen::Isometry3d Pose(const Body& b, const KinematicsData& kin) const;  // at now_
  bool Present(const Pair& p) const;  // its moving body, if any, is there at now_

  const RobotModel* model_;
  std::unique_ptr<DistanceBackend> fcl_;
  std::vector<Body> bodies_;
  std::vector<Pair> pairs_;
  std::vector<double> bound_;  // per pair, this step's lower bound (Evaluate)
  KinematicsData kin_;
  std::vector<MovingBody> movers_;
  double now_ = 0;  // s, the step being judged (the moving bodies' poses)
  bool crane_moving_ = true;  // OnStep: from the actuated joints' speeds; Evaluate alone: assumed
  double exact_within_;
  JudgeStats stats_;
  double cycle_min_ = std::numeric_limits<double>::infinity();
  double last_t_ = std::numeric_limits<double>::quiet_NaN();  // the previous step's time (its duration)
  int swing_joint_ = -1;  // the first passive joint, and the model link under it
};

}  // namespace craneguard
